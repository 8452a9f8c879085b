//! The surfaces at eight f32 hits as the `lit` kernel reads them, in lanes.

use glam::{Vec3, Vec3A};
use rayon::prelude::*;
use wide::{f32x8, CmpEq, CmpGt};

use super::{Accel, Hit};
use crate::geometry::leaves::{Leaves, Shape};
use crate::geometry::{Face, LitPoints, Sphere, SurfacePoint, Triangles, NONE};
use crate::simd::{lanes8, transpose8};

/// Lanes of one quantity per hit, `[x, y, z]`.
type Gathered = [[f32; 8]; 3];

/// What [`Accel::lit_points`] reads of the triangles besides their leaves, kept per leaf
/// slot by [`Accel::keep_lit_slots`] (empty until then).
#[derive(Clone, Debug, Default)]
pub(super) struct LitSlots {
    /// Each slot's triangle's f32 vertex normals, as [`Accel::surface`] reads them in f32;
    /// zero for a flat face, a sphere and an unused slot (zero sums to a zero normal: the
    /// geometric normal, as for a flat face). Empty when `records` are kept.
    normals: Vec<[Vec3; 3]>,
    /// Each slot's [`Record`], when kept.
    records: Vec<Record>,
    /// The material of every face, when they all have the same one and none has vertex
    /// colours: no face is read.
    material: Option<u32>,
}

/// All that [`Accel::lit_points`] reads of a slot's triangle but the hit, in three rows of
/// eight f32 to be loaded whole and transposed eight slots at a time: the eye-relative
/// corners `a, b, c` as the leaves hold them, the geometric normal `g` and the vertex
/// normals `n0, n1, n2` (as `normals`), then 1 (0 for a sphere or an unused slot):
/// `[ax ay az bx by bz cx cy | cz gx gy gz n0x n0y n0z n1x | n1y n1z n2x n2y n2z 1 0 0]`.
type Record = [[f32; 8]; 3];

/// [`Record`] of a triangle.
fn record(corners: [Vec3A; 3], g: Vec3, normals: [Vec3; 3]) -> Record {
    let mut f = [0.0; 24];
    write_corners(&mut f, corners);
    f[9..12].copy_from_slice(&g.to_array());
    for (j, n) in normals.iter().enumerate() {
        f[12 + 3 * j..15 + 3 * j].copy_from_slice(&n.to_array());
    }
    f[21] = 1.0;
    bytemuck::cast(f)
}

/// The corners' nine coordinates at the start of a [`Record`]'s floats.
fn write_corners(f: &mut [f32; 24], corners: [Vec3A; 3]) {
    for (j, c) in corners.iter().enumerate() {
        f[3 * j..3 * j + 3].copy_from_slice(&c.to_array());
    }
}

impl LitSlots {
    /// Bytes held.
    pub(super) fn bytes(&self) -> usize {
        self.normals.len() * std::mem::size_of::<[Vec3; 3]>()
            + self.records.len() * std::mem::size_of::<Record>()
    }

    /// The records' corners again from `leaves` (after their corners changed), if any
    /// are kept.
    pub(super) fn update(&mut self, leaves: &Leaves) {
        (self.records.par_iter_mut().enumerate())
            .with_min_len(1 << 12)
            .for_each(|(slot, r)| {
                if let (Shape::Triangle(v), _) = leaves.get(slot) {
                    let mut f: [f32; 24] = bytemuck::cast(*r);
                    write_corners(&mut f, v);
                    *r = bytemuck::cast(f);
                }
            });
    }

    /// The vertex normals kept for `slot`, if any.
    #[inline(always)]
    fn kept(&self, slot: usize) -> Option<[Vec3; 3]> {
        if let Some(r) = self.records.get(slot) {
            let f: &[f32; 24] = bytemuck::cast_ref(r);
            let n = |j: usize| Vec3::new(f[12 + 3 * j], f[13 + 3 * j], f[14 + 3 * j]);
            return Some([n(0), n(1), n(2)]);
        }
        self.normals.get(slot).copied()
    }
}

impl Accel {
    /// Keeps beside the leaves, for [`Accel::lit_points`], each slot's triangle's vertex
    /// normals in slot order (only when some face of `tris`, the triangles the tree was
    /// built over, has vertex normals: 36 bytes a slot, or with `records` its whole
    /// `Record`, 96 bytes a slot, updated by [`Accel::rebase`]) and whether every face
    /// has the same material without vertex colours: the same points and normals with
    /// fewer and nearer loads.
    pub fn keep_lit_slots(&mut self, tris: &Triangles, records: bool) {
        let first = tris.faces.first().map(|f| f.material);
        let uniform = tris
            .faces
            .iter()
            .all(|f| Some(f.material) == first && !f.colored);
        let smooth = tris.faces.iter().any(|f| f.n[0] != NONE);
        let refs = self.leaves.refs(0..self.leaves.len());
        let slots = || (refs.par_iter().enumerate()).with_min_len(1 << 12);
        // A slot's triangle's corners and vertex normals (zero for a flat face).
        let triangle = |slot: usize, r: u32| match (self.leaves.get(slot), Leaves::unpack(r)) {
            ((Shape::Triangle(v), _), Ok(face)) => {
                let n = tris.faces[face as usize].n;
                let n = match n[0] == NONE {
                    true => [Vec3::ZERO; 3],
                    false => n.map(|i| self.vertex_normals[i as usize]),
                };
                Some((v, n))
            }
            _ => None,
        };
        let (normals, records) = match (smooth, records) {
            (false, _) => (Vec::new(), Vec::new()),
            (true, false) => {
                let normals = slots().map(|(slot, &r)| match triangle(slot, r) {
                    Some((_, n)) => n,
                    None => [Vec3::ZERO; 3],
                });
                (normals.collect(), Vec::new())
            }
            (true, true) => {
                let records = slots().map(|(slot, &r)| match triangle(slot, r) {
                    Some((v, n)) => record(v, self.normals[slot], n),
                    None => [[0.0; 8]; 3],
                });
                (Vec::new(), records.collect())
            }
        };
        self.lit = LitSlots {
            normals,
            records,
            material: if uniform { first } else { None },
        };
    }

    /// [`Accel::surface`] in f32 of what the lighting reads at eight hits, hit `i` of ray
    /// `rays[i]` (origin, unit direction) in lane `i`, bit for bit: for a triangle its
    /// corners and geometric normal from the leaf and its f32 vertex normals gathered lane
    /// by lane, then the same operations as one hit's, per lane (eight SIMD lanes); no
    /// texture coordinates or primitive id (a sphere through [`Accel::surface`]).
    #[inline(always)]
    #[must_use]
    pub fn lit_points(
        &self,
        hits: &[Hit<f32>; 8],
        rays: &[(Vec3A, Vec3A); 8],
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> LitPoints<f32> {
        if let Some(points) = self
            .lit
            .material
            .and_then(|m| self.lit_points_kept(hits, rays, m))
        {
            return points;
        }
        self.points8::<true>(hits, rays, tris, spheres).0
    }

    /// [`Accel::lit_points`] without colours and materials (`None` and 0 in every lane), and
    /// each hit's primitive id ([`Accel::prim_id`]): the point, shading normal and side of
    /// eight hits, bit for bit those of [`Accel::surface`], for layers of geometry alone. A
    /// face is read only for its vertex normals, when the mesh has some and
    /// [`Accel::keep_lit_slots`] did not keep them.
    #[inline(always)]
    #[must_use]
    pub fn seen_points(
        &self,
        hits: &[Hit<f32>; 8],
        rays: &[(Vec3A, Vec3A); 8],
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> (LitPoints<f32>, [u32; 8]) {
        self.points8::<false>(hits, rays, tris, spheres)
    }

    /// [`Accel::lit_points`] (with `LIT`) or [`Accel::seen_points`] (without: no colour or
    /// material), and the hits' primitive ids.
    #[inline(always)]
    fn points8<const LIT: bool>(
        &self,
        hits: &[Hit<f32>; 8],
        rays: &[(Vec3A, Vec3A); 8],
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> (LitPoints<f32>, [u32; 8]) {
        // Per lane: the corners, the vertex normals (zero for a flat face), the geometric
        // normal, the ray direction, the barycentric weights `b1`, `b2`, and 1 where the
        // face is smooth, else 0.
        let mut corners = [[[0.0; 8]; 3]; 3];
        let mut normals = [[[0.0; 8]; 3]; 3];
        let (mut ng, mut dir): (Gathered, Gathered) = ([[0.0; 8]; 3], [[0.0; 8]; 3]);
        let (mut w, mut smooth) = ([[0.0; 8]; 2], [0.0; 8]);
        let mut color = [None; 8];
        let mut material = [0; 8];
        let mut prims = [0; 8];
        // The spheres' lanes: 1 where a sphere is, its point and normal, 1 where back facing.
        let mut sphere = [0.0; 8];
        let (mut sphere_p, mut sphere_n): (Gathered, Gathered) = ([[0.0; 8]; 3], [[0.0; 8]; 3]);
        let mut sphere_back = [0.0; 8];
        let mut any_sphere = false;
        for (l, (hit, &(o, d))) in hits.iter().zip(rays).enumerate() {
            let [b1, b2] = hit.b;
            (w[0][l], w[1][l]) = (b1, b2);
            for (axis, x) in dir.iter_mut().zip(d.to_array()) {
                axis[l] = x;
            }
            let slot = hit.leaf as usize;
            let (Shape::Triangle(v), index) = self.leaves.get(slot) else {
                let sp = self.sphere_lit(hit, o.into(), d.into(), tris, spheres);
                (sphere[l], any_sphere) = (1.0, true);
                sphere_back[l] = if sp.back_facing { 1.0 } else { 0.0 };
                for k in 0..3 {
                    (sphere_p[k][l], sphere_n[k][l]) = (sp.p[k], sp.n[k]);
                }
                (material[l], prims[l]) = (sp.material, sp.prim_id);
                continue;
            };
            prims[l] = index;
            let g = self.normals[slot];
            for k in 0..3 {
                ng[k][l] = g[k];
                for (c, v) in corners.iter_mut().zip(&v) {
                    c[k][l] = v[k];
                }
            }
            let kept = self.lit.kept(slot);
            if let Some(vn) = &kept {
                smooth[l] = 1.0;
                for (c, vn) in normals.iter_mut().zip(vn) {
                    for k in 0..3 {
                        c[k][l] = vn[k];
                    }
                }
            }
            // A face's vertex normals into lane `l`, if it has some.
            let mut face_normals = |face: &Face| {
                if face.n[0] != NONE {
                    smooth[l] = 1.0;
                    for (c, &i) in normals.iter_mut().zip(&face.n) {
                        let vn = self.vertex_normals[i as usize];
                        for k in 0..3 {
                            c[k][l] = vn[k];
                        }
                    }
                }
            };
            if !LIT {
                // No face has vertex normals when the mesh has none.
                if kept.is_none() && !self.vertex_normals.is_empty() {
                    face_normals(&tris.faces[index as usize]);
                }
                continue;
            }
            if let (Some(m), Some(_)) = (self.lit.material, kept) {
                material[l] = m;
                continue;
            }
            let face = &tris.faces[index as usize];
            if kept.is_none() {
                face_normals(face);
            }
            if face.colored {
                let w = [1.0 - b1 - b2, b1, b2];
                color[l] = Some((0..3).map(|k| tris.colors[face.p[k] as usize] * w[k]).sum());
            }
            material[l] = face.material;
        }
        let lanes = |v: &Gathered| [f32x8::new(v[0]), f32x8::new(v[1]), f32x8::new(v[2])];
        let corners = [lanes(&corners[0]), lanes(&corners[1]), lanes(&corners[2])];
        let normals = [lanes(&normals[0]), lanes(&normals[1]), lanes(&normals[2])];
        let b = (f32x8::new(w[0]), f32x8::new(w[1]));
        let (mut p, mut n, mut back_facing) = surface_lanes(
            (corners, normals, lanes(&ng)),
            lanes(&dir),
            b,
            f32x8::new(smooth),
        );
        let zero = f32x8::splat(0.0);
        if any_sphere {
            let at = f32x8::new(sphere).cmp_gt(zero);
            let (sp, sn) = (lanes(&sphere_p), lanes(&sphere_n));
            for k in 0..3 {
                p[k] = at.blend(sp[k], p[k]);
                n[k] = at.blend(sn[k], n[k]);
            }
            back_facing = at.blend(f32x8::new(sphere_back).cmp_gt(zero), back_facing);
        }
        let points = LitPoints {
            p,
            n,
            back_facing,
            color,
            material,
        };
        (points, prims)
    }

    /// [`Accel::lit_points`] of eight triangle hits from their kept [`Record`]s, all of
    /// `material` (`None`, nothing computed, without records or if some lane is a sphere).
    #[inline(always)]
    fn lit_points_kept(
        &self,
        hits: &[Hit<f32>; 8],
        rays: &[(Vec3A, Vec3A); 8],
        material: u32,
    ) -> Option<LitPoints<f32>> {
        if self.lit.records.is_empty() {
            return None;
        }
        let records: [&Record; 8] =
            std::array::from_fn(|l| &self.lit.records[hits[l].leaf as usize]);
        let rows = |c: usize| transpose8(records.map(|r| f32x8::from(r[c])));
        let [ax, ay, az, bx, by, bz, cx, cy] = rows(0);
        let [cz, gx, gy, gz, n0x, n0y, n0z, n1x] = rows(1);
        let [n1y, n1z, n2x, n2y, n2z, triangle, _, _] = rows(2);
        if triangle.cmp_eq(f32x8::splat(0.0)).any() {
            return None;
        }
        let corners = [[ax, ay, az], [bx, by, bz], [cx, cy, cz]];
        let normals = [[n0x, n0y, n0z], [n1x, n1y, n1z], [n2x, n2y, n2z]];
        let b = (
            f32x8::from(hits.map(|h| h.b[0])),
            f32x8::from(hits.map(|h| h.b[1])),
        );
        let d = lanes8(rays.map(|r| r.1));
        let (p, n, back_facing) =
            surface_lanes((corners, normals, [gx, gy, gz]), d, b, f32x8::splat(1.0));
        Some(LitPoints {
            p,
            n,
            back_facing,
            color: [None; 8],
            material: [material; 8],
        })
    }

    /// [`Accel::surface`] of a sphere.
    #[cold]
    #[inline(never)]
    fn sphere_lit(
        &self,
        hit: &Hit<f32>,
        origin: Vec3,
        dir: Vec3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> SurfacePoint<f32> {
        self.surface::<f32>(hit, origin, dir, tris, spheres)
    }
}

/// The points, shading normals and sides of eight triangle hits in lanes, each as
/// [`Accel::surface`] computes it in f32: from the corners, vertex normals and geometric
/// normal (`[x, y, z]` each), the ray directions, the barycentric weights `b1, b2`, and 1
/// where the face is smooth (else 0). The same operations per lane as for one hit.
#[inline(always)]
fn surface_lanes(
    (corners, normals, ng): ([[f32x8; 3]; 3], [[f32x8; 3]; 3], [f32x8; 3]),
    d: [f32x8; 3],
    (b1, b2): (f32x8, f32x8),
    smooth: f32x8,
) -> ([f32x8; 3], [f32x8; 3], f32x8) {
    let (zero, one) = (f32x8::splat(0.0), f32x8::splat(1.0));
    let b0 = one - b1 - b2;
    let [a, b, c] = corners;
    let point = |k: usize| a[k] * b0 + b[k] * b1 + c[k] * b2;
    let p = [point(0), point(1), point(2)];
    let [n0, n1, n2] = normals;
    // From zero, as `Accel::surface` sums (-0 + 0 = +0).
    let sum = |k: usize| zero + n0[k] * b0 + n1[k] * b1 + n2[k] * b2;
    let s = [sum(0), sum(1), sum(2)];
    let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    let inverse = one / len;
    let keep = len.cmp_gt(zero) & len.is_finite() & smooth.cmp_gt(zero);
    let normal = |k: usize| keep.blend(s[k] * inverse, ng[k]);
    let n = [normal(0), normal(1), normal(2)];
    let back_facing = (d[0] * ng[0] + d[1] * ng[1] + d[2] * ng[2]).cmp_gt(zero);
    (p, n, back_facing)
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::geometry::{BvhPreset, Face};
    use crate::real::Lanes;

    /// Triangles around the origin, smooth (some with zero vertex normals, which fall back to
    /// the geometric normal), flat and (unless `uniform`) vertex coloured or of a second
    /// material; spheres among them with `spheres`.
    fn scene(uniform: bool, spheres: bool) -> (Triangles, Vec<Sphere>) {
        let mut rnd = super::super::tests::numbers(987);
        let mut tris = Triangles::default();
        for i in 0..2000u32 {
            let c = DVec3::new(rnd(), rnd(), rnd()) * 4.0;
            for _ in 0..3 {
                tris.positions
                    .push(c + DVec3::new(rnd(), rnd(), rnd()) * 0.4);
                let n = DVec3::new(rnd(), rnd(), rnd()).normalize();
                tris.normals.push(if i % 7 == 3 { DVec3::ZERO } else { n });
                tris.colors
                    .push(Vec3::new(0.5, 0.25, 0.75) * (1.0 + rnd() as f32));
            }
            let corners = [3 * i, 3 * i + 1, 3 * i + 2];
            tris.faces.push(Face {
                p: corners,
                n: if i % 3 == 1 { [NONE; 3] } else { corners },
                uv: [NONE; 3],
                colored: !uniform && i % 5 == 2,
                material: if uniform { 1 } else { i % 2 },
            });
        }
        let spheres = (0..if spheres { 40 } else { 0 })
            .map(|i| Sphere {
                center: DVec3::new(rnd(), rnd(), rnd()) * 4.0,
                radius: 0.2 + 0.2 * rnd().abs(),
                material: 2 + i % 2,
            })
            .collect();
        (tris, spheres)
    }

    /// Eight surfaces at once in lanes are each what `Accel::surface` gives one hit, bit for
    /// bit (point, shading normal, side, colour, material; `seen_points`' point, normal,
    /// side and primitive id), without the slots kept by `keep_lit_slots`, with their
    /// vertex normals and with their whole records (also after a rebase), in scenes of one
    /// material and of several with vertex colours, with spheres and without.
    #[test]
    fn eight_points_in_lanes_are_each_the_surface_alone() {
        let (mut checked, mut kinds) = (0, [0; 4]);
        for (uniform, with_spheres) in [(true, false), (false, true), (true, true)] {
            let (tris, spheres) = scene(uniform, with_spheres);
            let eye = DVec3::new(0.3, -0.2, 11.0);
            let mut plain = Accel::build(&tris, &spheres, eye, BvhPreset::Medium);
            let (mut kept, mut recorded) = (plain.clone(), plain.clone());
            kept.keep_lit_slots(&tris, false);
            recorded.keep_lit_slots(&tris, true);
            assert_eq!(kept.lit.material.is_some(), uniform);
            assert!(kept.lit.bytes() > 0 && kept.lit.records.is_empty());
            assert!(recorded.lit.normals.is_empty() && !recorded.lit.records.is_empty());
            // At the eye of the build, then rebased to another (the records' corners with it).
            for eye in [eye, DVec3::new(-0.9, 0.4, 10.0)] {
                for accel in [&mut plain, &mut kept, &mut recorded] {
                    accel.rebase(&tris, &spheres, eye);
                }
                let mut found = Vec::new();
                for i in 0..8000 {
                    let a = i as f32 * 0.618;
                    let dir = Vec3A::new(0.35 * a.sin(), 0.35 * (1.3 * a).cos(), -1.0).normalize();
                    let origin = match i % 3 {
                        0 => Vec3A::ZERO,
                        _ => Vec3A::new((0.7 * a).sin(), (1.1 * a).cos(), 0.5 * (0.3 * a).sin()),
                    };
                    if let Some(hit) = plain.closest_hit(origin, dir) {
                        found.push((hit, (origin, dir)));
                    }
                }
                for accel in [&plain, &kept, &recorded] {
                    for eight in found.chunks_exact(8) {
                        let hits = std::array::from_fn(|l| eight[l].0);
                        let rays = std::array::from_fn(|l| eight[l].1);
                        let got = accel.lit_points(&hits, &rays, &tris, &spheres);
                        let (seen, prims) = accel.seen_points(&hits, &rays, &tris, &spheres);
                        for (l, (hit, (o, d))) in eight.iter().enumerate() {
                            let want = plain.surface::<f32>(
                                hit,
                                (*o).into(),
                                (*d).into(),
                                &tris,
                                &spheres,
                            );
                            let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                            let lane =
                                |v: [f32x8; 3]| Vec3::new(v[0].lane(l), v[1].lane(l), v[2].lane(l));
                            let side = |m| <f32x8 as Lanes<f32>>::bits(m) >> l & 1 == 1;
                            for (got, what) in [(&got, "lit"), (&seen, "seen")] {
                                let (p, n) = (bits(lane(got.p)), bits(lane(got.n)));
                                assert_eq!(p, bits(want.p), "{what} point, lane {l}");
                                assert_eq!(n, bits(want.n), "{what} normal, lane {l}");
                                let back = side(got.back_facing);
                                assert_eq!(back, want.back_facing, "{what} side, lane {l}");
                            }
                            assert_eq!(prims[l], want.prim_id, "primitive, lane {l}");
                            assert_eq!(prims[l], accel.prim_id(hit), "primitive, lane {l}");
                            let color = got.color[l].map(bits);
                            assert_eq!(color, want.color.map(bits), "colour, lane {l}");
                            assert_eq!(got.material[l], want.material, "material, lane {l}");
                            checked += 1;
                            let smooth = want.n != want.ng;
                            kinds[usize::from(want.color.is_some()) + 2 * usize::from(smooth)] += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 60_000, "{checked} hits");
        // Flat and smooth, coloured and not: every kind met.
        assert!(kinds.iter().all(|&n| n > 100), "{kinds:?}");
    }
}
