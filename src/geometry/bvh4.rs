//! raylit's own closest-hit traversal: obvhs's BVH2 collapsed into a 4-wide BVH whose
//! nodes hold their children's boxes in structure-of-arrays form, so one SSE slab test
//! (glam `Vec4`) tests four boxes against one ray, or, for a packet of rays, one box
//! against eight rays (`wide`'s `f32x8`, one AVX operation). Children are visited nearest first and popped entries farther than
//! the best hit (of every ray of a packet) are skipped. obvhs has no wide CPU layout (its CWBVH is
//! compressed for GPUs and traced slower here), hence this file.

use std::cell::RefCell;

mod project;

use glam::{Vec3A, Vec4};
use obvhs::bvh2::Bvh2;
use rayon::prelude::*;
use wide::{f32x8, CmpLe, CmpLt, CmpNe};

pub use project::{Projection, Rects};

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
    /// Per node, the [`Bvh2`] node each child lane was collapsed from ([`Bvh4::refit`]).
    sources: Vec<[u32; 4]>,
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
        let mut sources: Vec<[u32; 4]> = Vec::with_capacity(n2.len() / 2);
        // (bvh2 inner node, node4 slot to fill)
        let mut work = vec![(0usize, 0usize, 0usize)];
        let mut depth = 0;
        nodes.push(empty_node());
        sources.push([0; 4]);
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
                sources[slot][lane] = k as u32;
                let b = n2[k].aabb();
                for axis in 0..3 {
                    node.bounds[axis][lane] = b.min[axis];
                    node.bounds[axis + 3][lane] = b.max[axis];
                }
                node.child[lane] = if n2[k].is_leaf() {
                    leaf_ref(k)
                } else {
                    nodes.push(empty_node());
                    sources.push([0; 4]);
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
            sources,
        }
    }

    /// Sets every box to that of the [`Bvh2`] node it was collapsed from ([`Bvh4::from_bvh2`]
    /// of this `bvh2`, since refitted: same nodes, new boxes), keeping the tree's shape.
    pub fn refit(&mut self, bvh2: &Bvh2) {
        (self.nodes.par_iter_mut().zip(&self.sources)).for_each(|(node, sources)| {
            for (lane, &k) in sources.iter().enumerate() {
                if node.child[lane] == EMPTY {
                    continue;
                }
                let b = bvh2.nodes[k as usize].aabb();
                for axis in 0..3 {
                    node.bounds[axis][lane] = b.min[axis];
                    node.bounds[axis + 3][lane] = b.max[axis];
                }
            }
        });
    }

    /// Bytes of the node array and of its sources.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node4>()
            + self.sources.len() * std::mem::size_of::<[u32; 4]>()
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
        tmax: f32,
        slack: f32,
        mut leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> f32 {
        if self.root & LEAF != 0 {
            return leaf((self.root & !LEAF) >> 4, self.root & 15, tmax);
        }
        if self.nodes.is_empty() {
            return tmax;
        }
        let inv = [dir.x, dir.y, dir.z].map(safe_inverse);
        self.traverse_from(self.root, origin.into(), inv, tmax, 1.0 + slack, leaf)
    }

    /// [`Bvh4::traverse`] of the subtree of node `start`, for the ray from `origin` with
    /// inverse direction `inv` (`safe_inverse` of each component), exit distances enlarged
    /// by the factor `grow`.
    #[inline(always)]
    fn traverse_from(
        &self,
        start: u32,
        origin: [f32; 3],
        inv: [f32; 3],
        mut tmax: f32,
        grow: f32,
        mut leaf: impl FnMut(u32, u32, f32) -> f32,
    ) -> f32 {
        let (ox, oy, oz) = (
            Vec4::splat(origin[0]),
            Vec4::splat(origin[1]),
            Vec4::splat(origin[2]),
        );
        let (ix, iy, iz) = (
            Vec4::splat(inv[0]),
            Vec4::splat(inv[1]),
            Vec4::splat(inv[2]),
        );
        // Near and far planes per axis by the sign of the direction.
        let near = [
            if inv[0] >= 0.0 { 0 } else { 3 },
            if inv[1] >= 0.0 { 1 } else { 4 },
            if inv[2] >= 0.0 { 2 } else { 5 },
        ];
        let far = near.map(|k| (k + 3) % 6);
        let grow = Vec4::splat(grow);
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
        stack[0] = (start, 0.0);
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

/// Rays traced together by the packet traversal (`Bvh4::traverse_packet`): at most 256
/// (a block of 16 x 16 pixels), one bit each in a `Mask`.
pub const PACKET: usize = 256;
/// Rays tested together per SIMD operation (`wide`'s `f32x8`: one AVX register).
pub const WIDTH: usize = 8;
/// Groups of [`WIDTH`] rays in a packet: one SIMD lane per ray.
pub const GROUPS: usize = PACKET / WIDTH;
/// Words of a [`Mask`].
const WORDS: usize = PACKET / 64;
/// A set of a packet's rays, bit `8 g + l` for lane `l` of group `g` (byte `g % 8` of word
/// `g / 8`); the rays of a group are a block of 4 x 2 of the packet's rows of 16
/// ([`ray_of`]).
pub type Mask = [u64; WORDS];

/// The packet's ray in lane `l` of group `g`: the rays of a packet are rows of 16 (a block
/// of 16 x 16 pixels, row by row), and group `g` holds columns `4 (g % 4)` to `4 (g % 4) +
/// 3` of rows `2 (g / 4)` (lanes 0 to 3) and `2 (g / 4) + 1` (lanes 4 to 7). The rays of a
/// small box seen from the eye fill fewer groups of 4 x 2 than of 8 x 1 (the bunny's 1080p
/// frame: its leaf visits' rays occupy 240,204 groups against 281,893).
#[inline(always)]
#[must_use]
pub fn ray_of(g: usize, l: usize) -> usize {
    32 * (g / 4) + 4 * (g % 4) + lane_offset(l)
}

/// The packet's ray in lane `l` of a group less that in its lane 0 ([`ray_of`]).
#[inline(always)]
#[must_use]
pub fn lane_offset(l: usize) -> usize {
    const OFFSETS: [usize; WIDTH] = [0, 1, 2, 3, 16, 17, 18, 19];
    OFFSETS[l % WIDTH]
}

/// The bit of ray `i` in a [`Mask`] (`8 g + l` where `i` is [`ray_of`]`(g, l)`).
#[inline(always)]
#[must_use]
pub fn bit_of(i: usize) -> usize {
    let (row, column) = (i / 16, i % 16);
    8 * (4 * (row / 2) + column / 4) + 4 * (row % 2) + column % 4
}

/// The groups holding rays `0..n` (`n` in `1..=PACKET`): all of its row pairs' groups but
/// the last pair's, of which those up to the last ray's when that ray is in the pair's first
/// row.
#[inline(always)]
fn groups_of(n: usize) -> usize {
    let (row, column) = ((n - 1) / 16, (n - 1) % 16);
    4 * (row / 2) + if row % 2 == 1 { 4 } else { column / 4 + 1 }
}

/// The rays of group `g` in `mask`, bit per lane.
#[inline(always)]
pub fn lanes(mask: &Mask, g: usize) -> u32 {
    ((mask[g / 8] >> (8 * (g % 8))) & 0xff) as u32
}

/// The groups `first..last` holding the rays of `mask` (not empty).
#[inline(always)]
pub fn group_range(mask: &Mask) -> (usize, usize) {
    let w0 = mask.iter().position(|&w| w != 0).unwrap_or(0);
    let w1 = mask.iter().rposition(|&w| w != 0).unwrap_or(0);
    (
        8 * w0 + mask[w0].trailing_zeros() as usize / 8,
        8 * w1 + (63 - mask[w1].leading_zeros() as usize) / 8 + 1,
    )
}

/// A packet's rays by coordinate, eight to a group.
struct Packet {
    /// Origin x, y, z, direction x, y, z and inverse direction x, y, z (`safe_inverse`; only
    /// in packets without a [`Projection`], the others read none).
    o: [[f32x8; GROUPS]; 3],
    d: [[f32x8; GROUPS]; 3],
    inv: [[f32x8; GROUPS]; 3],
    /// Best distance so far; `-inf` in lanes without a ray, so they never enter a box.
    tmax: [f32x8; GROUPS],
    groups: usize,
    /// The bounds of all the rays.
    bounds: Bounds,
}

/// The least and greatest inverse direction and origin of a packet's rays, per axis, each
/// splatted.
#[derive(Clone, Copy, Default)]
struct Bounds {
    inv_lo: [Vec4; 3],
    inv_hi: [Vec4; 3],
    o_lo: [Vec4; 3],
    o_hi: [Vec4; 3],
}

/// The working memory of the packet traversal, kept per thread (writing it anew for every
/// packet costs more than tracing some of them): the packet, its projection and the
/// traversal stack.
struct Scratch {
    packet: Packet,
    view: Option<Projection>,
    stack: Vec<(u32, Mask, f32)>,
}

impl Scratch {
    fn new() -> Scratch {
        Scratch {
            packet: Packet {
                o: [[f32x8::ZERO; GROUPS]; 3],
                d: [[f32x8::ZERO; GROUPS]; 3],
                inv: [[f32x8::ZERO; GROUPS]; 3],
                tmax: [f32x8::ZERO; GROUPS],
                groups: 0,
                bounds: Bounds::default(),
            },
            view: None,
            stack: Vec::new(),
        }
    }
}

impl Bvh4 {
    /// [`Bvh4::traverse`] for up to [`PACKET`] rays at once, whose directions all have the
    /// same sign on each axis (`false`, and nothing traced, if not, or if there are more
    /// rays): each node is first tested once for the whole packet (interval arithmetic
    /// over the rays' origins and inverse directions: a child no ray can enter is set
    /// aside), then only for the groups of eight rays that reach it, eight rays per SIMD
    /// operation, however few rays reach it (tracing the subtree of a node of at most 2 to
    /// 32 rays ray by ray instead costs 3 to 1380 M instructions more in the 2M terrain's
    /// 1080p `depth` frame, callgrind). Children
    /// are visited in the order of the nearest ray's entry (for a child that the interval
    /// test proves every ray enters, a lower bound of it). Rays from one origin are
    /// projected ([`Projection`]): a node's children take the rays of their rectangles'
    /// columns and rows that can reach them before their best distances, in the order of
    /// the interval test's least entry. `leaf(rays, first, count, tmax, view)` tests the
    /// primitives for the rays of `rays` and lowers their best distances, `tmax` by group;
    /// `view` is the packet's projection, if any.
    #[inline]
    pub fn traverse_packet(
        &self,
        rays: &[(Vec3A, Vec3A)],
        slack: f32,
        leaf: impl FnMut(&Mask, u32, u32, &mut [f32x8; GROUPS], Option<&Projection>),
    ) -> bool {
        thread_local! {
            static SCRATCH: RefCell<Option<Box<Scratch>>> = const { RefCell::new(None) };
        }
        SCRATCH.with_borrow_mut(|scratch| {
            let scratch = scratch.get_or_insert_with(|| Box::new(Scratch::new()));
            self.traverse_packet_in(scratch, rays, slack, leaf)
        })
    }

    /// [`Bvh4::traverse_packet`] with the working memory `scratch`.
    #[inline(always)]
    fn traverse_packet_in(
        &self,
        scratch: &mut Scratch,
        rays: &[(Vec3A, Vec3A)],
        slack: f32,
        mut leaf: impl FnMut(&Mask, u32, u32, &mut [f32x8; GROUPS], Option<&Projection>),
    ) -> bool {
        let n = rays.len();
        if n > PACKET || n == 0 {
            return false;
        }
        let groups = groups_of(n);
        let Scratch {
            packet: p,
            view,
            stack,
        } = scratch;
        p.groups = groups;
        // The rays by coordinate, eight at a time (one 8 x 8 transpose of their origins and
        // directions), with the extremes of their directions; lanes without a ray repeat the
        // last one, and their `tmax` keeps them out.
        let (o0, d0) = rays[0];
        let first_o = [o0.x, o0.y, o0.z].map(f32x8::splat);
        let first_d = [d0.x, d0.y, d0.z].map(f32x8::splat);
        let (mut lo, mut hi) = (
            [f32x8::splat(f32::INFINITY); 3],
            [f32x8::splat(f32::NEG_INFINITY); 3],
        );
        // Lanes whose origin differs from the first ray's (all bits), and whose direction's
        // sign does on some axis (sign bit; it decides the sign of `safe_inverse`, also for
        // zeros).
        let (mut moved, mut flipped) = (f32x8::ZERO, f32x8::ZERO);
        let row =
            |&(o, d): &(Vec3A, Vec3A)| -> f32x8 { bytemuck::cast([o.extend(0.0), d.extend(0.0)]) };
        for g in 0..groups {
            // Lane 7 holds the group's last ray.
            let full = ray_of(g, WIDTH - 1) < n;
            let rows: [f32x8; WIDTH] = if full {
                // Two runs of four rays.
                let at = ray_of(g, 0);
                let (a, b) = (&rays[at..at + 4], &rays[at + 16..at + 20]);
                std::array::from_fn(|l| row(if l < 4 { &a[l] } else { &b[l - 4] }))
            } else {
                std::array::from_fn(|l| row(&rays[ray_of(g, l).min(n - 1)]))
            };
            let [ox, oy, oz, _, dx, dy, dz, _] = f32x8::transpose(rows);
            for (axis, (o, d)) in [(ox, dx), (oy, dy), (oz, dz)].into_iter().enumerate() {
                flipped |= d ^ first_d[axis];
                moved |= o.cmp_ne(first_o[axis]);
                (p.o[axis][g], p.d[axis][g]) = (o, d);
                lo[axis] = lo[axis].fast_min(d);
                hi[axis] = hi[axis].fast_max(d);
            }
            p.tmax[g] = if full {
                f32x8::splat(f32::INFINITY)
            } else {
                f32x8::from(std::array::from_fn::<f32, WIDTH, _>(|l| {
                    if ray_of(g, l) < n {
                        f32::INFINITY
                    } else {
                        f32::NEG_INFINITY
                    }
                }))
            };
        }
        if flipped.move_mask() != 0 {
            return false;
        }
        let shared = moved.move_mask() == 0;
        // Rays from one origin: projected, unless some ray leans too far from the others.
        *view = if shared {
            Projection::new(rays, &p.d)
        } else {
            None
        };
        let view = view.as_ref();
        let (olo, ohi) = if shared {
            (first_o, first_o)
        } else {
            let o = &p.o;
            (
                std::array::from_fn(|axis| {
                    o[axis][..groups]
                        .iter()
                        .fold(f32x8::splat(f32::INFINITY), |m, &v| m.fast_min(v))
                }),
                std::array::from_fn(|axis| {
                    o[axis][..groups]
                        .iter()
                        .fold(f32x8::splat(f32::NEG_INFINITY), |m, &v| m.fast_max(v))
                }),
            )
        };
        let least = |v: f32x8| v.to_array().into_iter().fold(f32::INFINITY, f32::min);
        let most = |v: f32x8| v.to_array().into_iter().fold(f32::NEG_INFINITY, f32::max);
        // The inverse directions by group only where `node_test` reads them (no projection);
        // with one, only their extremes, from the directions': `safe_inverse` does not
        // increase on either sign's half-line (rounding included), the rays' directions
        // share their sign bits on each axis, and a projection has no NaN direction.
        let (inv_lo, inv_hi) = if view.is_some() {
            (
                hi.map(|v| safe_inverse(most(v))),
                lo.map(|v| safe_inverse(least(v))),
            )
        } else {
            let (mut ilo, mut ihi) = (
                [f32x8::splat(f32::INFINITY); 3],
                [f32x8::splat(f32::NEG_INFINITY); 3],
            );
            for g in 0..groups {
                for axis in 0..3 {
                    let inv = safe_inverse8(p.d[axis][g]);
                    p.inv[axis][g] = inv;
                    ilo[axis] = ilo[axis].fast_min(inv);
                    ihi[axis] = ihi[axis].fast_max(inv);
                }
            }
            (ilo.map(least), ihi.map(most))
        };
        p.bounds = Bounds {
            inv_lo: inv_lo.map(Vec4::splat),
            inv_hi: inv_hi.map(Vec4::splat),
            o_lo: olo.map(|v| Vec4::splat(least(v))),
            o_hi: ohi.map(|v| Vec4::splat(most(v))),
        };
        let negative = d0.is_negative_bitmask();
        let near = [0, 1, 2].map(|axis| {
            if negative & (1 << axis) == 0 {
                axis
            } else {
                axis + 3
            }
        });
        let far = near.map(|k| (k + 3) % 6);
        let all: Mask = if n == PACKET {
            [u64::MAX; WORDS]
        } else {
            let mut all = [0; WORDS];
            for i in 0..n {
                let bit = bit_of(i);
                all[bit / 64] |= 1 << (bit % 64);
            }
            all
        };
        // The largest best distance of any ray (entries beyond it reach no ray) and the
        // smallest, after the rays of `mask` have lowered theirs: lanes without a ray hold
        // `-inf`, the others distances `>= 0` (or `inf`), so the absolute values leave the
        // former out of the least. Per word of a mask (eight groups) the largest, lane by
        // lane, in `word_most`: only the words of `mask` are folded again, and the least is
        // the old one or one of theirs (distances only fall).
        let words = groups.div_ceil(8);
        let mut word_most: [f32x8; WORDS] = std::array::from_fn(|w| {
            f32x8::splat(if w < words {
                f32::INFINITY
            } else {
                f32::NEG_INFINITY
            })
        });
        let reach = |p: &Packet, mask: &Mask, word_most: &mut [f32x8; WORDS], least: f32| {
            let mut low = f32x8::splat(least);
            for w in 0..WORDS {
                if mask[w] == 0 {
                    continue;
                }
                let (most, l) = p.tmax[8 * w..(8 * w + 8).min(p.groups)]
                    .iter()
                    .fold((f32x8::splat(f32::NEG_INFINITY), low), |(m, l), &t| {
                        (m.fast_max(t), l.fast_min(t.abs()))
                    });
                (word_most[w], low) = (most, l);
            }
            let most = word_most[1..]
                .iter()
                .fold(word_most[0], |m, &v| m.fast_max(v));
            (
                most.to_array()
                    .into_iter()
                    .fold(f32::NEG_INFINITY, f32::max),
                low.to_array().into_iter().fold(f32::INFINITY, f32::min),
            )
        };
        if self.root & LEAF != 0 {
            leaf(
                &all,
                (self.root & !LEAF) >> 4,
                self.root & 15,
                &mut p.tmax,
                view,
            );
            return true;
        }
        if self.nodes.is_empty() {
            return true;
        }
        let grow = Vec4::splat(1.0 + slack);
        let need = 3 * self.depth + 4;
        if stack.len() < need {
            stack.resize(need, (0, [0; WORDS], 0.0));
        }
        let mut top = 1usize;
        stack[0] = (self.root, all, 0.0);
        let (mut most, mut least) = (f32::INFINITY, f32::INFINITY);
        while top > 0 {
            top -= 1;
            let (r, mask, entry) = stack[top];
            if entry >= most {
                continue;
            }
            if r & LEAF != 0 {
                leaf(&mask, (r & !LEAF) >> 4, r & 15, &mut p.tmax, view);
                (most, least) = reach(p, &mask, &mut word_most, least);
                continue;
            }
            let node = &self.nodes[r as usize];
            let (kids, entries) = if let Some(view) = view {
                node_view(node, p, view, &mask, near, far, grow, most, least)
            } else if shared {
                node_test::<true>(node, p, &mask, near, far, grow, most, least)
            } else {
                node_test::<false>(node, p, &mask, near, far, grow, most, least)
            };
            let children = std::array::from_fn(|lane| {
                ((node.child[lane], kids[lane], entries[lane]), entries[lane])
            });
            let reached = (0..4)
                .filter(|&l| kids[l] != [0; WORDS])
                .fold(0, |m, l| m | 1 << l);
            top = push_by_entry(stack, top, &children, reached);
        }
        true
    }
}

/// Slab tests of a node's four boxes against the `mask` rays of packet `p`: the rays that
/// enter each child and each child's nearest entry. First, for the whole packet, interval
/// arithmetic over the rays' origins and inverse directions ([`reachable`]) sets aside the
/// children that no ray can enter before `reach` (the largest best distance) and finds
/// those that every ray with a best distance of at least `least` (the smallest) enters:
/// these take `mask` whole. The others are tested group by group over the groups `mask`
/// holds. (The same interval test per group first costs more than it saves: 63.9 M
/// instructions more in the bunny's 1080p `depth` frame, callgrind, it rejects 8 % of the
/// groups.) With `SHARED`, every ray starts at the first lane's origin, so the planes are
/// moved there once per node.
// Index loops over the four children: the iterator forms cost 1.5-8.5 M instructions a
// 1080p depth frame here (callgrind, bunny/dragon/terrain).
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
#[inline(always)]
fn node_test<const SHARED: bool>(
    node: &Node4,
    p: &Packet,
    mask: &Mask,
    near: [usize; 3],
    far: [usize; 3],
    grow: Vec4,
    reach: f32,
    least: f32,
) -> ([Mask; 4], [f32; 4]) {
    let b = node.bounds.map(|v| v.to_array());
    let origin = [0, 1, 2].map(|axis| p.o[axis][0].as_array_ref()[0]);
    let rel: [Vec4; 6] = std::array::from_fn(|k| node.bounds[k] - Vec4::splat(origin[k % 3]));
    let (can, every, entry_lo) = reachable::<SHARED>(
        node,
        &rel,
        &p.bounds,
        near,
        far,
        grow,
        Vec4::splat(reach),
        Vec4::splat(least),
    );
    let live = (0..4).fold(0u32, |m, c| {
        m | u32::from(node.child[c] != EMPTY && can & (1 << c) != 0) << c
    });
    if live == 0 {
        return ([[0; WORDS]; 4], [f32::INFINITY; 4]);
    }
    let every = every & live;
    let test = live & !every;
    let mut kids = [[0u64; WORDS]; 4];
    for c in 0..4 {
        if every & (1 << c) != 0 {
            kids[c] = *mask;
        }
    }
    // Their entries: the interval's least (which changes no image of `scenes/`; the least
    // over their rays' exact entries costs a pass over the groups).
    let entry_lo = entry_lo.to_array();
    let mut nearest = [f32::INFINITY; 4];
    for c in 0..4 {
        if every & (1 << c) != 0 {
            nearest[c] = entry_lo[c];
        }
    }
    if test == 0 {
        return (kids, nearest);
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
    let (zero, grow8, inf) = (
        f32x8::ZERO,
        f32x8::splat(grow.x),
        f32x8::splat(f32::INFINITY),
    );
    let mut entries = [inf; 4];
    let (g0, g1) = group_range(mask);
    for g in g0..g1 {
        let active = lanes(mask, g);
        if active == 0 {
            continue;
        }
        let [ix, iy, iz] = [p.inv[0][g], p.inv[1][g], p.inv[2][g]];
        let [ox, oy, oz] = [p.o[0][g], p.o[1][g], p.o[2][g]];
        let tmax = p.tmax[g];
        for c in 0..4 {
            if test & (1 << c) == 0 {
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
            let hit = tn.cmp_le((tf * grow8).fast_min(tmax));
            kids[c][g / 8] |= u64::from(hit.move_mask() as u32 & active) << (8 * (g % 8));
            entries[c] = entries[c].fast_min(hit.blend(tn, inf));
        }
    }
    let fold = |e: f32x8| e.to_array().into_iter().fold(f32::INFINITY, f32::min);
    for c in 0..4 {
        if test & (1 << c) != 0 {
            nearest[c] = fold(entries[c]);
        }
    }
    (kids, nearest)
}

/// [`node_test`] for rays from one origin with projection `view`: the children that
/// [`reachable`] does not settle take the rays of `mask` in their rectangles' columns and
/// rows ([`Projection::rays`]; a child not wholly in front takes `mask`), less those whose
/// best distance is below the child's least entry (a ray enters a box no nearer than that,
/// and the slab test drops a ray whose best distance is below its entry). Every child's
/// entry is the interval's least.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
#[inline(always)]
fn node_view(
    node: &Node4,
    p: &Packet,
    view: &Projection,
    mask: &Mask,
    near: [usize; 3],
    far: [usize; 3],
    grow: Vec4,
    reach: f32,
    least: f32,
) -> ([Mask; 4], [f32; 4]) {
    let origin = [0, 1, 2].map(|axis| p.o[axis][0].as_array_ref()[0]);
    let rel: [Vec4; 6] = std::array::from_fn(|k| node.bounds[k] - Vec4::splat(origin[k % 3]));
    let (can, every, entry_lo) = reachable::<true>(
        node,
        &rel,
        &p.bounds,
        near,
        far,
        grow,
        Vec4::splat(reach),
        Vec4::splat(least),
    );
    let entry = entry_lo.to_array();
    let mut kids = [[0u64; WORDS]; 4];
    let live = (0..4).fold(0u32, |m, c| {
        m | u32::from(node.child[c] != EMPTY && can & (1 << c) != 0) << c
    });
    if live == 0 {
        return (kids, [f32::INFINITY; 4]);
    }
    let every = every & live;
    let test = live & !every;
    for c in 0..4 {
        if every & (1 << c) != 0 {
            kids[c] = *mask;
        }
    }
    if test == 0 {
        return (kids, entry);
    }
    let rects = view.rects(&rel);
    for c in 0..4 {
        if test & (1 << c) == 0 {
            continue;
        }
        let mut m = if rects.front & (1 << c) != 0 {
            view.rays(&rects, c, mask)
        } else {
            *mask
        };
        if entry[c] > least {
            // A word's eight groups at a time (one word of the mask, no shifts by the group).
            let e = f32x8::splat(entry[c]);
            for w in 0..WORDS {
                if m[w] == 0 {
                    continue;
                }
                let tmax = &p.tmax[8 * w..8 * w + 8];
                let short = (0..8).fold(0u64, |s, j| {
                    s | u64::from(tmax[j].cmp_lt(e).move_mask() as u32) << (8 * j)
                });
                m[w] &= !short;
            }
        }
        kids[c] = m;
    }
    (kids, entry)
}

/// Interval arithmetic over the rays within `bounds` against the children of `node`: per
/// axis, `(plane - origin) * inv` is monotonic in the origin and in `inv` (rounding
/// included, as f32 subtraction and multiplication round monotonically, `inv` of one
/// sign), so its values at the extreme origins and inverses bound every ray's. Returns,
/// bit per lane, the children that some ray can enter before `reach` (a child whose least
/// entry exceeds its greatest exit, enlarged by `grow`, or `reach` is entered by none), the
/// children that every ray of `bounds` with a best distance of at least `least` enters,
/// and each child's least entry.
///
/// The second set is exact for [`node_test`]'s per-group test: a ray's entry `tn` there is
/// at most the greatest entry `hi` here (each of its three terms and 0 are), and its exit
/// `tf * grow` at least the least exit `lo * grow` here (`tf >= lo`, and multiplying by
/// `grow > 0` rounds monotonically); so `hi <= lo * grow` and `hi <= least <= tmax` give
/// `tn <= min(tf * grow, tmax)`, the per-group test's hit. (No NaN arises: the planes of a
/// child are finite, and so are the inverses.) With `SHARED`, `rel` holds the node's planes
/// minus the rays' one origin.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn reachable<const SHARED: bool>(
    node: &Node4,
    rel: &[Vec4; 6],
    bounds: &Bounds,
    near: [usize; 3],
    far: [usize; 3],
    grow: Vec4,
    reach: Vec4,
    least: Vec4,
) -> (u32, u32, Vec4) {
    let q = |k: usize, axis: usize| {
        let (ilo, ihi) = (bounds.inv_lo[axis], bounds.inv_hi[axis]);
        if SHARED {
            let (a, c) = (rel[k] * ilo, rel[k] * ihi);
            (a.min(c), a.max(c))
        } else {
            let (pl, ph) = (
                node.bounds[k] - bounds.o_hi[axis],
                node.bounds[k] - bounds.o_lo[axis],
            );
            let (a, c, d, e) = (pl * ilo, pl * ihi, ph * ilo, ph * ihi);
            (a.min(c).min(d).min(e), a.max(c).max(d).max(e))
        }
    };
    let (n0, n1, n2) = (q(near[0], 0), q(near[1], 1), q(near[2], 2));
    let (f0, f1, f2) = (q(far[0], 0), q(far[1], 1), q(far[2], 2));
    let entry_lo = n0.0.max(n1.0).max(n2.0).max(Vec4::ZERO);
    let entry_hi = n0.1.max(n1.1).max(n2.1).max(Vec4::ZERO);
    let exit_hi = f0.1.min(f1.1).min(f2.1) * grow;
    let exit_lo = f0.0.min(f1.0).min(f2.0) * grow;
    let some = entry_lo.cmple(exit_hi.min(reach)).bitmask();
    let every = entry_hi.cmple(exit_lo.min(least)).bitmask();
    (some, every, entry_lo)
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

/// [`push_nearest_last`] for entries too large to move about (a packet's, with its
/// [`Mask`]): sorts the lanes, then copies each entry once. The same comparisons in the
/// same order, so the same order on the stack.
#[inline(always)]
fn push_by_entry<T: Copy>(
    stack: &mut [T],
    top: usize,
    children: &[(T, f32); 4],
    reached: u32,
) -> usize {
    let mut order = [0usize; 4];
    let mut k = 0;
    for lane in 0..4 {
        if reached & (1 << lane) != 0 {
            order[k] = lane;
            k += 1;
        }
    }
    for i in 1..k {
        let mut j = i;
        while j > 0 && children[order[j - 1]].1 < children[order[j]].1 {
            order.swap(j - 1, j);
            j -= 1;
        }
    }
    for (slot, &lane) in stack[top..top + k].iter_mut().zip(&order[..k]) {
        *slot = children[lane].0;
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

/// [`safe_inverse`] of each lane (`1 / EPSILON` is `2^23`, exactly).
#[inline(always)]
fn safe_inverse8(x: f32x8) -> f32x8 {
    let small = x.abs().cmp_le(f32x8::splat(f32::EPSILON));
    let signed = (x & f32x8::splat(-0.0)) | f32x8::splat(1.0 / f32::EPSILON);
    small.blend(signed, f32x8::ONE / x)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Each of a packet's rays is one lane of one group ([`ray_of`] and [`bit_of`] are
    /// inverse), the lanes of a group are a block of 4 x 2 of its rows of 16, and
    /// `groups_of(n)` groups hold rays `0..n` and no fewer, for every `n`.
    #[test]
    fn groups_are_blocks_of_four_by_two_rays() {
        let mut seen = [false; PACKET];
        for g in 0..GROUPS {
            let (row, column) = (ray_of(g, 0) / 16, ray_of(g, 0) % 16);
            assert!(row % 2 == 0 && column % 4 == 0, "group {g}");
            for l in 0..WIDTH {
                let i = ray_of(g, l);
                assert_eq!((i / 16, i % 16), (row + l / 4, column + l % 4), "{g} {l}");
                assert_eq!(bit_of(i), WIDTH * g + l);
                assert!(!seen[i], "ray {i} twice");
                seen[i] = true;
            }
        }
        for n in 1..=PACKET {
            let most = (0..n).map(|i| bit_of(i) / WIDTH).max().unwrap();
            assert_eq!(groups_of(n), most + 1, "{n} rays");
        }
    }

    /// A projected packet takes its inverse directions' extremes from its directions'
    /// (`safe_inverse` of the greatest is the least and of the least the greatest): rays of
    /// one sign, directions of zero, subnormal, at and around `EPSILON` (where
    /// `safe_inverse` clamps) and ordinary, lane by lane as the packet computes them.
    #[test]
    fn inverse_extremes_are_those_of_the_direction_extremes() {
        let mut seed = 7u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let eps = f32::EPSILON;
        let special = [
            0.0,
            f32::MIN_POSITIVE / 4.0,
            f32::MIN_POSITIVE,
            eps / 2.0,
            eps,
            eps * (1.0 + eps),
            2.0 * eps,
            0.5,
            1.0,
        ];
        let (mut clamped, mut free) = (0, 0);
        for case in 0..4000 {
            let sign = if case % 2 == 0 { 1.0 } else { -1.0 };
            let d = f32x8::from(std::array::from_fn::<f32, 8, _>(|_| {
                let r = rnd();
                let v = if r < 0.5 {
                    special[(rnd() * 9.0) as usize % 9]
                } else {
                    r.powi(1 + case % 12)
                };
                sign * v
            }));
            let inv = safe_inverse8(d).to_array();
            let d = d.to_array();
            let least = |v: [f32; 8]| v.into_iter().fold(f32::INFINITY, f32::min);
            let most = |v: [f32; 8]| v.into_iter().fold(f32::NEG_INFINITY, f32::max);
            assert_eq!(
                safe_inverse(most(d)).to_bits(),
                least(inv).to_bits(),
                "{d:?}"
            );
            assert_eq!(
                safe_inverse(least(d)).to_bits(),
                most(inv).to_bits(),
                "{d:?}"
            );
            // And each lane's inverse, by the definition (the clamp at `EPSILON`, else
            // the quotient), in f64 rounded once: `1 / x` in f32 is the correctly rounded
            // quotient.
            for (&x, &i) in d.iter().zip(&inv) {
                let want = if x.abs() <= eps {
                    clamped += 1;
                    f64::from(sign) / f64::from(eps)
                } else {
                    free += 1;
                    1.0 / f64::from(x)
                };
                assert_eq!(i, want as f32, "{x}");
            }
        }
        assert!(clamped > 1000 && free > 1000, "{clamped} {free}");
    }
}
