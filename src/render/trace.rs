//! Tracing in either precision: camera rays, closest hits, and where a pixel is seen from.

use glam::{DVec3, Vec2, Vec3, Vec3A};
use wide::f64x4;

use super::shading::Shading;
use super::{half_size, Mode, Quadrant, Renderer};
use crate::camera::Camera;
use crate::geometry::{Hit, LitPoints, SurfacePoint, PACKET};
use crate::real::{Lanes, Real, Vector};

/// Tracing in one precision: camera rays and closest hits.
pub(super) trait Trace: Real + Default {
    /// A ray as the traversal takes it: origin and unit direction.
    type Ray: Copy + Send + Default;
    /// The origin and direction of `ray`.
    fn ends(ray: &Self::Ray) -> (Self::V3, Self::V3);
    /// The rays through image positions `at` (pixels), appended to `out`.
    fn rays(view: &Camera, at: &[Vec2], out: &mut Vec<Self::Ray>);
    /// The rays through the centres of the pixels of `rect` (`[x0, y0, x1, y1]`), row by
    /// row, into `out` (replacing its rays): [`Trace::rays`] at the centres.
    fn centre_rays(view: &Camera, rect: [u32; 4], out: &mut Vec<Self::Ray>);
    fn hit(r: &Renderer, ray: &Self::Ray) -> Option<Hit<Self>>;
    /// Where `ray` meets the surface at `hit`, as exactly as this precision allows, in f64.
    fn point(r: &Renderer, hit: &Hit<Self>, ray: &Self::Ray) -> DVec3;
    /// What the lighting reads of the surfaces at eight hits, hit `i` of `rays[i]` in lane
    /// `i`: that of [`Accel::surface`](crate::geometry::Accel::surface), bit for bit.
    fn lit_points(r: &Renderer, hits: &[Hit<Self>; 8], rays: &[Self::Ray; 8]) -> LitPoints<Self>;
    /// [`Trace::point`] of four hits, hit `l` along ray `l`: the points' x, y and z.
    fn points4(r: &Renderer, hits: [&Hit<Self>; 4], rays: [&Self::Ray; 4]) -> [f64x4; 3];
    /// [`Trace::points4`] of rays that start at the eye, in a frame whose tree keeps its
    /// planes ([`Accel::eye_points4`](crate::geometry::Accel::eye_points4)): the same
    /// values.
    #[inline(always)]
    fn eye_points4(r: &Renderer, hits: [&Hit<Self>; 4], rays: [&Self::Ray; 4]) -> [f64x4; 3] {
        Self::points4(r, hits, rays)
    }
    /// [`Trace::hit`] of each ray, written to `hits` (one by one unless overridden).
    fn hits(r: &Renderer, rays: &[Self::Ray], hits: &mut [Option<Hit<Self>>]) {
        one_by_one(r, rays, hits);
    }
    fn shading<'r>(r: &'r Renderer) -> &'r Shading<Self>;
    /// Whether [`Trace::hits`] leaves out rays that cannot meet the scene's box
    /// ([`Renderer::bounds`](super::Bounds)), so that a block of them need not be traced.
    fn culls(r: &Renderer) -> bool;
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
    fn centre_rays(view: &Camera, rect: [u32; 4], out: &mut Vec<(Vec3A, Vec3A)>) {
        view.centre_rays(rect, out);
    }
    #[inline]
    fn hit(r: &Renderer, &(o, d): &(Vec3A, Vec3A)) -> Option<Hit<f32>> {
        r.accel.closest_hit(o, d)
    }
    #[inline(always)]
    fn point(r: &Renderer, hit: &Hit<f32>, &(o, d): &(Vec3A, Vec3A)) -> DVec3 {
        r.accel.point(hit, o, d)
    }
    #[inline(always)]
    fn lit_points(
        r: &Renderer,
        hits: &[Hit<f32>; 8],
        rays: &[(Vec3A, Vec3A); 8],
    ) -> LitPoints<f32> {
        let (tris, spheres) = (&r.scene.triangles, &r.scene.spheres);
        r.accel.lit_points(hits, rays, tris, spheres)
    }
    #[inline(always)]
    fn points4(r: &Renderer, hits: [&Hit<f32>; 4], rays: [&(Vec3A, Vec3A); 4]) -> [f64x4; 3] {
        r.accel.points4(hits, rays)
    }
    #[inline(always)]
    fn eye_points4(r: &Renderer, hits: [&Hit<f32>; 4], rays: [&(Vec3A, Vec3A); 4]) -> [f64x4; 3] {
        r.accel.eye_points4(hits, rays.map(|r| r.1))
    }
    fn hits(r: &Renderer, rays: &[(Vec3A, Vec3A)], hits: &mut [Option<Hit<f32>>]) {
        if r.packets {
            // The packets `closest_hits` makes, each traced only if a ray of it may hit
            // something (the same hits: a packet is traced whole or not at all).
            for (rays, hits) in rays.chunks(PACKET).zip(hits.chunks_mut(PACKET)) {
                if r.bounds.meets_any(rays) {
                    r.accel.closest_hits(rays, hits);
                } else {
                    hits.fill(None);
                }
            }
        } else {
            one_by_one(r, rays, hits);
        }
    }
    fn shading<'r>(r: &'r Renderer) -> &'r Shading<f32> {
        &r.shading32
    }
    fn culls(r: &Renderer) -> bool {
        r.packets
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
    fn centre_rays(view: &Camera, [x0, y0, x1, y1]: [u32; 4], out: &mut Vec<(DVec3, DVec3)>) {
        out.clear();
        let centre = |v: u32| f64::from(v as f32 + 0.5);
        for y in y0..y1 {
            out.extend((x0..x1).map(|x| view.ray_f64(centre(x), centre(y))));
        }
    }
    fn hit(r: &Renderer, &(o, d): &(DVec3, DVec3)) -> Option<Hit<f64>> {
        r.accel
            .closest_hit_f64(o, d, &r.scene.triangles, &r.scene.spheres)
    }
    fn point(_: &Renderer, hit: &Hit<f64>, &(o, d): &(DVec3, DVec3)) -> DVec3 {
        o + d * hit.t
    }
    fn lit_points(
        r: &Renderer,
        hits: &[Hit<f64>; 8],
        rays: &[(DVec3, DVec3); 8],
    ) -> LitPoints<f64> {
        type L = <f64 as Real>::V8;
        let (tris, spheres) = (&r.scene.triangles, &r.scene.spheres);
        let sp: [SurfacePoint<f64>; 8] = std::array::from_fn(|i| {
            let (o, d) = rays[i];
            r.accel.surface(&hits[i], o, d, tris, spheres)
        });
        let lanes =
            |v: fn(&SurfacePoint<f64>) -> DVec3| [0, 1, 2].map(|k| L::from_fn(|i| v(&sp[i])[k]));
        let back = L::from_fn(|i| if sp[i].back_facing { 1.0 } else { 0.0 });
        LitPoints {
            p: lanes(|s| s.p),
            n: lanes(|s| s.n),
            back_facing: back.gt(L::splat(0.0)),
            color: sp.map(|s| s.color),
            material: sp.map(|s| s.material),
        }
    }
    fn points4(r: &Renderer, hits: [&Hit<f64>; 4], rays: [&(DVec3, DVec3); 4]) -> [f64x4; 3] {
        let p: [DVec3; 4] = std::array::from_fn(|l| Self::point(r, hits[l], rays[l]));
        std::array::from_fn(|k| f64x4::from(p.map(|p| p[k])))
    }
    fn shading<'r>(r: &'r Renderer) -> &'r Shading<f64> {
        &r.shading64
    }
    fn culls(_: &Renderer) -> bool {
        false
    }
}

/// [`Trace::hit`] of each ray in turn.
fn one_by_one<R: Trace>(r: &Renderer, rays: &[R::Ray], hits: &mut [Option<Hit<R>>]) {
    for (ray, hit) in rays.iter().zip(hits) {
        *hit = R::hit(r, ray);
    }
}

/// Where a pixel is seen from: its camera and its quadrant of the `components` mosaic.
#[derive(Clone, Copy)]
pub(super) struct Seen<'a> {
    pub(super) quadrant: Quadrant,
    pub(super) view: &'a Camera,
}

/// One traced ray: its hit and surface point, and where it came from.
pub(super) struct Traced<'a, R: Trace> {
    pub(super) hit: Hit<R>,
    pub(super) sp: SurfacePoint<R>,
    pub(super) ray: R::Ray,
    /// Image position in the view's image, pixels.
    pub(super) at: Vec2,
    pub(super) seen: Seen<'a>,
}

impl Renderer<'_> {
    /// Where pixel `(x, y)` is seen from, and the pixel in that camera's image.
    pub(super) fn view_of(&self, x: u32, y: u32) -> (Seen<'_>, u32, u32) {
        if self.scene.shading.mode != Mode::Components {
            let seen = Seen {
                quadrant: Quadrant::Combined,
                view: &self.camera,
            };
            return (seen, x, y);
        }
        let (wl, ht) = half_size(&self.scene.image);
        let quadrant = match (x >= wl, y >= ht) {
            (false, false) => Quadrant::Ambient,
            (true, false) => Quadrant::Diffuse,
            (false, true) => Quadrant::Specular,
            (true, true) => Quadrant::Combined,
        };
        let seen = Seen {
            quadrant,
            view: &self.quadrants[quadrant as usize],
        };
        let left = if x >= wl { wl } else { 0 };
        let top = if y >= ht { ht } else { 0 };
        (seen, x - left, y - top)
    }

    /// Traces the ray through `offset` within pixel `(x, y)` in precision `R`.
    pub(super) fn trace_at<R: Trace>(&self, x: u32, y: u32, offset: Vec2) -> Option<Traced<'_, R>> {
        let (seen, px, py) = self.view_of(x, y);
        let at = Vec2::new(px as f32, py as f32) + offset;
        let mut rays = Vec::with_capacity(1);
        R::rays(seen.view, &[at], &mut rays);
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
            seen,
        })
    }

    /// An eye-relative surface point in world space and f64.
    pub(super) fn world<R: Real>(&self, sp: &SurfacePoint<R>) -> SurfacePoint<f64> {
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
}
