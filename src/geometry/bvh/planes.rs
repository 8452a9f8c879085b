//! The planes of the leaves' triangles in f64, per slot: where a ray from the origin (a
//! perspective camera's eye) meets a hit triangle's plane without reading its corners.

use glam::Vec3A;
use rayon::prelude::*;
use wide::{f32x4, f64x4};

use super::{Accel, Hit, Leaves};
use crate::simd::{finite, transpose4, widen};

/// Per leaf slot, the plane `n . p = k` of its triangle as [`Accel::point`] computes it in
/// f64 from the f32 corners `a, b, c`: `n = (b - a) x (c - a)`, `k = a . n`, stored as
/// `[n.x, n.y, n.z, k]` (NaN for spheres). 32 bytes a slot; empty until
/// [`Accel::add_planes`].
#[derive(Clone, Debug, Default)]
pub(super) struct Planes {
    planes: Vec<[f64; 4]>,
}

impl Planes {
    /// The planes of every slot of `leaves`.
    fn new(leaves: &Leaves) -> Planes {
        /// Slots per task.
        const CHUNK: usize = 4096;
        let mut planes = vec![[0.0; 4]; leaves.len()];
        planes
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, part)| {
                for (slot, plane) in (c * CHUNK..).zip(part) {
                    *plane = match leaves.corners_wide(slot) {
                        Some([a, b, c]) => {
                            let n = (b - a).cross(c - a);
                            [n.x, n.y, n.z, a.dot(n)]
                        }
                        None => [f64::NAN; 4],
                    };
                }
            });
        Planes { planes }
    }

    /// The planes again from `leaves` (after their corners changed), if there are any.
    pub(super) fn update(&mut self, leaves: &Leaves) {
        if !self.planes.is_empty() {
            *self = Planes::new(leaves);
        }
    }

    /// Bytes held.
    pub(super) fn bytes(&self) -> usize {
        self.planes.len() * std::mem::size_of::<[f64; 4]>()
    }
}

impl Accel {
    /// Keeps the plane of every triangle (32 bytes a leaf slot, updated by
    /// [`Accel::rebase`]) for [`Accel::eye_points4`].
    pub fn add_planes(&mut self) {
        if self.planes.planes.is_empty() {
            self.planes = Planes::new(&self.leaves);
        }
    }

    /// Whether [`Accel::add_planes`] was called.
    #[must_use]
    pub fn has_planes(&self) -> bool {
        !self.planes.planes.is_empty() || self.leaves.is_empty()
    }

    /// [`Accel::points4`] of four hits of rays from the origin (`Vec3A::ZERO`), hit `l`
    /// along direction `dirs[l]`, bit for bit: `(a - 0) . n` is the stored `a . n`, the
    /// rest the same f64 operations; a sphere's NaN plane falls back to the hit's `t` as
    /// a non-finite `t` does. Needs [`Accel::add_planes`].
    #[inline(always)]
    #[must_use]
    pub fn eye_points4(&self, hits: [&Hit<f32>; 4], dirs: [Vec3A; 4]) -> [f64x4; 3] {
        let p = transpose4(hits.map(|h| f64x4::from(self.planes.planes[h.leaf as usize])));
        let plane = |k: usize| p[k];
        let [x, y, z, _] = f32x4::transpose(dirs.map(|d| bytemuck::cast(d.extend(0.0))));
        let d = [x, y, z].map(widen);
        let dn = d[0] * plane(0) + d[1] * plane(1) + d[2] * plane(2);
        let t = plane(3) / dn;
        let t = finite(t).blend(t, widen(f32x4::from(hits.map(|h| h.t))));
        // `o + d t` with `o = +0`: the same bits as `points4`'s sum.
        d.map(|d| f64x4::ZERO + d * t)
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::super::BvhPreset;
    use super::*;

    /// `eye_points4` against `point`, bit for bit, on thousands of hits of rays from the
    /// eye, four at a time: triangles and spheres, after a rebase to a new eye too.
    #[test]
    fn eye_points_are_the_points_of_rays_from_the_eye() {
        let (tris, spheres) = super::super::tests::soup_of(99, 2000, 0.4, 40);
        let mut accel = Accel::build(
            &tris,
            &spheres,
            DVec3::new(0.0, 0.0, 9.0),
            BvhPreset::Medium,
        );
        accel.add_planes();
        for eye in [DVec3::new(0.0, 0.0, 9.0), DVec3::new(1.5, -0.5, 8.0)] {
            accel.rebase(&tris, &spheres, eye);
            let mut found = Vec::new();
            for i in 0..6000 {
                let a = i as f32 * 0.618;
                let dir = Vec3A::new(0.4 * a.sin(), 0.4 * (1.3 * a).cos(), -1.0).normalize();
                if let Some(hit) = accel.closest_hit(Vec3A::ZERO, dir) {
                    found.push((hit, dir));
                }
            }
            let spheres_hit = (found.iter())
                .filter(|(h, _)| accel.leaves.corners_wide(h.leaf as usize).is_none())
                .count();
            assert!(
                found.len() > 2000 && spheres_hit > 20,
                "{} hits",
                found.len()
            );
            for four in found.chunks_exact(4) {
                let got = accel.eye_points4(
                    std::array::from_fn(|l| &four[l].0),
                    std::array::from_fn(|l| four[l].1),
                );
                for (l, (hit, d)) in four.iter().enumerate() {
                    let want = accel.point(hit, Vec3A::ZERO, *d);
                    let got = got.map(|v| v.to_array()[l].to_bits());
                    assert_eq!(got, want.to_array().map(f64::to_bits), "{eye}, {hit:?}");
                }
            }
        }
    }
}
