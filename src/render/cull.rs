//! Packets of rays that cannot hit anything, found before they are traced: a slab test of
//! each ray against a padded box around every primitive.

use glam::{DVec3, Vec3A};

use crate::camera::Camera;

use crate::geometry::{Sphere, Triangles};

/// A box around every vertex and sphere of a scene, relative to an origin, padded well
/// beyond f32 rounding: a ray that misses it hits nothing.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    lo: Vec3A,
    hi: Vec3A,
    /// Padding per unit of a ray origin's largest coordinate, for origins far from the box.
    pad_per_origin: f32,
}

impl Bounds {
    /// The box of `tris`' vertices (used or not) and `spheres`, relative to `origin`
    /// (empty for no primitive: every ray misses it).
    #[must_use]
    pub fn new(tris: &Triangles, spheres: &[Sphere], origin: DVec3) -> Bounds {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for &p in &tris.positions {
            lo = lo.min(p - origin);
            hi = hi.max(p - origin);
        }
        for s in spheres {
            lo = lo.min(s.center - origin - s.radius);
            hi = hi.max(s.center - origin + s.radius);
        }
        if lo.cmpgt(hi).any() {
            return Bounds {
                lo: Vec3A::INFINITY,
                hi: Vec3A::NEG_INFINITY,
                pad_per_origin: 0.0,
            };
        }
        // The f32 leaves, the traversal's boxes and this slab test each round by about 1e-7
        // of the coordinates: a thousandth of the box's size and distance is far beyond.
        let pad = 1e-3
            * (hi - lo)
                .max_element()
                .max(lo.abs().max(hi.abs()).max_element());
        Bounds {
            lo: (lo - pad).as_vec3a(),
            hi: (hi + pad).as_vec3a(),
            pad_per_origin: 1e-3,
        }
    }

    /// Whether the ray from `o` along `d` (any non-zero length, finite) may meet the box
    /// at a distance >= 0. NaN from a ray along a slab's plane drops that slab.
    #[inline]
    #[must_use]
    pub fn meets(&self, o: Vec3A, d: Vec3A) -> bool {
        let pad = Vec3A::splat(self.pad_per_origin * o.abs().max_element());
        let inv = d.recip();
        let t1 = (self.lo - pad - o) * inv;
        let t2 = (self.hi + pad - o) * inv;
        // `f32::min` / `max` return the other operand for a NaN one: `t0` is a number, `t1`
        // NaN only when every slab is dropped.
        let (near, far) = (t1.min(t2), t1.max(t2));
        let t0 = near.x.max(near.y).max(near.z).max(0.0);
        let t1 = far.x.min(far.y).min(far.z);
        t1 >= t0 || t1.is_nan()
    }

    /// Whether a ray of `camera` through the image rectangle `rect` (`[x0, y0, x1, y1]`,
    /// pixels) may meet the box: whether the box, padded as [`Bounds::meets`] pads it for
    /// those rays' origins, reaches inside every side of their frustum
    /// ([`Camera::sides`]). A block of rays it rules out all miss the box.
    #[must_use]
    pub fn may_meet_block(&self, camera: &Camera, rect: [u32; 4]) -> bool {
        if self.lo.cmpgt(self.hi).any() {
            return false;
        }
        let (sides, far) = camera.sides(rect.map(f64::from));
        let pad = f64::from(self.pad_per_origin) * far;
        let (lo, hi) = (self.lo.as_dvec3() - pad, self.hi.as_dvec3() + pad);
        let (centre, half) = ((lo + hi) * 0.5, (hi - lo) * 0.5);
        // The box's farthest point along each side's normal, against its bound (rounding in
        // f64: far below the padding).
        sides
            .iter()
            .all(|&(n, k)| n.dot(centre) + n.abs().dot(half) >= k)
    }

    /// Whether any of `rays` (origin, direction) may meet the box ([`Bounds::meets`]).
    #[inline]
    #[must_use]
    pub fn meets_any(&self, rays: &[(Vec3A, Vec3A)]) -> bool {
        rays.iter().any(|&(o, d)| self.meets(o, d))
    }
}
