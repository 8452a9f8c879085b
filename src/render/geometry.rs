//! Geometry alone, without a film: each pixel's planar depth, distance, shading normal,
//! hit point and ids written straight into the caller's arrays, band by band of rows by
//! the tasks that trace them (each page of the arrays first touched by the task that
//! fills it: the band's pixels first as misses, then its hits over them, eight at a time,
//! their surfaces in SIMD lanes, [`Accel::seen_points`](crate::geometry::Accel::seen_points)).
//! The values are those of a render without colour ([`Renderer::with_color`]), its film's
//! depth and normal and its [`Film::hits`](crate::Film::hits), bit for bit.

use glam::DVec3;
use rayon::prelude::*;
use wide::{f32x8, CmpGt};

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
        let wants = Wants::of(&out, self.scene.shading.mode == Mode::Depth);
        let rows = TILE as usize;
        let bands = out.split(rows * w as usize, (h as usize).div_ceil(rows));
        bands.into_par_iter().enumerate().for_each_init(
            Scratch::default,
            |scratch, (b, mut band)| {
                let y0 = b as u32 * TILE;
                let y1 = (y0 + TILE).min(h);
                // Every pixel a miss, then the hits written over.
                band.misses(0..(y1 - y0) as usize * w as usize);
                for x0 in (0..w).step_by(TILE as usize) {
                    let x1 = (x0 + TILE).min(w);
                    let rect = [x0, y0, x1, y1];
                    self.geometry_tile(rect, ids, scratch, (&mut band, wants));
                }
                if scratch.group.len > 0 {
                    self.geometry_hits(&mut scratch.group, ids, &mut band, wants);
                }
            },
        );
        true
    }

    /// The hits of the tile `rect` of the band `band` (whose top row is `rect`'s, every
    /// pixel already a miss) block by block, as [`super::tile::tile`] traces it, eight at a
    /// time through `scratch`'s group.
    fn geometry_tile(
        &self,
        rect: [u32; 4],
        ids: &GeometryIds,
        scratch: &mut Scratch,
        (band, wants): (&mut GeometryLayers, Wants),
    ) {
        let Scratch { rays, hits, group } = scratch;
        let [x0, y0, x1, y1] = rect;
        let width = self.scene.image.width as usize;
        for by in (y0..y1).step_by(BLOCK as usize) {
            for bx in (x0..x1).step_by(BLOCK as usize) {
                let block = [bx, by, (bx + BLOCK).min(x1), (by + BLOCK).min(y1)];
                let bw = (block[2] - bx) as usize;
                if f32::culls(self) && !self.bounds.may_meet_block(&self.camera, block) {
                    continue;
                }
                // The band's pixel of the block's first sample.
                let first = (by - y0) as usize * width + bx as usize;
                f32::centre_rays(&self.camera, block, rays);
                hits.clear();
                hits.resize(rays.len(), None);
                f32::hits(self, rays, hits);
                let traced = rays.chunks_exact(bw).zip(hits.chunks_exact(bw));
                for (row, (rays, hits)) in (first..).step_by(width).zip(traced) {
                    for (i, (ray, hit)) in (row..).zip(rays.iter().zip(hits.iter())) {
                        let Some(hit) = hit else { continue };
                        // `len < 8` always: the mask lets the compiler see it.
                        let l = group.len & 7;
                        (group.hits[l], group.rays[l], group.pixels[l]) = (*hit, *ray, i);
                        group.len += 1;
                        if group.len == 8 {
                            self.geometry_hits(group, ids, band, wants);
                        }
                    }
                }
            }
        }
    }

    /// The layers of the hits waiting in `group` (lanes past its count repeat the last), and
    /// the group emptied.
    #[inline(never)]
    fn geometry_hits(
        &self,
        group: &mut Group,
        ids: &GeometryIds,
        band: &mut GeometryLayers,
        wants: Wants,
    ) {
        let k = group.len;
        let last = (group.hits[k - 1], group.rays[k - 1]);
        group.hits[k..].fill(last.0);
        group.rays[k..].fill(last.1);
        group.len = 0;
        let pixels = &group.pixels[..k];
        let (tris, spheres) = (&self.scene.triangles, &self.scene.spheres);
        let mut prims = None;
        if wants.surface {
            let (s, p) = (self.accel).seen_points(&group.hits, &group.rays, tris, spheres);
            prims = Some(p);
            if let Some(out) = &mut band.normal {
                // `facing`, then `Vec3::normalize_or_zero` of `0 + n`, lane by lane.
                let (n, _) = f32::shading(self).facing_lanes(s.n, s.back_facing);
                let zero = f32x8::splat(0.0);
                let n = n.map(|v| zero + v);
                let rcp = f32x8::splat(1.0) / (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                let keep = rcp.is_finite() & rcp.cmp_gt(zero);
                let [x, y, z] = n.map(|v| keep.blend(v * rcp, zero).to_array());
                for (l, &i) in pixels.iter().enumerate() {
                    out[i] = [x[l], y[l], z[l]];
                }
            }
            if let (Some(out), false) = (&mut band.depth, wants.depth_mode) {
                // `Shading::depth` of each point, rounded to f32 (it is one).
                let z = f32::shading(self).along_view(s.p).abs().to_array();
                for (l, &i) in pixels.iter().enumerate() {
                    out[i] = z[l];
                }
            }
        }
        if wants.point {
            for (half, pixels) in pixels.chunks(4).enumerate() {
                let at = |l: usize| 4 * half + l;
                let hits = [0, 1, 2, 3].map(|l| &group.hits[at(l)]);
                let rays = [0, 1, 2, 3].map(|l| &group.rays[at(l)]);
                let [x, y, z] = self.accel.points4(hits, rays).map(|v| v.to_array());
                for (l, &i) in pixels.iter().enumerate() {
                    let p = DVec3::new(x[l], y[l], z[l]);
                    self.geometry_point(i, p, band, wants);
                }
            }
        }
        if wants.ids {
            for (l, &i) in pixels.iter().enumerate() {
                let prim = match prims {
                    Some(p) => p[l],
                    None => self.accel.prim_id(&group.hits[l]),
                };
                let (g, k) = ids.of(prim);
                if let Some(gid) = &mut band.geometry_id {
                    gid[i] = g as i32;
                }
                if let Some(pid) = &mut band.primitive_id {
                    pid[i] = k as i32;
                }
            }
        }
    }

    /// Pixel `i`'s layers of its eye-relative hit point `p` ([`Trace::point`]): its planar
    /// depth in `depth` mode, distance and world position.
    #[inline(always)]
    fn geometry_point(&self, i: usize, p: DVec3, band: &mut GeometryLayers, wants: Wants) {
        if let (Some(z), true) = (&mut band.depth, wants.depth_mode) {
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
}

/// What a geometry render computes at each hit, decided once for the whole image from the
/// layers asked for.
#[derive(Clone, Copy, Debug)]
struct Wants {
    /// `depth` mode: depth is the planar depth of the f64 point.
    depth_mode: bool,
    /// The surface in lanes ([`Accel::seen_points`](crate::geometry::Accel::seen_points)):
    /// for the normal, or the depth outside `depth` mode.
    surface: bool,
    /// The f64 point ([`Trace::point`]): for the distance, the position or `depth` mode's
    /// depth.
    point: bool,
    /// Either id.
    ids: bool,
}

impl Wants {
    fn of(out: &GeometryLayers, depth_mode: bool) -> Wants {
        Wants {
            depth_mode,
            surface: out.normal.is_some() || (out.depth.is_some() && !depth_mode),
            point: out.distance.is_some()
                || out.position.is_some()
                || (out.depth.is_some() && depth_mode),
            ids: out.geometry_id.is_some() || out.primitive_id.is_some(),
        }
    }
}

/// What a task of a geometry render keeps from block to block (no allocation per block): a
/// block's rays and hits, and the hits waiting for their layers.
#[derive(Default)]
struct Scratch {
    rays: Vec<<f32 as Trace>::Ray>,
    hits: Vec<Option<Hit<f32>>>,
    group: Group,
}

/// Up to eight hits waiting for their layers: each one's hit, ray and pixel in the band;
/// the first `len` are in use.
#[derive(Default)]
struct Group {
    hits: [Hit<f32>; 8],
    rays: [<f32 as Trace>::Ray; 8],
    pixels: [usize; 8],
    len: usize,
}
