//! One BVH over all triangles and spheres, and closest-hit traversal for primary rays.
//!
//! obvhs builds the tree (a BVH2, which traced fastest on CPUs); leaves hold the primitives
//! themselves in tree order, four to a block of SIMD lanes, relative to a chosen origin
//! (the camera), so that large world coordinates do not cost f32 precision near the eye.
//! The leaf tests are raylit's own: watertight triangles and analytic spheres. Rays are
//! traced one at a time or in packets of up to 256 (camera rays of a block of pixels).

use glam::{DVec3, Vec3, Vec3A, Vec4};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::{leaf_collapser::collapse, reinsertion::ReinsertionOptimizer};
use obvhs::ploc::PlocBuilder;
use obvhs::ray::{Ray, RayHit};
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;
use obvhs::{Boundable, BvhBuildParams};
use rayon::prelude::*;
use wide::{f32x8, f64x4, i32x8, CmpEq};

use super::bvh4::{
    group_range, lane_offset, lanes, ray_of, Bvh4, Projection, Rects, GROUPS, PACKET, WIDTH,
};
use super::intersect::{one_triangle, sphere, Fixed, RayShear, RayShear8, Triangles4};
use super::leaves::{Leaves, Shape};
use super::{Face, Sphere, SurfacePoint, Triangles, NONE};
use crate::real::{Real, Vector};

mod lit;
mod planes;

/// obvhs's build presets, fastest build to best tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BvhPreset {
    /// `fastest_build`.
    Fastest,
    /// `very_fast_build`.
    VeryFast,
    /// `fast_build`.
    Fast,
    /// `medium_build`: about Embree's build time.
    Medium,
    /// `slow_build`: with triangle pre-splitting.
    Slow,
    /// `very_slow_build`: the best tree obvhs makes; traced fastest in our measurements.
    VerySlow,
}

impl BvhPreset {
    /// Every preset, fastest build first.
    pub const ALL: [BvhPreset; 6] = [
        BvhPreset::Fastest,
        BvhPreset::VeryFast,
        BvhPreset::Fast,
        BvhPreset::Medium,
        BvhPreset::Slow,
        BvhPreset::VerySlow,
    ];

    /// obvhs's name of the preset, without `_build`: `fastest` … `very_slow`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            BvhPreset::Fastest => "fastest",
            BvhPreset::VeryFast => "very_fast",
            BvhPreset::Fast => "fast",
            BvhPreset::Medium => "medium",
            BvhPreset::Slow => "slow",
            BvhPreset::VerySlow => "very_slow",
        }
    }

    /// Rays per primitive from which [`BvhPreset::auto`] picks `very_slow`.
    pub const VERY_SLOW_RAYS_PER_PRIMITIVE: u64 = 4096;

    /// The preset raylit picks for `primitives` primitives and `rays` to trace with the tree,
    /// the one of least build plus trace cost: `very_slow` when its build stays under about a
    /// second on two cores (1 to 300k primitives) and pays for itself, else `very_fast`.
    /// `very_fast` builds in half the work of `medium` and its tree traces as fast
    /// (callgrind, 1 thread, 480x270 frames: bunny `depth` build 99 against 204 M
    /// instructions, frame 75.6 against 75.0 M; llvmpipe's 80k sphere `lit` build 120
    /// against 257 M, frame 114.6 against 119.3 M), so no frame of one render repays
    /// `medium`'s longer build. `very_slow`'s tree traces at most a few per cent faster
    /// (bunny 1080p: 32.6 against 33.3 ms; sphere80k none) for about 1.4 µs more build per
    /// primitive (bunny: 126 against 33 ms), so it pays from about 4096 rays per primitive
    /// (the bunny at 1080p and 140 samples per pixel).
    #[must_use]
    pub fn auto(primitives: usize, rays: u64) -> BvhPreset {
        let few = (1..=300_000).contains(&primitives);
        if few && rays / Self::VERY_SLOW_RAYS_PER_PRIMITIVE >= primitives as u64 {
            BvhPreset::VerySlow
        } else {
            BvhPreset::VeryFast
        }
    }

    /// obvhs's parameters of the preset, with leaves of at most four primitives: one
    /// four-lane block of the leaf test, which costs the same for one triangle as for four
    /// (obvhs's presets allow eight; with four, bare traversal of the bunny, sphere80k and
    /// terrain is 5 to 8 % faster, `cargo bench --bench traversal`).
    fn params(self) -> BvhBuildParams {
        let params = match self {
            BvhPreset::Fastest => BvhBuildParams::fastest_build(),
            BvhPreset::VeryFast => BvhBuildParams::very_fast_build(),
            BvhPreset::Fast => BvhBuildParams::fast_build(),
            BvhPreset::Medium => BvhBuildParams::medium_build(),
            BvhPreset::Slow => BvhBuildParams::slow_build(),
            BvhPreset::VerySlow => BvhBuildParams::very_slow_build(),
        };
        BvhBuildParams {
            max_prims_per_leaf: params.max_prims_per_leaf.min(4),
            ..params
        }
    }
}

/// A closest hit: distance along the (unit) ray direction and where on the primitive.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hit<R> {
    /// Distance from the ray origin, > 0.
    pub t: R,
    /// Barycentric weights of the triangle's second and third corner (0 for spheres).
    pub b: [R; 2],
    leaf: u32,
}

/// The acceleration structure of a scene: build once, trace many rays.
#[derive(Clone)]
pub struct Accel {
    bvh: Bvh2,
    bvh4: Bvh4,
    leaves: Leaves,
    /// The [`Bvh2`] leaves in slot order (each starts a block of [`Leaves`]).
    leaf_nodes: Vec<u32>,
    /// Per leaf slot, a triangle's unit geometric normal as [`Accel::surface`] computes it
    /// in f32 (zero for spheres and unused slots).
    normals: Vec<Vec3>,
    /// The mesh's vertex normals rounded to f32, as [`Accel::surface`] reads them in f32
    /// (half the bytes of the f64 ones, no conversion per hit).
    vertex_normals: Vec<Vec3>,
    /// Per leaf slot, its triangle's f64 plane (empty unless [`Accel::add_planes`]).
    planes: planes::Planes,
    /// What the `lit` kernel reads per slot besides the leaves ([`Accel::keep_lit_slots`]).
    lit: lit::LitSlots,
    origin: DVec3,
    face_count: u32,
    sphere_count: usize,
    triangles: usize,
    preset: BvhPreset,
}

impl Accel {
    /// Builds the BVH over the scene's triangles and spheres, with leaf data relative to
    /// `origin` (world space). Zero-area and non-finite triangles are left out: they can
    /// never be hit. Runs on the current rayon pool.
    #[must_use]
    pub fn build(tris: &Triangles, spheres: &[Sphere], origin: DVec3, preset: BvhPreset) -> Accel {
        let local = |p: DVec3| Vec3A::from((p - origin).as_vec3());
        let mut kept = Vec::with_capacity(tris.faces.len());
        let mut triangles = Vec::with_capacity(tris.faces.len());
        for (i, f) in tris.faces.iter().enumerate() {
            let [a, b, c] = tris.corners(f).map(local);
            let finite = a.is_finite() && b.is_finite() && c.is_finite();
            if finite && (b - a).cross(c - a) != Vec3A::ZERO {
                kept.push(i as u32);
                triangles.push(Triangle {
                    v0: a,
                    v1: b,
                    v2: c,
                });
            }
        }
        let params = preset.params();
        let mut aabbs: Vec<Aabb> = triangles.par_iter().map(Boundable::aabb).collect();
        let mut indices: Vec<u32> = (0..aabbs.len() as u32).collect();
        if params.pre_split && !triangles.is_empty() {
            let halves: Vec<f32> = aabbs.iter().map(Aabb::half_area).collect();
            let avg = halves.iter().sum::<f32>() / halves.len() as f32;
            let largest = halves.iter().copied().fold(0.0, f32::max);
            split_aabbs_preset(&mut aabbs, &mut indices, &triangles, avg, largest);
        }
        let sphere_shapes: Vec<Shape> = spheres
            .iter()
            .map(|s| Shape::Sphere {
                center: local(s.center),
                radius: s.radius as f32,
            })
            .collect();
        for (i, s) in sphere_shapes.iter().enumerate() {
            if let Shape::Sphere { center, radius } = *s {
                aabbs.push(Aabb::new(center - radius, center + radius));
                indices.push((triangles.len() + i) as u32);
            }
        }
        let mut bvh = if aabbs.is_empty() {
            Bvh2::default()
        } else {
            build_bvh2(&aabbs, indices, params)
        };
        let shape = |i: u32| {
            let i = i as usize;
            if i < triangles.len() {
                let t = &triangles[i];
                (Shape::Triangle([t.v0, t.v1, t.v2]), kept[i])
            } else {
                let s = i - triangles.len();
                (sphere_shapes[s], s as u32)
            }
        };
        // Each leaf from a block boundary, in tree order; the nodes then refer to slots.
        let mut leaf_nodes: Vec<usize> = (0..bvh.nodes.len())
            .filter(|&n| bvh.nodes[n].is_leaf())
            .collect();
        leaf_nodes.par_sort_unstable_by_key(|&n| bvh.nodes[n].first_index);
        let prims: Vec<&[u32]> = (leaf_nodes.iter())
            .map(|&n| {
                let node = &bvh.nodes[n];
                let first = node.first_index as usize;
                &bvh.primitive_indices[first..first + node.prim_count as usize]
            })
            .collect();
        let (leaves, normals, firsts) = Leaves::build(&prims, |i| match shape(i) {
            (shape @ Shape::Triangle(_), face) => {
                let [a, b, c] = tris.corners(&tris.faces[face as usize]);
                (shape, face, geometric_normal::<f32>(a, b, c))
            }
            (shape @ Shape::Sphere { .. }, index) => (shape, index, Vec3::ZERO),
        });
        for (&n, &first) in leaf_nodes.iter().zip(&firsts) {
            bvh.nodes[n].first_index = first;
        }
        // Parents before children: `refit_all` ([`Accel::rebase`]) then refits in one sweep
        // (no walk of the tree to order it each time). The same tree, its nodes renumbered;
        // the leaves found again by their first slot (distinct: a leaf has a primitive).
        bvh.reorder_in_stack_traversal_order();
        let mut leaf_nodes = vec![0; firsts.len()];
        for (i, node) in bvh.nodes.iter().enumerate().filter(|(_, n)| n.is_leaf()) {
            leaf_nodes[firsts
                .binary_search(&node.first_index)
                .expect("a leaf's slot")] = i as u32;
        }
        Accel {
            bvh4: Bvh4::from_bvh2(&bvh),
            bvh,
            leaves,
            leaf_nodes,
            normals,
            vertex_normals: tris.normals.iter().map(|n| n.as_vec3()).collect(),
            planes: planes::Planes::default(),
            lit: lit::LitSlots::default(),
            origin,
            face_count: tris.faces.len() as u32,
            sphere_count: spheres.len(),
            triangles: triangles.len(),
            preset,
        }
    }

    /// Whether these faces and spheres can be the ones the tree was built over: as many of
    /// each, as [`Accel::rebase`] needs (it cannot tell apart two scenes of as many).
    #[must_use]
    pub fn fits(&self, tris: &Triangles, spheres: &[Sphere]) -> bool {
        self.face_count as usize == tris.faces.len() && self.sphere_count == spheres.len()
    }

    /// The preset the tree was built with.
    #[must_use]
    pub fn preset(&self) -> BvhPreset {
        self.preset
    }

    /// Drops what [`Accel::add_planes`] and [`Accel::keep_lit_slots`] kept: the tree as
    /// [`Accel::build`] made it (relative to its origin).
    pub fn drop_kept(&mut self) {
        self.planes = planes::Planes::default();
        self.lit = lit::LitSlots::default();
    }

    /// The same tree with its leaf data relative to `origin` instead: every primitive
    /// rounded to f32 from `origin` exactly as [`Accel::build`] rounds it, in place, and the
    /// node bounds refitted to those corners, the shape of both trees kept (a new eye
    /// without a new build). Hits are those of
    /// a tree built at `origin` but for which of two primitives at exactly the same
    /// distance is reported. Nothing changes when `origin` is already the tree's. Runs on
    /// the current rayon pool.
    pub fn rebase(&mut self, tris: &Triangles, spheres: &[Sphere], origin: DVec3) {
        if origin == self.origin {
            return;
        }
        let local = |p: DVec3| Vec3A::from((p - origin).as_vec3());
        // Each vertex rounded once (the bunny's serves six triangles), the same bits.
        let vertices: Vec<Vec3A> = (tris.positions.par_iter())
            .with_min_len(1 << 12)
            .map(|&p| local(p))
            .collect();
        // A primitive's shape from its reference.
        let shape = |r: u32| match Leaves::unpack(r) {
            Ok(face) => Shape::Triangle(tris.faces[face as usize].p.map(|i| vertices[i as usize])),
            Err(s) => Shape::Sphere {
                center: local(spheres[s as usize].center),
                radius: spheres[s as usize].radius as f32,
            },
        };
        let nodes = &self.bvh.nodes;
        let leaves: Vec<(u32, u32)> = (self.leaf_nodes.iter())
            .map(|&n| (nodes[n as usize].first_index, nodes[n as usize].prim_count))
            .collect();
        let boxes = self.leaves.reshape(&leaves, shape);
        for (&n, [lo, hi]) in self.leaf_nodes.iter().zip(boxes) {
            self.bvh.nodes[n as usize].set_aabb(Aabb::new(lo, hi));
        }
        self.bvh.refit_all();
        self.bvh4.refit(&self.bvh);
        self.planes.update(&self.leaves);
        self.lit.update(&self.leaves);
        self.origin = origin;
    }

    /// The world-space point that traced coordinates are relative to.
    #[must_use]
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// Triangles in the tree (after dropping degenerate ones).
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Nodes and leaf references of the tree, and its size in bytes (nodes + leaves).
    #[must_use]
    pub fn stats(&self) -> (usize, usize, usize) {
        let bytes = self.bvh.nodes.len() * std::mem::size_of::<obvhs::bvh2::node::Bvh2Node>()
            + self.bvh4.bytes()
            + self.leaves.bytes()
            + self.leaf_nodes.len() * std::mem::size_of::<u32>()
            + (self.normals.len() + self.vertex_normals.len()) * std::mem::size_of::<Vec3>()
            + self.planes.bytes()
            + self.lit.bytes();
        (self.bvh.nodes.len(), self.leaves.len(), bytes)
    }

    /// The nearest hit of the ray `origin + t dir` with `t > 0`, `dir` unit length, both
    /// relative to [`Accel::origin`]: raylit's 4-wide traversal.
    #[inline]
    #[must_use]
    pub fn closest_hit(&self, origin: Vec3A, dir: Vec3A) -> Option<Hit<f32>> {
        let shear = RayShear::new(origin, dir);
        let mut best = None;
        self.bvh4.traverse(
            origin,
            dir,
            f32::INFINITY,
            Bvh4::SLACK,
            |first, count, tmax| {
                let four = |c: &Triangles4, active, tmax| shear.triangles4(c, active, tmax);
                self.leaf_hit(first, count, four, (origin, dir), tmax, &mut best)
            },
        );
        best
    }

    /// [`Accel::closest_hit`] of each ray in `rays`, written to `hits`: packets of up to
    /// [`PACKET`] rays whose directions share their signs (as neighbouring camera rays do)
    /// traverse the tree together; a packet's rays of several sign octants (a block on an
    /// axis of the image) are traced as one packet per octant. Same hits as one ray at a
    /// time, up to which of two primitives is reported where they meet the ray at the same
    /// distance within rounding (a shared edge or vertex: the watertight test compares the
    /// distance to the best one scaled, so the one met first can keep the ray).
    pub fn closest_hits(&self, rays: &[(Vec3A, Vec3A)], hits: &mut [Option<Hit<f32>>]) {
        let octant = |r: &(Vec3A, Vec3A)| r.1.is_negative_bitmask();
        for (rays, hits) in rays.chunks(PACKET).zip(hits.chunks_mut(PACKET)) {
            // The traversal itself refuses a packet of several octants (it compares the
            // signs while it transposes the rays): no pass over the rays beforehand.
            if self.packet_hits(rays, hits) {
                continue;
            }
            let mut part = [(Vec3A::ZERO, Vec3A::ZERO); PACKET];
            let mut part_hits = [None; PACKET];
            let mut index = [0u16; PACKET];
            for oct in 0..8 {
                let mut n = 0;
                for (i, r) in rays.iter().enumerate() {
                    if octant(r) == oct {
                        (part[n], index[n]) = (*r, i as u16);
                        n += 1;
                    }
                }
                if n > 0 {
                    let traced = self.packet_hits(&part[..n], &mut part_hits[..n]);
                    debug_assert!(traced, "a packet of one sign octant");
                    for (&i, hit) in index[..n].iter().zip(&part_hits[..n]) {
                        hits[i as usize] = *hit;
                    }
                }
            }
        }
    }

    /// [`Accel::closest_hits`] of at most [`PACKET`] rays as one packet: `false`, and
    /// nothing traced, unless their directions share their signs.
    fn packet_hits(&self, rays: &[(Vec3A, Vec3A)], hits: &mut [Option<Hit<f32>>]) -> bool {
        // Per group of eight rays, their shears as lanes if they share their axis
        // permutation (as neighbouring camera rays do), made when the group first reaches
        // a leaf (groups that reach none, as most of a background block's, need none).
        let mut groups: [Option<Option<RayShear8>>; GROUPS] = [None; GROUPS];
        hits.fill(None);
        let origin = rays.first().map_or(Vec3A::ZERO, |r| r.0);
        self.bvh4
            .traverse_packet(rays, Bvh4::SLACK, |mask, first, count, tmax, view| {
                let rects = view
                    .filter(|_| count <= 4)
                    .and_then(|view| self.triangle_rects(view, origin, first, count));
                let (g0, g1) = group_range(mask);
                for g in g0..g1 {
                    let lanes = lanes(mask, g);
                    if lanes == 0 {
                        continue;
                    }
                    // The block lanes to test for this group, and the primitives tested.
                    let (slots, tested) = match (&rects, view) {
                        (Some((rects, triangles, others)), Some(view)) => {
                            let slots = view.meets(rects, g) & triangles | others;
                            if slots == 0 {
                                continue;
                            }
                            (slots, slots.count_ones())
                        }
                        _ => (0xf, count),
                    };
                    let mut group = GroupRays {
                        rays,
                        hits: &mut *hits,
                        at: ray_of(g, 0),
                    };
                    let tmax = &mut tmax[g];
                    match groups[g].get_or_insert_with(|| RayShear8::new(&group.all())) {
                        Some(wide) => wide.fixed(GroupLeaf {
                            accel: self,
                            first,
                            count,
                            group,
                            lanes,
                            slots,
                            tested,
                            tmax,
                        }),
                        // Rays of different permutations (rare for camera rays: only across
                        // a 45 degree line), their shears made as needed.
                        None => {
                            let four = |_, (o, d): (Vec3A, Vec3A), c: &Triangles4, active, tmax| {
                                RayShear::new(o, d).triangles4(c, active & slots, tmax)
                            };
                            self.leaf_hits(first, count, four, &mut group, lanes, tmax);
                        }
                    }
                }
            })
    }

    /// The rectangles of the triangles' boxes of the leaf of slots `first..first + count`
    /// (at most four: one block) from `origin`, projected as `view` ([`Projection::rects`]),
    /// the lanes of the triangles in front, and the other lanes to test always (spheres,
    /// triangles not wholly in front); `None` for no block.
    #[inline(always)]
    fn triangle_rects(
        &self,
        view: &Projection,
        origin: Vec3A,
        first: u32,
        count: u32,
    ) -> Option<(Rects, u32, u32)> {
        let (_, c, triangles, spheres) = self.leaves.blocks(first, count).next()?;
        let rel: [Vec4; 6] = std::array::from_fn(|k| {
            let axis = k % 3;
            let (a, b, e) = (c[axis], c[3 + axis], c[6 + axis]);
            let bound = if k < 3 {
                a.min(b).min(e)
            } else {
                a.max(b).max(e)
            };
            bound - Vec4::splat(origin[axis])
        });
        let rects = view.rects(&rel);
        let front = triangles & rects.front;
        Some((rects, front, spheres | (triangles & !front)))
    }

    /// [`Accel::leaf_hit`] of each of the `lanes` (bit per lane) of `group` in turn, the
    /// block test of lane `l`'s ray being `four(l, ray, block, lanes, tmax)`: lowers their best
    /// distances, the lanes of `tmax`, and updates their hits.
    #[inline(always)]
    fn leaf_hits(
        &self,
        first: u32,
        count: u32,
        four: impl Fn(usize, (Vec3A, Vec3A), &Triangles4, u32, f32) -> Option<(usize, f32, f32, f32)>,
        group: &mut GroupRays<'_>,
        lanes: u32,
        tmax: &mut f32x8,
    ) {
        let tmax = tmax.as_array_mut();
        for l in bits(lanes) {
            let ray = group.ray(l);
            let four = |c: &Triangles4, active, t| four(l, ray, c, active, t);
            tmax[l] = self.leaf_hit(first, count, four, ray, tmax[l], group.hit(l));
        }
    }

    /// [`Accel::leaf_hit`] for the `lanes` (bit per lane) of `rays`, whose shears are
    /// `group`, each triangle against all of them at once: lowers their best distances, the
    /// lanes of `tmax`, and updates their hits. Tests each ray's primitives in the same
    /// order as [`Accel::leaf_hit`], so it finds the same hits; of each block only the
    /// triangles of the lanes `slots` (bit per lane: those the rays can hit).
    /// `KX, KY, KZ, AT_ZERO` are `group`'s ([`Fixed`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn leaf_hits8<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
        &self,
        first: u32,
        count: u32,
        group: &RayShear8,
        rays: &mut GroupRays<'_>,
        lanes: u32,
        slots: u32,
        tmax: &mut f32x8,
    ) {
        let lane_bits = i32x8::from([1, 2, 4, 8, 16, 32, 64, 128]);
        let active: f32x8 =
            bytemuck::cast((i32x8::splat(lanes as i32) & lane_bits).cmp_eq(lane_bits));
        for (slot, block, triangles, spheres) in self.leaves.blocks(first, count) {
            for lane in bits(triangles & slots) {
                let leaf = (slot + lane) as u32;
                let found = group.triangle::<KX, KY, KZ, AT_ZERO>(block, lane, *tmax, active);
                if found.lanes != 0 {
                    *tmax = found.mask.blend(found.t, *tmax);
                    let (t, b1, b2) = (
                        found.t.as_array_ref(),
                        found.b1.as_array_ref(),
                        found.b2.as_array_ref(),
                    );
                    for l in bits(found.lanes) {
                        *rays.hit(l) = Some(Hit {
                            t: t[l],
                            b: [b1[l], b2[l]],
                            leaf,
                        });
                    }
                }
                for l in bits(found.one_by_one) {
                    let k = |j: usize| block[j].as_ref()[lane];
                    let at = |j: usize| Vec3A::new(k(3 * j), k(3 * j + 1), k(3 * j + 2));
                    let t = &mut tmax.as_array_mut()[l];
                    let (o, d) = rays.ray(l);
                    if let Some((tl, b1, b2)) = one_triangle(o, d, &[at(0), at(1), at(2)], *t) {
                        *t = tl;
                        *rays.hit(l) = Some(Hit {
                            t: tl,
                            b: [b1, b2],
                            leaf,
                        });
                    }
                }
            }
            for lane in bits(spheres) {
                let id = (slot + lane) as u32;
                let Shape::Sphere { center, radius } = self.leaves.get(id as usize).0 else {
                    continue;
                };
                let tmax = tmax.as_array_mut();
                for l in bits(lanes) {
                    let (o, d) = rays.ray(l);
                    if let Some(t) = sphere(o, d, center, radius, tmax[l]) {
                        tmax[l] = t;
                        *rays.hit(l) = Some(Hit {
                            t,
                            b: [0.0; 2],
                            leaf: id,
                        });
                    }
                }
            }
        }
    }

    /// Tests the primitives in slots `first..first + count` against the ray `(origin,
    /// dir)`, whose triangle test of a block is `four(block, lanes, tmax)`
    /// ([`RayShear::triangles4`]): updates `best` and returns its distance, or `tmax` if
    /// nothing nearer was hit.
    #[inline(always)]
    fn leaf_hit(
        &self,
        first: u32,
        count: u32,
        four: impl Fn(&Triangles4, u32, f32) -> Option<(usize, f32, f32, f32)>,
        (origin, dir): (Vec3A, Vec3A),
        mut tmax: f32,
        best: &mut Option<Hit<f32>>,
    ) -> f32 {
        for (slot, block, triangles, spheres) in self.leaves.blocks(first, count) {
            if let Some((lane, t, b1, b2)) = four(block, triangles, tmax) {
                tmax = t;
                *best = Some(Hit {
                    t,
                    b: [b1, b2],
                    leaf: (slot + lane) as u32,
                });
            }
            for lane in bits(spheres) {
                let id = (slot + lane) as u32;
                let Shape::Sphere { center, radius } = self.leaves.get(id as usize).0 else {
                    continue;
                };
                if let Some(t) = sphere(origin, dir, center, radius, tmax) {
                    tmax = t;
                    *best = Some(Hit {
                        t,
                        b: [0.0; 2],
                        leaf: id,
                    });
                }
            }
        }
        tmax
    }

    /// The stable primitive id of `hit` ([`SurfacePoint::prim_id`]): the triangle's index,
    /// or the number of faces plus the sphere's index.
    #[inline]
    #[must_use]
    pub fn prim_id<R>(&self, hit: &Hit<R>) -> u32 {
        match Leaves::unpack(self.leaves.refs(hit.leaf as usize..hit.leaf as usize + 1)[0]) {
            Ok(face) => face,
            Err(sphere) => self.face_count + sphere,
        }
    }

    /// The unit geometric normal at the f32 `hit` of the ray `origin + t dir`: the `ng` of
    /// [`Accel::surface`] in f32, read from the leaf for a triangle.
    #[inline]
    #[must_use]
    pub fn geometric_normal(
        &self,
        hit: &Hit<f32>,
        origin: Vec3A,
        dir: Vec3A,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> Vec3 {
        match Leaves::unpack(self.leaves.refs(hit.leaf as usize..hit.leaf as usize + 1)[0]) {
            Ok(_) => self.normals[hit.leaf as usize],
            Err(_) => {
                (self.surface_unshaded::<f32>(hit, origin.into(), dir.into(), tris, spheres)).ng
            }
        }
    }

    /// The point of the f32 `hit` of the ray `origin + t dir`: for a triangle, the ray met
    /// again in f64 with the plane of the corners it was tested against. The f32 distance
    /// `t` loses precision as `1 / cos` of the angle of incidence (220 ulps at 0.09°, the
    /// terrain's grazing slopes); this keeps only the f32 rounding of the inputs. In f64.
    #[inline(always)]
    #[must_use]
    pub fn point(&self, hit: &Hit<f32>, origin: Vec3A, dir: Vec3A) -> DVec3 {
        let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
        let along = |t: f64| o + d * t;
        let Some([a, b, c]) = self.leaves.corners_wide(hit.leaf as usize) else {
            return along(f64::from(hit.t));
        };
        let n = (b - a).cross(c - a);
        let t = (a - o).dot(n) / d.dot(n);
        along(if t.is_finite() { t } else { f64::from(hit.t) })
    }

    /// [`Accel::point`] of four hits, hit `l` along ray `l` (origin, direction), bit for
    /// bit: the same f64 operations four lanes at a time. The points' x, y and z.
    #[inline(always)]
    #[must_use]
    pub fn points4(&self, hits: [&Hit<f32>; 4], rays: [&(Vec3A, Vec3A); 4]) -> [f64x4; 3] {
        let wide = |v: [f32; 4]| f64x4::from(Vec4::from_array(v).to_array().map(f64::from));
        let o: [f64x4; 3] = std::array::from_fn(|k| wide(rays.map(|r| r.0[k])));
        let d: [f64x4; 3] = std::array::from_fn(|k| wide(rays.map(|r| r.1[k])));
        let ([a, b, c], spheres) = self.leaves.corners_wide4(hits.map(|h| h.leaf as usize));
        let sub = |u: [f64x4; 3], v: [f64x4; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
        let dot = |u: [f64x4; 3], v: [f64x4; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        // `DVec3::cross`, lane by lane.
        let (e, f) = (sub(b, a), sub(c, a));
        let n = [
            e[1] * f[2] - f[1] * e[2],
            e[2] * f[0] - f[2] * e[0],
            e[0] * f[1] - f[0] * e[1],
        ];
        let t = dot(sub(a, o), n) / dot(d, n);
        let mut plane = t.is_finite();
        if spheres != 0 {
            let sphere = f64x4::from(std::array::from_fn(|l| f64::from(spheres >> l & 1)));
            plane &= sphere.cmp_eq(f64x4::ZERO);
        }
        let t = plane.blend(t, wide(hits.map(|h| h.t)));
        std::array::from_fn(|k| o[k] + d[k] * t)
    }

    /// [`Accel::closest_hit`] with obvhs's own BVH2 traversal (`ray_traverse`): the
    /// baseline the benchmarks compare against. Same hits.
    #[must_use]
    pub fn closest_hit_stock(&self, origin: Vec3A, dir: Vec3A) -> Option<Hit<f32>> {
        if self.leaves.is_empty() {
            return None;
        }
        let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
        let shear = RayShear::new(origin, dir);
        let mut hit = RayHit::none();
        let mut b = [0.0; 2];
        let found = self.bvh.ray_traverse(ray, &mut hit, |r, id| {
            match self.test(id as u32, &shear, origin, dir, r.tmax) {
                Some((t, bary)) => {
                    b = bary;
                    t
                }
                None => f32::INFINITY,
            }
        });
        found.then_some(Hit {
            t: hit.t,
            b,
            leaf: hit.primitive_id,
        })
    }

    /// The leaf test of primitive `id` (tree order): distance and barycentrics, if nearer
    /// than `tmax`.
    #[inline(always)]
    fn test(
        &self,
        id: u32,
        shear: &RayShear<f32, Vec3A>,
        origin: Vec3A,
        dir: Vec3A,
        tmax: f32,
    ) -> Option<(f32, [f32; 2])> {
        match self.leaves.get(id as usize).0 {
            Shape::Triangle(v) => shear.triangle(&v, tmax).map(|(t, b1, b2)| (t, [b1, b2])),
            Shape::Sphere { center, radius } => {
                sphere(origin, dir, center, radius, tmax).map(|t| (t, [0.0; 2]))
            }
        }
    }

    /// [`Accel::closest_hit`] with every primitive test in f64 on the f64 geometry (the
    /// reference path). The tree is the f32 one, with its boxes' exit distances enlarged by
    /// a relative 1e-5 so that the f64 primitives, which may stick out of their f32 boxes
    /// by a rounding error, are still found.
    #[must_use]
    pub fn closest_hit_f64(
        &self,
        origin: DVec3,
        dir: DVec3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> Option<Hit<f64>> {
        let shear = RayShear::new(origin, dir);
        let mut best: Option<Hit<f64>> = None;
        let (o32, d32) = (origin.as_vec3a(), dir.as_vec3a());
        self.bvh4
            .traverse(o32, d32, f32::INFINITY, 1e-5, |first, count, tmax32| {
                for id in first..first + count {
                    let (shape, index) = self.leaves.get(id as usize);
                    let tmax = best.map_or(f64::INFINITY, |h| h.t);
                    let found = match shape {
                        Shape::Triangle(_) => {
                            let v = tris
                                .corners(&tris.faces[index as usize])
                                .map(|p| p - self.origin);
                            shear.triangle(&v, tmax).map(|(t, b1, b2)| (t, [b1, b2]))
                        }
                        Shape::Sphere { .. } => {
                            let s = &spheres[index as usize];
                            sphere(origin, dir, s.center - self.origin, s.radius, tmax)
                                .map(|t| (t, [0.0; 2]))
                        }
                    };
                    if let Some((t, b)) = found {
                        best = Some(Hit { t, b, leaf: id });
                    }
                }
                // Cull with the best distance rounded up, so no nearer f64 hit is lost.
                best.map_or(tmax32, |h| {
                    (h.t as f32).max(0.0) * (1.0 + 1e-5) + f32::MIN_POSITIVE
                })
            });
        best
    }

    /// The surface attributes at `hit` of the ray `origin + t dir`, computed in precision
    /// `R` from the f64 geometry.
    #[must_use]
    pub fn surface<R: Real>(
        &self,
        hit: &Hit<R>,
        origin: R::V3,
        dir: R::V3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> SurfacePoint<R> {
        self.surface_in::<R, true>(hit, origin, dir, tris, spheres)
    }

    /// [`Accel::surface`] for a renderer that does not use the shading normal (`unlit`,
    /// `primid`, `wireframe` without EXR layers): a triangle's vertex normals are not
    /// interpolated, `n` is the geometric normal.
    #[must_use]
    pub fn surface_unshaded<R: Real>(
        &self,
        hit: &Hit<R>,
        origin: R::V3,
        dir: R::V3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> SurfacePoint<R> {
        self.surface_in::<R, false>(hit, origin, dir, tris, spheres)
    }

    /// [`Accel::surface`], interpolating the vertex normals only with `NORMAL`.
    #[inline(always)]
    fn surface_in<R: Real, const NORMAL: bool>(
        &self,
        hit: &Hit<R>,
        origin: R::V3,
        dir: R::V3,
        tris: &Triangles,
        spheres: &[Sphere],
    ) -> SurfacePoint<R> {
        let (shape, index) = self.leaves.get(hit.leaf as usize);
        let local = |p: DVec3| R::V3::of((p - self.origin).to_array());
        let zero = R::zero();
        match shape {
            Shape::Triangle(v) => {
                let face: &Face = &tris.faces[index as usize];
                let [b1, b2] = hit.b;
                let b0 = R::one() - b1 - b2;
                // In f32 the leaf holds exactly what the mesh would give: the corners
                // relative to the origin rounded to f32, and the normal below.
                let ([a, b, c], ng) = if R::LEAF_PRECISION {
                    let of = |v: Vec3A| R::V3::of(v.to_array().map(f64::from));
                    let ng = self.normals[hit.leaf as usize].to_array().map(f64::from);
                    (v.map(of), R::V3::of(ng))
                } else {
                    let [a, b, c] = tris.corners(face);
                    ([a, b, c].map(local), geometric_normal::<R>(a, b, c))
                };
                let p = a * b0 + b * b1 + c * b2;
                let w = [b0, b1, b2];
                let n = if NORMAL && face.n[0] != NONE {
                    let corner = |k: usize| {
                        let i = face.n[k] as usize;
                        if R::LEAF_PRECISION {
                            R::V3::of(self.vertex_normals[i].to_array().map(f64::from))
                        } else {
                            R::V3::of(tris.normals[i].to_array())
                        }
                    };
                    let n = (0..3)
                        .map(|k| corner(k) * w[k])
                        .fold(R::V3::ZERO, |s, x| s + x);
                    let len = n.length();
                    if len > zero && len.is_finite() {
                        n * (R::one() / len)
                    } else {
                        ng
                    }
                } else {
                    ng
                };
                let wf = w.map(|x| x.wide() as f32);
                let uv = (face.uv[0] != NONE)
                    .then(|| (0..3).map(|k| tris.uvs[face.uv[k] as usize] * wf[k]).sum());
                let color = face.colored.then(|| {
                    (0..3)
                        .map(|k| tris.colors[face.p[k] as usize] * wf[k])
                        .sum()
                });
                SurfacePoint {
                    p,
                    n,
                    ng,
                    uv,
                    color,
                    material: face.material,
                    back_facing: dir.dot(ng) > zero,
                    prim_id: index,
                }
            }
            Shape::Sphere { .. } => {
                let s = &spheres[index as usize];
                let center = local(s.center);
                let n = unit::<R>(origin + dir * hit.t - center);
                SurfacePoint {
                    p: center + n * R::of(s.radius),
                    n,
                    ng: n,
                    uv: None,
                    color: None,
                    material: s.material,
                    back_facing: dir.dot(n) > zero,
                    prim_id: self.face_count + index,
                }
            }
        }
    }
}

/// The leaf test of one leaf for a group of rays that share a [`RayShear8`]: the
/// arguments of [`Accel::leaf_hits8`] and [`Accel::leaf_hits`], compiled for the group's
/// axes and origins ([`Fixed`]).
struct GroupLeaf<'a> {
    accel: &'a Accel,
    first: u32,
    count: u32,
    group: GroupRays<'a>,
    lanes: u32,
    /// The lanes of each block whose triangles are tested (bit per lane).
    slots: u32,
    /// The primitives to test against some lane.
    tested: u32,
    tmax: &'a mut f32x8,
}

/// The rays of a group of a packet and their hits so far: lane `l` is the packet's ray
/// `at + `[`lane_offset`]`(l)` ([`ray_of`]).
struct GroupRays<'a> {
    rays: &'a [(Vec3A, Vec3A)],
    hits: &'a mut [Option<Hit<f32>>],
    at: usize,
}

impl GroupRays<'_> {
    /// The ray of lane `l` (one of the packet's).
    #[inline(always)]
    fn ray(&self, l: usize) -> (Vec3A, Vec3A) {
        self.rays[self.at + lane_offset(l)]
    }

    /// The hit of lane `l`'s ray.
    #[inline(always)]
    fn hit(&mut self, l: usize) -> &mut Option<Hit<f32>> {
        &mut self.hits[self.at + lane_offset(l)]
    }

    /// The rays of the lanes, those past the packet's last ray repeating it.
    #[inline(always)]
    fn all(&self) -> [(Vec3A, Vec3A); WIDTH] {
        let (at, last) = (self.at, self.rays.len() - 1);
        if at + lane_offset(WIDTH - 1) <= last {
            // Two runs of four rays.
            let (a, b) = (&self.rays[at..at + 4], &self.rays[at + 16..at + 20]);
            std::array::from_fn(|l| if l < 4 { a[l] } else { b[l - 4] })
        } else {
            std::array::from_fn(|l| self.rays[(at + lane_offset(l)).min(last)])
        }
    }
}

impl Fixed for GroupLeaf<'_> {
    type Out = ();

    #[inline(always)]
    fn run<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
        self,
        wide: &RayShear8,
    ) {
        let GroupLeaf {
            accel,
            first,
            count,
            mut group,
            lanes,
            slots,
            tested,
            tmax,
        } = self;
        // Each triangle against all the group's rays where that takes at most about as
        // many tests as each ray against the blocks of four (`4 rays blocks >= 3
        // triangles`: least instructions of 2 to 6 in place of 3, callgrind, bunny,
        // sphere80k, terrain).
        if 4 * lanes.count_ones() * count.div_ceil(4) >= 3 * tested {
            accel.leaf_hits8::<KX, KY, KZ, AT_ZERO>(
                first, count, wide, &mut group, lanes, slots, tmax,
            );
        } else {
            let four = |l: usize, ray, c: &Triangles4, active: u32, tmax| {
                wide.triangles4::<KX, KY, KZ, AT_ZERO>(l, ray, c, active & slots, tmax)
            };
            accel.leaf_hits(first, count, four, &mut group, lanes, tmax);
        }
    }
}

fn unit<R: Real>(v: R::V3) -> R::V3 {
    v * (R::one() / v.length())
}

/// The unit normal of triangle `a b c` (world space, counter-clockwise front) in `R`:
/// computed in f64, rounded, made unit in `R`.
fn geometric_normal<R: Real>(a: DVec3, b: DVec3, c: DVec3) -> R::V3 {
    unit::<R>(R::V3::of((b - a).cross(c - a).normalize().to_array()))
}

/// obvhs's `build_bvh2_from_tris`, over AABBs of mixed primitives (triangles pre-split).
fn build_bvh2(aabbs: &[Aabb], indices: Vec<u32>, params: BvhBuildParams) -> Bvh2 {
    let mut bvh = PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        aabbs,
        indices,
        params.sort_precision,
        params.search_depth_threshold,
    );
    bvh.uses_spatial_splits = params.pre_split;
    let mut reinsertion = ReinsertionOptimizer::default();
    reinsertion.run(&mut bvh, params.reinsertion_batch_ratio, None);
    collapse(
        &mut bvh,
        params.max_prims_per_leaf.clamp(1, 255),
        params.collapse_traversal_cost,
    );
    reinsertion.run(
        &mut bvh,
        params.reinsertion_batch_ratio * params.post_collapse_reinsertion_batch_ratio_multiplier,
        None,
    );
    bvh
}

/// The set bits of `mask`, lowest first.
#[inline(always)]
fn bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let l = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            l
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Numbers in [-1, 1), the same ones for the same `seed` (a 64-bit LCG).
    pub(super) fn numbers(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// A deterministic soup from `seed`: `count` flat triangles, their corners within
    /// `size` (per axis) of centres in [-4, 4)^3, then `spheres` spheres there, radius 0.2
    /// to 0.4.
    pub(super) fn soup_of(
        seed: u64,
        count: u32,
        size: f64,
        spheres: usize,
    ) -> (Triangles, Vec<Sphere>) {
        let mut rnd = numbers(seed);
        let mut tris = Triangles::default();
        for i in 0..count {
            let c = DVec3::new(rnd(), rnd(), rnd()) * 4.0;
            for _ in 0..3 {
                tris.positions
                    .push(c + DVec3::new(rnd(), rnd(), rnd()) * size);
            }
            tris.faces.push(Face {
                p: [3 * i, 3 * i + 1, 3 * i + 2],
                n: [NONE; 3],
                uv: [NONE; 3],
                colored: false,
                material: 0,
            });
        }
        let spheres = (0..spheres)
            .map(|_| Sphere {
                center: DVec3::new(rnd(), rnd(), rnd()) * 4.0,
                radius: 0.2 + 0.2 * rnd().abs(),
                material: 0,
            })
            .collect();
        (tris, spheres)
    }

    /// The soup most tests here trace.
    fn soup() -> (Triangles, Vec<Sphere>) {
        soup_of(12345, 3000, 0.3, 50)
    }

    /// `points4` against `point`, bit for bit, on thousands of hits four at a time: rays
    /// from the eye and from scattered origins, triangles and spheres, a scene without
    /// spheres.
    #[test]
    fn four_points_at_once_are_the_points_one_by_one() {
        let (tris, spheres) = soup();
        let (mut checked, mut sphere_hits) = ([0; 2], 0);
        for (s, spheres) in [&spheres[..], &[]].into_iter().enumerate() {
            let accel = Accel::build(&tris, spheres, DVec3::new(0.0, 0.0, 9.0), BvhPreset::Medium);
            let mut found = Vec::new();
            for i in 0..6000 {
                let a = i as f32 * 0.618;
                let dir = Vec3A::new(0.4 * a.sin(), 0.4 * (1.3 * a).cos(), -1.0).normalize();
                let origin = match i % 3 {
                    0 => Vec3A::ZERO,
                    _ => Vec3A::new((0.7 * a).sin(), (1.1 * a).cos(), 0.5 * (0.3 * a).sin()),
                };
                if let Some(hit) = accel.closest_hit(origin, dir) {
                    found.push((hit, (origin, dir)));
                }
            }
            for four in found.chunks_exact(4) {
                let got = accel.points4(
                    std::array::from_fn(|l| &four[l].0),
                    std::array::from_fn(|l| &four[l].1),
                );
                for (l, (hit, (o, d))) in four.iter().enumerate() {
                    let want = accel.point(hit, *o, *d).to_array().map(f64::to_bits);
                    let got = got.map(|v| v.to_array()[l].to_bits());
                    assert_eq!(got, want, "scene {s}, hit {l} of {four:?}");
                }
            }
            checked[s] = found.len();
            sphere_hits += (found.iter())
                .filter(|(h, _)| accel.leaves.corners_wide(h.leaf as usize).is_none())
                .count();
        }
        assert!(checked.iter().all(|&n| n > 2000), "{checked:?} hits");
        assert!(sphere_hits > 20, "{sphere_hits} sphere hits");
    }

    #[test]
    fn wide_traversal_finds_the_same_hits_as_obvhs() {
        let (tris, spheres) = soup();
        for preset in [BvhPreset::Fastest, BvhPreset::Medium, BvhPreset::VerySlow] {
            let accel = Accel::build(&tris, &spheres, DVec3::new(0.0, 0.0, 9.0), preset);
            let mut hits = 0;
            for i in 0..4000 {
                let a = i as f32 * 0.618;
                let dir = Vec3A::new(0.4 * a.sin(), 0.4 * (1.3 * a).cos(), -1.0).normalize();
                let ours = accel.closest_hit(Vec3A::ZERO, dir);
                let stock = accel.closest_hit_stock(Vec3A::ZERO, dir);
                match (ours, stock) {
                    (Some(x), Some(y)) => {
                        assert_eq!(x.t, y.t, "{preset:?} ray {i}");
                        assert_eq!(x.b, y.b);
                        hits += 1;
                    }
                    (None, None) => {}
                    other => panic!("{preset:?} ray {i}: {other:?}"),
                }
            }
            assert!(hits > 1000, "only {hits} hits");
        }
    }

    #[test]
    fn a_rebased_tree_finds_the_hits_of_a_tree_built_at_its_origin() {
        let (tris, spheres) = soup();
        let (start, far, eye) = (
            DVec3::new(0.0, 0.0, 9.0),
            DVec3::new(300.0, -40.0, 1e4),
            DVec3::new(1.5, -0.5, 7.0),
        );
        let built = Accel::build(&tris, &spheres, eye, BvhPreset::Medium);
        let mut rebased = Accel::build(&tris, &spheres, start, BvhPreset::Medium);
        // Through a far origin: nothing of it may stay.
        rebased.rebase(&tris, &spheres, far);
        rebased.rebase(&tris, &spheres, eye);
        assert_eq!(rebased.origin(), eye);
        let rays: Vec<(Vec3A, Vec3A)> = (0..4000)
            .map(|i| {
                let a = i as f32 * 0.618;
                let d = Vec3A::new(0.4 * a.sin() - 0.1, 0.4 * (1.3 * a).cos() + 0.05, -1.0);
                (Vec3A::ZERO, d.normalize())
            })
            .collect();
        let mut packets = vec![None; rays.len()];
        rebased.closest_hits(&rays, &mut packets);
        let mut hits = 0;
        for (i, (&(o, d), packet)) in rays.iter().zip(&packets).enumerate() {
            let want = built.closest_hit(o, d);
            // The packet traversal, the single-ray one and obvhs's on the refitted BVH2.
            for got in [
                *packet,
                rebased.closest_hit(o, d),
                rebased.closest_hit_stock(o, d),
            ] {
                match (want, got) {
                    (Some(x), Some(y)) => {
                        assert_eq!((x.t, x.b), (y.t, y.b), "ray {i}");
                        assert_eq!(built.prim_id(&x), rebased.prim_id(&y), "ray {i}");
                    }
                    (None, None) => {}
                    other => panic!("ray {i}: {other:?}"),
                }
            }
            hits += usize::from(want.is_some());
        }
        assert!(hits > 1000, "only {hits} hits");
    }

    #[test]
    fn the_automatic_preset_builds_very_slow_only_where_it_pays() {
        let per = BvhPreset::VERY_SLOW_RAYS_PER_PRIMITIVE;
        // The bunny: 1080p at 4 samples is 119 rays per primitive; at 140 samples 4180.
        let bunny = 69_451;
        assert_eq!(BvhPreset::auto(bunny, 1920 * 1080 * 4), BvhPreset::VeryFast);
        assert_eq!(
            BvhPreset::auto(bunny, 1920 * 1080 * 140),
            BvhPreset::VerySlow
        );
        assert_eq!(
            BvhPreset::auto(bunny, bunny as u64 * per),
            BvhPreset::VerySlow
        );
        assert_eq!(
            BvhPreset::auto(bunny, bunny as u64 * per - 1),
            BvhPreset::VeryFast
        );
        // Above 300k primitives the build would take over a second: never.
        assert_eq!(BvhPreset::auto(300_001, u64::MAX), BvhPreset::VeryFast);
        assert_eq!(BvhPreset::auto(300_000, u64::MAX), BvhPreset::VerySlow);
        // Nothing to build: nothing to gain.
        assert_eq!(BvhPreset::auto(0, 1920 * 1080), BvhPreset::VeryFast);
    }

    #[test]
    fn hit_points_at_grazing_incidence_are_exact_to_the_inputs() {
        // A ground triangle and rays meeting it at 0.05° .. 1°: the point must be the f64
        // intersection of the same (f32) ray and triangle, whatever f32's t loses.
        let tris = Triangles {
            positions: vec![
                DVec3::new(-50.0, -0.02, -50.0),
                DVec3::new(50.0, -0.017, -50.0),
                DVec3::new(0.0, -0.023, 50.0),
            ],
            faces: vec![Face {
                p: [0, 1, 2],
                n: [NONE; 3],
                uv: [NONE; 3],
                colored: false,
                material: 0,
            }],
            ..Triangles::default()
        };
        let accel = Accel::build(&tris, &[], DVec3::ZERO, BvhPreset::Medium);
        let [a, b, c] = tris.positions.clone().try_into().unwrap();
        let n = (b - a).cross(c - a).normalize();
        for k in 0..200 {
            let angle = (0.05 + 0.95 * k as f64 / 200.0).to_radians();
            let dir =
                Vec3A::new(0.01 * k as f32 - 1.0, -8.0 * angle.tan() as f32, -8.0).normalize();
            let hit = accel
                .closest_hit(Vec3A::ZERO, dir)
                .expect("the ground is hit");
            let d = dir.as_dvec3();
            let exact = d * (a.dot(n) / d.dot(n));
            let got = accel.point(&hit, Vec3A::ZERO, dir);
            assert!(
                (got - exact).length() < 2e-7 * exact.length(),
                "ray {k}: {got} vs {exact}"
            );
        }
    }

    /// An `n` x `n` grid of squares, each split in two, vertex `(i, j)` at `at(i, j)` (called
    /// row by row, `i` fastest).
    fn grid(n: u32, mut at: impl FnMut(u32, u32) -> DVec3) -> Triangles {
        let mut tris = Triangles::default();
        for j in 0..=n {
            for i in 0..=n {
                tris.positions.push(at(i, j));
            }
        }
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let face = |p| Face {
            p,
            n: [NONE; 3],
            uv: [NONE; 3],
            colored: false,
            material: 0,
        };
        for j in 0..n {
            for i in 0..n {
                tris.faces
                    .push(face([id(i, j), id(i + 1, j), id(i + 1, j + 1)]));
                tris.faces
                    .push(face([id(i, j), id(i + 1, j + 1), id(i, j + 1)]));
            }
        }
        tris
    }

    #[test]
    fn packets_aimed_at_shared_vertices_find_the_same_hits_as_single_rays() {
        // A 40 x 40 grid of squares at z = -2, each split in two; rays aimed exactly at its
        // vertices and edge midpoints, in 8 x 8 blocks, take the edge path of the leaf test.
        let at = |i: u32, j: u32| DVec3::new(i as f64 * 0.05 - 1.0, j as f64 * 0.05 - 1.0, -2.0);
        let tris = grid(40, at);
        let accel = Accel::build(&tris, &[], DVec3::ZERO, BvhPreset::Medium);
        let rays: Vec<(Vec3A, Vec3A)> = (0..64 * 64)
            .map(|k| {
                let (block, l) = (k / 64, k % 64);
                let (x, y) = (block % 8 * 8 + l % 8, block / 8 * 8 + l / 8);
                let p = at(0, 0) + DVec3::new(x as f64 * 0.025, y as f64 * 0.025, 0.0);
                (Vec3A::ZERO, p.as_vec3a())
            })
            .collect();
        assert_eq!(
            packets_match_single_rays(&accel, &rays),
            rays.len(),
            "a ray slipped through"
        );
    }

    /// Traces `rays` in packets and one by one; asserts the same hits and counts them.
    /// Packets from one origin inside a soup of triangles and spheres, their rays spread
    /// over a whole octant (one along an axis, others with components of zero or below
    /// `f32::EPSILON`), find exactly what single rays find: the packet's interval test
    /// never sets aside a box that one of its rays enters.
    #[test]
    fn spread_packets_from_inside_find_the_same_hits_as_single_rays() {
        let (tris, spheres) = soup();
        let accel = Accel::build(&tris, &spheres, DVec3::ZERO, BvhPreset::VerySlow);
        let mut seed = 99u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut found = 0;
        for packet in 0..160 {
            let sign = [0, 1, 2].map(|k| if packet >> k & 1 == 0 { 1.0f32 } else { -1.0 });
            let origin = Vec3A::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 6.0;
            let rays: Vec<(Vec3A, Vec3A)> = (0..PACKET)
                .map(|i| {
                    let c = [0, 1, 2].map(|k| match (i + k) % 7 {
                        0 => 0.0,
                        1 => 1e-9,
                        _ => rnd() + 1e-3,
                    });
                    let c = if i == 0 { [1.0, 0.0, 0.0] } else { c };
                    let d = Vec3A::from(std::array::from_fn(|k| sign[k] * c[k]));
                    (origin, d.normalize())
                })
                .collect();
            let octant = rays[0].1.is_negative_bitmask();
            assert!(rays.iter().all(|r| r.1.is_negative_bitmask() == octant));
            found += packets_match_single_rays(&accel, &rays);
        }
        assert!(found > 2000, "only {found} hits");
    }

    /// Packets of 16 x 16 pinhole rays from one eye (the projected traversal), in every
    /// direction and at pitches from a 4K frame's to a few degrees, some jittered off the
    /// grid, from eyes outside and inside a soup of triangles and spheres (boxes that
    /// straddle the eye's plane), and over a ground grid down to grazing angles: the same
    /// hits as single rays, but on the grid's shared edges and vertices: there either of two
    /// triangles, at distances within rounding of each other (which one a ray keeps depends
    /// on the order it meets them, and the packet orders boxes by a lower bound of their
    /// entries, not by the ray's own).
    #[test]
    fn projected_packets_find_the_same_hits_as_single_rays() {
        let mut seed = 31u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let (tris, spheres) = soup();
        let accel = Accel::build(&tris, &spheres, DVec3::ZERO, BvhPreset::Medium);
        let mut found = 0;
        for case in 0..240 {
            let eye = match case % 3 {
                0 => Vec3A::ZERO,
                1 => Vec3A::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 8.0,
                _ => Vec3A::new(0.0, 0.0, 14.0),
            };
            let target = Vec3A::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 6.0;
            let forward = (target - eye).normalize();
            let right = forward
                .cross(Vec3A::new(rnd() - 0.5, 1.0, rnd() - 0.5))
                .normalize();
            let up = right.cross(forward);
            let pitch = [2e-4, 1e-3, 4e-3, 0.03][case % 4];
            let jitter = if case % 5 == 0 { 1.5 } else { 0.0 };
            let rows = if case % 7 == 0 { 5 } else { 16 };
            let rays: Vec<(Vec3A, Vec3A)> = (0..16 * rows)
                .map(|i| {
                    let x = pitch * ((i % 16) as f32 - 8.0 + jitter * (rnd() - 0.5));
                    let y = pitch * ((i / 16) as f32 - 8.0 + jitter * (rnd() - 0.5));
                    (eye, (forward + right * x - up * y).normalize())
                })
                .collect();
            found += packets_match_single_rays(&accel, &rays);
        }
        assert!(found > 15_000, "only {found} hits");
        // A ground grid of squares split in two, 0.02 below the eye, seen at 40 degrees
        // down to half a degree (and past its far edge), rays towards its vertices and edge
        // midpoints.
        let at = |i: u32, j: u32| DVec3::new(i as f64 * 0.05 - 1.0, -0.02, -(j as f64) * 0.05);
        let tris = grid(40, at);
        let accel = Accel::build(&tris, &[], DVec3::ZERO, BvhPreset::Medium);
        let (mut found, mut ties) = (0, 0);
        for block in 0..40u32 {
            let rays: Vec<(Vec3A, Vec3A)> = (0..256u32)
                .map(|k| {
                    let (i, j) = (block % 5 * 16 + k % 16, block / 5 * 10 + k / 16 + 1);
                    let p = at(0, 0) + DVec3::new(f64::from(i) * 0.025, 0.0, -f64::from(j) * 0.025);
                    (Vec3A::ZERO, p.as_vec3a().normalize())
                })
                .collect();
            let mut hits = vec![None; rays.len()];
            accel.closest_hits(&rays, &mut hits);
            for (i, (&(o, d), hit)) in rays.iter().zip(&hits).enumerate() {
                let single = accel.closest_hit(o, d);
                assert_eq!(hit.is_some(), single.is_some(), "block {block} ray {i}");
                let (Some(hit), Some(single)) = (hit, single) else {
                    continue;
                };
                found += 1;
                if (hit.t, hit.leaf) != (single.t, single.leaf) {
                    // Two triangles meeting the ray at one edge or vertex, at distances
                    // that differ by their rounding: the packet's is hit there by that
                    // triangle's own test.
                    let Shape::Triangle(v) = accel.leaves.get(hit.leaf as usize).0 else {
                        panic!("block {block} ray {i}: not a triangle");
                    };
                    let own = RayShear::new(o, d).triangle(&v, f32::INFINITY);
                    assert_eq!(own.map(|h| h.0), Some(hit.t), "block {block} ray {i}");
                    let apart = (single.t - hit.t).abs();
                    assert!(
                        apart <= 4.0 * f32::EPSILON * single.t,
                        "block {block} ray {i}"
                    );
                    ties += 1;
                }
            }
        }
        assert!(found > 8000, "only {found} hits on the ground");
        assert!(ties > 0, "no ray met two triangles at once");
    }

    fn packets_match_single_rays(accel: &Accel, rays: &[(Vec3A, Vec3A)]) -> usize {
        let mut hits = vec![None; rays.len()];
        accel.closest_hits(rays, &mut hits);
        for (i, (&(o, d), hit)) in rays.iter().zip(&hits).enumerate() {
            let single = accel.closest_hit(o, d);
            assert_eq!(
                hit.map(|h| (h.t, h.b, h.leaf)),
                single.map(|h| (h.t, h.b, h.leaf)),
                "ray {i}"
            );
        }
        hits.iter().filter(|h| h.is_some()).count()
    }

    #[test]
    fn packets_find_the_same_hits_as_single_rays() {
        let (tris, spheres) = soup();
        let accel = Accel::build(
            &tris,
            &spheres,
            DVec3::new(0.0, 0.0, 9.0),
            BvhPreset::VerySlow,
        );
        // Camera-like rays on a 72 x 72 grid in blocks of 8 x 8, from two origins; the
        // blocks on the axes mix signs, and their packets are split by sign octant.
        for origin in [Vec3A::ZERO, Vec3A::new(0.3, -0.2, 0.1)] {
            let rays: Vec<(Vec3A, Vec3A)> = (0..72 * 72)
                .map(|i| {
                    let (block, k) = (i / 64, i % 64);
                    let x = (block % 9 * 8 + k % 8) as f32 / 36.0 - 0.99;
                    let y = (block / 9 * 8 + k / 8) as f32 / 36.0 - 0.99;
                    (origin, Vec3A::new(0.6 * x, 0.6 * y, -1.0).normalize())
                })
                .collect();
            let uniform = rays
                .chunks(64)
                .filter(|p| {
                    p.iter()
                        .all(|r| r.1.is_negative_bitmask() == p[0].1.is_negative_bitmask())
                })
                .count();
            assert!(uniform >= 60, "{uniform} packets of one sign");
            let found = packets_match_single_rays(&accel, &rays);
            assert!(found > 1000, "only {found} hits");
            // Packets of fewer rays than eight groups hold (as at an image's edge).
            for n in [1, 13, 100] {
                packets_match_single_rays(&accel, &rays[41 * 64..41 * 64 + n]);
            }
        }
        // Orthographic-like rays: one direction, origins on a grid (no shared origin).
        let dir = Vec3A::new(0.01, -0.02, -1.0).normalize();
        let rays: Vec<(Vec3A, Vec3A)> = (0..72 * 72)
            .map(|i| {
                let (block, k) = (i / 64, i % 64);
                let x = (block % 9 * 8 + k % 8) as f32 / 9.0 - 4.0;
                let y = (block / 9 * 8 + k / 8) as f32 / 9.0 - 4.0;
                (Vec3A::new(x, y, 0.0), dir)
            })
            .collect();
        let found = packets_match_single_rays(&accel, &rays);
        assert!(found > 1000, "only {found} hits");
    }

    /// A heightfield of `n x n` cells, each split in two, seen from the eye at the origin:
    /// vertex `(i, j)` at `x = (i - n / 2) h`, `z = -near - j h`, its height `y` rough
    /// (random within a tenth of a cell) over a slope, `h = span / n`.
    fn heightfield(n: u32, span: f64, near: f64) -> Triangles {
        let mut rnd = numbers(77);
        let h = span / f64::from(n);
        grid(n, |i, j| {
            let (x, z) = (
                (f64::from(i) - f64::from(n) / 2.0) * h,
                -near - f64::from(j) * h,
            );
            let y = -0.4 + 0.2 * (x * 3.0).sin() * (z * 2.0).cos() + 0.05 * h * rnd();
            DVec3::new(x, y, z)
        })
    }

    /// Packets of 16 x 16 pinhole rays over a heightfield of about two triangles a pixel
    /// (and a quarter of that to four times it), from its near edge to past its horizon:
    /// the same hits as single rays, but where two triangles meet a ray at one edge or
    /// vertex at distances within rounding of each other; there the packet's triangle is
    /// hit by its own test, within 4 ulp of the single ray's distance.
    #[test]
    fn packets_over_a_fine_heightfield_find_the_same_hits_as_single_rays() {
        let tris = heightfield(400, 2.0, 0.3);
        let accel = Accel::build(&tris, &[], DVec3::ZERO, BvhPreset::VeryFast);
        let (mut found, mut ties) = (0, 0);
        let forward = Vec3A::new(0.0, -0.35, -1.0).normalize();
        let right = Vec3A::X;
        let up = right.cross(forward);
        for (case, pitch) in [0.0025f32, 0.005, 0.01, 0.02].into_iter().enumerate() {
            for block in 0..24u32 {
                let (bx, by) = (block % 6, block / 6);
                let rays: Vec<(Vec3A, Vec3A)> = (0..256u32)
                    .map(|k| {
                        let x = pitch * ((bx * 16 + k % 16) as f32 - 48.0);
                        let y = pitch * ((by * 16 + k / 16) as f32 - 32.0);
                        (Vec3A::ZERO, (forward + right * x - up * y).normalize())
                    })
                    .collect();
                let mut hits = vec![None; rays.len()];
                accel.closest_hits(&rays, &mut hits);
                for (i, (&(o, d), hit)) in rays.iter().zip(&hits).enumerate() {
                    let at = format!("pitch {case} block {block} ray {i}");
                    let single = accel.closest_hit(o, d);
                    assert_eq!(hit.is_some(), single.is_some(), "{at}");
                    let (Some(hit), Some(single)) = (hit, single) else {
                        continue;
                    };
                    found += 1;
                    if (hit.t, hit.b, hit.leaf) != (single.t, single.b, single.leaf) {
                        let Shape::Triangle(v) = accel.leaves.get(hit.leaf as usize).0 else {
                            panic!("{at}: not a triangle");
                        };
                        let own = RayShear::new(o, d).triangle(&v, f32::INFINITY);
                        assert_eq!(own.map(|h| h.0), Some(hit.t), "{at}");
                        let apart = (single.t - hit.t).abs();
                        assert!(apart <= 4.0 * f32::EPSILON * single.t, "{at}");
                        ties += 1;
                    }
                }
            }
        }
        assert!(found > 20_000, "only {found} hits");
        assert!(ties * 1000 < found, "{ties} ties of {found} hits");
    }
}
