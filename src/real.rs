//! The float type the shading equations are written over: `f32` for rendering, `f64` for
//! the reference. One generic kernel serves both, so the reference cannot drift from the
//! code it checks.

use std::fmt::Debug;
use std::ops::{Add, BitAnd, BitOr, Div, Index, Mul, Neg, Not, Sub};

use glam::{BVec4, BVec4A, DVec3, DVec4, Vec3, Vec3A, Vec4};
use wide::{f32x8, CmpEq, CmpGe, CmpGt};

/// A float precision: `f32` or `f64`, with its 3-vector type from glam.
pub trait Real: num_traits::Float + Debug + Send + Sync + 'static {
    /// The glam 3-vector of this precision (`Vec3` or `DVec3`).
    type V3: Vector<Self>;
    /// Four lanes of this precision (`Vec4` or `DVec4`).
    type V4: Lanes<Self>;
    /// One lane of this precision: the scalar as [`Lanes`].
    type V1: Lanes<Self>;
    /// Eight lanes of this precision (`wide::f32x8`: one AVX register where the build
    /// enables AVX, else two SSE ones; two `DVec4` for f64).
    type V8: Lanes<Self>;
    /// Whether this is `f32`, the precision of the BVH's leaf data: the renderer's
    /// surfaces then read the leaves' corners and normals instead of the f64 mesh.
    const LEAF_PRECISION: bool;
    /// Converts from f64, rounding to nearest.
    fn of(x: f64) -> Self;
    /// Widens to f64 (exact).
    fn wide(self) -> f64;
}

/// The operations of a glam 3-vector that the kernel needs.
pub trait Vector<R>:
    Copy
    + Debug
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<R, Output = Self>
    + Neg<Output = Self>
    + Index<usize, Output = R>
{
    /// The zero vector.
    const ZERO: Self;
    /// `(x, y, z)`.
    fn new(x: R, y: R, z: R) -> Self;
    /// Dot product.
    fn dot(self, other: Self) -> R;
    /// Euclidean length.
    fn length(self) -> R;
    /// Components as an array.
    fn to_array(self) -> [R; 3];
    /// From an f64 array, rounding each component to nearest.
    fn of(a: [f64; 3]) -> Self;
}

macro_rules! impl_real {
    ($r:ty, $v:ty, $v4:ty, $v8:ty, $m:ty) => {
        impl Real for $r {
            type V3 = $v;
            type V4 = $v4;
            type V1 = One<$r>;
            type V8 = $v8;
            const LEAF_PRECISION: bool = std::mem::size_of::<$r>() == 4;
            #[inline(always)]
            fn of(x: f64) -> Self {
                x as $r
            }
            #[inline(always)]
            fn wide(self) -> f64 {
                self as f64
            }
        }
        impl_vector!($r, $v);
        impl_lanes!($r, $v4, $m);
        impl_one!($r);
    };
}

macro_rules! impl_vector {
    ($r:ty, $v:ty) => {
        impl Vector<$r> for $v {
            const ZERO: Self = <$v>::ZERO;
            #[inline(always)]
            fn new(x: $r, y: $r, z: $r) -> Self {
                <$v>::new(x, y, z)
            }
            #[inline(always)]
            fn dot(self, other: Self) -> $r {
                <$v>::dot(self, other)
            }
            #[inline(always)]
            fn length(self) -> $r {
                <$v>::length(self)
            }
            #[inline(always)]
            fn to_array(self) -> [$r; 3] {
                <$v>::to_array(&self)
            }
            #[inline(always)]
            fn of(a: [f64; 3]) -> Self {
                <$v>::new(a[0] as $r, a[1] as $r, a[2] as $r)
            }
        }
    };
}

/// Values side by side, the lanes that [`crate::shade::Lights`] evaluates lights in: four
/// (glam's `Vec4`, SIMD, for f32; `DVec4` for f64), eight ([`Real::V8`]) or one ([`One`]);
/// at most eight. Every operation is lane by lane and rounds as the scalar one does.
pub trait Lanes<R>:
    Copy
    + Debug
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// One boolean per lane.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// The number of lanes.
    const N: usize;
    /// `x` in every lane.
    fn splat(x: R) -> Self;
    /// Lane `i` is `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> R) -> Self;
    /// Lane `i`, `< N`.
    fn lane(self, i: usize) -> R;
    /// Square root.
    fn sqrt(self) -> Self;
    /// The lesser (either where a lane is NaN).
    fn min(self, other: Self) -> Self;
    /// The greater (either where a lane is NaN).
    fn max(self, other: Self) -> Self;
    /// `self > other` (false for NaN).
    fn gt(self, other: Self) -> Self::Mask;
    /// `self >= other` (false for NaN).
    fn ge(self, other: Self) -> Self::Mask;
    /// `self == other` (false for NaN).
    fn eq(self, other: Self) -> Self::Mask;
    /// Neither infinite nor NaN.
    fn finite(self) -> Self::Mask;
    /// `yes` where `mask`, else `no`.
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self;
    /// Whether every lane of `mask` is set.
    fn all(mask: Self::Mask) -> bool;
    /// Whether some lane of `mask` is set.
    fn any(mask: Self::Mask) -> bool;
    /// The lanes of `mask` as bits, lane `i` bit `i`.
    fn bits(mask: Self::Mask) -> u32;
    /// The sum of the lanes.
    fn sum(self) -> R;
}

macro_rules! impl_lanes {
    ($r:ty, $v:ty, $m:ty) => {
        impl Lanes<$r> for $v {
            type Mask = $m;
            const N: usize = 4;
            #[inline(always)]
            fn splat(x: $r) -> Self {
                <$v>::splat(x)
            }
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> $r) -> Self {
                // Not `std::array::from_fn`: in large callers that stayed a call.
                <$v>::new(f(0), f(1), f(2), f(3))
            }
            #[inline(always)]
            fn lane(self, i: usize) -> $r {
                // By address: glam's `Index` is a jump table over the lanes.
                self.to_array()[i]
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$v>::sqrt(self)
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                <$v>::min(self, other)
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                <$v>::max(self, other)
            }
            #[inline(always)]
            fn gt(self, other: Self) -> $m {
                self.cmpgt(other)
            }
            #[inline(always)]
            fn ge(self, other: Self) -> $m {
                self.cmpge(other)
            }
            #[inline(always)]
            fn eq(self, other: Self) -> $m {
                self.cmpeq(other)
            }
            #[inline(always)]
            fn finite(self) -> $m {
                self.is_finite_mask()
            }
            #[inline(always)]
            fn select(mask: $m, yes: Self, no: Self) -> Self {
                <$v>::select(mask, yes, no)
            }
            #[inline(always)]
            fn all(mask: $m) -> bool {
                mask.all()
            }
            #[inline(always)]
            fn any(mask: $m) -> bool {
                mask.any()
            }
            #[inline(always)]
            fn bits(mask: $m) -> u32 {
                mask.bitmask()
            }
            #[inline(always)]
            fn sum(self) -> $r {
                self.element_sum()
            }
        }
    };
}

/// One value as [`Lanes`]: the scalar code of the lane-wise equations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct One<R>(pub R);

macro_rules! impl_one {
    ($r:ty) => {
        impl Add for One<$r> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                One(self.0 + o.0)
            }
        }
        impl Sub for One<$r> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                One(self.0 - o.0)
            }
        }
        impl Mul for One<$r> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                One(self.0 * o.0)
            }
        }
        impl Div for One<$r> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                One(self.0 / o.0)
            }
        }
        impl Neg for One<$r> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                One(-self.0)
            }
        }
        impl Lanes<$r> for One<$r> {
            type Mask = bool;
            const N: usize = 1;
            #[inline(always)]
            fn splat(x: $r) -> Self {
                One(x)
            }
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> $r) -> Self {
                One(f(0))
            }
            #[inline(always)]
            fn lane(self, _: usize) -> $r {
                self.0
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                One(self.0.sqrt())
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                One(self.0.min(other.0))
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                One(self.0.max(other.0))
            }
            #[inline(always)]
            fn gt(self, other: Self) -> bool {
                self.0 > other.0
            }
            #[inline(always)]
            fn ge(self, other: Self) -> bool {
                self.0 >= other.0
            }
            #[inline(always)]
            fn eq(self, other: Self) -> bool {
                self.0 == other.0
            }
            #[inline(always)]
            fn finite(self) -> bool {
                self.0.is_finite()
            }
            #[inline(always)]
            fn select(mask: bool, yes: Self, no: Self) -> Self {
                if mask {
                    yes
                } else {
                    no
                }
            }
            #[inline(always)]
            fn all(mask: bool) -> bool {
                mask
            }
            #[inline(always)]
            fn any(mask: bool) -> bool {
                mask
            }
            #[inline(always)]
            fn bits(mask: bool) -> u32 {
                u32::from(mask)
            }
            #[inline(always)]
            fn sum(self) -> $r {
                self.0
            }
        }
    };
}

impl_real!(f32, Vec3, Vec4, f32x8, BVec4A);
impl_real!(f64, DVec3, DVec4, Pair<DVec4>, BVec4);
impl_vector!(f32, Vec3A);

/// `wide`'s eight f32 lanes. Its `fast_min` and `fast_max` are SSE's and AVX's `min` and
/// `max`, as glam's `Vec4` (the second operand where a lane is NaN), and the comparisons
/// are ordered, so eight lanes round and compare as four do.
impl Lanes<f32> for f32x8 {
    type Mask = f32x8;
    const N: usize = 8;
    #[inline(always)]
    fn splat(x: f32) -> Self {
        f32x8::splat(x)
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        // Written out, as for four lanes.
        f32x8::new([f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7)])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.as_array_ref()[i]
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32x8::sqrt(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.fast_min(other)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.fast_max(other)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> f32x8 {
        self.cmp_gt(other)
    }
    #[inline(always)]
    fn ge(self, other: Self) -> f32x8 {
        self.cmp_ge(other)
    }
    #[inline(always)]
    fn eq(self, other: Self) -> f32x8 {
        self.cmp_eq(other)
    }
    #[inline(always)]
    fn finite(self) -> f32x8 {
        self.is_finite()
    }
    #[inline(always)]
    fn select(mask: f32x8, yes: Self, no: Self) -> Self {
        mask.blend(yes, no)
    }
    #[inline(always)]
    fn all(mask: f32x8) -> bool {
        mask.all()
    }
    #[inline(always)]
    fn any(mask: f32x8) -> bool {
        mask.any()
    }
    #[inline(always)]
    fn bits(mask: f32x8) -> u32 {
        mask.move_mask() as u32
    }
    #[inline(always)]
    fn sum(self) -> f32 {
        self.reduce_add()
    }
}

/// Two sets of lanes side by side as one: eight f64 lanes from two `DVec4`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair<L>(L, L);

macro_rules! impl_pair_op {
    ($t:ident, $f:ident) => {
        impl<L: $t<Output = L>> $t for Pair<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Pair(self.0.$f(o.0), self.1.$f(o.1))
            }
        }
    };
}
impl_pair_op!(Add, add);
impl_pair_op!(Sub, sub);
impl_pair_op!(Mul, mul);
impl_pair_op!(Div, div);
impl_pair_op!(BitAnd, bitand);
impl_pair_op!(BitOr, bitor);

impl<L: Neg<Output = L>> Neg for Pair<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pair(-self.0, -self.1)
    }
}

impl<L: Not<Output = L>> Not for Pair<L> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Pair(!self.0, !self.1)
    }
}

impl<R: Real, L: Lanes<R>> Lanes<R> for Pair<L> {
    type Mask = Pair<L::Mask>;
    const N: usize = 2 * L::N;
    #[inline(always)]
    fn splat(x: R) -> Self {
        Pair(L::splat(x), L::splat(x))
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> R) -> Self {
        let low = L::from_fn(&mut f);
        Pair(low, L::from_fn(|i| f(i + L::N)))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> R {
        if i < L::N {
            self.0.lane(i)
        } else {
            self.1.lane(i - L::N)
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        Pair(self.0.min(other.0), self.1.min(other.1))
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        Pair(self.0.max(other.0), self.1.max(other.1))
    }
    #[inline(always)]
    fn gt(self, other: Self) -> Self::Mask {
        Pair(self.0.gt(other.0), self.1.gt(other.1))
    }
    #[inline(always)]
    fn ge(self, other: Self) -> Self::Mask {
        Pair(self.0.ge(other.0), self.1.ge(other.1))
    }
    #[inline(always)]
    fn eq(self, other: Self) -> Self::Mask {
        Pair(self.0.eq(other.0), self.1.eq(other.1))
    }
    #[inline(always)]
    fn finite(self) -> Self::Mask {
        Pair(self.0.finite(), self.1.finite())
    }
    #[inline(always)]
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self {
        Pair(
            L::select(mask.0, yes.0, no.0),
            L::select(mask.1, yes.1, no.1),
        )
    }
    #[inline(always)]
    fn all(mask: Self::Mask) -> bool {
        L::all(mask.0) && L::all(mask.1)
    }
    #[inline(always)]
    fn any(mask: Self::Mask) -> bool {
        L::any(mask.0) || L::any(mask.1)
    }
    #[inline(always)]
    fn bits(mask: Self::Mask) -> u32 {
        L::bits(mask.0) | L::bits(mask.1) << L::N
    }
    #[inline(always)]
    fn sum(self) -> R {
        self.0.sum() + self.1.sum()
    }
}
