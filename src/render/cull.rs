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
        // f64: far below the padding). A box of infinite extent (a vertex at infinity) gives
        // NaN or infinity here: never ruled out.
        !sides
            .iter()
            .any(|&(n, k)| n.dot(centre) + n.abs().dot(half) < k)
    }

    /// Whether any of `rays` (origin, direction) may meet the box ([`Bounds::meets`]).
    #[inline]
    #[must_use]
    pub fn meets_any(&self, rays: &[(Vec3A, Vec3A)]) -> bool {
        rays.iter().any(|&(o, d)| self.meets(o, d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{CameraDesc, Projection};
    use glam::Vec2;

    /// A block of pixels the frustum test rules out has no ray through any point of its
    /// pixels (a dense grid, edges included) that the slab test lets through; around a
    /// sphere's box, in perspective and orthographically, some blocks are ruled out and
    /// some kept.
    #[test]
    fn blocks_ruled_out_have_no_ray_that_meets_the_box() {
        let spheres = [Sphere {
            center: DVec3::new(0.3, -0.2, -4.0),
            radius: 0.7,
            material: 0,
        }];
        let tris = Triangles::default();
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let desc = CameraDesc {
                projection,
                position: [0.1, 0.2, 1.0],
                look_at: [0.0, 0.0, -4.0],
                up: [0.0, 1.0, 0.0],
                fov: 60.0,
                height: 4.0,
                pinhole: None,
            };
            let (w, h) = (320, 240);
            let camera = Camera::new(&desc, w, h);
            let bounds = Bounds::new(&tris, &spheres, camera.eye);
            let (mut ruled_out, mut kept) = (0, 0);
            for by in (0..h).step_by(16) {
                for bx in (0..w).step_by(16) {
                    let grid = (0..=32).flat_map(|j| {
                        (0..=32).map(move |i| {
                            Vec2::new(bx as f32, by as f32) + Vec2::new(i as f32, j as f32) * 0.5
                        })
                    });
                    let at: Vec<Vec2> = grid.collect();
                    let mut meets = false;
                    camera.rays(&at, |o, d| meets |= bounds.meets(o, d));
                    if bounds.may_meet_block(&camera, [bx, by, bx + 16, by + 16]) {
                        kept += 1;
                    } else {
                        assert!(!meets, "{projection:?}: block at ({bx}, {by})");
                        ruled_out += 1;
                    }
                }
            }
            assert!(
                ruled_out >= 20 && kept >= 4,
                "{projection:?}: {ruled_out} ruled out, {kept} kept"
            );
            // A vertex at infinity: the box has no finite side, no block is ruled out.
            let far = Triangles {
                positions: vec![DVec3::new(0.0, f64::INFINITY, 0.0), DVec3::ZERO],
                ..Triangles::default()
            };
            let unbounded = Bounds::new(&far, &spheres, camera.eye);
            for block in [[0, 0, 16, 16], [160, 112, 176, 128], [304, 224, 320, 240]] {
                assert!(
                    unbounded.may_meet_block(&camera, block),
                    "{projection:?}: {block:?}"
                );
            }
        }
    }
}
