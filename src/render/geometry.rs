//! Geometry alone, without a film: each pixel's planar depth, distance, shading normal,
//! hit point and ids written straight into the caller's arrays, band by band of rows by
//! the tasks that trace them (each page of the arrays first touched by the task that
//! fills it). The values are those of a render without colour ([`Renderer::with_color`]),
//! its film's depth and normal and its [`Film::hits`](crate::Film::hits), bit for bit.

use glam::Vec3;
use rayon::prelude::*;

use super::trace::Trace;
use super::{Mode, Precision, Renderer, BLOCK, TILE};
use crate::geometry::Hit;
use crate::ids::GeometryIds;

/// The arrays a geometry render writes ([`Renderer::render_geometry`]), each `None` when
/// not asked for, else one entry per pixel of the image, row by row from the top.
#[derive(Debug, Default)]
pub struct GeometryLayers<'a> {
    /// Planar depth along the view axis, world units; `+inf` where nothing is hit.
    pub depth: Option<&'a mut [f32]>,
    /// Distance from the eye to the hit point, world units; `+inf` on a miss.
    pub distance: Option<&'a mut [f32]>,
    /// Unit shading normal of the side seen, world space; zero on a miss.
    pub normal: Option<&'a mut [[f32; 3]]>,
    /// Hit point, world space; NaN on a miss.
    pub position: Option<&'a mut [[f32; 3]]>,
    /// Geometry id of the hit ([`GeometryIds::of`]), -1 on a miss.
    pub geometry_id: Option<&'a mut [i32]>,
    /// Index of the hit primitive within its geometry ([`GeometryIds::of`]), -1 on a miss.
    pub primitive_id: Option<&'a mut [i32]>,
}

/// Splits `s` into chunks of `len` entries (`count` of them; all `None` without `s`).
fn chunks<T>(s: Option<&mut [T]>, len: usize, count: usize) -> Vec<Option<&mut [T]>> {
    match s {
        Some(s) => s.chunks_mut(len.max(1)).map(Some).collect(),
        None => (0..count).map(|_| None).collect(),
    }
}

impl<'a> GeometryLayers<'a> {
    /// The layers cut into `count` parts of `pixels` pixels each, in order (a batch's views,
    /// an image's bands of rows).
    #[must_use]
    pub fn split(self, pixels: usize, count: usize) -> Vec<GeometryLayers<'a>> {
        let mut depth = chunks(self.depth, pixels, count).into_iter();
        let mut distance = chunks(self.distance, pixels, count).into_iter();
        let mut normal = chunks(self.normal, pixels, count).into_iter();
        let mut position = chunks(self.position, pixels, count).into_iter();
        let mut geometry_id = chunks(self.geometry_id, pixels, count).into_iter();
        let mut primitive_id = chunks(self.primitive_id, pixels, count).into_iter();
        (0..count)
            .map(|_| GeometryLayers {
                depth: depth.next().flatten(),
                distance: distance.next().flatten(),
                normal: normal.next().flatten(),
                position: position.next().flatten(),
                geometry_id: geometry_id.next().flatten(),
                primitive_id: primitive_id.next().flatten(),
            })
            .collect()
    }

    /// The pixels `pixels` as misses.
    fn misses(&mut self, pixels: std::ops::Range<usize>) {
        if let Some(d) = &mut self.depth {
            d[pixels.clone()].fill(f32::INFINITY);
        }
        if let Some(d) = &mut self.distance {
            d[pixels.clone()].fill(f32::INFINITY);
        }
        if let Some(n) = &mut self.normal {
            n[pixels.clone()].fill([0.0; 3]);
        }
        if let Some(p) = &mut self.position {
            p[pixels.clone()].fill([f32::NAN; 3]);
        }
        if let Some(g) = &mut self.geometry_id {
            g[pixels.clone()].fill(-1);
        }
        if let Some(p) = &mut self.primitive_id {
            p[pixels].fill(-1);
        }
    }
}

impl Renderer<'_> {
    /// Whether [`Renderer::render_geometry`] renders this renderer's frames: one sample per
    /// pixel, f32, rays in packets, any mode but `components`.
    #[must_use]
    pub fn renders_geometry(&self) -> bool {
        self.scene.image.samples == 1
            && self.precision == Precision::F32
            && self.packets
            && self.scene.shading.mode != Mode::Components
    }

    /// The whole image's geometry into `out` (each layer `width * height` entries): what a
    /// render without colour ([`Renderer::with_color`]) gives as its film's depth and normal
    /// and as its hits' distance (`|point|`), world point (eye + point) and ids (`ids` of
    /// their primitive), bit for bit, the same rays traced in the same packets; in `depth`
    /// mode, its depth shading's planar depth. Runs on the current rayon pool. Returns false,
    /// writing nothing, when not [`Renderer::renders_geometry`].
    ///
    /// # Panics
    /// If a layer of `out` has not one entry per pixel.
    pub fn render_geometry(&self, ids: &GeometryIds, out: GeometryLayers<'_>) -> bool {
        if !self.renders_geometry() {
            return false;
        }
        let (w, h) = (self.scene.image.width, self.scene.image.height);
        let n = w as usize * h as usize;
        let sizes = [
            out.depth.as_ref().map(|s| s.len()),
            out.distance.as_ref().map(|s| s.len()),
            out.normal.as_ref().map(|s| s.len()),
            out.position.as_ref().map(|s| s.len()),
            out.geometry_id.as_ref().map(|s| s.len()),
            out.primitive_id.as_ref().map(|s| s.len()),
        ];
        assert!(
            sizes.iter().flatten().all(|&len| len == n),
            "render_geometry: layers of {sizes:?} entries for {w} x {h} pixels"
        );
        let rows = TILE as usize;
        let bands = out.split(rows * w as usize, (h as usize).div_ceil(rows));
        bands.into_par_iter().enumerate().for_each_init(
            || (Vec::new(), Vec::new()),
            |(rays, hits), (b, mut band)| {
                let y0 = b as u32 * TILE;
                let y1 = (y0 + TILE).min(h);
                for x0 in (0..w).step_by(TILE as usize) {
                    let x1 = (x0 + TILE).min(w);
                    self.geometry_tile([x0, y0, x1, y1], ids, (rays, hits), &mut band);
                }
            },
        );
        true
    }

    /// The tile `rect` of the band `band` (whose top row is `rect`'s) block by block, as
    /// [`super::tile::tile`] traces it.
    fn geometry_tile(
        &self,
        rect: [u32; 4],
        ids: &GeometryIds,
        (rays, hits): (&mut Vec<<f32 as Trace>::Ray>, &mut Vec<Option<Hit<f32>>>),
        band: &mut GeometryLayers,
    ) {
        let [x0, y0, x1, y1] = rect;
        let width = self.scene.image.width as usize;
        for by in (y0..y1).step_by(BLOCK as usize) {
            for bx in (x0..x1).step_by(BLOCK as usize) {
                let block = [bx, by, (bx + BLOCK).min(x1), (by + BLOCK).min(y1)];
                let bw = (block[2] - bx) as usize;
                // The band's pixel of the block's first sample, and its rows.
                let first = (by - y0) as usize * width + bx as usize;
                let rows = first..first + (block[3] - by) as usize * width;
                if f32::culls(self) && !self.bounds.may_meet_block(&self.camera, block) {
                    for row in rows.step_by(width) {
                        band.misses(row..row + bw);
                    }
                    continue;
                }
                f32::centre_rays(&self.camera, block, rays);
                hits.clear();
                hits.resize(rays.len(), None);
                f32::hits(self, rays, hits);
                let traced = rays.chunks_exact(bw).zip(hits.chunks_exact(bw));
                for (row, (rays, hits)) in rows.step_by(width).zip(traced) {
                    let mut j = 0;
                    while j < bw {
                        if let Some(hit) = &hits[j] {
                            self.geometry_pixel(row + j, &rays[j], hit, ids, band);
                            j += 1;
                            continue;
                        }
                        // A run of misses, each layer filled at once.
                        let run = hits[j..].iter().take_while(|h| h.is_none()).count();
                        band.misses(row + j..row + j + run);
                        j += run;
                    }
                }
            }
        }
    }

    /// Pixel `i` of `band` from its ray and hit.
    #[inline(always)]
    fn geometry_pixel(
        &self,
        i: usize,
        ray: &<f32 as Trace>::Ray,
        hit: &Hit<f32>,
        ids: &GeometryIds,
        band: &mut GeometryLayers,
    ) {
        let depth_mode = self.scene.shading.mode == Mode::Depth;
        let shading = f32::shading(self);
        let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
        let shaded = band.normal.is_some();
        let surface = band.normal.is_some() || (band.depth.is_some() && !depth_mode);
        let point = band.distance.is_some() || band.position.is_some() || depth_mode;
        let ids_wanted = band.geometry_id.is_some() || band.primitive_id.is_some();
        let (o, d) = *ray;
        let p = point.then(|| f32::point(self, hit, ray));
        if surface {
            let (org, dir) = (o.into(), d.into());
            let sp = match shaded {
                true => self.accel.surface::<f32>(hit, org, dir, tris, spheres),
                false => (self.accel).surface_unshaded::<f32>(hit, org, dir, tris, spheres),
            };
            if let Some(n) = &mut band.normal {
                let normal = shading.facing(sp.n, sp.back_facing).0;
                n[i] = (Vec3::ZERO + normal).normalize_or_zero().to_array();
            }
            if let (Some(z), false) = (&mut band.depth, depth_mode) {
                z[i] = shading.depth(sp.p) as f32;
            }
        }
        if let Some(p) = p {
            if let (Some(z), true) = (&mut band.depth, depth_mode) {
                // Planar depth in f64, rounded once, as the depth kernel stores it.
                z[i] = p.dot(self.camera.forward).abs() as f32;
            }
            if let Some(dist) = &mut band.distance {
                dist[i] = p.length() as f32;
            }
            if let Some(pos) = &mut band.position {
                pos[i] = (self.camera.eye + p).as_vec3().to_array();
            }
        }
        if ids_wanted {
            let (g, k) = ids.of(self.accel.prim_id(hit));
            if let Some(gid) = &mut band.geometry_id {
                gid[i] = g as i32;
            }
            if let Some(pid) = &mut band.primitive_id {
                pid[i] = k as i32;
            }
        }
    }
}
