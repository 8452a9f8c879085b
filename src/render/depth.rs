//! Depth shading: each hit's quantity (depth or elevation), coloured once the range is
//! known. A fitted range spans the image's hits, so the whole image is traced before any
//! pixel is coloured: the film keeps each sample's quantity meanwhile.

use glam::{DVec3, Vec3};
use rayon::prelude::*;
use wide::{f32x4, f64x4};

use super::hit::f32s;
use super::tile::{Centres, Kernel, Output, Row, Shaded, Sink, Slot, Taken, Traced};
use super::trace::Trace;
use super::Renderer;
use crate::film::{fill_misses, Band, Film, LayerSum, PixelSum, Sample, SampleHit};
use crate::geometry::Hit;
use crate::modes::{DepthQuantity, Ramp};

/// The least and greatest of some quantities, none NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Span {
    lo: f32,
    hi: f32,
}

impl Span {
    /// The span of no value: [`Span::union`]'s identity.
    pub(super) const EMPTY: Span = Span {
        lo: f32::INFINITY,
        hi: f32::NEG_INFINITY,
    };

    /// The smallest span holding both (plain comparisons: one `minss` and one `maxss`).
    #[inline]
    pub(super) fn union(self, other: Span) -> Span {
        Span {
            lo: if other.lo < self.lo {
                other.lo
            } else {
                self.lo
            },
            hi: if other.hi > self.hi {
                other.hi
            } else {
                self.hi
            },
        }
    }

    /// A fitted range `[lo, hi]`.
    fn range(self) -> [f64; 2] {
        [f64::from(self.lo), f64::from(self.hi)]
    }
}

/// A depth-shaded sample: its colour (the ramp's, unresolved: a pixel of one sample is
/// this colour as it is), its planar depth (NaN for a miss) and, for a film's normal layer,
/// the normal of the side seen.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct DepthSample {
    color: [f32; 4],
    depth: f32,
    normal: Vec3,
}

impl DepthSample {
    /// The sample as a hit's layers hold it: its normal, no components.
    #[inline]
    fn hit(&self) -> Option<SampleHit> {
        (!self.depth.is_nan()).then(|| SampleHit {
            depth: self.depth,
            normal: self.normal,
            ..SampleHit::default()
        })
    }
}

impl Shaded for DepthSample {
    #[inline]
    fn store(&self, band: &mut Band, i: usize) {
        band.color[i] = self.color;
        band.depth[i] = if self.depth.is_nan() {
            f32::INFINITY
        } else {
            self.depth
        };
        if band.has_layers() {
            band.set_layers(i, self.hit().as_ref());
        }
    }
    #[inline]
    fn miss_color(&self) -> [f32; 4] {
        self.color
    }
    #[inline]
    fn add_to(&self, pixel: &mut PixelSum, layers: Option<&mut LayerSum>) {
        let sample = Sample {
            color: self.color,
            hit: self.hit(),
        };
        sample.add_to(pixel, layers);
    }
}

/// The kernel of `depth`: each hit's quantity, coloured by the ramp, or without one kept
/// in the film to be coloured later; no light is evaluated, no surface computed but for a
/// film's normal layer.
pub(super) struct DepthKernel {
    ramp: Option<Ramp>,
    layers: bool,
    /// Whether every ray starts at the eye and the tree keeps its planes
    /// ([`Trace::eye_points4`]).
    eye: bool,
    span: Span,
}

impl DepthKernel {
    pub(super) fn new(ramp: Option<Ramp>, layers: bool, eye: bool) -> Self {
        DepthKernel {
            ramp,
            layers,
            eye,
            span: Span::EMPTY,
        }
    }
}

/// Up to four hits of a block waiting to be shaded together: lane `l` holds a hit and its
/// ray, its slot and which of its pixel's samples it is.
struct Group<'b, R: Trace> {
    hits: Waiting<'b, R>,
    slots: [Slot; 4],
    samples: [u32; 4],
}

/// A group's hits and rays, lane by lane (lanes past the group's count repeat its last).
type Lanes<'b, R> = ([&'b Hit<R>; 4], [&'b <R as Trace>::Ray; 4]);

/// Up to four hits waiting to be shaded together, with their rays (`None` in lanes not yet
/// filled).
type Waiting<'b, R> = [Option<(&'b Hit<R>, &'b <R as Trace>::Ray)>; 4];

impl DepthKernel {
    /// The hits and rays of lanes `..n` of `group` (`n` in `1..=4`), the last repeated.
    #[inline(always)]
    fn lanes<'b, R: Trace>(hits: &Waiting<'b, R>, n: usize) -> Lanes<'b, R> {
        let lanes = [0, 1, 2, 3].map(|l| hits[l.min(n - 1)].expect("a hit in each lane"));
        (lanes.map(|l| l.0), lanes.map(|l| l.1))
    }

    /// The colours, planar depths and quantities of four hits (lanes `..n` counted in the
    /// span when there is no ramp), four lanes at a time; colours are zero without a ramp.
    #[inline(always)]
    fn colors4<R: Trace>(
        &mut self,
        r: &Renderer,
        (hits, rays): Lanes<'_, R>,
        n: usize,
    ) -> ([[f32; 4]; 4], [f32; 4], [f32; 4]) {
        let points = match self.eye {
            true => R::eye_points4(r, hits, rays),
            false => R::points4(r, hits, rays),
        };
        let (qs, depths) = r.depth_quantities4(points);
        let colors = match &self.ramp {
            Some(ramp) => ramp.colors4(qs, r.scene.image.background),
            None => {
                for &q in &qs[..n] {
                    self.span = self.span.union(Span { lo: q, hi: q });
                }
                [[0.0; 4]; 4]
            }
        };
        (colors, depths, qs)
    }

    /// Shades the hits of lanes `..n` of `group` (`n` in `1..=4`) into `sink`.
    #[inline(always)]
    fn shade4<R: Trace, O: Output>(
        &mut self,
        r: &Renderer,
        group: &Group<'_, R>,
        n: usize,
        sink: &mut Sink<'_, '_, DepthSample, O>,
    ) {
        let (hits, rays) = Self::lanes(&group.hits, n);
        let (colors, depths, qs) = self.colors4(r, (hits, rays), n);
        for l in 0..n {
            if self.ramp.is_none() {
                sink.defer(group.slots[l].pixel, group.samples[l], qs[l]);
            }
            let normal = match self.layers {
                true => r.seen_normal(hits[l], rays[l]),
                false => Vec3::ZERO,
            };
            let sample = DepthSample {
                color: colors[l],
                depth: depths[l],
                normal,
            };
            sink.put(group.slots[l], sample);
        }
    }

    /// [`Kernel::shade`] of a block of pixel centres whose samples go straight into the
    /// band (one per pixel) without layers, row by row: each row's pixels written as misses
    /// at once, then each hit's colour and depth (and without a ramp its quantity) over
    /// them: what [`DepthSample::store`] writes.
    fn shade_rows<'b, R: Trace>(
        &mut self,
        r: &Renderer,
        rows: impl Iterator<Item = Row<'b, R>>,
        band: &mut Band,
    ) {
        let Band {
            color,
            depth,
            quantity,
            ..
        } = band;
        let defer = self.ramp.is_none();
        let miss = match self.ramp {
            Some(_) => r.scene.image.background,
            None => [0.0; 4],
        };
        let mut queue = Queue::<R>::default();
        let mut n = 0;
        for (row, rays, hits) in rows {
            fill_misses(&mut color[row.clone()], &mut depth[row.clone()], miss);
            if defer {
                quantity[row.clone()].fill(f32::NAN);
            }
            for ((i, ray), hit) in row.zip(rays).zip(hits) {
                let Some(hit) = hit else {
                    continue;
                };
                // `n < 4` always: the mask lets the compiler see it.
                let l = n & 3;
                (queue.hits[l], queue.rays[l], queue.pixels[l]) = (*hit, *ray, i);
                n += 1;
                if n == 4 {
                    self.put4(r, &queue, 4, (&mut **color, &mut **depth, &mut **quantity));
                    n = 0;
                }
            }
        }
        if n > 0 {
            // The lanes beyond the hits repeat the last.
            for l in n..4 {
                (queue.hits[l], queue.rays[l]) = (queue.hits[n - 1], queue.rays[n - 1]);
            }
            self.put4(r, &queue, n, (color, depth, quantity));
        }
    }

    /// Writes the colours, depths and (without a ramp) quantities of the first `n` hits of
    /// `queue` (`n` in `1..=4`; its four lanes hold hits) to their pixels of a band's
    /// colour, depth and quantity, as [`DepthKernel::shade_rows`] does.
    #[inline(always)]
    fn put4<R: Trace>(
        &mut self,
        r: &Renderer,
        queue: &Queue<R>,
        n: usize,
        (color, depth, quantity): (&mut [[f32; 4]], &mut [f32], &mut [f32]),
    ) {
        let hits = [0, 1, 2, 3].map(|l| &queue.hits[l]);
        let rays = [0, 1, 2, 3].map(|l| &queue.rays[l]);
        let (colors, depths, qs) = self.colors4(r, (hits, rays), n);
        let depths = f32x4::from(depths);
        let depths = depths.is_nan().blend(f32x4::splat(f32::INFINITY), depths);
        let depths = depths.to_array();
        // One length for both: one bounds check a pixel.
        let len = color.len().min(depth.len());
        let (color, depth) = (&mut color[..len], &mut depth[..len]);
        for l in 0..n.min(4) {
            let i = queue.pixels[l];
            color[i] = colors[l];
            depth[i] = depths[l];
        }
        if self.ramp.is_none() {
            for l in 0..n.min(4) {
                quantity[queue.pixels[l]] = qs[l];
            }
        }
    }
}

/// Up to four hits of a block waiting to be shaded together by
/// [`DepthKernel::shade_rows`]: lane `l`'s hit, ray and pixel in the band.
struct Queue<R: Trace> {
    hits: [Hit<R>; 4],
    rays: [R::Ray; 4],
    pixels: [usize; 4],
}

impl<R: Trace> Default for Queue<R> {
    fn default() -> Self {
        Queue {
            hits: [Hit::default(); 4],
            rays: [R::Ray::default(); 4],
            pixels: [0; 4],
        }
    }
}

impl<'a, R: Trace> Kernel<'a, R> for DepthKernel {
    type Shaded = DepthSample;

    fn miss(&self, r: &Renderer) -> DepthSample {
        DepthSample {
            // Without a ramp the colour is made later, from the quantity.
            color: match self.ramp {
                Some(_) => r.scene.image.background,
                None => [0.0; 4],
            },
            depth: f32::NAN,
            normal: Vec3::ZERO,
        }
    }

    fn shade<O: Output, T: Taken<'a>>(
        &mut self,
        r: &Renderer,
        block: &Traced<'_, 'a, R, T>,
        sink: &mut Sink<'_, '_, DepthSample, O>,
    ) {
        if !O::PER_BLOCK && !self.layers {
            // One sample per pixel, straight into the band.
            if let Some(rows) = block.centre_rows() {
                self.shade_rows(r, rows, sink.band);
                return;
            }
        }
        // Hits four at a time: their points and quantities computed in four lanes.
        let mut group = Group {
            hits: [None; 4],
            slots: [Slot::default(); 4],
            samples: [0; 4],
        };
        let mut n = 0;
        block.for_each(|t| {
            let Some(hit) = t.hit else {
                if self.ramp.is_none() {
                    sink.defer(t.at.pixel, t.at.sample, f32::NAN);
                }
                sink.put_miss(t.slot());
                return;
            };
            // `n < 4` always: the mask lets the compiler see it.
            let l = n & 3;
            group.hits[l] = Some((hit, t.ray));
            group.slots[l] = t.slot();
            group.samples[l] = t.at.sample;
            n += 1;
            if n == 4 {
                self.shade4(r, &group, 4, sink);
                n = 0;
            }
        });
        if n > 0 {
            self.shade4(r, &group, n, sink);
        }
    }

    fn misses<O: Output>(&mut self, block: &Centres, sink: &mut Sink<'_, '_, DepthSample, O>) {
        for (k, pixels) in block.rows() {
            if self.ramp.is_none() {
                // One sample per pixel: the pixel's quantity.
                sink.band.quantity[pixels.clone()].fill(f32::NAN);
            }
            sink.put_misses(k, pixels);
        }
    }

    fn span(&self) -> Span {
        self.span
    }
}

impl Renderer<'_> {
    /// Depth shading's quantity at an eye-relative hit point `p` ([`Trace::point`]):
    /// planar depth, or elevation `P . axis` in world space. In f64, rounded once (the
    /// other modes' depth comes from the point in their precision: in f32 it may differ in
    /// the last bit).
    pub(super) fn depth_quantity(&self, p: DVec3) -> f32 {
        match self.scene.depth_shading.quantity {
            DepthQuantity::Depth => p.dot(self.camera.forward).abs() as f32,
            DepthQuantity::Elevation => {
                let world = self.accel.origin() + p;
                world.dot(DVec3::from(self.scene.depth_shading.axis)) as f32
            }
        }
    }

    /// [`Renderer::depth_quantity`] of four points (x, y and z, lane by lane), and their
    /// planar depths: the same values, four lanes at a time.
    #[inline(always)]
    fn depth_quantities4(&self, [x, y, z]: [f64x4; 3]) -> ([f32; 4], [f32; 4]) {
        let dot = |v: DVec3, [x, y, z]: [f64x4; 3]| {
            x * f64x4::splat(v.x) + y * f64x4::splat(v.y) + z * f64x4::splat(v.z)
        };
        let narrow = |v: f64x4| crate::simd::narrow(v).to_array();
        let depth = narrow(dot(self.camera.forward, [x, y, z]).abs());
        let q = match self.scene.depth_shading.quantity {
            DepthQuantity::Depth => depth,
            DepthQuantity::Elevation => {
                let o = self.accel.origin();
                let world = [
                    f64x4::splat(o.x) + x,
                    f64x4::splat(o.y) + y,
                    f64x4::splat(o.z) + z,
                ];
                let axis = DVec3::from(self.scene.depth_shading.axis);
                narrow(dot(axis, world))
            }
        };
        (q, depth)
    }

    /// The unit shading normal of the side seen at `hit` of `ray`, for the normal layer.
    #[inline(never)]
    fn seen_normal<R: Trace>(&self, hit: &Hit<R>, ray: &R::Ray) -> Vec3 {
        let (org, dir) = R::ends(ray);
        let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
        let sp = self.accel.surface(hit, org, dir, tris, spheres);
        let (n, _) = R::shading(self).side(sp.n, sp.material, sp.back_facing, sp.color);
        f32s::<R>(n)
    }

    /// The colour of a sample of quantity `q` (NaN for a miss: the background).
    pub(super) fn depth_color(&self, q: f32, ramp: &Ramp) -> [f32; 4] {
        if q.is_nan() {
            return self.scene.image.background;
        }
        ramp.color(q).extend(1.0).to_array()
    }

    /// The whole image into `film` with a range fitted to its hits: every sample traced,
    /// its quantity kept in the film's `quantity`, then each pixel coloured.
    pub(super) fn render_deferred(&self, film: &mut Film, progress: &(dyn Fn(u64) + Sync)) {
        let image = &self.scene.image;
        let spp = image.samples as usize;
        film.quantity.resize(film.color.len() * spp, f32::NAN);
        let region = [0, 0, image.width, image.height];
        let span = self.render_bands_in(region, film, None, progress);
        let ramp = self.scene.depth_shading.ramp(span.range());
        /// Pixels coloured per task.
        const CHUNK: usize = 4096;
        (film.color.par_chunks_mut(CHUNK))
            .zip(film.quantity.par_chunks(CHUNK * spp))
            .for_each(|(colors, qs)| {
                for (c, qs) in colors.iter_mut().zip(qs.chunks_exact(spp)) {
                    if let [q] = qs {
                        // One sample: its colour as it is.
                        *c = self.depth_color(*q, &ramp);
                        continue;
                    }
                    // Counted as misses: a pixel's colour does not depend on which of its
                    // samples hit.
                    let mut p = PixelSum::default();
                    for &q in qs {
                        p.add_color(self.depth_color(q, &ramp));
                        p.add_miss();
                    }
                    *c = p.resolve().0;
                }
            });
    }

    /// The range depth shading colours over: the scene's, or else fitted to the whole
    /// image's hits (their rays traced, into a film of colour and quantity alone; no light
    /// is evaluated).
    pub(super) fn depth_range_of_image(&self) -> [f64; 2] {
        if let Some(range) = self.scene.depth_shading.range {
            return range;
        }
        let image = &self.scene.image;
        let mut film = Film::new(image.width, image.height, false);
        film.quantity = vec![f32::NAN; film.color.len() * image.samples as usize];
        let region = [0, 0, image.width, image.height];
        self.render_bands_in(region, &mut film, None, &|_| {})
            .range()
    }
}
