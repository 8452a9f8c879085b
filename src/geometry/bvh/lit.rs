//! The surface at an f32 hit as the `lit` kernel reads it.

use glam::Vec3;

use super::{Accel, Hit};
use crate::geometry::leaves::Shape;
use crate::geometry::{LitPoint, Sphere, Triangles, NONE};

impl Accel {
    /// [`Accel::surface`] in f32 of what the lighting reads, bit for bit: for a triangle the
    /// corners and geometric normal from the leaf, the f32 vertex normals, no texture
    /// coordinates or primitive id (a sphere through [`Accel::surface`]).
    #[inline(always)]
    #[must_use]
    pub fn lit_surface(
        &self,
        hit: &Hit<f32>,
        origin: Vec3,
        dir: Vec3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> LitPoint<f32> {
        let slot = hit.leaf as usize;
        let (Shape::Triangle(v), index) = self.leaves.get(slot) else {
            return self.sphere_lit(hit, origin, dir, tris, spheres);
        };
        let face = &tris.faces[index as usize];
        let ng = self.normals[slot];
        let [b1, b2] = hit.b;
        let b0 = 1.0 - b1 - b2;
        let [a, b, c] = v.map(Vec3::from);
        let p = a * b0 + b * b1 + c * b2;
        let n = if face.n[0] != NONE {
            let corner = |k: usize| self.vertex_normals[face.n[k] as usize];
            // From zero, as `Accel::surface` sums (-0 + 0 = +0).
            let n = Vec3::ZERO + corner(0) * b0 + corner(1) * b1 + corner(2) * b2;
            let len = n.length();
            if len > 0.0 && len.is_finite() {
                n * (1.0 / len)
            } else {
                ng
            }
        } else {
            ng
        };
        let w = [b0, b1, b2];
        let color = face
            .colored
            .then(|| (0..3).map(|k| tris.colors[face.p[k] as usize] * w[k]).sum());
        LitPoint {
            p,
            n,
            color,
            material: face.material,
            back_facing: dir.dot(ng) > 0.0,
        }
    }

    /// [`Accel::lit_surface`] of a sphere.
    #[cold]
    #[inline(never)]
    fn sphere_lit(
        &self,
        hit: &Hit<f32>,
        origin: Vec3,
        dir: Vec3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> LitPoint<f32> {
        self.surface::<f32>(hit, origin, dir, tris, spheres).into()
    }
}
