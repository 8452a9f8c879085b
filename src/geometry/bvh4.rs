//! raylit's own closest-hit traversal: obvhs's BVH2 collapsed into a 4-wide BVH whose
//! nodes hold their children's boxes in structure-of-arrays form, so one SSE slab test
//! (glam `Vec4`) tests four boxes against one ray, or, for a packet of rays, one box
//! against eight rays (`wide`'s `f32x8`, one AVX operation). Children are visited nearest first and popped entries farther than
//! the best hit (of every ray of a packet) are skipped. obvhs has no wide CPU layout (its CWBVH is
//! compressed for GPUs and traced slower here), hence this file.

use glam::{Vec3A, Vec4};
use obvhs::bvh2::Bvh2;
use wide::{f32x8, CmpLe};

/// Leaf flag of a child reference; the low bits are `first << 4 | count`.
const LEAF: u32 = 1 << 31;
/// Empty child slot: its box is inverted and can never be hit.
const EMPTY: u32 = u32::MAX;

/// Four children's boxes and references, 128 bytes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct Node4 {
    /// `[min x, min y, min z, max x, max y, max z]`, one lane per child.
    bounds: [Vec4; 6],
    /// Node index, or `LEAF | first << 4 | count`, or `EMPTY`.
    child: [u32; 4],
    _pad: [u32; 4],
}

/// A 4-wide BVH over the leaf order of a [`Bvh2`].
#[derive(Clone, Debug, Default)]
pub struct Bvh4 {
    nodes: Vec<Node4>,
    /// The root is itself a leaf reference (a tree of one leaf), or node 0.
    root: u32,
    /// Levels of nodes below the root.
    depth: usize,
}

impl Bvh4 {
    /// `2 gamma_3 = 6 u / (1 - 3 u)` with `u = 2^-24`, rounded up: the exit-distance slack
    /// that makes f32 slab tests conservative for boxes that bound their primitives exactly.
    pub const SLACK: f32 = 3.6e-7;

    /// Collapses `bvh2` (leaves of at most 15 primitives, depth-first): each node takes the
    /// children of its largest inner children until it has four.
    #[must_use]
    pub fn from_bvh2(bvh2: &Bvh2) -> Bvh4 {
        let n2 = &bvh2.nodes;
        if n2.is_empty() {
            return Bvh4::default();
        }
        let leaf_ref = |i: usize| {
            let n = &n2[i];
            debug_assert!(n.prim_count < 16 && n.first_index < (1 << 27));
            LEAF | n.first_index << 4 | n.prim_count
        };
        if n2[0].is_leaf() {
            return Bvh4 {
                root: leaf_ref(0),
                ..Bvh4::default()
            };
        }
        let mut nodes: Vec<Node4> = Vec::with_capacity(n2.len() / 2);
        // (bvh2 inner node, node4 slot to fill)
        let mut work = vec![(0usize, 0usize, 0usize)];
        let mut depth = 0;
        nodes.push(empty_node());
        while let Some((src, slot, level)) = work.pop() {
            depth = depth.max(level);
            let first = n2[src].first_index as usize;
            let mut kids = vec![first, first + 1];
            while kids.len() < 4 {
                let widest = kids
                    .iter()
                    .enumerate()
                    .filter(|(_, &k)| !n2[k].is_leaf())
                    .max_by(|a, b| {
                        n2[*a.1]
                            .aabb()
                            .half_area()
                            .total_cmp(&n2[*b.1].aabb().half_area())
                    })
                    .map(|(i, _)| i);
                let Some(i) = widest else { break };
                let k = kids.swap_remove(i);
                let f = n2[k].first_index as usize;
                kids.extend([f, f + 1]);
            }
            let mut node = empty_node();
            for (lane, &k) in kids.iter().enumerate() {
                let b = n2[k].aabb();
                for axis in 0..3 {
                    node.bounds[axis][lane] = b.min[axis];
                    node.bounds[axis + 3][lane] = b.max[axis];
                }
                node.child[lane] = if n2[k].is_leaf() {
                    leaf_ref(k)
                } else {
                    nodes.push(empty_node());
                    work.push((k, nodes.len() - 1, level + 1));
                    (nodes.len() - 1) as u32
                };
            }
            nodes[slot] = node;
        }
        Bvh4 {
            nodes,
            root: 0,
            depth,
        }
    }

    /// Bytes of the node array.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node4>()
    }

    /// Closest hit of the ray `origin + t dir`, `0 < t < tmax`: `leaf(first, count, tmax)`
    /// tests the primitives `first..first + count` (tree order) and returns the new best
    /// distance (or `tmax` when nothing nearer was hit).
    ///
    /// The slab test is conservative: each box's exit distance is enlarged by
    /// `1 + slack` (Woop, Benthin and Wald 2013, section 3.3: `slack = 2 gamma_3` covers
    /// the rounding of the f32 slab arithmetic, so a ray that the watertight triangle test
    /// hits is never culled by the box of that triangle). Use [`Bvh4::SLACK`], or more when
    /// the primitives tested are not exactly the ones the boxes were built from.
    #[inline]
    pub fn traverse(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        mut tmax: f32,
        slack: f32,
        mut leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> f32 {
        if self.root & LEAF != 0 {
            return leaf((self.root & !LEAF) >> 4, self.root & 15, tmax);
        }
        if self.nodes.is_empty() {
            return tmax;
        }
        let inv = Vec3A::new(
            safe_inverse(dir.x),
            safe_inverse(dir.y),
            safe_inverse(dir.z),
        );
        let (ox, oy, oz) = (
            Vec4::splat(origin.x),
            Vec4::splat(origin.y),
            Vec4::splat(origin.z),
        );
        let (ix, iy, iz) = (Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z));
        // Near and far planes per axis by the sign of the direction.
        let near = [
            if inv.x >= 0.0 { 0 } else { 3 },
            if inv.y >= 0.0 { 1 } else { 4 },
            if inv.z >= 0.0 { 2 } else { 5 },
        ];
        let far = near.map(|k| (k + 3) % 6);
        let grow = Vec4::splat(1.0 + slack);
        // Each level pushes at most 3 entries beyond the one it pops.
        let need = 3 * self.depth + 4;
        let mut fixed = [(0u32, 0f32); 64];
        let mut heap = Vec::new();
        let stack: &mut [(u32, f32)] = if need <= fixed.len() {
            &mut fixed
        } else {
            heap.resize(need, (0, 0.0));
            &mut heap
        };
        let mut top = 1usize;
        stack[0] = (self.root, 0.0);
        while top > 0 {
            top -= 1;
            let (r, t_enter) = stack[top];
            if t_enter >= tmax {
                continue;
            }
            if r & LEAF != 0 {
                tmax = leaf((r & !LEAF) >> 4, r & 15, tmax);
                continue;
            }
            let n = &self.nodes[r as usize];
            let b = &n.bounds;
            let tnear = ((b[near[0]] - ox) * ix)
                .max((b[near[1]] - oy) * iy)
                .max((b[near[2]] - oz) * iz)
                .max(Vec4::ZERO);
            let tfar = (((b[far[0]] - ox) * ix)
                .min((b[far[1]] - oy) * iy)
                .min((b[far[2]] - oz) * iz)
                * grow)
                .min(Vec4::splat(tmax));
            let mask = tnear.cmple(tfar).bitmask();
            if mask == 0 {
                continue;
            }
            let t = tnear.to_array();
            let children = std::array::from_fn(|lane| ((n.child[lane], t[lane]), t[lane]));
            top = push_nearest_last(stack, top, children, mask);
        }
        tmax
    }
}

/// Rays traced together by the packet traversal (`Bvh4::traverse_packet`): at most 64, one
/// bit each in a mask.
pub const PACKET: usize = 64;
/// Rays tested together per SIMD operation (`wide`'s `f32x8`: one AVX register).
pub const WIDTH: usize = 8;
/// Groups of [`WIDTH`] rays in a packet: one SIMD lane per ray.
const GROUPS: usize = PACKET / WIDTH;
/// A group's lanes as bits.
const GROUP_BITS: u64 = (1 << WIDTH) - 1;

/// A packet's rays by coordinate, eight to a group.
struct Packet {
    /// Origin x, y, z and inverse direction x, y, z.
    o: [[f32x8; GROUPS]; 3],
    inv: [[f32x8; GROUPS]; 3],
    /// Best distance so far; `-inf` in lanes without a ray, so they never enter a box.
    tmax: [f32x8; GROUPS],
    groups: usize,
    /// The least and greatest inverse direction of the rays, per axis.
    inv_lo: [Vec4; 3],
    inv_hi: [Vec4; 3],
}

impl Bvh4 {
    /// [`Bvh4::traverse`] for up to [`PACKET`] rays at once, whose directions all have the
    /// same sign on each axis (`None` if not, or if there are more rays): each node is
    /// fetched once for all the rays that reach it, and each child's box is tested against
    /// eight rays per SIMD operation; children are visited in the order of the nearest
    /// ray's entry. `leaf(group, lanes, first, count, tmax)` tests the primitives for the
    /// rays `8 group + lane` of each lane in `lanes` (bit per lane) and lowers their best
    /// distances, the lanes of `tmax`. Returns every ray's final `tmax`.
    #[inline]
    pub fn traverse_packet(
        &self,
        rays: &[(Vec3A, Vec3A)],
        slack: f32,
        mut leaf: impl FnMut(usize, u32, u32, u32, &mut f32x8),
    ) -> Option<[f32; PACKET]> {
        let n = rays.len();
        // The sign bit decides the sign of `safe_inverse`, also for zeros.
        let sign = |d: Vec3A| d.is_negative_bitmask();
        if n > PACKET || n == 0 || rays.iter().any(|r| sign(r.1) != sign(rays[0].1)) {
            return None;
        }
        let mut p = Packet {
            o: [[f32x8::ZERO; GROUPS]; 3],
            inv: [[f32x8::ZERO; GROUPS]; 3],
            tmax: [f32x8::splat(f32::NEG_INFINITY); GROUPS],
            groups: n.div_ceil(WIDTH),
            inv_lo: [Vec4::INFINITY; 3],
            inv_hi: [Vec4::NEG_INFINITY; 3],
        };
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for (g, group) in rays.chunks(WIDTH).enumerate() {
            // Lanes without a ray repeat the last one; their `tmax` keeps them out.
            let ray = |l: usize| group[l.min(group.len() - 1)];
            for axis in 0..3 {
                let o = p.o[axis][g].as_array_mut();
                let inv = p.inv[axis][g].as_array_mut();
                for l in 0..WIDTH {
                    let (origin, dir) = ray(l);
                    o[l] = origin[axis];
                    inv[l] = safe_inverse(dir[axis]);
                    lo[axis] = lo[axis].min(inv[l]);
                    hi[axis] = hi[axis].max(inv[l]);
                }
            }
            p.tmax[g].as_array_mut()[..group.len()].fill(f32::INFINITY);
        }
        p.inv_lo = lo.map(Vec4::splat);
        p.inv_hi = hi.map(Vec4::splat);
        let shared = rays.iter().all(|r| r.0 == rays[0].0);
        let negative = sign(rays[0].1);
        let near = [0, 1, 2].map(|axis| {
            if negative & (1 << axis) == 0 {
                axis
            } else {
                axis + 3
            }
        });
        let far = near.map(|k| (k + 3) % 6);
        let all = u64::MAX >> (64 - n);
        let mut leaf_rays = |p: &mut Packet, r: u32, mask: u64| {
            // Bit 8 g set where group g has a ray in `mask`.
            let mut any = mask | mask >> 4;
            any |= any >> 2;
            any |= any >> 1;
            any &= 0x0101_0101_0101_0101;
            while any != 0 {
                let g = any.trailing_zeros() as usize / WIDTH;
                any &= any - 1;
                let lanes = (mask >> (WIDTH * g)) & GROUP_BITS;
                leaf(g, lanes as u32, (r & !LEAF) >> 4, r & 15, &mut p.tmax[g]);
            }
        };
        if self.root & LEAF != 0 {
            leaf_rays(&mut p, self.root, all);
        } else if !self.nodes.is_empty() {
            let grow = Vec4::splat(1.0 + slack);
            let need = 3 * self.depth + 4;
            let mut fixed = [(0u32, 0u64, 0f32); 64];
            let mut heap = Vec::new();
            let stack: &mut [(u32, u64, f32)] = if need <= fixed.len() {
                &mut fixed
            } else {
                heap.resize(need, (0, 0, 0.0));
                &mut heap
            };
            let mut top = 1usize;
            stack[0] = (self.root, all, 0.0);
            // The largest best distance of any ray: entries beyond it reach no ray.
            let mut reach = f32::INFINITY;
            while top > 0 {
                top -= 1;
                let (r, mask, entry) = stack[top];
                if entry >= reach {
                    continue;
                }
                if r & LEAF != 0 {
                    leaf_rays(&mut p, r, mask);
                    let most = p.tmax[..p.groups]
                        .iter()
                        .fold(f32x8::splat(f32::NEG_INFINITY), |m, &t| m.fast_max(t));
                    reach = most
                        .to_array()
                        .into_iter()
                        .fold(f32::NEG_INFINITY, f32::max);
                    continue;
                }
                let node = &self.nodes[r as usize];
                let (kids, entries) = if shared {
                    node_test::<true>(node, &p, mask, near, far, grow, reach)
                } else {
                    node_test::<false>(node, &p, mask, near, far, grow, reach)
                };
                let children = std::array::from_fn(|lane| {
                    ((node.child[lane], kids[lane], entries[lane]), entries[lane])
                });
                let reached = (0..4).filter(|&l| kids[l] != 0).fold(0, |m, l| m | 1 << l);
                top = push_nearest_last(stack, top, children, reached);
            }
        }
        let mut tmax = [0.0; PACKET];
        for (i, t) in tmax.iter_mut().enumerate().take(n) {
            *t = p.tmax[i / WIDTH].as_array_ref()[i % WIDTH];
        }
        Some(tmax)
    }
}

/// Slab tests of a node's four boxes against the `mask` rays of packet `p`: the rays that
/// enter each child (bit per ray) and each child's nearest entry. With `SHARED`, every ray
/// starts at the first lane's origin, so the planes are moved there once per node, and a
/// child that no ray of the packet can enter (interval arithmetic over the rays' inverse
/// directions, against `reach`, the largest best distance) is not tested ray by ray.
#[inline(always)]
fn node_test<const SHARED: bool>(
    node: &Node4,
    p: &Packet,
    mask: u64,
    near: [usize; 3],
    far: [usize; 3],
    grow: Vec4,
    reach: f32,
) -> ([u64; 4], [f32; 4]) {
    let b = node.bounds.map(|v| v.to_array());
    let origin = [0, 1, 2].map(|axis| p.o[axis][0].as_array_ref()[0]);
    let mut live: [bool; 4] = std::array::from_fn(|c| node.child[c] != EMPTY);
    if SHARED {
        // Per axis, `(plane - origin) * inv` is monotonic in `inv` (rounding included), so
        // its values at the extreme inverses bound every ray's: a child whose least entry
        // exceeds its greatest exit (or `reach`) is entered by none.
        let q = |k: usize, axis: usize| {
            let plane = node.bounds[k] - Vec4::splat(origin[axis]);
            let (a, c) = (plane * p.inv_lo[axis], plane * p.inv_hi[axis]);
            (a.min(c), a.max(c))
        };
        let (n0, n1, n2) = (q(near[0], 0).0, q(near[1], 1).0, q(near[2], 2).0);
        let (f0, f1, f2) = (q(far[0], 0).1, q(far[1], 1).1, q(far[2], 2).1);
        let entry = n0.max(n1).max(n2).max(Vec4::ZERO);
        let exit = (f0.min(f1).min(f2) * grow).min(Vec4::splat(reach));
        let can = entry.cmple(exit).bitmask();
        for (c, l) in live.iter_mut().enumerate() {
            *l &= can & (1 << c) != 0;
        }
        if !live.contains(&true) {
            return ([0; 4], [f32::INFINITY; 4]);
        }
    }
    // Per child: its near and far planes, splatted (minus the shared origin).
    let planes: [[f32x8; 6]; 4] = std::array::from_fn(|c| {
        std::array::from_fn(|k| {
            let (plane, axis) = if k < 3 {
                (near[k], k)
            } else {
                (far[k - 3], k - 3)
            };
            if SHARED {
                f32x8::splat(b[plane][c] - origin[axis])
            } else {
                f32x8::splat(b[plane][c])
            }
        })
    });
    let (zero, grow) = (f32x8::ZERO, f32x8::splat(grow.x));
    let mut kids = [0u64; 4];
    let mut entries = [f32x8::splat(f32::INFINITY); 4];
    for g in 0..p.groups {
        let active = (mask >> (WIDTH * g)) & GROUP_BITS;
        if active == 0 {
            continue;
        }
        let [ix, iy, iz] = [p.inv[0][g], p.inv[1][g], p.inv[2][g]];
        let tmax = p.tmax[g];
        for c in 0..4 {
            if !live[c] {
                continue;
            }
            let q = &planes[c];
            // `fast_max` and `fast_min` are SSE's and AVX's `max` and `min`, as glam's.
            let (tn, tf) = if SHARED {
                (
                    (q[0] * ix).fast_max(q[1] * iy).fast_max(q[2] * iz),
                    (q[3] * ix).fast_min(q[4] * iy).fast_min(q[5] * iz),
                )
            } else {
                let [ox, oy, oz] = [p.o[0][g], p.o[1][g], p.o[2][g]];
                (
                    ((q[0] - ox) * ix)
                        .fast_max((q[1] - oy) * iy)
                        .fast_max((q[2] - oz) * iz),
                    ((q[3] - ox) * ix)
                        .fast_min((q[4] - oy) * iy)
                        .fast_min((q[5] - oz) * iz),
                )
            };
            let tn = tn.fast_max(zero);
            let hit = tn.cmp_le((tf * grow).fast_min(tmax));
            kids[c] |= (hit.move_mask() as u64 & active) << (WIDTH * g);
            entries[c] = entries[c].fast_min(hit.blend(tn, f32x8::splat(f32::INFINITY)));
        }
    }
    let nearest = |e: f32x8| e.to_array().into_iter().fold(f32::INFINITY, f32::min);
    (kids, entries.map(nearest))
}

/// Pushes the `reached` children (bit per lane; each a stack entry and its entry distance)
/// onto `stack` above `top`, farthest first, so the nearest is popped next; returns the new
/// top. An insertion sort: at most four entries.
#[inline(always)]
fn push_nearest_last<T: Copy>(
    stack: &mut [T],
    top: usize,
    children: [(T, f32); 4],
    reached: u32,
) -> usize {
    let mut hits = children;
    let mut k = 0;
    for (lane, &child) in children.iter().enumerate() {
        if reached & (1 << lane) != 0 {
            hits[k] = child;
            k += 1;
        }
    }
    for i in 1..k {
        let mut j = i;
        while j > 0 && hits[j - 1].1 < hits[j].1 {
            hits.swap(j - 1, j);
            j -= 1;
        }
    }
    for (slot, &(entry, _)) in stack[top..top + k].iter_mut().zip(&hits[..k]) {
        *slot = entry;
    }
    top + k
}

fn empty_node() -> Node4 {
    Node4 {
        bounds: [
            Vec4::INFINITY,
            Vec4::INFINITY,
            Vec4::INFINITY,
            Vec4::NEG_INFINITY,
            Vec4::NEG_INFINITY,
            Vec4::NEG_INFINITY,
        ],
        child: [EMPTY; 4],
        _pad: [0; 4],
    }
}

/// obvhs's `safe_inverse`: `1/x`, with |x| <= f32::EPSILON mapped to ±1/EPSILON so that no
/// slab test sees infinity times zero.
#[inline(always)]
fn safe_inverse(x: f32) -> f32 {
    if x.abs() <= f32::EPSILON {
        x.signum() / f32::EPSILON
    } else {
        1.0 / x
    }
}
