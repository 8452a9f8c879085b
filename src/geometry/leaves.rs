//! The primitives in tree order, four to a block of SIMD lanes: each BVH leaf starts a new
//! block, so one four-lane watertight test covers up to four of its triangles.

use glam::{DVec3, Vec3A, Vec4};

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
}

impl Leaves {
    /// Appends one leaf's primitives from a new block boundary; returns its first slot.
    pub fn push_leaf(&mut self, prims: impl IntoIterator<Item = (Shape, u32)>) -> u32 {
        let first = self.refs.len();
        for (shape, index) in prims {
            let slot = self.refs.len();
            let (block, lane) = (slot / 4, slot % 4);
            if lane == 0 {
                self.blocks.push([Vec4::ZERO; 9]);
                self.spheres.push(0);
            }
            let (corners, r) = match shape {
                Shape::Triangle(v) => (v, index),
                Shape::Sphere { center, radius } => {
                    self.spheres[block] |= 1 << lane;
                    ([center, Vec3A::splat(radius), Vec3A::ZERO], SPHERE | index)
                }
            };
            for (j, v) in corners.iter().enumerate() {
                for axis in 0..3 {
                    self.blocks[block][3 * j + axis][lane] = v[axis];
                }
            }
            self.refs.push(r);
        }
        self.refs.resize(self.refs.len().next_multiple_of(4), 0);
        first as u32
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
