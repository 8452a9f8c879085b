//! The primitives in tree order, four to a block of SIMD lanes: each BVH leaf starts a new
//! block, so one four-lane watertight test covers up to four of its triangles.

use glam::{DVec3, Mat4, Vec3A, Vec4};
use rayon::prelude::*;
use wide::f64x4;

use super::intersect::Triangles4;

/// A primitive with its index among the scene's faces or spheres.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// Corners relative to the tree's origin.
    Triangle([Vec3A; 3]),
    /// Centre relative to the tree's origin, and radius.
    Sphere { center: Vec3A, radius: f32 },
}

/// Marks a sphere in [`Leaves`]'s references.
const SPHERE: u32 = 1 << 31;

/// Slots of four lanes: 36 bytes of corners per slot (a sphere keeps its centre in corner 0
/// and its radius in corner 1's x), a 4-byte reference per slot and a sphere bit per lane.
#[derive(Clone, Debug, Default)]
pub struct Leaves {
    blocks: Vec<Triangles4>,
    /// Index among the faces, or `SPHERE |` index among the spheres; unused slots 0.
    refs: Vec<u32>,
    /// Per block, the lanes that hold spheres.
    spheres: Vec<u8>,
    /// Whether any slot holds a sphere.
    any_sphere: bool,
}

impl Leaves {
    /// The leaves `leaves` (each its primitives, in tree order), each from a new block
    /// boundary, filled in parallel (groups of leaves per task): `shape` gives each
    /// primitive's shape, its index among the faces or spheres, and a per-slot value kept
    /// beside it (`T::default()` in unused slots). Returns the leaves, those values and
    /// each leaf's first slot.
    pub fn build<T: Default + Clone + Send>(
        leaves: &[&[u32]],
        shape: impl Fn(u32) -> (Shape, u32, T) + Sync,
    ) -> (Leaves, Vec<T>, Vec<u32>) {
        let slots = |leaf: &[u32]| leaf.len().next_multiple_of(4);
        let mut firsts = Vec::with_capacity(leaves.len());
        let mut total = 0;
        for leaf in leaves {
            firsts.push(total as u32);
            total += slots(leaf);
        }
        let mut all = Leaves {
            blocks: vec![[Vec4::ZERO; 9]; total / 4],
            refs: vec![0; total],
            spheres: vec![0; total / 4],
            any_sphere: false,
        };
        let mut values = vec![T::default(); total];
        // Disjoint parts of the arrays, one per group of leaves.
        const GROUP: usize = 2048;
        let mut parts = Vec::with_capacity(leaves.len().div_ceil(GROUP));
        let (mut blocks, mut refs) = (&mut all.blocks[..], &mut all.refs[..]);
        let (mut spheres, mut rest) = (&mut all.spheres[..], &mut values[..]);
        for group in leaves.chunks(GROUP) {
            let n: usize = group.iter().map(|leaf| slots(leaf)).sum();
            let (b, r, s, v);
            (b, blocks) = std::mem::take(&mut blocks).split_at_mut(n / 4);
            (r, refs) = std::mem::take(&mut refs).split_at_mut(n);
            (s, spheres) = std::mem::take(&mut spheres).split_at_mut(n / 4);
            (v, rest) = std::mem::take(&mut rest).split_at_mut(n);
            parts.push((group, b, r, s, v));
        }
        parts
            .into_par_iter()
            .for_each(|(group, blocks, refs, spheres, values)| {
                let mut first = 0;
                for leaf in group {
                    for (slot, &prim) in (first..).zip(leaf.iter()) {
                        let (block, lane) = (slot / 4, slot % 4);
                        let (shape, index, value) = shape(prim);
                        let (corners, r) = match shape {
                            Shape::Triangle(v) => (v, index),
                            Shape::Sphere { center, radius } => {
                                spheres[block] |= 1 << lane;
                                ([center, Vec3A::splat(radius), Vec3A::ZERO], SPHERE | index)
                            }
                        };
                        for (j, v) in corners.iter().enumerate() {
                            for axis in 0..3 {
                                blocks[block][3 * j + axis][lane] = v[axis];
                            }
                        }
                        (refs[slot], values[slot]) = (r, value);
                    }
                    first += slots(leaf);
                }
            });
        all.any_sphere = all.spheres.iter().any(|&s| s != 0);
        (all, values, firsts)
    }

    /// Rewrites the corners of every used slot in place, in parallel (groups of leaves per
    /// task): `leaves` each leaf's first slot and primitive count, in slot order (as
    /// [`Leaves::build`] returned them), and `shape` the new shape of a reference
    /// ([`Leaves::refs`]), which must be of the same kind. The references and the layout are
    /// kept; each block is written whole (its unused lanes zero, as built). Returns each
    /// leaf's box, least and greatest corner of its primitives' boxes.
    pub fn reshape(
        &mut self,
        leaves: &[(u32, u32)],
        shape: impl Fn(u32) -> Shape + Sync,
    ) -> Vec<[Vec3A; 2]> {
        const GROUP: usize = 2048;
        let mut boxes = vec![[Vec3A::MAX, Vec3A::MIN]; leaves.len()];
        let mut parts = Vec::with_capacity(leaves.len().div_ceil(GROUP));
        let (mut blocks, mut rest) = (&mut self.blocks[..], &mut boxes[..]);
        let mut start = 0;
        for group in leaves.chunks(GROUP) {
            let last = group.last().expect("non-empty");
            let end = (last.0 + last.1).next_multiple_of(4) as usize / 4;
            let (b, r);
            (b, blocks) = std::mem::take(&mut blocks).split_at_mut(end - start);
            (r, rest) = std::mem::take(&mut rest).split_at_mut(group.len());
            parts.push((group, b, r, start));
            start = end;
        }
        let refs = &self.refs;
        parts
            .into_par_iter()
            .for_each(|(group, blocks, boxes, base)| {
                for (&(first, count), bounds) in group.iter().zip(boxes) {
                    let (first, end) = (first as usize, (first + count) as usize);
                    let [mut lo, mut hi] = *bounds;
                    for b in first / 4..end.div_ceil(4) {
                        // The block's lanes, unused ones zero (as built), written whole.
                        let mut lanes = [[Vec3A::ZERO; 3]; 4];
                        for (lane, &r) in lanes.iter_mut().zip(&refs[4 * b..end.min(4 * b + 4)]) {
                            let (corners, l, h) = match shape(r) {
                                Shape::Triangle(v) => {
                                    (v, v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]))
                                }
                                Shape::Sphere { center, radius } => (
                                    [center, Vec3A::splat(radius), Vec3A::ZERO],
                                    center - radius,
                                    center + radius,
                                ),
                            };
                            *lane = corners;
                            (lo, hi) = (lo.min(l), hi.max(h));
                        }
                        blocks[b - base] = transposed(&lanes);
                    }
                    *bounds = [lo, hi];
                }
            });
        boxes
    }

    /// The primitive in `slot` and its index among the faces or spheres.
    #[inline(always)]
    #[must_use]
    pub fn get(&self, slot: usize) -> (Shape, u32) {
        let (c, lane, r) = (&self.blocks[slot / 4], slot % 4, self.refs[slot]);
        let k = |j: usize| c[j].as_ref()[lane];
        let at = |j: usize| Vec3A::new(k(3 * j), k(3 * j + 1), k(3 * j + 2));
        if r & SPHERE == 0 {
            (Shape::Triangle([at(0), at(1), at(2)]), r)
        } else {
            let radius = at(1).x;
            (
                Shape::Sphere {
                    center: at(0),
                    radius,
                },
                r & !SPHERE,
            )
        }
    }

    /// The references of `slots`: each an index among the faces, or `SPHERE |` an index
    /// among the spheres (read with [`Leaves::unpack`]).
    #[must_use]
    pub fn refs(&self, slots: std::ops::Range<usize>) -> &[u32] {
        &self.refs[slots]
    }

    /// A reference of [`Leaves::refs`]: `Ok(face)` or `Err(sphere)`.
    pub fn unpack(r: u32) -> Result<u32, u32> {
        if r & SPHERE == 0 {
            Ok(r)
        } else {
            Err(r & !SPHERE)
        }
    }

    /// The corners of the triangle in `slot`, widened to f64; `None` for a sphere.
    #[inline(always)]
    #[must_use]
    pub fn corners_wide(&self, slot: usize) -> Option<[DVec3; 3]> {
        let (c, lane) = (&self.blocks[slot / 4], slot % 4);
        let at = |j: usize| {
            let k = |axis: usize| f64::from(c[3 * j + axis].as_ref()[lane]);
            DVec3::new(k(0), k(1), k(2))
        };
        // The block's sphere bits, not the slot's reference: the traversal has just read
        // them (a cache miss fewer per hit in depth shading).
        (self.spheres[slot / 4] >> lane & 1 == 0).then(|| [at(0), at(1), at(2)])
    }

    /// [`Leaves::corners_wide`] of four slots at once: coordinate `axis` of corner `j` of
    /// slot `slots[l]` in lane `l` of `[j][axis]`, and the lanes whose slot holds a sphere
    /// (bit per lane; such a lane's corners are the sphere's slot values).
    #[inline(always)]
    #[must_use]
    pub fn corners_wide4(&self, slots: [usize; 4]) -> ([[f64x4; 3]; 3], u32) {
        let blocks = slots.map(|s| (&self.blocks[s / 4], s % 4));
        // Four f32 lanes widened at once (one conversion of a vector).
        let corners = std::array::from_fn(|j| {
            std::array::from_fn(|axis| {
                let v = Vec4::from_array(blocks.map(|(c, lane)| c[3 * j + axis].as_ref()[lane]));
                f64x4::from(v.to_array().map(f64::from))
            })
        });
        let spheres = match self.any_sphere {
            true => (0..4).fold(0, |m, l| {
                let s = slots[l];
                m | u32::from(self.spheres[s / 4] >> (s % 4) & 1) << l
            }),
            false => 0,
        };
        (corners, spheres)
    }

    /// The blocks covering slots `first..first + count` (`first` a block boundary): each
    /// block's lanes, its triangle lanes and its sphere lanes (bit per lane).
    #[inline(always)]
    pub fn blocks(
        &self,
        first: u32,
        count: u32,
    ) -> impl Iterator<Item = (usize, &Triangles4, u32, u32)> + '_ {
        let (first, end) = (first as usize, (first + count) as usize);
        (first / 4..end.div_ceil(4)).map(move |b| {
            let lanes = (1u32 << (end - 4 * b).min(4)) - 1;
            let spheres = u32::from(self.spheres[b]) & lanes;
            (4 * b, &self.blocks[b], lanes & !spheres, spheres)
        })
    }

    /// Slots, used or not.
    #[must_use]
    pub fn len(&self) -> usize {
        self.refs.len()
    }

    /// Whether there are no primitives.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.refs.is_empty()
    }

    /// Bytes of the slots and blocks.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.blocks.len() * (std::mem::size_of::<Triangles4>() + 1) + self.refs.len() * 4
    }
}

/// A block of four lanes' corners: corner `j`'s x, y and z of the lanes in rows `3 j`,
/// `3 j + 1` and `3 j + 2`.
#[inline(always)]
fn transposed(lanes: &[[Vec3A; 3]; 4]) -> Triangles4 {
    let corner = |j: usize| {
        Mat4::from_cols(
            lanes[0][j].extend(0.0),
            lanes[1][j].extend(0.0),
            lanes[2][j].extend(0.0),
            lanes[3][j].extend(0.0),
        )
        .transpose()
    };
    let [a, b, c] = [corner(0), corner(1), corner(2)];
    [
        a.x_axis, a.y_axis, a.z_axis, b.x_axis, b.y_axis, b.z_axis, c.x_axis, c.y_axis, c.z_axis,
    ]
}
