//! The renderer: tiles of pixels, samples per pixel, one primary ray per sample, and the
//! render mode's colour at its nearest hit.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use glam::{DVec2, DVec3, Vec2, Vec3, Vec3A, Vec4};
use rayon::prelude::*;
use serde::Deserialize;

use crate::camera::{Camera, Projection, SamplePattern};
use crate::film::{Band, Film, LayerSum, PixelSum, Sample, SampleHit};
use crate::geometry::{Accel, BvhPreset, Hit, SurfacePoint};
use crate::modes::{DepthQuantity, FogDistance, Ramp};
use crate::real::{Lanes, Real, Vector};
use crate::scene::{LightDesc, Scene};
use crate::shade::{Components, Light, LightModel, Lights, Material, Viewer};

/// What a pixel shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The local illumination sum, then depth cueing.
    #[default]
    Lit,
    /// The material's diffuse colour (times its texture), then depth cueing.
    Unlit,
    /// Depth shading: intensity from depth or elevation; no light is evaluated.
    Depth,
    /// The shading normal mapped from [-1, 1] to [0, 1].
    Normals,
    /// A 2x2 mosaic of ambient, diffuse, specular and all combined.
    Components,
    /// Anti-aliased triangle edges one pixel wide over the background; sphere silhouettes.
    Wireframe,
    /// A stable colour per primitive.
    Primid,
}

/// The float precision of intersection and shading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// f32: the renderer's.
    #[default]
    F32,
    /// f64: the reference, to measure the f32 path's error.
    F64,
}

impl Mode {
    /// Every mode, in the order of [`Mode::name`]'s documentation.
    pub const ALL: [Mode; 7] = [
        Mode::Lit,
        Mode::Unlit,
        Mode::Depth,
        Mode::Normals,
        Mode::Components,
        Mode::Wireframe,
        Mode::Primid,
    ];

    /// The mode's name in scene files and on the command line: `lit` … `primid`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lit => "lit",
            Mode::Unlit => "unlit",
            Mode::Depth => "depth",
            Mode::Normals => "normals",
            Mode::Components => "components",
            Mode::Wireframe => "wireframe",
            Mode::Primid => "primid",
        }
    }
}

impl Precision {
    /// Both precisions.
    pub const ALL: [Precision; 2] = [Precision::F32, Precision::F64];

    /// The precision's name on the command line: `f32` or `f64`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
}

/// The most worker threads [`thread_pool`] starts: far beyond any core count, and below
/// the thousands whose start alone takes seconds (5000: 15.8 s).
pub const MAX_THREADS: usize = 1024;

/// A rayon pool of `threads` workers (all cores when `None`) to render in with
/// [`rayon::ThreadPool::install`]; a count outside `1..=MAX_THREADS` is refused.
pub fn thread_pool(threads: Option<usize>) -> crate::Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if !(1..=MAX_THREADS).contains(&n) {
            return Err(crate::Error::Threads {
                message: format!("{n} worker threads: expected 1 to {MAX_THREADS}"),
            });
        }
        builder = builder.num_threads(n);
    }
    builder.build().map_err(|e| crate::Error::Threads {
        message: format!("cannot start the worker threads: {e}"),
    })
}

/// Lights, light model and materials in one precision, relative to the eye: what the
/// renderer and the shading query evaluate [`Lights::shade`] with.
pub(crate) struct Shading<R: Real> {
    pub(crate) lights: Lights<R>,
    pub(crate) model: LightModel<R>,
    pub(crate) materials: Vec<[Material<R>; 2]>,
}

impl<R: Real> Shading<R> {
    pub(crate) fn new(scene: &Scene, camera: &Camera) -> Self {
        let eye = camera.eye;
        let lights: Vec<Light<R>> = scene
            .lights
            .iter()
            .filter(|l| contributes(l))
            .map(|l| {
                LightDesc {
                    position: (DVec3::from(l.position) - eye).to_array(),
                    ..*l
                }
                .to_light()
            })
            .collect();
        let s = &scene.shading;
        let viewer = if s.local_viewer && camera.projection() == Projection::Perspective {
            Viewer::Local(R::V3::ZERO)
        } else {
            Viewer::Infinite(R::V3::of((-camera.forward).to_array()))
        };
        let [r, g, b, _] = s.ambient;
        let model = LightModel {
            ambient: R::V3::of([r, g, b]),
            viewer,
            specular_model: s.model,
        };
        Shading {
            lights: Lights::new(&lights, &model),
            model,
            materials: scene
                .materials
                .iter()
                .map(|m| [m.front.to_material(), m.back.to_material()])
                .collect(),
        }
    }
}

/// Whether a light can change any pixel: enabled, and some colour non-zero. The others
/// are dropped before rendering (they add exactly zero).
pub fn contributes(l: &LightDesc) -> bool {
    l.enabled
        && [l.ambient, l.diffuse, l.specular]
            .iter()
            .flatten()
            .any(|&c| c != 0.0)
}

/// Tracing in one precision: camera rays and closest hits.
trait Trace: Real {
    /// A ray as the traversal takes it: origin and unit direction.
    type Ray: Copy + Send;
    /// The origin and direction of `ray`.
    fn ends(ray: &Self::Ray) -> (Self::V3, Self::V3);
    /// The rays through image positions `at` (pixels), appended to `out`.
    fn rays(view: &Camera, at: &[Vec2], out: &mut Vec<Self::Ray>);
    fn hit(r: &Renderer, ray: &Self::Ray) -> Option<Hit<Self>>;
    /// Where `ray` meets the surface at `hit`, as exactly as this precision allows, in f64.
    fn point(r: &Renderer, hit: &Hit<Self>, ray: &Self::Ray) -> DVec3;
    /// [`Trace::hit`] of each ray, written to `hits` (one by one unless overridden).
    fn hits(r: &Renderer, rays: &[Self::Ray], hits: &mut [Option<Hit<Self>>]) {
        one_by_one(r, rays, hits);
    }
    fn shading<'r>(r: &'r Renderer) -> &'r Shading<Self>;
}

impl Trace for f32 {
    type Ray = (Vec3A, Vec3A);
    #[inline]
    fn ends(&(o, d): &(Vec3A, Vec3A)) -> (Vec3, Vec3) {
        (o.into(), d.into())
    }
    fn rays(view: &Camera, at: &[Vec2], out: &mut Vec<(Vec3A, Vec3A)>) {
        view.rays(at, |o, d| out.push((o, d)));
    }
    #[inline]
    fn hit(r: &Renderer, &(o, d): &(Vec3A, Vec3A)) -> Option<Hit<f32>> {
        r.accel.closest_hit(o, d)
    }
    #[inline(always)]
    fn point(r: &Renderer, hit: &Hit<f32>, &(o, d): &(Vec3A, Vec3A)) -> DVec3 {
        r.accel.point(hit, o, d)
    }
    fn hits(r: &Renderer, rays: &[(Vec3A, Vec3A)], hits: &mut [Option<Hit<f32>>]) {
        if r.packets {
            r.accel.closest_hits(rays, hits);
        } else {
            one_by_one(r, rays, hits);
        }
    }
    fn shading<'r>(r: &'r Renderer) -> &'r Shading<f32> {
        &r.shading32
    }
}

impl Trace for f64 {
    type Ray = (DVec3, DVec3);
    #[inline]
    fn ends(&ray: &(DVec3, DVec3)) -> (DVec3, DVec3) {
        ray
    }
    fn rays(view: &Camera, at: &[Vec2], out: &mut Vec<(DVec3, DVec3)>) {
        out.extend(at.iter().map(|p| view.ray_f64(p.x as f64, p.y as f64)));
    }
    fn hit(r: &Renderer, &(o, d): &(DVec3, DVec3)) -> Option<Hit<f64>> {
        r.accel
            .closest_hit_f64(o, d, &r.scene.triangles, &r.scene.spheres)
    }
    fn point(_: &Renderer, hit: &Hit<f64>, &(o, d): &(DVec3, DVec3)) -> DVec3 {
        o + d * hit.t
    }
    fn shading<'r>(r: &'r Renderer) -> &'r Shading<f64> {
        &r.shading64
    }
}

/// [`Trace::hit`] of each ray in turn.
fn one_by_one<R: Trace>(r: &Renderer, rays: &[R::Ray], hits: &mut [Option<Hit<R>>]) {
    for (ray, hit) in rays.iter().zip(hits) {
        *hit = R::hit(r, ray);
    }
}

/// A render in progress: the scene prepared for tracing in camera-relative coordinates.
pub struct Renderer<'a> {
    scene: &'a Scene,
    camera: Camera,
    accel: Accel,
    precision: Precision,
    shading32: Shading<f32>,
    shading64: Shading<f64>,
    layers: bool,
    /// Trace f32 rays in packets (else one by one: same hits, the bench's baseline).
    packets: bool,
    stop: Option<&'a AtomicBool>,
    /// Components mode: the camera of each quadrant (its own image size).
    quadrants: [Camera; 4],
    /// Wall time of the BVH build.
    pub bvh_time: Duration,
    /// The BVH's build preset, and whether it was the automatic one.
    pub preset: (BvhPreset, bool),
}

/// Side length of a square tile, in pixels.
const TILE: u32 = 16;
/// Side of the blocks of pixels whose samples are traced together, in pixels.
const BLOCK: u32 = 8;

impl<'a> Renderer<'a> {
    /// Builds the BVH (with `preset`, or [`BvhPreset::auto`] for one render of the scene) and prepares lights and
    /// materials for tracing and shading in `precision`. Everything is shifted so that the
    /// eye is the origin.
    #[must_use]
    pub fn new(scene: &'a Scene, preset: Option<BvhPreset>, precision: Precision) -> Renderer<'a> {
        let camera = Camera::new(&scene.camera, scene.image.width, scene.image.height);
        Renderer::with_camera(scene, camera, preset, precision)
    }

    /// [`Renderer::new`] seeing the scene through `camera` (for the scene's image size)
    /// instead of the scene's `[camera]` (which components mode's quadrants still use).
    #[must_use]
    pub fn with_camera(
        scene: &'a Scene,
        camera: Camera,
        preset: Option<BvhPreset>,
        precision: Precision,
    ) -> Renderer<'a> {
        let image = &scene.image;
        let started = Instant::now();
        // The rays of one render of the scene (a caller rendering many frames may pick a
        // preset for them).
        let rays = u64::from(image.width) * u64::from(image.height) * u64::from(image.samples);
        let primitives = scene.triangles.faces.len() + scene.spheres.len();
        let preset = (
            preset.unwrap_or_else(|| BvhPreset::auto(primitives, rays)),
            preset.is_none(),
        );
        let accel = Accel::build(&scene.triangles, &scene.spheres, camera.eye, preset.0);
        let bvh_time = started.elapsed();
        Renderer {
            scene,
            camera,
            accel,
            precision,
            shading32: Shading::new(scene, &camera),
            shading64: Shading::new(scene, &camera),
            layers: true,
            packets: true,
            stop: None,
            quadrants: {
                let (w, h) = (image.width, image.height);
                let (wl, ht) = half_size(image);
                [(wl, ht), (w - wl, ht), (wl, h - ht), (w - wl, h - ht)]
                    .map(|(qw, qh)| Camera::new(&scene.camera, qw.max(1), qh.max(1)))
            },
            bvh_time,
            preset,
        }
    }

    /// Sees the scene through `camera` (for the scene's image size) from now on, as
    /// [`Renderer::with_camera`] would, without building the BVH again: it is rebased to
    /// the new eye ([`Accel::rebase`]). Components mode's quadrants keep the scene's
    /// `[camera]`.
    pub fn set_camera(&mut self, camera: Camera) {
        self.accel
            .rebase(&self.scene.triangles, &self.scene.spheres, camera.eye);
        self.shading32 = Shading::new(self.scene, &camera);
        self.shading64 = Shading::new(self.scene, &camera);
        self.camera = camera;
    }

    /// A flag that, once set (e.g. by a Ctrl-C handler), makes the render skip every tile
    /// not yet started: the film is then incomplete and should be thrown away.
    #[must_use]
    pub fn with_stop(mut self, stop: &'a AtomicBool) -> Self {
        self.stop = Some(stop);
        self
    }

    /// Whether the film has normal and component layers (the default). Without them (PNG
    /// output only) the film keeps colour and depth, and `depth` mode computes nothing at
    /// a hit but its depth or elevation.
    #[must_use]
    pub fn with_layers(mut self, layers: bool) -> Self {
        self.layers = layers;
        self
    }

    /// Whether f32 rays are traced in packets of up to 64 (the default) or one by one:
    /// the same hits but for which of two primitives at exactly the same distance.
    #[must_use]
    pub fn with_packets(mut self, packets: bool) -> Self {
        self.packets = packets;
        self
    }

    /// Triangles in the BVH (degenerate ones are dropped).
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.accel.triangle_count()
    }

    /// The acceleration structure.
    #[must_use]
    pub fn accel(&self) -> &Accel {
        &self.accel
    }

    /// The lights as the f32 renderer evaluates them.
    #[must_use]
    pub fn lights(&self) -> &Lights<f32> {
        &self.shading32.lights
    }

    /// Renders the whole image on the current rayon pool; `progress` is called with the
    /// number of pixels of each finished tile. The result does not depend on the thread
    /// count.
    pub fn render(&self, progress: &(dyn Fn(u64) + Sync)) -> Film {
        let image = &self.scene.image;
        self.render_region([0, 0, image.width, image.height], progress)
    }

    /// Renders the pixels `x0 <= x < x1`, `y0 <= y < y1` of the image (`[x0, y0, x1, y1]`,
    /// within the image) into a film of that size, exactly as they are in the whole image.
    pub fn render_region(&self, region: [u32; 4], progress: &(dyn Fn(u64) + Sync)) -> Film {
        let [rx0, ry0, rx1, ry1] = region;
        let mut film = Film::new(rx1 - rx0, ry1 - ry0, self.layers);
        self.render_region_into(region, &mut film, progress);
        film
    }

    /// [`Renderer::render`] into `film`, which is reused when it has the image's size and
    /// this renderer's layers (as a viewer reuses its frame buffer: no allocation, no
    /// page of memory touched for the first time), else replaced.
    pub fn render_into(&self, film: &mut Film, progress: &(dyn Fn(u64) + Sync)) {
        let image = &self.scene.image;
        self.render_region_into([0, 0, image.width, image.height], film, progress);
    }

    /// [`Renderer::render_region`] into `film`, reused as in [`Renderer::render_into`].
    pub fn render_region_into(
        &self,
        region: [u32; 4],
        film: &mut Film,
        progress: &(dyn Fn(u64) + Sync),
    ) {
        let [rx0, ry0, rx1, ry1] = region;
        if !film.fits(rx1 - rx0, ry1 - ry0, self.layers) {
            *film = Film::new(rx1 - rx0, ry1 - ry0, self.layers);
        }
        let image = &self.scene.image;
        let depth = self.scene.shading.mode == Mode::Depth;
        if depth
            && self.scene.depth_shading.range.is_none()
            && region == [0, 0, image.width, image.height]
        {
            if image.samples == 1 {
                // One sample per pixel: each pixel's `q` waits in the film's `quantity`
                // until the range is known, then one pass colours the film.
                film.quantity.resize(film.color.len(), f32::NAN);
                let span = self.render_bands_in(region, film, None, progress);
                let ramp = self.scene.depth_shading.ramp(fitted(span));
                const CHUNK: usize = 4096;
                (film.color.par_chunks_mut(CHUNK))
                    .zip(film.quantity.par_chunks(CHUNK))
                    .for_each(|(colors, qs)| {
                        for (c, &q) in colors.iter_mut().zip(qs) {
                            *c = self.depth_color(q, &ramp);
                        }
                    });
                return;
            }
            // The range spans the image's hits: every tile is traced before any is coloured.
            let mut done = self.trace_tiles(region, progress);
            let ramp = self.scene.depth_shading.ramp(self.depth_range(&done));
            let per_band = (rx1 - rx0).div_ceil(TILE) as usize;
            film.bands(TILE as usize)
                .into_par_iter()
                .zip(done.par_chunks_mut(per_band))
                .for_each(|(mut band, tiles)| {
                    for tile in tiles {
                        self.resolve_tile(tile, &mut band, rx0, &ramp);
                    }
                });
            return;
        }
        // Each band of tiles traced and written by one task, as soon as it is traced.
        let range = if depth {
            self.depth_range_of_image()
        } else {
            [0.0; 2]
        };
        let ramp = self.scene.depth_shading.ramp(range);
        self.render_bands_in(region, film, Some(&ramp), progress);
    }

    /// [`Renderer::render_bands`] in the renderer's precision.
    fn render_bands_in(
        &self,
        region: [u32; 4],
        film: &mut Film,
        ramp: Option<&Ramp>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> (f32, f32) {
        match self.precision {
            Precision::F32 => self.render_bands::<f32>(region, film, ramp, progress),
            Precision::F64 => self.render_bands::<f64>(region, film, ramp, progress),
        }
    }

    /// Traces `region` band by band of tiles in precision `R` and writes each tile to
    /// `film` as it is done; each task reuses its buffers. Returns the span of depth
    /// mode's `q` over the hits. `ramp` colours depth mode's samples; it is `None` only
    /// for depth shading at one sample per pixel without layers, whose `q` then waits in
    /// the film's `quantity` ([`Renderer::depth_tile`]).
    fn render_bands<R: Trace>(
        &self,
        region: [u32; 4],
        film: &mut Film,
        ramp: Option<&Ramp>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> (f32, f32) {
        let [rx0, ry0, rx1, ry1] = region;
        let image = &self.scene.image;
        // One sample per pixel without layers: every mode but textured lighting and the
        // components writes straight into the film; depth shading with layers too. Several
        // samples without layers: the same modes but depth sum a block's samples per pixel
        // (`samples_tile`); depth keeps only each sample's quantity (`render_tile`).
        let lean = !self.layers && image.samples == 1;
        let untextured = self.scene.materials.iter().all(|m| m.texture.is_none());
        let mode = self.scene.shading.mode;
        // The modes whose hits `Renderer::sample` shades one by one, from one camera.
        let sampled = !matches!(mode, Mode::Depth | Mode::Lit | Mode::Components);
        let lean_depth = image.samples == 1 && mode == Mode::Depth;
        let lean_lit = lean && untextured && mode == Mode::Lit;
        let lean_other = lean && sampled;
        let lean_samples =
            !self.layers && image.samples > 1 && ((untextured && mode == Mode::Lit) || sampled);
        film.bands(TILE as usize)
            .into_par_iter()
            .enumerate()
            .map_init(
                || (Block::<R>::default(), TileResult::default()),
                |(block, tile), (b, mut band)| {
                    let y0 = ry0 + b as u32 * TILE;
                    let mut span = NO_SPAN;
                    for x0 in (rx0..rx1).step_by(TILE as usize) {
                        if self.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                            break;
                        }
                        let rect = [x0, y0, (x0 + TILE).min(rx1), (y0 + TILE).min(ry1)];
                        if lean_depth {
                            let tile_span = self.depth_tile::<R>(rect, block, &mut band, rx0, ramp);
                            span = union(span, tile_span);
                        } else if lean_lit {
                            self.lit_tile::<R>(rect, block, &mut band, rx0);
                        } else if lean_samples {
                            self.samples_tile::<R>(rect, block, &mut band, rx0);
                        } else if lean_other {
                            self.sample_tile::<R>(rect, block, &mut band, rx0);
                        } else {
                            let ramp = ramp.expect("a ramp: only lean depth colours later");
                            self.render_tile::<R>(rect, block, tile);
                            self.resolve_tile(tile, &mut band, rx0, ramp);
                            span = union(span, tile.span);
                        }
                        progress(((rect[2] - rect[0]) * (rect[3] - rect[1])) as u64);
                    }
                    span
                },
            )
            .reduce(|| NO_SPAN, union)
    }

    /// Writes `tile` (of a region starting at column `rx0`) to its rows of `band`; in
    /// depth mode its samples are coloured by `ramp` first.
    fn resolve_tile(&self, tile: &mut TileResult, band: &mut Band, rx0: u32, ramp: &Ramp) {
        let [x0, _, x1, _] = tile.rect;
        let tw = (x1 - x0) as usize;
        // Rows from what the tile holds (none for a tile a stop left untraced).
        let rows = (tile.pixels.len().max(tile.nearest.len())).max(tile.resolved.len()) / tw;
        // Tile row `row` and where it goes in the band.
        let (width, left) = (band.width, (x0 - rx0) as usize);
        let row = move |row: usize| (row * tw..(row + 1) * tw, row * width + left);
        let spp = self.scene.image.samples as usize;
        if self.scene.shading.mode == Mode::Depth && self.layers {
            for (p, qs) in tile.pixels.iter_mut().zip(tile.q.chunks_exact(spp)) {
                p.clear_color();
                for &q in qs {
                    p.add_color(self.depth_color(q, ramp));
                }
            }
        }
        if !tile.resolved.is_empty() {
            for (ks, i) in (0..rows).map(row) {
                for ((c, d), &r) in (band.color[i..i + tw].iter_mut())
                    .zip(&mut band.depth[i..i + tw])
                    .zip(&tile.resolved[ks])
                {
                    (*c, *d) = r;
                }
            }
            return;
        }
        // Depth shading without layers resolves straight from the samples' `q`.
        let lean = !tile.nearest.is_empty();
        for (ks, i0) in (0..rows).map(row) {
            for (k, i) in ks.zip(i0..) {
                if lean {
                    let qs = &tile.q[k * spp..(k + 1) * spp];
                    (band.color[i], band.depth[i]) = self.depth_pixel(qs, tile.nearest[k], ramp);
                } else {
                    band.set(i, &tile.pixels[k], tile.layers.get(k));
                }
            }
        }
    }

    /// Traces and shades `region` in tiles, in parallel, keeping every tile.
    fn trace_tiles(&self, region: [u32; 4], progress: &(dyn Fn(u64) + Sync)) -> Vec<TileResult> {
        let [rx0, ry0, rx1, ry1] = region;
        let tiles: Vec<[u32; 4]> = (ry0..ry1)
            .step_by(TILE as usize)
            .flat_map(|y0| (rx0..rx1).step_by(TILE as usize).map(move |x0| [x0, y0]))
            .map(|[x0, y0]| [x0, y0, (x0 + TILE).min(rx1), (y0 + TILE).min(ry1)])
            .collect();
        match self.precision {
            Precision::F32 => self.trace_tiles_in::<f32>(&tiles, progress),
            Precision::F64 => self.trace_tiles_in::<f64>(&tiles, progress),
        }
    }

    /// [`Renderer::trace_tiles`] in precision `R`; each task reuses its ray buffers.
    fn trace_tiles_in<R: Trace>(
        &self,
        tiles: &[[u32; 4]],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Vec<TileResult> {
        tiles
            .par_iter()
            .map_init(Block::<R>::default, |block, &rect| {
                let mut tile = TileResult {
                    rect,
                    ..TileResult::default()
                };
                if !self.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    self.render_tile::<R>(rect, block, &mut tile);
                    progress(((rect[2] - rect[0]) * (rect[3] - rect[1])) as u64);
                }
                tile
            })
            .collect()
    }

    /// What the ray through the centre of pixel `(x, y)` meets: the surface point (world
    /// space), and the sample it makes in the scene's mode. `None` for a miss.
    #[must_use]
    pub fn probe(&self, x: u32, y: u32) -> Option<(SurfacePoint<f64>, Sample)> {
        match self.precision {
            Precision::F32 => self.probe_in::<f32>(x, y),
            Precision::F64 => self.probe_in::<f64>(x, y),
        }
    }

    /// The surface point (world space) that the ray through `offset` (in `[0, 1)^2`, e.g.
    /// a [`SamplePattern::offset`]) within pixel `(x, y)` meets, traced in this renderer's
    /// precision. `None` for a miss.
    #[must_use]
    pub fn surface_at(&self, x: u32, y: u32, offset: Vec2) -> Option<SurfacePoint<f64>> {
        match self.precision {
            Precision::F32 => self
                .trace_at::<f32>(x, y, offset)
                .map(|t| self.world(&t.sp)),
            Precision::F64 => self
                .trace_at::<f64>(x, y, offset)
                .map(|t| self.world(&t.sp)),
        }
    }

    fn probe_in<R: Trace>(&self, x: u32, y: u32) -> Option<(SurfacePoint<f64>, Sample)> {
        let t = self.trace_at::<R>(x, y, Vec2::splat(0.5))?;
        let (org, dir) = R::ends(&t.ray);
        let mut sample = self.sample(&t.sp, org, dir, (t.at, t.quadrant, t.view), None);
        if self.scene.shading.mode == Mode::Depth {
            let ds = &self.scene.depth_shading;
            let q = self.depth_quantity(R::point(self, &t.hit, &t.ray)).0 as f64;
            let c = ds
                .colormap
                .color(ds.u(q, self.depth_range_of_image()) as f32);
            sample.color = [c.x, c.y, c.z, 1.0];
        }
        Some((self.world(&t.sp), sample))
    }

    /// Traces the ray through `offset` within pixel `(x, y)` in precision `R`.
    fn trace_at<R: Trace>(&self, x: u32, y: u32, offset: Vec2) -> Option<Traced<'_, R>> {
        let (view, quadrant, px, py) = self.view_of(x, y);
        let at = Vec2::new(px as f32, py as f32) + offset;
        let mut rays = Vec::with_capacity(1);
        R::rays(view, &[at], &mut rays);
        let ray = rays[0];
        let hit = R::hit(self, &ray)?;
        let (org, dir) = R::ends(&ray);
        let sp = self
            .accel
            .surface(&hit, org, dir, &self.scene.triangles, &self.scene.spheres);
        Some(Traced {
            hit,
            sp,
            ray,
            at,
            quadrant,
            view,
        })
    }

    /// An eye-relative surface point in world space and f64.
    fn world<R: Real>(&self, sp: &SurfacePoint<R>) -> SurfacePoint<f64> {
        let v = |v: R::V3| DVec3::from(v.to_array().map(R::wide));
        SurfacePoint {
            p: self.accel.origin() + v(sp.p),
            n: v(sp.n),
            ng: v(sp.ng),
            uv: sp.uv,
            color: sp.color,
            material: sp.material,
            back_facing: sp.back_facing,
            prim_id: sp.prim_id,
        }
    }

    /// Traces and shades the tile `rect` into `out`, whose buffers are reused.
    fn render_tile<'s, R: Trace>(
        &'s self,
        rect: [u32; 4],
        block: &mut Block<'s, R>,
        out: &mut TileResult,
    ) {
        let [x0, y0, x1, y1] = rect;
        let (w, spp) = ((x1 - x0) as usize, self.scene.image.samples as usize);
        let n = w * (y1 - y0) as usize;
        let mode = self.scene.shading.mode;
        // Depth shading without an EXR: only the hit point matters; its colour comes
        // from `q` once the range is known.
        let depth_only = mode == Mode::Depth && !self.layers;
        // One sample per pixel without layers: each pixel is its sample, resolved at once.
        let direct = spp == 1 && !self.layers && mode != Mode::Depth;
        out.rect = rect;
        refill(
            &mut out.pixels,
            if depth_only || direct { 0 } else { n },
            PixelSum::default(),
        );
        refill(
            &mut out.resolved,
            if direct { n } else { 0 },
            ([0.0; 4], 0.0),
        );
        refill(
            &mut out.nearest,
            if depth_only { n } else { 0 },
            f32::INFINITY,
        );
        refill(
            &mut out.layers,
            if self.layers { n } else { 0 },
            LayerSum::default(),
        );
        let q_len = if mode == Mode::Depth { n * spp } else { 0 };
        refill(&mut out.q, q_len, f32::NAN);
        out.span = NO_SPAN;
        let TileResult {
            pixels,
            layers,
            resolved,
            q,
            nearest,
            span,
            ..
        } = out;
        let Block {
            rays,
            samples,
            hits,
            at,
            ..
        } = block;
        let pattern = SamplePattern::new(spp as u32);
        for by in (y0..y1).step_by(BLOCK as usize) {
            for bx in (x0..x1).step_by(BLOCK as usize) {
                // Every sample of a block of pixels, traced together, then shaded.
                rays.clear();
                samples.clear();
                at.clear();
                for y in by..(by + BLOCK).min(y1) {
                    let (xs, row) = (bx..(bx + BLOCK).min(x1), (y - y0) as usize * w);
                    let i = |x: u32| row + (x - x0) as usize;
                    if spp == 1 && mode != Mode::Components {
                        // The common case, a row at a time (one capacity check per row, not
                        // per sample: 10 instructions per sample fewer, callgrind, 960x540
                        // terrain depth).
                        let (view, quadrant, ..) = self.view_of(bx, y);
                        let sample = |x| Vec2::new(x as f32, y as f32) + pattern.offset(x, y, 0);
                        at.extend(xs.clone().map(sample));
                        samples.extend(xs.map(|x| ([i(x) as u32; 2], quadrant, view)));
                        continue;
                    }
                    let first = at.len();
                    at.resize(first + xs.len() * spp, Vec2::ZERO);
                    pattern.row(bx, y, &mut at[first..]);
                    for (x, offsets) in xs.zip(at[first..].chunks_mut(spp)) {
                        let (view, quadrant, px, py) = self.view_of(x, y);
                        let (i, corner) = (i(x), Vec2::new(px as f32, py as f32));
                        for (k, o) in offsets.iter_mut().enumerate() {
                            *o = corner + *o;
                            samples.push(([i, i * spp + k].map(|n| n as u32), quadrant, view));
                        }
                    }
                }
                if mode == Mode::Components {
                    // The rays of each run of samples seen through one camera (one for each
                    // quadrant).
                    let mut start = 0;
                    while let Some(&(.., view)) = samples.get(start) {
                        let run = samples[start..]
                            .iter()
                            .take_while(|s| std::ptr::eq(s.2, view))
                            .count();
                        R::rays(view, &at[start..start + run], rays);
                        start += run;
                    }
                } else {
                    R::rays(&self.camera, at, rays);
                }
                hits.resize(rays.len(), None);
                R::hits(self, rays, hits);
                let traced = rays.iter().zip(hits.iter());
                if depth_only {
                    self.depth_block::<R>(traced.zip(samples.iter()), q, nearest, span);
                } else {
                    let traced = traced.zip(samples.iter().zip(at.iter()));
                    let background = self.miss();
                    let sums = Sums {
                        pixels,
                        layers,
                        resolved,
                        background: (background, background.resolve()),
                    };
                    self.shade_block::<R>(traced, sums, (&mut q[..], span));
                }
            }
        }
    }

    /// Traces the tile `rect` at one sample per pixel (its centre), block by block, and
    /// gives `row` each row of a block: its rays, their hits, their image positions and
    /// the index in `band` of its first pixel (`band`'s rows start at `rect`'s top, its
    /// columns at `rx0`).
    fn trace_centres<'s, R: Trace>(
        &'s self,
        rect: [u32; 4],
        block: &mut Block<'s, R>,
        (width, rx0): (usize, u32),
        mut row: impl FnMut(&[R::Ray], &[Option<Hit<R>>], &[Vec2], usize),
    ) {
        let [x0, y0, x1, y1] = rect;
        let Block { rays, hits, at, .. } = block;
        for by in (y0..y1).step_by(BLOCK as usize) {
            for bx in (x0..x1).step_by(BLOCK as usize) {
                let (xs, ys) = (bx..(bx + BLOCK).min(x1), by..(by + BLOCK).min(y1));
                at.clear();
                for y in ys.clone() {
                    at.extend(xs.clone().map(|x| Vec2::new(x as f32, y as f32) + 0.5));
                }
                rays.clear();
                R::rays(&self.camera, at, rays);
                hits.resize(rays.len(), None);
                R::hits(self, rays, hits);
                let cols = xs.len();
                let traced = rays
                    .chunks(cols)
                    .zip(hits.chunks(cols))
                    .zip(at.chunks(cols));
                for (y, ((rays, hits), at)) in ys.zip(traced) {
                    row(
                        rays,
                        hits,
                        at,
                        (y - y0) as usize * width + (bx - rx0) as usize,
                    );
                }
            }
        }
    }

    /// Depth shading at one sample per pixel: traces the tile `rect`
    /// ([`Renderer::trace_centres`]) and writes each pixel's depth (`+inf` for a miss)
    /// straight into `band`, with its colour by `ramp`, or without a ramp its `q` (NaN for
    /// a miss) into the band's `quantity`; with layers also its normal (and components,
    /// zero), as [`Renderer::sample`] gives them. No tile buffers, no per-sample
    /// bookkeeping. Returns the span of `q` over the hits.
    fn depth_tile<'s, R: Trace>(
        &'s self,
        rect: [u32; 4],
        block: &mut Block<'s, R>,
        band: &mut Band,
        rx0: u32,
        ramp: Option<&Ramp>,
    ) -> (f32, f32) {
        let mut span = NO_SPAN;
        self.trace_centres(rect, block, (band.width, rx0), |rays, hits, _, row| {
            for ((ray, hit), i) in rays.iter().zip(hits).zip(row..) {
                let (q, depth) = match hit {
                    Some(hit) => self.depth_quantity(R::point(self, hit, ray)),
                    None => (f32::NAN, f32::INFINITY),
                };
                if hit.is_some() {
                    span = union(span, (q, q));
                }
                if self.layers {
                    self.depth_layers::<R>((ray, hit), depth, band, i);
                }
                band.depth[i] = depth;
                match ramp {
                    Some(ramp) => band.color[i] = self.depth_color(q, ramp),
                    None => band.quantity[i] = q,
                }
            }
        });
        span
    }

    /// [`Renderer::depth_tile`]'s layers of pixel `i` of `band`: the sample's normal (and
    /// zero components) at the traced `hit` of `ray`, of planar `depth`.
    #[inline(never)]
    fn depth_layers<R: Trace>(
        &self,
        (ray, hit): TracedRay<R>,
        depth: f32,
        band: &mut Band,
        i: usize,
    ) {
        let s = match hit {
            None => self.miss(),
            Some(hit) => {
                let (org, dir) = R::ends(ray);
                let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
                let sp = self.accel.surface(hit, org, dir, tris, spheres);
                Sample {
                    color: [0.0; 4],
                    hit: Some(SampleHit {
                        depth,
                        normal: f32s::<R>(self.lighting_input(&sp).0),
                        ..SampleHit::default()
                    }),
                }
            }
        };
        band.set_sample(i, &s);
    }

    /// `lit` at one sample per pixel without layers or textures: traces the tile `rect`
    /// ([`Renderer::trace_centres`]), lights its hits eight at a time
    /// ([`Lights::shade_eight_total`], the colour alone) and writes each pixel's colour and
    /// depth straight into `band`: what [`Renderer::sample`] resolves to, bit for bit,
    /// without the terms apart, tile buffers or per-sample bookkeeping.
    fn lit_tile<'s, R: Trace>(
        &'s self,
        rect: [u32; 4],
        block: &mut Block<'s, R>,
        band: &mut Band,
        rx0: u32,
    ) {
        let background = self.miss().resolve();
        let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
        let mut eight = Eight::<R>::default();
        self.trace_centres(rect, block, (band.width, rx0), |rays, hits, _, row| {
            for ((ray, hit), i) in rays.iter().zip(hits).zip(row..) {
                let Some(hit) = hit else {
                    (band.color[i], band.depth[i]) = background;
                    continue;
                };
                let (org, dir) = R::ends(ray);
                let sp = self.accel.surface(hit, org, dir, tris, spheres);
                let (n, material) = self.lighting_input(&sp);
                if eight.push(sp.p, n, material, i) {
                    self.light_eight(&mut eight, |i, s| {
                        (band.color[i], band.depth[i]) = s.resolve()
                    });
                }
            }
        });
        if eight.len > 0 {
            self.light_eight(&mut eight, |i, s| {
                (band.color[i], band.depth[i]) = s.resolve()
            });
        }
    }

    /// Several samples per pixel without layers, in `lit` without textures and in the modes
    /// of [`Renderer::sample_tile`]: traces the samples of each block of pixels of the tile
    /// `rect` together, shades them into the block's `shaded` (`lit` eight hits at a time,
    /// [`Renderer::light_eight`]; the others one by one, [`Renderer::sample`]), then adds
    /// each pixel's samples in their order and writes what they resolve to into `band`
    /// (rows from `rect`'s top, columns from `rx0`): what the sums of the general path
    /// resolve to, bit for bit. A pixel's sum depends on its own samples alone, so a crop
    /// is exactly the whole image's window.
    fn samples_tile<'s, R: Trace>(
        &'s self,
        rect: [u32; 4],
        block: &mut Block<'s, R>,
        band: &mut Band,
        rx0: u32,
    ) {
        let [x0, y0, x1, y1] = rect;
        let spp = self.scene.image.samples as usize;
        let pattern = SamplePattern::new(spp as u32);
        let miss = self.miss();
        let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
        let lit = self.scene.shading.mode == Mode::Lit;
        let mut eight = Eight::<R>::default();
        let Block {
            rays,
            hits,
            at,
            shaded,
            ..
        } = block;
        for by in (y0..y1).step_by(BLOCK as usize) {
            for bx in (x0..x1).step_by(BLOCK as usize) {
                let (xs, ys) = (bx..(bx + BLOCK).min(x1), by..(by + BLOCK).min(y1));
                let cols = xs.len();
                refill(at, cols * ys.len() * spp, Vec2::ZERO);
                for (y, row) in ys.clone().zip(at.chunks_mut(cols * spp)) {
                    pattern.row(bx, y, row);
                    for (x, samples) in xs.clone().zip(row.chunks_mut(spp)) {
                        let corner = Vec2::new(x as f32, y as f32);
                        samples.iter_mut().for_each(|o| *o = corner + *o);
                    }
                }
                rays.clear();
                R::rays(&self.camera, at, rays);
                hits.resize(rays.len(), None);
                R::hits(self, rays, hits);
                // A miss's colour, and NaN for its depth: no hit.
                refill(shaded, rays.len(), (miss.color, f32::NAN));
                for (k, (ray, hit)) in rays.iter().zip(hits.iter()).enumerate() {
                    let Some(hit) = hit else { continue };
                    let (org, dir) = R::ends(ray);
                    // (Not `surface_unshaded` where the normal is not shown: that stays
                    // inlined into `sample_tile`, its one caller, 5 % of an unlit frame.)
                    let sp = self.accel.surface(hit, org, dir, tris, spheres);
                    if !lit {
                        let seen = (at[k], 3, &self.camera);
                        shaded[k] = sample_kept(&self.sample(&sp, org, dir, seen, None));
                        continue;
                    }
                    let (n, material) = self.lighting_input(&sp);
                    if eight.push(sp.p, n, material, k) {
                        self.light_eight(&mut eight, |k, s| shaded[k] = sample_kept(&s));
                    }
                }
                if eight.len > 0 {
                    self.light_eight(&mut eight, |k, s| shaded[k] = sample_kept(&s));
                }
                for (y, row) in ys.zip(shaded.chunks(cols * spp)) {
                    let first = (y - y0) as usize * band.width + (bx - rx0) as usize;
                    for (i, samples) in (first..).zip(row.chunks(spp)) {
                        (band.color[i], band.depth[i]) = resolve_kept(samples);
                    }
                }
            }
        }
    }

    /// `unlit`, `normals`, `primid` and `wireframe` at one sample per pixel without layers:
    /// traces the tile `rect` ([`Renderer::trace_centres`]) and writes each pixel's colour
    /// and depth ([`Renderer::sample`], resolved) straight into `band`.
    fn sample_tile<'s, R: Trace>(
        &'s self,
        rect: [u32; 4],
        block: &mut Block<'s, R>,
        band: &mut Band,
        rx0: u32,
    ) {
        let background = self.miss().resolve();
        let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
        // Without layers only `normals` shows the shading normal.
        let shaded = self.scene.shading.mode == Mode::Normals;
        self.trace_centres(rect, block, (band.width, rx0), |rays, hits, at, row| {
            for (((ray, hit), &at), i) in rays.iter().zip(hits).zip(at).zip(row..) {
                (band.color[i], band.depth[i]) = match hit {
                    None => background,
                    Some(hit) => {
                        let (org, dir) = R::ends(ray);
                        let sp = if shaded {
                            self.accel.surface(hit, org, dir, tris, spheres)
                        } else {
                            self.accel.surface_unshaded(hit, org, dir, tris, spheres)
                        };
                        let seen = (at, 3, &self.camera);
                        self.sample(&sp, org, dir, seen, None).resolve()
                    }
                };
            }
        });
    }

    /// Lights the hits waiting in `eight` (one to eight; lanes beyond them repeat the last)
    /// and gives `put` each one's index (its `pixel`) and sample; empties `eight`.
    #[inline(never)]
    fn light_eight<R: Trace>(&self, eight: &mut Eight<R>, mut put: impl FnMut(usize, Sample)) {
        let prepared = R::shading(self);
        let k = eight.len;
        for l in k..8 {
            (eight.p[l], eight.n[l]) = (eight.p[k - 1], eight.n[k - 1]);
            eight.materials[l] = eight.materials[k - 1];
        }
        let m = &eight.materials;
        let materials = [&m[0], &m[1], &m[2], &m[3], &m[4], &m[5], &m[6], &m[7]];
        let lights = &prepared.lights;
        let total = lights.shade_eight_total(eight.p, eight.n, materials, &prepared.model);
        let forward = R::V3::of(self.camera.forward.to_array());
        let lanes = m.iter().zip(eight.p).zip(eight.pixel).take(k);
        for (l, ((material, p), i)) in lanes.enumerate() {
            let rgb = R::V3::new(total[0].lane(l), total[1].lane(l), total[2].lane(l));
            let depth = p.dot(forward).abs().wide();
            let rgb = self.depth_cue(f32s::<R>(rgb), || p.length().wide(), depth);
            let s = Sample {
                color: [rgb.x, rgb.y, rgb.z, material.alpha.wide() as f32],
                hit: Some(SampleHit {
                    depth: depth as f32,
                    ..SampleHit::default()
                }),
            };
            put(i, s);
        }
        eight.len = 0;
    }

    /// Depth shading without layers: each hit's quantity and depth, nothing else.
    #[inline(never)]
    fn depth_block<'t, R: Trace>(
        &self,
        traced: impl Iterator<Item = (TracedRay<'t, R>, &'t SampleAt<'t>)>,
        q: &mut [f32],
        nearest: &mut [f32],
        span: &mut (f32, f32),
    ) {
        for ((ray, hit), &([i, j], ..)) in traced {
            if let Some(hit) = hit {
                let (qh, depth) = self.depth_quantity(R::point(self, hit, ray));
                q[j as usize] = qh;
                *span = union(*span, (qh, qh));
                // `min` without its NaN test (a depth is never NaN).
                let d = &mut nearest[i as usize];
                *d = if depth < *d { depth } else { *d };
            }
        }
    }

    /// Shades each traced sample into its pixel's sums (and layers, when kept).
    #[inline(never)]
    fn shade_block<'t, R: Trace>(
        &self,
        traced: impl Iterator<Item = (TracedRay<'t, R>, (&'t SampleAt<'t>, &'t Vec2))>,
        mut sums: Sums,
        (q, span): (&mut [f32], &mut (f32, f32)),
    ) {
        let mode = self.scene.shading.mode;
        if matches!(mode, Mode::Lit | Mode::Components) {
            return self.light_block(traced, sums);
        }
        for ((ray, hit), (&([i, j], quadrant, view), &at)) in traced {
            let (i, j) = (i as usize, j as usize);
            let (org, dir) = R::ends(ray);
            let s = match hit {
                None => {
                    sums.add_miss(i);
                    continue;
                }
                Some(hit) => {
                    let sp = self.accel.surface(
                        hit,
                        org,
                        dir,
                        &self.scene.triangles,
                        &self.scene.spheres,
                    );
                    let mut s = self.sample(&sp, org, dir, (at, quadrant, view), None);
                    if mode == Mode::Depth {
                        // The same quantity and depth as without layers.
                        let (qh, depth) = self.depth_quantity(R::point(self, hit, ray));
                        q[j] = qh;
                        *span = union(*span, (qh, qh));
                        if let Some(h) = &mut s.hit {
                            h.depth = depth;
                        }
                    }
                    s
                }
            };
            sums.add(i, &s);
        }
    }

    /// [`Renderer::shade_block`] in `lit` and `components` modes: the hits are lit four at
    /// a time ([`Lights::shade_four`]), each added to its pixel once its four are lit. With
    /// several samples per pixel a four never spans pixels and a miss waits for the hits
    /// before it, so each pixel adds its samples in their order (a crop is exactly the whole
    /// image's window, and [`Renderer::samples_tile`] the same sums).
    #[inline(never)]
    fn light_block<'t, R: Trace>(
        &self,
        traced: impl Iterator<Item = (TracedRay<'t, R>, (&'t SampleAt<'t>, &'t Vec2))>,
        mut sums: Sums,
    ) {
        let mut waiting: [Option<Waiting<R>>; 4] = [None; 4];
        let mut k = 0;
        let one_sample = self.scene.image.samples == 1;
        for ((ray, hit), (&([i, _], quadrant, view), &at)) in traced {
            let next_pixel = waiting[0].as_ref().is_some_and(|w| w.pixel != i as usize);
            if k > 0 && !one_sample && next_pixel {
                self.light_four(&waiting[..k], &mut sums);
                k = 0;
            }
            let Some(hit) = hit else {
                // With several samples per pixel the waiting hits are this pixel's: they
                // are added first, so that a pixel adds its samples in their order.
                if k > 0 && !one_sample {
                    self.light_four(&waiting[..k], &mut sums);
                    k = 0;
                }
                sums.add_miss(i as usize);
                continue;
            };
            let (org, dir) = R::ends(ray);
            let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
            waiting[k] = Some(Waiting {
                pixel: i as usize,
                sp: self.accel.surface(hit, org, dir, tris, spheres),
                ends: (org, dir),
                seen: (at, quadrant, view),
            });
            k += 1;
            if k == 4 {
                self.light_four(&waiting[..k], &mut sums);
                k = 0;
            }
        }
        if k > 0 {
            self.light_four(&waiting[..k], &mut sums);
        }
    }

    /// Lights the one to four `waiting` hits together and adds each to its pixel.
    fn light_four<R: Trace>(&self, waiting: &[Option<Waiting<R>>], sums: &mut Sums) {
        let prepared = R::shading(self);
        let sp = |i: usize| lane_surface(waiting, i);
        let [a, b, c, d] = [0, 1, 2, 3].map(|i| self.lighting_input(sp(i)));
        let lit = prepared.lights.shade_four(
            [sp(0).p, sp(1).p, sp(2).p, sp(3).p],
            [a.0, b.0, c.0, d.0],
            [&a.1, &b.1, &c.1, &d.1],
            &prepared.model,
        );
        for (h, c) in waiting.iter().flatten().zip(lit) {
            let s = self.sample(&h.sp, h.ends.0, h.ends.1, h.seen, Some(c));
            sums.add(h.pixel, &s);
        }
    }

    /// The camera that pixel `(x, y)` is seen through, the components-mode quadrant
    /// (0 top-left .. 3 bottom-right, else 3), and the pixel in that camera's image.
    fn view_of(&self, x: u32, y: u32) -> (&Camera, usize, u32, u32) {
        if self.scene.shading.mode != Mode::Components {
            return (&self.camera, 3, x, y);
        }
        let (wl, ht) = half_size(&self.scene.image);
        let (right, bottom) = (x >= wl, y >= ht);
        let quadrant = right as usize + 2 * bottom as usize;
        (
            &self.quadrants[quadrant],
            quadrant,
            x - if right { wl } else { 0 },
            y - if bottom { ht } else { 0 },
        )
    }

    /// Shades one hit in the scene's mode.
    /// `seen`: the image position in `view`'s image, the quadrant and `view`; `lit`: the
    /// hit's lighting when already computed (else it is, here, in modes that light).
    fn sample<R: Trace>(
        &self,
        sp: &SurfacePoint<R>,
        org: R::V3,
        dir: R::V3,
        (at, quadrant, view): (Vec2, usize, &Camera),
        lit: Option<Components<R>>,
    ) -> Sample {
        let shading = &self.scene.shading;
        let prepared = R::shading(self);
        let (n, material) = self.lighting_input(sp);
        let forward = R::V3::of(self.camera.forward.to_array());
        let depth = sp.p.dot(forward).abs().wide();
        let desc = &self.scene.materials[sp.material as usize];
        let texel = desc.texture.zip(sp.uv).map(|(i, uv)| {
            let uv = desc
                .uv_transform
                .map_or(uv, |[scale, offset]| uv * scale + offset);
            self.scene.textures[i].sample(uv)
        });
        let alpha = material.alpha.wide() as f32 * texel.map_or(1.0, |t| t.w);
        let radial = || sp.p.length().wide();
        let mut components = [Vec3::ZERO; 4];
        let rgb = match shading.mode {
            Mode::Lit | Mode::Components => {
                // Alone, as it would be lit among other hits (the same bits).
                let mut c = lit.unwrap_or_else(|| {
                    let model = &prepared.model;
                    prepared.lights.shade_as_four(sp.p, n, &material, model)
                });
                if let Some(t) = texel {
                    let t = R::V3::of(t.truncate().as_dvec3().to_array());
                    c = c.modulate(t, shading.separate_specular);
                }
                // Not `[..].map(f32s)`: the compiler left that a call per hit.
                let f = f32s::<R>;
                components = [f(c.emission), f(c.ambient), f(c.diffuse), f(c.specular)];
                match quadrant {
                    0 => components[1],
                    1 => components[2],
                    2 => components[3],
                    _ => self.depth_cue(f32s::<R>(c.total()), radial, depth),
                }
            }
            Mode::Unlit => {
                let d = f32s::<R>(material.diffuse) * texel.map_or(Vec3::ONE, |t| t.truncate());
                self.depth_cue(d, radial, depth)
            }
            Mode::Normals => f32s::<R>(n) * 0.5 + 0.5,
            Mode::Depth => Vec3::ZERO,
            Mode::Wireframe => {
                let c = self.edge_coverage::<R>(sp.prim_id, org, dir, at, view) as f32;
                let background = Vec4::from(self.scene.image.background);
                return Sample {
                    color: background.lerp(Vec4::ONE, c).to_array(),
                    hit: Some(SampleHit {
                        depth: depth as f32,
                        normal: f32s::<R>(n),
                        components,
                    }),
                };
            }
            Mode::Primid => primid_color(sp.prim_id),
        };
        let alpha = match shading.mode {
            Mode::Lit | Mode::Unlit | Mode::Components => alpha,
            _ => 1.0,
        };
        Sample {
            color: [rgb.x, rgb.y, rgb.z, alpha],
            hit: Some(SampleHit {
                depth: depth as f32,
                normal: f32s::<R>(n),
                components,
            }),
        }
    }

    /// The normal of the side seen (the back one with two-sided lighting) and that side's
    /// material, vertex colours applied: what lighting needs of a hit.
    fn lighting_input<R: Trace>(&self, sp: &SurfacePoint<R>) -> (R::V3, Material<R>) {
        let back = self.scene.shading.two_sided && sp.back_facing;
        let n = if back { -sp.n } else { sp.n };
        let mut material = R::shading(self).materials[sp.material as usize][back as usize];
        if let Some(c) = sp.color {
            material.ambient = R::V3::of(c.as_dvec3().to_array());
            material.diffuse = material.ambient;
        }
        (n, material)
    }

    /// Depth cueing of `rgb` at a hit `radial()` from the eye (computed only for radial
    /// fog), `depth` along the view axis.
    fn depth_cue(&self, rgb: Vec3, radial: impl FnOnce() -> f64, depth: f64) -> Vec3 {
        let Some(cue) = &self.scene.depth_cue else {
            return rgb;
        };
        let z = match cue.distance {
            FogDistance::Planar => depth,
            FogDistance::Radial => radial(),
        };
        let g = cue.factor(z) as f32;
        let color = cue.color.map_or_else(
            || {
                let [r, g, b, _] = self.scene.image.background;
                Vec3::new(r, g, b)
            },
            |c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32),
        );
        rgb * g + color * (1.0 - g)
    }

    /// Depth shading's quantity `q` and the depth of an eye-relative hit point `p`
    /// ([`Trace::point`]): planar depth, or elevation `P . axis` in world space. Both
    /// in f64, rounded once (the other modes' depth comes from the point in their precision:
    /// in f32 it may differ in the last bit).
    fn depth_quantity(&self, p: DVec3) -> (f32, f32) {
        let depth = p.dot(self.camera.forward).abs() as f32;
        let q = match self.scene.depth_shading.quantity {
            DepthQuantity::Depth => depth,
            DepthQuantity::Elevation => {
                let world = self.accel.origin() + p;
                world.dot(DVec3::from(self.scene.depth_shading.axis)) as f32
            }
        };
        (q, depth)
    }

    /// Depth mode's `[lo, hi]`: the scene's range, or the span of `q` over `tiles` (all of
    /// the image's samples, so no ray is traced twice).
    fn depth_range(&self, tiles: &[TileResult]) -> [f64; 2] {
        (self.scene.depth_shading.range)
            .unwrap_or_else(|| fitted(tiles.iter().map(|t| t.span).fold(NO_SPAN, union)))
    }

    /// [`Renderer::depth_range`] of the whole image, for a crop or a probe: a fitted range
    /// spans the whole image's visible hits, so those rays are traced (no light is).
    fn depth_range_of_image(&self) -> [f64; 2] {
        if let Some(range) = self.scene.depth_shading.range {
            return range;
        }
        let image = &self.scene.image;
        let tiles = self.trace_tiles([0, 0, image.width, image.height], &|_| {});
        self.depth_range(&tiles)
    }

    /// Depth mode without layers: a pixel's colour and depth from its samples' `q` (NaN
    /// for a miss) and its nearest hit's depth, as [`PixelSum`] would resolve them.
    fn depth_pixel(&self, qs: &[f32], nearest: f32, ramp: &Ramp) -> ([f32; 4], f32) {
        let mut p = PixelSum::default();
        for &q in qs {
            p.add_color(self.depth_color(q, ramp));
            if q.is_nan() {
                p.add_miss();
            } else {
                p.add_depth(nearest);
            }
        }
        p.resolve()
    }

    /// The sample of a ray that hits nothing: the background.
    fn miss(&self) -> Sample {
        Sample {
            color: self.scene.image.background,
            hit: None,
        }
    }

    /// The colour of a sample of quantity `q` (NaN for a miss: the background).
    fn depth_color(&self, q: f32, ramp: &Ramp) -> [f32; 4] {
        if q.is_nan() {
            return self.scene.image.background;
        }
        ramp.color(q).extend(1.0).to_array()
    }

    /// Wireframe: how much of the edge colour the sample at image position `at` (pixels)
    /// on primitive `prim_id` takes, in `[0, 1]`. A triangle: `1 - d` for the distance `d`
    /// (pixels) to its nearest projected edge. A sphere: `1.5 - s`, where the ray passes
    /// `s` pixels (at the centre's depth) inside its silhouette. Both clamped to `[0, 1]`.
    fn edge_coverage<R: Real>(
        &self,
        prim_id: u32,
        org: R::V3,
        dir: R::V3,
        at: Vec2,
        view: &Camera,
    ) -> f64 {
        let faces = self.scene.triangles.faces.len();
        let local = |p: DVec3| R::V3::of((p - self.accel.origin()).to_array());
        let wide = |v: R::V3| DVec3::from(v.to_array().map(R::wide));
        let coverage = if prim_id as usize >= faces {
            let s = &self.scene.spheres[prim_id as usize - faces];
            let c = local(s.center);
            let rho = (org + dir * (c - org).dot(dir) - c).length();
            1.5 - (R::of(s.radius) - rho).wide() / view.pixel_size(wide(c))
        } else {
            let f = &self.scene.triangles.faces[prim_id as usize];
            let v = self.scene.triangles.corners(f).map(|p| wide(local(p)));
            // The least squared distance, then its root: the root of each is monotonic
            // (correctly rounded), so the same value, with one root instead of three.
            let d2 = (view.project_edges(v).into_iter().flatten())
                .map(|(a, b)| segment_distance_squared(at.as_dvec2(), a, b))
                .fold(f64::INFINITY, f64::min);
            1.0 - d2.sqrt()
        };
        coverage.clamp(0.0, 1.0)
    }
}

/// Squared distance from `p` to the segment `a b` (2-D).
fn segment_distance_squared(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let s = if ab == DVec2::ZERO {
        0.0
    } else {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    };
    (p - (a + ab * s)).length_squared()
}

/// A traced ray: its hit and surface point, and where it came from.
struct Traced<'a, R: Trace> {
    hit: Hit<R>,
    sp: SurfacePoint<R>,
    ray: R::Ray,
    /// Image position in `view`'s image, pixels.
    at: Vec2,
    quadrant: usize,
    view: &'a Camera,
}

/// A block's samples as they are traced: where each is taken, its ray and its hit. Kept
/// from block to block (no allocation per block or tile).
struct Block<'a, R: Trace> {
    rays: Vec<R::Ray>,
    samples: Vec<SampleAt<'a>>,
    hits: Vec<Option<Hit<R>>>,
    /// Image positions, pixels: the camera makes the rays of a run of them at once.
    at: Vec<Vec2>,
    /// Each sample's colour and depth (NaN for a miss) once shaded
    /// ([`Renderer::samples_tile`]).
    shaded: Vec<([f32; 4], f32)>,
}

impl<R: Trace> Default for Block<'_, R> {
    fn default() -> Self {
        Block {
            rays: Vec::new(),
            samples: Vec::new(),
            hits: Vec::new(),
            at: Vec::new(),
            shaded: Vec::new(),
        }
    }
}

/// A hit waiting to be lit with three others: its pixel (index in the tile), surface, ray
/// (origin, direction) and where it was seen (image position, quadrant, camera).
#[derive(Clone, Copy)]
struct Waiting<'a, R: Real> {
    pixel: usize,
    sp: SurfacePoint<R>,
    ends: (R::V3, R::V3),
    seen: (Vec2, usize, &'a Camera),
}

/// Up to eight hits waiting to be lit together ([`Renderer::lit_tile`],
/// [`Renderer::samples_tile`]): each one's point, normal of the side seen, material (vertex
/// colours applied) and pixel in the band (or sample in the block).
struct Eight<R: Real> {
    p: [R::V3; 8],
    n: [R::V3; 8],
    materials: [Material<R>; 8],
    pixel: [usize; 8],
    len: usize,
}

impl<R: Real> Eight<R> {
    /// Adds a hit at `p`, of normal `n` and `material`, for pixel (or sample) `index`;
    /// whether the eight are now full.
    #[inline]
    fn push(&mut self, p: R::V3, n: R::V3, material: Material<R>, index: usize) -> bool {
        let k = self.len;
        (self.p[k], self.n[k], self.pixel[k]) = (p, n, index);
        self.materials[k] = material;
        self.len += 1;
        self.len == 8
    }
}

impl<R: Real> Default for Eight<R> {
    fn default() -> Self {
        let (zero, none) = (R::V3::ZERO, R::zero());
        let material = Material {
            emission: zero,
            ambient: zero,
            diffuse: zero,
            alpha: none,
            specular: zero,
            shininess: none,
        };
        Eight {
            p: [zero; 8],
            n: [zero; 8],
            materials: [material; 8],
            pixel: [0; 8],
            len: 0,
        }
    }
}

/// A traced sample: its ray and closest hit.
type TracedRay<'a, R> = (&'a <R as Trace>::Ray, &'a Option<Hit<R>>);
/// Where a sample was taken: its pixel's and its own index in the tile, quadrant and
/// camera (its image position is kept beside, in [`Block`]'s `at`).
type SampleAt<'a> = ([u32; 2], usize, &'a Camera);

/// A tile's pixels and, in depth mode, each sample's `q` (NaN for a miss).
#[derive(Default)]
struct TileResult {
    rect: [u32; 4],
    pixels: Vec<PixelSum>,
    /// Per pixel, when the film has layers; else empty.
    layers: Vec<LayerSum>,
    /// Per pixel instead of `pixels` with one sample per pixel and no layers, outside
    /// depth mode: the pixel's colour and depth; else empty.
    resolved: Vec<([f32; 4], f32)>,
    /// Per sample in depth mode: the quantity shaded, NaN for a miss; else empty.
    q: Vec<f32>,
    /// Per pixel in depth mode without layers (instead of `pixels`): the nearest hit's
    /// depth, `+inf` without one; else empty.
    nearest: Vec<f32>,
    /// Depth mode: the least and greatest `q` of the tile's hits (`(+inf, -inf)` without
    /// one), folded into a fitted range without another pass over `q`.
    span: (f32, f32),
}

/// Where a tile's shaded samples go, by pixel index in the tile.
struct Sums<'a> {
    pixels: &'a mut [PixelSum],
    /// Empty without layers.
    layers: &'a mut [LayerSum],
    /// With one sample per pixel and no layers (then `pixels` is empty): the pixel's
    /// colour and depth, its one sample resolved.
    resolved: &'a mut [([f32; 4], f32)],
    /// A miss's sample, and what it resolves to.
    background: (Sample, ([f32; 4], f32)),
}

impl Sums<'_> {
    /// Adds sample `s` to pixel `i`.
    #[inline]
    fn add(&mut self, i: usize, s: &Sample) {
        if let Some(r) = self.resolved.get_mut(i) {
            *r = s.resolve();
            return;
        }
        self.pixels[i].add(s);
        if let Some(l) = self.layers.get_mut(i) {
            l.add(s);
        }
    }

    /// Adds a miss (the background) to pixel `i`.
    #[inline]
    fn add_miss(&mut self, i: usize) {
        if let Some(r) = self.resolved.get_mut(i) {
            *r = self.background.1;
            return;
        }
        let background = self.background.0;
        self.add(i, &background);
    }
}

/// The surface of the waiting hit in lane `i`; lanes beyond the hits repeat the last one.
#[inline(always)]
fn lane_surface<'w, R: Trace>(waiting: &'w [Option<Waiting<R>>], i: usize) -> &'w SurfacePoint<R> {
    &waiting[i.min(waiting.len() - 1)]
        .as_ref()
        .expect("a waiting hit")
        .sp
}

/// A shaded sample's colour and depth (NaN for a miss), as [`Renderer::samples_tile`] keeps
/// them.
fn sample_kept(s: &Sample) -> ([f32; 4], f32) {
    (s.color, s.hit.as_ref().map_or(f32::NAN, |h| h.depth))
}

/// What a pixel of the kept samples `samples` ([`sample_kept`]) resolves to: their
/// [`PixelSum`], added in their order.
fn resolve_kept(samples: &[([f32; 4], f32)]) -> ([f32; 4], f32) {
    let mut p = PixelSum::default();
    for &(color, depth) in samples {
        p.add_color(color);
        if depth.is_nan() {
            p.add_miss();
        } else {
            p.add_depth(depth);
        }
    }
    p.resolve()
}

/// Makes `v` hold `n` copies of `value`, keeping its allocation.
fn refill<T: Clone>(v: &mut Vec<T>, n: usize, value: T) {
    v.clear();
    v.resize(n, value);
}

/// The span of no value: `union`'s identity.
const NO_SPAN: (f32, f32) = (f32::INFINITY, f32::NEG_INFINITY);

/// The smallest interval holding both (of values that are not NaN: plain comparisons, one
/// `minss` and one `maxss`).
fn union((lo, hi): (f32, f32), (l, h): (f32, f32)) -> (f32, f32) {
    (if l < lo { l } else { lo }, if h > hi { h } else { hi })
}

/// A fitted range: the span of the hits' `q`.
fn fitted((lo, hi): (f32, f32)) -> [f64; 2] {
    [lo as f64, hi as f64]
}

/// Width of the left and height of the top quadrants of the components mosaic.
fn half_size(image: &crate::scene::ImageDesc) -> (u32, u32) {
    ((image.width / 2).max(1), (image.height / 2).max(1))
}

/// A vector rounded to f32.
#[inline]
fn f32s<R: Real>(v: R::V3) -> Vec3 {
    let [x, y, z] = v.to_array();
    Vec3::new(x.wide() as f32, y.wide() as f32, z.wide() as f32)
}

/// A stable, well-spread colour for primitive `id` (a hash, not a palette).
fn primid_color(id: u32) -> Vec3 {
    let mut h = id.wrapping_mul(0x9e37_79b9) ^ 0x85eb_ca6b;
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    Vec3::new(
        0.15 + 0.85 * ((h & 0xff) as f32 / 255.0),
        0.15 + 0.85 * (((h >> 8) & 0xff) as f32 / 255.0),
        0.15 + 0.85 * (((h >> 16) & 0xff) as f32 / 255.0),
    )
}
