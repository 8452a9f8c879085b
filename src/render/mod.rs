//! The renderer: tiles of pixels, samples per pixel, one primary ray per sample, and the
//! render mode's colour at its nearest hit.
//!
//! A frame is cut into bands of tiles, one task per band. Every tile goes through one
//! driver (`tile`): a block of pixels becomes a block of rays, traced together, shaded
//! by the mode's kernel and written to the film by the frame's output strategy. Which
//! kernel and which output is decided once per frame, in `Renderer::render_bands`:
//!
//! - kernels: `lit` and `components` light their hits in batches (`lit`); `unlit`,
//!   `normals`, `primid` and `wireframe` shade each hit alone (`hit`); `depth` computes
//!   its quantity, coloured once its range is known (`depth`);
//! - outputs: one sample per pixel goes straight into the film, several through each
//!   pixel's sums (`tile::Direct`, `tile::Sums`).
//!
//! `shading` holds the fixed-function steps around the lighting sum, shared with the
//! shading query; `trace` the rays and hits in either precision.

mod cull;
mod depth;
mod geometry;
mod hit;
mod lit;
pub(crate) mod shading;
mod tile;
mod trace;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use glam::Vec2;
use rayon::prelude::*;
use serde::Deserialize;

use crate::camera::{Camera, Projection};
use crate::film::{Film, PixelHit, Sample, Scratch};
use crate::geometry::{Accel, BvhPreset, SurfacePoint};
use crate::modes::Ramp;
use crate::scene::{ImageDesc, LightDesc, Scene};
use crate::shade::Lights;

pub use crate::modes::Mode;
pub use cull::Bounds;
pub use geometry::GeometryLayers;

use depth::{DepthKernel, Span};
use hit::{GeometryOnly, PerHit};
use lit::{LitTerms, LitTotals};
use shading::Shading;
use tile::{Block, Direct, Kernel, Output, Sums};
use trace::Trace;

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

/// Whether a light can change any pixel: enabled, and some colour non-zero. The others
/// are dropped before rendering (they add exactly zero).
pub fn contributes(l: &LightDesc) -> bool {
    l.enabled
        && [l.ambient, l.diffuse, l.specular]
            .iter()
            .flatten()
            .any(|&c| c != 0.0)
}

/// The BVH preset a renderer was built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PresetChoice {
    /// The preset.
    pub preset: BvhPreset,
    /// Whether it was chosen by [`BvhPreset::auto`] (no preset was given).
    pub automatic: bool,
}

/// Which quarter of the `components` mosaic a pixel is in; every pixel of the other modes
/// is in `Combined` (the whole image, one camera).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Quadrant {
    /// Top left: the ambient term.
    Ambient = 0,
    /// Top right: the diffuse term.
    Diffuse = 1,
    /// Bottom left: the specular term.
    Specular = 2,
    /// Bottom right: the lit colour, depth cued.
    Combined = 3,
}

/// A render in progress: the scene prepared for tracing in camera-relative coordinates.
/// A clone is a second renderer of the same scene and settings (the BVH copied, not
/// rebuilt), e.g. to [`Renderer::set_camera`] one while the other renders.
#[derive(Clone)]
pub struct Renderer<'a> {
    scene: &'a Scene,
    camera: Camera,
    accel: Accel,
    /// A box around the scene relative to the eye: packets of rays that miss it are not
    /// traced.
    bounds: Bounds,
    precision: Precision,
    shading32: Shading<f32>,
    shading64: Shading<f64>,
    layers: bool,
    /// Whether colour is computed ([`Renderer::with_color`]).
    color: bool,
    /// Whether the film keeps each pixel's nearest hit ([`Film::hits`]).
    hits: bool,
    /// Trace f32 rays in packets (else one by one: same hits, the bench's baseline).
    packets: bool,
    stop: Option<&'a AtomicBool>,
    /// Components mode: the camera of each [`Quadrant`] (its own image size).
    quadrants: [Camera; 4],
    /// Lights that move with the eye ([`Renderer::with_eye_lights`]).
    eye_lights: Vec<LightDesc>,
    /// Wall time of the BVH build (of its rebase for a tree [`Renderer::reusing`] reused),
    /// its planes and lit slots included.
    pub bvh_time: Duration,
    /// The BVH's build preset, and whether it was the automatic one.
    pub preset: PresetChoice,
}

/// Side length of a square tile, in pixels.
const TILE: u32 = 16;
/// Side of the blocks of pixels whose samples are traced together, in pixels.
const BLOCK: u32 = 16;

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
        Renderer::reusing(scene, camera, preset, precision, None)
    }

    /// [`Renderer::with_camera`] on `tree`, the tree of an earlier renderer of this same
    /// scene ([`Renderer::into_accel`]), where it was built with the preset this renderer
    /// picks and over as many faces and spheres ([`Accel::fits`]; a tree of another scene
    /// gives wrong hits): rebased to `camera`'s eye (as [`Renderer::set_camera`] moves a
    /// renderer) instead of built again. Its leaves are then those of a tree built at that
    /// eye, bit for bit, so are the hits, but for which of two primitives at exactly the
    /// same distance a ray reports (a tree built there may differ in shape by rounding).
    /// Else, or with `None`, a new tree.
    #[must_use]
    pub fn reusing(
        scene: &'a Scene,
        camera: Camera,
        preset: Option<BvhPreset>,
        precision: Precision,
        tree: Option<Accel>,
    ) -> Renderer<'a> {
        let image = &scene.image;
        let started = Instant::now();
        // The rays of one render of the scene (a caller rendering many frames may pick a
        // preset for them).
        let rays = u64::from(image.width) * u64::from(image.height) * u64::from(image.samples);
        let primitives = scene.triangles.faces.len() + scene.spheres.len();
        let preset = PresetChoice {
            preset: preset.unwrap_or_else(|| BvhPreset::auto(primitives, rays)),
            automatic: preset.is_none(),
        };
        let fits =
            |t: &Accel| t.preset() == preset.preset && t.fits(&scene.triangles, &scene.spheres);
        let mut accel = match tree.filter(fits) {
            Some(mut tree) => {
                // Planes and lit slots are kept below as this render needs them.
                tree.drop_kept();
                tree.rebase(&scene.triangles, &scene.spheres, camera.eye);
                tree
            }
            None => Accel::build(&scene.triangles, &scene.spheres, camera.eye, preset.preset),
        };
        if eye_planes(scene, &camera, precision) {
            accel.add_planes();
        }
        if scene.shading.mode == Mode::Lit {
            // Whole records where the frame hits more than its primitives (as for the
            // planes: a record costs about what it saves at one hit).
            let records = rays >= 2 * primitives as u64;
            accel.keep_lit_slots(&scene.triangles, records);
        }
        let bvh_time = started.elapsed();
        Renderer {
            scene,
            camera,
            accel,
            bounds: Bounds::new(&scene.triangles, &scene.spheres, camera.eye),
            precision,
            shading32: Shading::new(scene, &camera, &[]),
            shading64: Shading::new(scene, &camera, &[]),
            layers: true,
            color: true,
            hits: false,
            packets: true,
            stop: None,
            quadrants: {
                let (w, h) = (image.width, image.height);
                let (wl, ht) = half_size(image);
                [(wl, ht), (w - wl, ht), (wl, h - ht), (w - wl, h - ht)].map(|(qw, qh)| {
                    let (qw, qh) = (qw.max(1), qh.max(1));
                    let mut desc = scene.camera;
                    // A quadrant sees the whole view: K scaled to its size.
                    desc.pinhole = (desc.pinhole).map(|p| {
                        p.scaled(f64::from(qw) / f64::from(w), f64::from(qh) / f64::from(h))
                    });
                    Camera::new(&desc, qw, qh)
                })
            },
            eye_lights: Vec::new(),
            bvh_time,
            preset,
        }
    }

    /// The renderer's tree, for [`Renderer::reusing`].
    #[must_use]
    pub fn into_accel(self) -> Accel {
        self.accel
    }

    /// Sees the scene through `camera` (for the scene's image size) from now on, as
    /// [`Renderer::with_camera`] would, without building the BVH again: it is rebased to
    /// the new eye ([`Accel::rebase`]). Components mode's quadrants keep the scene's
    /// `[camera]`.
    pub fn set_camera(&mut self, camera: Camera) {
        self.accel
            .rebase(&self.scene.triangles, &self.scene.spheres, camera.eye);
        if eye_planes(self.scene, &camera, self.precision) {
            self.accel.add_planes();
        }
        self.bounds = Bounds::new(&self.scene.triangles, &self.scene.spheres, camera.eye);
        self.shading32 = Shading::new(self.scene, &camera, &self.eye_lights);
        self.shading64 = Shading::new(self.scene, &camera, &self.eye_lights);
        self.camera = camera;
    }

    /// Adds `lights` after the scene's, their positions relative to the eye (world axes):
    /// they move with every camera ([`Renderer::set_camera`]), e.g. a headlight at
    /// `[0, 0, 0]`.
    #[must_use]
    pub fn with_eye_lights(mut self, lights: Vec<LightDesc>) -> Self {
        self.shading32 = Shading::new(self.scene, &self.camera, &lights);
        self.shading64 = Shading::new(self.scene, &self.camera, &lights);
        self.eye_lights = lights;
        self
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

    /// Whether colour is computed (the default). Without it, in every mode but `depth`
    /// and `components`, nothing is lit or coloured: the film's depth, normal and hits are
    /// those of a render with colour, its colour and components are not written.
    #[must_use]
    pub fn with_color(mut self, color: bool) -> Self {
        self.color = color;
        self
    }

    /// Whether the film keeps each pixel's nearest hit, its primitive and point
    /// ([`Film::hits`]; not by default): found from the rays the frame traces, no ray
    /// traced again.
    #[must_use]
    pub fn with_hits(mut self, hits: bool) -> Self {
        self.hits = hits;
        self
    }

    /// Whether f32 rays are traced in packets of up to 256 (the default) or one by one:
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
        let hits = if self.hits { film.pixels() } else { 0 };
        film.hits.resize(hits, PixelHit::MISS);
        if self.scene.shading.mode != Mode::Depth {
            self.render_bands_in(region, film, None, progress);
            return;
        }
        let shading = &self.scene.depth_shading;
        let image = &self.scene.image;
        if shading.range.is_none() && region == [0, 0, image.width, image.height] {
            // A fitted range spans the image's hits: the film keeps every sample's quantity
            // until all are traced, then is coloured (no ray is traced twice), in linear
            // colour (a film for PNG is replaced).
            if film.srgb8().is_some() {
                *film = Film::new(image.width, image.height, self.layers);
            }
            self.render_deferred(film, progress);
            return;
        }
        let ramp = shading.ramp(self.depth_range_of_image());
        self.render_bands_in(region, film, Some(&ramp), progress);
    }

    /// [`Renderer::render_bands`] in the renderer's precision.
    fn render_bands_in(
        &self,
        region: [u32; 4],
        film: &mut Film,
        ramp: Option<&Ramp>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Span {
        match self.precision {
            Precision::F32 => self.render_bands::<f32>(region, film, ramp, progress),
            Precision::F64 => self.render_bands::<f64>(region, film, ramp, progress),
        }
    }

    /// Renders `region` into `film` in precision `R`: the frame's one choice of the kernel
    /// that shades its hits and of the output that takes its samples to the film. `ramp`
    /// colours depth shading; without one each sample's quantity waits in the film. Returns
    /// the span of depth shading's quantity over the hits.
    fn render_bands<R: Trace>(
        &self,
        region: [u32; 4],
        film: &mut Film,
        ramp: Option<&Ramp>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Span {
        let mode = self.scene.shading.mode;
        let layers = self.layers;
        let direct = self.scene.image.samples == 1;
        // Only the colour is kept: no components, no texture to modulate them.
        let totals = !layers && self.scene.materials.iter().all(|m| m.texture.is_none());
        // Every ray from the eye: its hits' points from the tree's planes.
        let eye = self.camera.projection() == Projection::Perspective && self.accel.has_planes();
        let depth = || DepthKernel::new(ramp.copied(), layers, eye);
        // Without layers only `normals` shows the shading normal.
        let per_hit = || PerHit::new(layers || mode == Mode::Normals);
        let sums = Sums {
            layers,
            spp: self.scene.image.samples as usize,
        };
        let run = (region, film, progress);
        if !self.color && !matches!(mode, Mode::Depth | Mode::Components) {
            let geometry = || GeometryOnly::new(layers);
            return match direct {
                true => self.bands::<R, _>(run, geometry, Direct),
                false => self.bands::<R, _>(run, geometry, sums),
            };
        }
        match (mode, direct) {
            (Mode::Depth, true) => self.bands::<R, _>(run, depth, Direct),
            (Mode::Depth, false) => self.bands::<R, _>(run, depth, sums),
            (Mode::Lit, true) if totals => self.bands::<R, _>(run, LitTotals::default, Direct),
            (Mode::Lit, false) if totals => self.bands::<R, _>(run, LitTotals::default, sums),
            (Mode::Lit | Mode::Components, true) => {
                self.bands::<R, _>(run, LitTerms::default, Direct)
            }
            (Mode::Lit | Mode::Components, false) => {
                self.bands::<R, _>(run, LitTerms::default, sums)
            }
            (Mode::Unlit | Mode::Normals | Mode::Primid | Mode::Wireframe, true) => {
                self.bands::<R, _>(run, per_hit, Direct)
            }
            (Mode::Unlit | Mode::Normals | Mode::Primid | Mode::Wireframe, false) => {
                self.bands::<R, _>(run, per_hit, sums)
            }
        }
    }

    /// Renders `region` into `film` band by band of tiles, one task per band, each tile
    /// through [`tile`] with a kernel of `kernel` and `output`. Returns the kernels'
    /// [`Kernel::span`].
    fn bands<'s, R: Trace, K: Kernel<'s, R>>(
        &'s self,
        (region, film, progress): ([u32; 4], &mut Film, &(dyn Fn(u64) + Sync)),
        kernel: impl Fn() -> K + Sync,
        output: impl Output,
    ) -> Span {
        let [rx0, ry0, rx1, ry1] = region;
        let scratch = || (Block::<R, K::Shaded>::default(), Scratch::default());
        film.bands(TILE as usize)
            .into_par_iter()
            .enumerate()
            .map_init(scratch, |(block, scratch), (b, rows)| {
                let y0 = ry0 + b as u32 * TILE;
                let mut kernel = kernel();
                rows.render(scratch, |band| {
                    for x0 in (rx0..rx1).step_by(TILE as usize) {
                        if self.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                            break;
                        }
                        let rect = [x0, y0, (x0 + TILE).min(rx1), (y0 + TILE).min(ry1)];
                        tile::tile(self, rect, rx0, block, &mut kernel, output, band);
                        progress(((rect[2] - rect[0]) * (rect[3] - rect[1])) as u64);
                    }
                });
                kernel.span()
            })
            .reduce(|| Span::EMPTY, Span::union)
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
    /// a [`crate::camera::SamplePattern::offset`]) within pixel `(x, y)` meets, traced in
    /// this renderer's precision. `None` for a miss.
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
        let mut sample = self.sample(&t.sp, org, dir, t.at, &t.seen, None);
        if self.scene.shading.mode == Mode::Depth {
            let ds = &self.scene.depth_shading;
            let q = self.depth_quantity(R::point(self, &t.hit, &t.ray)) as f64;
            let c = ds
                .colormap
                .color(ds.u(q, self.depth_range_of_image()) as f32);
            sample.color = [c.x, c.y, c.z, 1.0];
        }
        Some((self.world(&t.sp), sample))
    }

    /// The sample of a ray that hits nothing: the background.
    fn miss(&self) -> Sample {
        Sample {
            color: self.scene.image.background,
            hit: None,
        }
    }
}

/// Whether a frame of `scene` seen through `camera` in `precision` reads the tree's planes
/// ([`Accel::add_planes`]): f32 `depth` shading from a perspective eye, with at least two
/// rays a primitive. Making a slot's plane costs about what it saves at one hit (~45
/// instructions, callgrind), and a frame hits fewer primitives than it has rays (the 2M
/// terrain's 1080p frame: 2.07M rays over 2.0M triangles, +80 MB of planes for no gain).
fn eye_planes(scene: &Scene, camera: &Camera, precision: Precision) -> bool {
    let image = &scene.image;
    let rays = u64::from(image.width) * u64::from(image.height) * u64::from(image.samples);
    let primitives = (scene.triangles.faces.len() + scene.spheres.len()) as u64;
    scene.shading.mode == Mode::Depth
        && precision == Precision::F32
        && camera.projection() == Projection::Perspective
        && rays >= 2 * primitives
}

/// Width of the left and height of the top quadrants of the components mosaic.
fn half_size(image: &ImageDesc) -> (u32, u32) {
    ((image.width / 2).max(1), (image.height / 2).max(1))
}
