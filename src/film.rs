//! The film: per-pixel layers, linear, box-filtered over a pixel's samples.

use glam::{Vec3, Vec4};

use crate::output::Tonemap;

/// What one sample contributes to its pixel.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sample {
    /// Final linear RGBA (straight alpha).
    pub color: [f32; 4],
    /// The hit, if any: planar depth, unit shading normal and the four components.
    pub hit: Option<SampleHit>,
}

impl Sample {
    /// What a pixel of this one sample resolves to ([`PixelSum::resolve`]).
    #[inline]
    #[must_use]
    pub fn resolve(&self) -> ([f32; 4], f32) {
        if self.color[3] == 1.0 {
            // The sum's one-opaque-sample case, without the sum: its colour added to zero
            // (which turns -0 into +0) and its depth.
            let depth = self.hit.as_ref().map_or(f32::INFINITY, |h| h.depth);
            return ((Vec4::ZERO + Vec4::from(self.color)).to_array(), depth);
        }
        let mut p = PixelSum::default();
        p.add(self);
        p.resolve()
    }
}

/// The per-hit layers of a sample.
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleHit {
    /// Distance along the view axis (world units).
    pub depth: f32,
    /// Unit shading normal (world space), after two-sided reversal.
    pub normal: Vec3,
    /// Emission, ambient, diffuse, specular (linear RGB; zero outside `lit`).
    pub components: [Vec3; 4],
}

/// The hit a pixel reports beside its layers: that of its nearest sample (the least
/// z-depth of the point [`PixelHit::point`] holds; the first such sample in a tie).
#[derive(Clone, Copy, Debug)]
pub struct PixelHit {
    /// The renderer's primitive id ([`crate::geometry::SurfacePoint::prim_id`]), or
    /// [`PixelHit::MISS`]'s `u32::MAX` where no sample hit.
    pub prim_id: u32,
    /// The hit point relative to the eye (world axes and units), as exactly as the
    /// render's precision gives it, in f64; NaN where no sample hit.
    pub point: glam::DVec3,
}

impl PixelHit {
    /// A pixel none of whose samples hit anything.
    pub const MISS: PixelHit = PixelHit {
        prim_id: u32::MAX,
        point: glam::DVec3::NAN,
    };
}

/// One pixel's accumulated samples.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelSum {
    color: [f32; 4],
    alpha_weighted: Vec3,
    depth: f32,
    samples: u32,
    hits: u32,
}

/// One pixel's accumulated normal and components (kept only for films with layers).
#[derive(Clone, Copy, Debug, Default)]
pub struct LayerSum {
    normal: Vec3,
    components: [Vec3; 4],
}

impl LayerSum {
    /// Adds a sample's hit layers.
    #[inline]
    pub fn add(&mut self, s: &Sample) {
        if let Some(h) = &s.hit {
            self.normal += h.normal;
            for (sum, c) in self.components.iter_mut().zip(h.components) {
                *sum += c;
            }
        }
    }
}

impl PixelSum {
    /// Forgets the colours added so far (the other layers stay).
    pub fn clear_color(&mut self) {
        self.color = [0.0; 4];
        self.alpha_weighted = Vec3::ZERO;
    }

    /// Adds one sample's colour only.
    #[inline]
    pub fn add_color(&mut self, color: [f32; 4]) {
        let [r, g, b, a] = color;
        for (sum, x) in self.color.iter_mut().zip(color) {
            *sum += x;
        }
        self.alpha_weighted += Vec3::new(r, g, b) * a;
    }

    /// The pixel's colour (alpha-weighted mean colour, mean alpha) and depth (nearest
    /// hit, `+inf` without one).
    #[inline]
    #[must_use]
    pub fn resolve(&self) -> ([f32; 4], f32) {
        let depth = if self.hits > 0 {
            self.depth
        } else {
            f32::INFINITY
        };
        if self.samples == 1 && self.color[3] == 1.0 {
            // One opaque sample: itself, as the division below would give it (`rgb * 1 /
            // 1`), without dividing.
            return (self.color, depth);
        }
        let n = self.samples.max(1) as f32;
        let alpha = self.color[3] / n;
        let rgb = if self.color[3] > 0.0 {
            self.alpha_weighted / self.color[3]
        } else {
            Vec3::new(self.color[0], self.color[1], self.color[2]) / n
        };
        ([rgb.x, rgb.y, rgb.z, alpha], depth)
    }

    /// Adds a hit sample whose colour is added later ([`PixelSum::add_color`]).
    #[inline]
    pub fn add_depth(&mut self, depth: f32) {
        self.samples += 1;
        self.depth = if self.hits == 0 {
            depth
        } else {
            self.depth.min(depth)
        };
        self.hits += 1;
    }

    /// Counts a sample that hit nothing (its colour added with [`PixelSum::add_color`]).
    #[inline]
    pub fn add_miss(&mut self) {
        self.samples += 1;
    }

    /// Adds a sample.
    #[inline]
    pub fn add(&mut self, s: &Sample) {
        self.add_color(s.color);
        self.samples += 1;
        if let Some(h) = &s.hit {
            self.depth = if self.hits == 0 {
                h.depth
            } else {
                self.depth.min(h.depth)
            };
            self.hits += 1;
        }
    }
}

/// How a PNG maps linear colour to 8 bits: the tone map and the exposure in stops.
pub type PngLook = (Tonemap, f64);

/// Whole rows of a [`Film`] to render: a [`Band`] of it, or the rows of a film for PNG,
/// whose band is rendered into a task's own buffers ([`Scratch`]) and converted.
pub(crate) enum Rows<'a> {
    Film(Band<'a>),
    Srgb8 {
        width: usize,
        out: &'a mut [[u8; 4]],
        hits: &'a mut [PixelHit],
        map: Tonemap,
        gain: f32,
    },
}

/// A task's linear colour and depth of a band of a film for PNG, reused from band to band.
#[derive(Default)]
pub(crate) struct Scratch {
    color: Vec<[f32; 4]>,
    depth: Vec<f32>,
}

impl Rows<'_> {
    /// Renders the rows with `render` (given their band): into the film, or into
    /// `scratch`, then converted to 8-bit sRGB.
    pub(crate) fn render<T>(self, scratch: &mut Scratch, render: impl FnOnce(&mut Band) -> T) -> T {
        match self {
            Rows::Film(mut band) => render(&mut band),
            Rows::Srgb8 {
                width,
                out,
                hits,
                map,
                gain,
            } => {
                let n = out.len();
                scratch.color.resize(n, [0.0; 4]);
                scratch.depth.resize(n, 0.0);
                let mut band = Band {
                    width,
                    color: &mut scratch.color[..n],
                    depth: &mut scratch.depth[..n],
                    normal: &mut [],
                    components: [&mut [], &mut [], &mut [], &mut []],
                    quantity: &mut [],
                    hits,
                };
                let result = render(&mut band);
                crate::output::png::convert(&scratch.color[..n], out, map, gain);
                result
            }
        }
    }
}

/// Whole rows of a [`Film`], each layer's part of them (empty for a film without layers).
pub(crate) struct Band<'a> {
    /// Pixels per row.
    pub(crate) width: usize,
    pub(crate) color: &'a mut [[f32; 4]],
    pub(crate) depth: &'a mut [f32],
    normal: &'a mut [Vec3],
    components: [&'a mut [Vec3]; 4],
    /// The film's `quantity` (empty when it has none): the band's pixels' samples.
    pub(crate) quantity: &'a mut [f32],
    /// The film's `hits` (empty when it has none).
    pub(crate) hits: &'a mut [PixelHit],
}

impl Band<'_> {
    /// Stores the band's pixel index `i` from its one sample `s` (and its layers, if the
    /// film has them): what [`Band::set`] stores from the sums of that sample alone, bit
    /// for bit (added to zero, divided by one), without the sums.
    #[inline]
    pub(crate) fn set_sample(&mut self, i: usize, s: &Sample) {
        (self.color[i], self.depth[i]) = s.resolve();
        // Checked here: without layers (PNG output) no call per pixel (17 instructions a
        // hit, callgrind, the bunny's `lit` frame).
        if self.has_layers() {
            self.set_layers(i, s.hit.as_ref());
        }
    }

    /// Stores the band's pixel index `i` as a miss of one sample whose resolved colour is
    /// `color`: what [`Band::set_sample`] stores for it, bit for bit.
    #[inline]
    pub(crate) fn set_miss(&mut self, i: usize, color: [f32; 4]) {
        (self.color[i], self.depth[i]) = (color, f32::INFINITY);
        if let Some(normal) = self.normal.get_mut(i) {
            *normal = Vec3::ZERO;
            for layer in &mut self.components {
                layer[i] = Vec3::ZERO;
            }
        }
    }

    /// [`Band::set_miss`] of each of the band's pixel indices `pixels`.
    #[inline]
    pub(crate) fn set_misses(&mut self, pixels: std::ops::Range<usize>, color: [f32; 4]) {
        fill_misses(
            &mut self.color[pixels.clone()],
            &mut self.depth[pixels.clone()],
            color,
        );
        if self.has_layers() {
            self.normal[pixels.clone()].fill(Vec3::ZERO);
            for layer in &mut self.components {
                layer[pixels.clone()].fill(Vec3::ZERO);
            }
        }
    }

    /// Stores the depth and normal (if the film has layers) of the band's pixel index `i`
    /// from the hit of its one sample, its planar depth and shading normal (`None` for a
    /// miss), as [`Band::set_sample`] stores them; its colour and components are not
    /// written.
    #[inline]
    pub(crate) fn set_geometry(&mut self, i: usize, hit: Option<(f32, Vec3)>) {
        self.depth[i] = hit.map_or(f32::INFINITY, |h| h.0);
        if let Some(normal) = self.normal.get_mut(i) {
            *normal = hit.map_or(Vec3::ZERO, |h| (Vec3::ZERO + h.1).normalize_or_zero());
        }
    }

    /// Whether the film has normal and component layers.
    #[inline]
    pub(crate) fn has_layers(&self) -> bool {
        !self.normal.is_empty()
    }

    /// Stores the layers (if the film has them) of the band's pixel index `i` from the hit
    /// of its one sample (`None` for a miss), as [`Band::set_sample`] stores them.
    #[inline]
    pub(crate) fn set_layers(&mut self, i: usize, hit: Option<&SampleHit>) {
        if let Some(normal) = self.normal.get_mut(i) {
            *normal = hit.map_or(Vec3::ZERO, |h| (Vec3::ZERO + h.normal).normalize_or_zero());
            let components = hit.map_or([Vec3::ZERO; 4], |h| h.components);
            for (layer, c) in self.components.iter_mut().zip(components) {
                layer[i] = Vec3::ZERO + c;
            }
        }
    }

    /// Stores the band's pixel index `i` from its accumulated samples (and layers, if the
    /// film has them).
    #[inline]
    pub(crate) fn set(&mut self, i: usize, p: &PixelSum, l: Option<&LayerSum>) {
        (self.color[i], self.depth[i]) = p.resolve();
        if let (Some(normal), Some(l)) = (self.normal.get_mut(i), l) {
            // Zero without a hit: a reused film keeps nothing of its last image.
            *normal = if p.hits > 0 {
                l.normal.normalize_or_zero()
            } else {
                Vec3::ZERO
            };
            // Misses add nothing to the components: zero without a hit.
            let n = p.samples.max(1) as f32;
            for (layer, c) in self.components.iter_mut().zip(l.components) {
                layer[i] = c / n;
            }
        }
    }
}

/// Each of `colors` set to `color` and each of `depths` (as many) to `+inf`: a row of a
/// block of 16 pixels in 16 and 2 vector stores, others in one loop for both.
#[inline]
pub(crate) fn fill_misses(colors: &mut [[f32; 4]], depths: &mut [f32], color: [f32; 4]) {
    if let (Ok(c), Ok(d)) = (
        <&mut [_; 16]>::try_from(&mut *colors),
        <&mut [_; 16]>::try_from(&mut *depths),
    ) {
        *c = [color; 16];
        *d = [f32::INFINITY; 16];
        return;
    }
    for (c, d) in colors.iter_mut().zip(depths) {
        *c = color;
        *d = f32::INFINITY;
    }
}

/// The finished image: one value per pixel per layer, row 0 at the top.
#[derive(Clone, Debug)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGBA, straight (unassociated) alpha. Colour is the alpha-weighted mean of
    /// the samples' colours, alpha their mean: with one sample, exactly the sample.
    pub color: Vec<[f32; 4]>,
    /// Nearest planar depth among the pixel's hits; `+inf` where nothing was hit.
    pub depth: Vec<f32>,
    /// Mean unit shading normal of the hits, renormalised; zero where nothing was hit.
    /// Empty when the film was made without layers.
    pub normal: Vec<Vec3>,
    /// Emission, ambient, diffuse, specular: means over all samples (misses count as 0).
    /// Empty when the film was made without layers.
    pub components: [Vec<Vec3>; 4],
    /// Depth shading with a fitted range: each sample's quantity (NaN for a miss), pixel by
    /// pixel, until the range is known, kept with the film to be reused with it. Empty
    /// otherwise.
    pub(crate) quantity: Vec<f32>,
    /// Each pixel's nearest hit (primitive and point), when the renderer was asked for
    /// them ([`crate::Renderer::with_hits`]); empty otherwise.
    pub hits: Vec<PixelHit>,
    /// A film for PNG alone ([`Film::for_png`]): its pixels in 8-bit sRGB, converted as
    /// each band is rendered with this tone map and exposure (`color` and `depth` are then
    /// empty).
    pub(crate) srgb8: Option<(Vec<[u8; 4]>, PngLook)>,
}

impl Film {
    /// A film of zeros everywhere, depth too (the renderer writes every pixel); without
    /// `layers` it keeps only colour and depth.
    #[must_use]
    pub fn new(width: u32, height: u32, layers: bool) -> Film {
        let n = width as usize * height as usize;
        let m = if layers { n } else { 0 };
        Film {
            width,
            height,
            // Zeroed allocations (pages the system zeroes as they are first written, by
            // the tasks that write them) rather than up to 80 bytes per pixel stored here.
            color: vec![[0.0; 4]; n],
            depth: vec![0.0; n],
            normal: bytemuck::zeroed_vec(m),
            components: std::array::from_fn(|_| bytemuck::zeroed_vec(m)),
            quantity: Vec::new(),
            hits: Vec::new(),
            srgb8: None,
        }
    }

    /// A film for a PNG alone, of `width` x `height` pixels: each band's linear colour is
    /// converted to 8-bit sRGB (`exposure` in stops, then `tonemap`) as soon as it is
    /// rendered, bit for bit the PNG of a [`Film::new`], and only those 4 bytes a pixel are
    /// kept (a band's linear colour and depth live in buffers each task reuses): a fifth
    /// of the memory touched for the first time. It has no `color`, `depth` or layers; a
    /// frame that needs them (depth shading with a fitted range) replaces it with a
    /// [`Film::new`].
    #[must_use]
    pub fn for_png(width: u32, height: u32, tonemap: Tonemap, exposure: f64) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            srgb8: Some((vec![[0; 4]; n], (tonemap, exposure))),
            ..Film::new(0, 0, false)
        }
    }

    /// The 8-bit sRGB pixels of a film for PNG ([`Film::for_png`]) and the tone map and
    /// exposure they were converted with.
    #[must_use]
    pub fn srgb8(&self) -> Option<(&[[u8; 4]], PngLook)> {
        self.srgb8.as_ref().map(|(p, s)| (&p[..], *s))
    }

    /// The number of pixels.
    #[must_use]
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Whether this film has `width` x `height` pixels and, with `layers`, its layers
    /// (a film for PNG has none).
    #[must_use]
    pub fn fits(&self, width: u32, height: u32, layers: bool) -> bool {
        let n = width as usize * height as usize;
        if let Some((pixels, _)) = &self.srgb8 {
            return (self.width, self.height) == (width, height) && pixels.len() == n && !layers;
        }
        (self.width, self.height) == (width, height)
            && self.color.len() == n
            && self.depth.len() == n
            && (self.normal.len() == n) == layers
            && self.components.iter().all(|c| (c.len() == n) == layers)
    }

    /// The normal of pixel index `i` (zero in a film without layers).
    #[must_use]
    pub fn normal_at(&self, i: usize) -> Vec3 {
        self.normal.get(i).copied().unwrap_or(Vec3::ZERO)
    }

    /// Component `k` (emission, ambient, diffuse, specular) of pixel index `i` (zero in a
    /// film without layers).
    #[must_use]
    pub fn component_at(&self, k: usize, i: usize) -> Vec3 {
        self.components[k].get(i).copied().unwrap_or(Vec3::ZERO)
    }

    /// The film cut into bands of `rows` rows each (the last may have fewer), top to
    /// bottom, for writing in parallel.
    pub(crate) fn bands(&mut self, rows: usize) -> Vec<Rows<'_>> {
        let band = (rows * self.width as usize).max(1);
        let width = self.width as usize;
        if let Some((pixels, (map, exposure))) = &mut self.srgb8 {
            let mut hits = self.hits.chunks_mut(band);
            let (map, gain) = (*map, crate::output::png::gain(*exposure));
            return pixels
                .chunks_mut(band)
                .map(|out| Rows::Srgb8 {
                    width,
                    out,
                    hits: hits.next().unwrap_or_default(),
                    map,
                    gain,
                })
                .collect();
        }
        let samples = (self.quantity.len())
            .checked_div(self.color.len())
            .unwrap_or(0)
            .max(1);
        let mut normal = self.normal.chunks_mut(band);
        let mut quantity = self.quantity.chunks_mut(band * samples);
        let mut hits = self.hits.chunks_mut(band);
        let [c0, c1, c2, c3] = &mut self.components;
        let mut components = [c0, c1, c2, c3].map(|c| c.chunks_mut(band));
        self.color
            .chunks_mut(band)
            .zip(self.depth.chunks_mut(band))
            .map(|(color, depth)| {
                Rows::Film(Band {
                    width,
                    color,
                    depth,
                    normal: normal.next().unwrap_or_default(),
                    quantity: quantity.next().unwrap_or_default(),
                    hits: hits.next().unwrap_or_default(),
                    components: components.each_mut().map(|c| c.next().unwrap_or_default()),
                })
            })
            .collect()
    }

    /// Pixel index of `(x, y)`.
    #[must_use]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }
}
