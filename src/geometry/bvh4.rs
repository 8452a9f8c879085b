//! raylit's own closest-hit traversal: obvhs's BVH2 collapsed into a 4-wide BVH whose
//! nodes hold their children's boxes in structure-of-arrays form, so one SSE slab test
//! (glam `Vec4`) tests four boxes. Children are visited nearest first and popped entries
//! farther than the best hit are skipped. obvhs has no wide CPU layout (its CWBVH is
//! compressed for GPUs and traced slower here), hence this file.

use glam::{Vec3A, Vec4};
use obvhs::bvh2::Bvh2;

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
            // Push the hit children farthest first, so the nearest is popped next.
            let t = tnear.to_array();
            let mut hits = [(0u32, 0f32); 4];
            let mut k = 0;
            for (lane, (&child, &tl)) in n.child.iter().zip(&t).enumerate() {
                if mask & (1 << lane) != 0 {
                    hits[k] = (child, tl);
                    k += 1;
                }
            }
            // Insertion sort, farthest first: at most four entries.
            for i in 1..k {
                let mut j = i;
                while j > 0 && hits[j - 1].1 < hits[j].1 {
                    hits.swap(j - 1, j);
                    j -= 1;
                }
            }
            stack[top..top + k].copy_from_slice(&hits[..k]);
            top += k;
        }
        tmax
    }
}

/// Rays traced together by [`Bvh4::traverse_packet`]: at most 64, one bit each in a mask.
pub const PACKET: usize = 64;

impl Bvh4 {
    /// [`Bvh4::traverse`] for up to [`PACKET`] rays at once, whose directions all have the
    /// same sign on each axis (`None` if not, or if there are more rays): each node is
    /// fetched once for all the rays that reach it and tested against each of them, and
    /// children are visited in the order of the nearest ray's entry. `leaf(ray, first,
    /// count, tmax)` tests the primitives for ray number `ray` and returns its new best
    /// distance. Returns every ray's final `tmax`.
    #[inline]
    pub fn traverse_packet(
        &self,
        rays: &[(Vec3A, Vec3A)],
        slack: f32,
        mut leaf: impl FnMut(usize, u32, u32, f32) -> f32,
    ) -> Option<[f32; PACKET]> {
        let n = rays.len();
        // The sign bit decides the sign of `safe_inverse`, also for zeros.
        let sign = |d: Vec3A| d.is_negative_bitmask();
        if n > PACKET || n == 0 || rays.iter().any(|r| sign(r.1) != sign(rays[0].1)) {
            return None;
        }
        let mut tmax = [f32::INFINITY; PACKET];
        let all = u64::MAX >> (64 - n);
        if self.root & LEAF != 0 {
            for (ray, t) in tmax.iter_mut().enumerate().take(n) {
                *t = leaf(ray, (self.root & !LEAF) >> 4, self.root & 15, *t);
            }
            return Some(tmax);
        }
        if self.nodes.is_empty() {
            return Some(tmax);
        }
        // Per ray: origin and inverse direction, each coordinate in all four lanes.
        let mut splat = [[Vec4::ZERO; 6]; PACKET];
        for (s, &(o, d)) in splat.iter_mut().zip(rays) {
            let inv = [safe_inverse(d.x), safe_inverse(d.y), safe_inverse(d.z)];
            *s = [
                Vec4::splat(o.x),
                Vec4::splat(o.y),
                Vec4::splat(o.z),
                Vec4::splat(inv[0]),
                Vec4::splat(inv[1]),
                Vec4::splat(inv[2]),
            ];
        }
        let negative = sign(rays[0].1);
        let near = [0, 1, 2].map(|axis| {
            if negative & (1 << axis) == 0 {
                axis
            } else {
                axis + 3
            }
        });
        let far = near.map(|k| (k + 3) % 6);
        let grow = Vec4::splat(1.0 + slack);
        let need = 3 * self.depth + 4;
        let mut fixed = [(0u32, 0u64); 64];
        let mut heap = Vec::new();
        let stack: &mut [(u32, u64)] = if need <= fixed.len() {
            &mut fixed
        } else {
            heap.resize(need, (0, 0));
            &mut heap
        };
        let mut top = 1usize;
        stack[0] = (self.root, all);
        while top > 0 {
            top -= 1;
            let (r, mask) = stack[top];
            if r & LEAF != 0 {
                let mut m = mask;
                while m != 0 {
                    let ray = m.trailing_zeros() as usize;
                    m &= m - 1;
                    tmax[ray] = leaf(ray, (r & !LEAF) >> 4, r & 15, tmax[ray]);
                }
                continue;
            }
            let b = &self.nodes[r as usize].bounds;
            let mut kids = [0u64; 4];
            let mut entry = Vec4::INFINITY;
            let mut m = mask;
            while m != 0 {
                let ray = m.trailing_zeros() as usize;
                m &= m - 1;
                let [ox, oy, oz, ix, iy, iz] = &splat[ray];
                let tnear = ((b[near[0]] - *ox) * *ix)
                    .max((b[near[1]] - *oy) * *iy)
                    .max((b[near[2]] - *oz) * *iz)
                    .max(Vec4::ZERO);
                let tfar = (((b[far[0]] - *ox) * *ix)
                    .min((b[far[1]] - *oy) * *iy)
                    .min((b[far[2]] - *oz) * *iz)
                    * grow)
                    .min(Vec4::splat(tmax[ray]));
                let hit = tnear.cmple(tfar);
                entry = entry.min(Vec4::select(hit, tnear, Vec4::INFINITY));
                let h = hit.bitmask();
                let bit = 1u64 << ray;
                for (lane, k) in kids.iter_mut().enumerate() {
                    *k |= (u64::from(h >> lane) & 1).wrapping_neg() & bit;
                }
            }
            // Push the reached children farthest first, so the nearest is popped next.
            let t = entry.to_array();
            let mut hits = [(0u32, 0u64, 0f32); 4];
            let mut k = 0;
            for lane in 0..4 {
                if kids[lane] != 0 {
                    hits[k] = (self.nodes[r as usize].child[lane], kids[lane], t[lane]);
                    k += 1;
                }
            }
            for i in 1..k {
                let mut j = i;
                while j > 0 && hits[j - 1].2 < hits[j].2 {
                    hits.swap(j - 1, j);
                    j -= 1;
                }
            }
            for &(child, kmask, _) in &hits[..k] {
                stack[top] = (child, kmask);
                top += 1;
            }
        }
        Some(tmax)
    }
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
