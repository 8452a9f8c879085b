//! Ray–primitive tests: a watertight triangle test and a numerically careful sphere test.

use glam::{Vec3A, Vec4};
use wide::{f32x8, i32x8, CmpEq, CmpGe, CmpLt};

use crate::real::{Lanes, Real, Vector};

/// Per-ray data of the watertight triangle test (Woop, Benthin and Wald, "Watertight
/// Ray/Triangle Intersection", JCGT 2013): the axis permutation and shear that map the ray
/// to +z. Written by hand because obvhs's Möller–Trumbore test is not watertight. Generic
/// over the vector type: `Vec3A` for rendering, `DVec3` for the f64 reference.
#[derive(Clone, Copy, Debug)]
pub struct RayShear<R, V> {
    origin: V,
    /// Rows of the shear: `(p . mx, p . my)` are a point's 2-D coordinates in the ray's
    /// frame and `p . mz` its scaled distance. Dot products with unit-axis rows compute
    /// exactly `p[kx] - sx p[kz]` etc. of the paper, without indexing by a runtime axis.
    m: [V; 3],
    /// The permuted axes `kx, ky, kz` and shear factors `sx, sy, sz` of the paper.
    k: [usize; 3],
    s: [R; 3],
}

impl<R: Real, V: Vector<R>> RayShear<R, V> {
    /// Prepares a ray; `dir` need not be unit (t is then in units of `|dir|`), but non-zero.
    #[inline]
    #[must_use]
    pub fn new(origin: V, dir: V) -> Self {
        let [kx, ky, kz] = permutation(dir.to_array());
        let dz = dir[kz];
        let (sx, sy, sz) = (dir[kx] / dz, dir[ky] / dz, R::one() / dz);
        let row = |k: usize, a: R, scale_z: R| {
            let mut r = [R::zero(); 3];
            r[k] = a;
            r[kz] = scale_z;
            V::of(r.map(R::wide))
        };
        RayShear {
            origin,
            m: [
                row(kx, R::one(), -sx),
                row(ky, R::one(), -sy),
                row(kz, sz, sz),
            ],
            k: [kx, ky, kz],
            s: [sx, sy, sz],
        }
    }

    /// Intersects triangle `v` with the ray: the hit distance `t` in `(0, tmax)` and the
    /// barycentrics `(b1, b2)` of `v[1]` and `v[2]`. Edges and vertices shared by two
    /// triangles are hit by exactly one or both, never neither; zero-area triangles never.
    #[inline(always)]
    #[must_use]
    pub fn triangle(&self, v: &[V; 3], tmax: R) -> Option<(R, R, R)> {
        let zero = R::zero();
        let [mx, my, mz] = self.m;
        let a = v[0] - self.origin;
        let b = v[1] - self.origin;
        let c = v[2] - self.origin;
        let (ax, ay) = (a.dot(mx), a.dot(my));
        let (bx, by) = (b.dot(mx), b.dot(my));
        let (cx, cy) = (c.dot(mx), c.dot(my));
        let mut u = cx * by - cy * bx;
        let mut v_ = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == zero || v_ == zero || w == zero {
            // On an edge: decide in f64, where products of f32 values are exact.
            let d = |p: R, q: R, r: R, s: R| R::of(p.wide() * q.wide() - r.wide() * s.wide());
            u = d(cx, by, cy, bx);
            v_ = d(ax, cy, ay, cx);
            w = d(bx, ay, by, ax);
        }
        if (u < zero || v_ < zero || w < zero) && (u > zero || v_ > zero || w > zero) {
            return None;
        }
        let det = u + v_ + w;
        if det == zero {
            return None;
        }
        let (az, bz, cz) = (a.dot(mz), b.dot(mz), c.dot(mz));
        let t_scaled = u * az + v_ * bz + w * cz;
        if !t_scaled.is_finite() {
            // A huge triangle far away: the scaled distance overflows; finish in f64.
            let wd = |x: R| x.wide();
            let t = (wd(u) * wd(az) + wd(v_) * wd(bz) + wd(w) * wd(cz)) / wd(det);
            return (t > 0.0 && t < wd(tmax)).then(|| (R::of(t), v_ / det, w / det));
        }
        let limit = tmax * det;
        let inside = if det > zero {
            t_scaled > zero && t_scaled < limit
        } else {
            t_scaled < zero && t_scaled > limit
        };
        if !inside {
            return None;
        }
        let inv = R::one() / det;
        Some((t_scaled * inv, v_ * inv, w * inv))
    }
}

/// The axes `kx, ky, kz` of the watertight test for direction `dir`: `kz` its largest
/// component's, `kx, ky` the others, swapped when `dir[kz] < 0` to keep the winding.
#[inline(always)]
fn permutation<R: Real>(dir: [R; 3]) -> [usize; 3] {
    let [ax, ay, az] = dir.map(R::abs);
    let kz = if ax >= ay && ax >= az {
        0
    } else if ay >= az {
        1
    } else {
        2
    };
    let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
    if dir[kz] < R::zero() {
        [ky, kx, kz]
    } else {
        [kx, ky, kz]
    }
}

/// [`RayShear::triangle`] of a ray without its shear at hand: the rare edge case of the
/// eight-ray tests, kept out of line.
#[cold]
#[inline(never)]
pub fn one_triangle(
    origin: Vec3A,
    dir: Vec3A,
    v: &[Vec3A; 3],
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    RayShear::new(origin, dir).triangle(v, tmax)
}

/// Four triangles by coordinate, one per SIMD lane: `c[3 * corner + axis]`.
pub type Triangles4 = [Vec4; 9];

impl RayShear<f32, Vec3A> {
    /// [`RayShear::triangle`] on the `active` lanes (bit per lane) of four triangles: the
    /// nearest hit `(lane, t, b1, b2)` with `t` in `(0, tmax)`. Bit for bit the result of
    /// testing the lanes one after another, each against the best distance so far: the
    /// same operations in the same order, four lanes at once; lanes on an edge or with an
    /// overflowing distance take the one-triangle path.
    #[inline(always)]
    #[must_use]
    pub fn triangles4(
        &self,
        c: &Triangles4,
        active: u32,
        tmax: f32,
    ) -> Option<(usize, f32, f32, f32)> {
        let [kx, ky, kz] = self.k;
        let [ox, oy, oz] = [kx, ky, kz].map(|k| Vec4::splat(self.origin[k]));
        let rel = |j: usize| (c[3 * j + kx] - ox, c[3 * j + ky] - oy, c[3 * j + kz] - oz);
        triangles4(rel, self.s, c, active, tmax, |v, tmax| {
            self.triangle(v, tmax)
        })
    }
}

/// [`RayShear::triangles4`] of the ray with shear `s`, whose corners relative to its origin
/// on its axes `kx, ky, kz` are `rel(corner)`; `one(corners, tmax)` is its one-triangle test.
#[inline(always)]
fn triangles4(
    rel: impl Fn(usize) -> (Vec4, Vec4, Vec4),
    s: [f32; 3],
    c: &Triangles4,
    active: u32,
    tmax: f32,
    one: impl Fn(&[Vec3A; 3], f32) -> Option<(f32, f32, f32)>,
) -> Option<(usize, f32, f32, f32)> {
    let e = lanewise(rel, s.map(Vec4::splat), Vec4::splat(tmax), active)?;
    let (v, w, det, t_scaled) = (e.v, e.w, e.det, e.t_scaled);
    let special = Vec4::bits(e.special) & active;
    let mut candidates = (Vec4::bits(e.hit) & active) | special;
    let mut best = None;
    let mut tmax = tmax;
    while candidates != 0 {
        let lane = candidates.trailing_zeros() as usize;
        candidates &= candidates - 1;
        let found = if special & (1 << lane) != 0 {
            let k = |j: usize| c[j].as_ref()[lane];
            let at = |j: usize| Vec3A::new(k(3 * j), k(3 * j + 1), k(3 * j + 2));
            one(&[at(0), at(1), at(2)], tmax)
        } else {
            // Lanes by address, not glam's `Index` (a jump table).
            let (ts, d) = (t_scaled.as_ref()[lane], det.as_ref()[lane]);
            let limit = tmax * d;
            let inside = if d > 0.0 {
                ts > 0.0 && ts < limit
            } else {
                ts < 0.0 && ts > limit
            };
            inside.then(|| {
                let inv = 1.0 / d;
                (ts * inv, v.as_ref()[lane] * inv, w.as_ref()[lane] * inv)
            })
        };
        if let Some((t, b1, b2)) = found {
            tmax = t;
            best = Some((lane, t, b1, b2));
        }
    }
    best
}

/// The watertight test's arithmetic lane by lane, shared by four triangles against one
/// ray ([`RayShear::triangles4`]) and one triangle against eight rays
/// ([`RayShear8::triangle`]).
struct Lanewise<L: Lanes<f32>> {
    /// The scaled barycentrics of corners 1 and 2, their sum with corner 0's, and the
    /// scaled distance: `t = t_scaled / det`, `b1 = v / det`, `b2 = w / det`.
    v: L,
    w: L,
    det: L,
    t_scaled: L,
    /// Inside the triangle, at a distance in `(0, tmax)`.
    hit: L::Mask,
    /// On an edge, or with an overflowing distance: for the one-triangle test.
    special: L::Mask,
}

/// [`Lanewise`] from each lane's corners `rel(j)` (corner `j` minus the ray's origin, on
/// the axes `kx, ky, kz`), shear `s` and best distance `tmax`: the operations of
/// [`RayShear::triangle`] in the same order, so each lane's numbers are the same. `None`
/// when every lane of `active` (bit per lane) is strictly outside its triangle, off its
/// edges (no hit, and nothing for the one-triangle test).
#[inline(always)]
fn lanewise<L: Lanes<f32>>(
    rel: impl Fn(usize) -> (L, L, L),
    [sx, sy, sz]: [L; 3],
    tmax: L,
    active: u32,
) -> Option<Lanewise<L>> {
    // A corner's 2-D coordinates in the ray's frame and its scaled distance; the products
    // by the shear rows' zeros and ones in `triangle` are exact, so these are the same.
    let corners = [rel(0), rel(1), rel(2)];
    let flat = |j: usize| {
        let (x, y, z) = corners[j];
        (x - sx * z, y - sy * z)
    };
    let (ax, ay) = flat(0);
    let (bx, by) = flat(1);
    let (cx, cy) = flat(2);
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = L::splat(0.0);
    let on_edge = Lanes::eq(u, zero) | Lanes::eq(v, zero) | Lanes::eq(w, zero);
    let outside = (zero.gt(u) | zero.gt(v) | zero.gt(w)) & (u.gt(zero) | v.gt(zero) | w.gt(zero));
    // Most triangles of a leaf miss all of a group's rays: the distance is not needed.
    if L::bits(!outside | on_edge) & active == 0 {
        return None;
    }
    let [az, bz, cz] = corners.map(|(_, _, z)| z * sz);
    let det = u + v + w;
    let t_scaled = u * az + v * bz + w * cz;
    let limit = tmax * det;
    let inside = (det.gt(zero) & t_scaled.gt(zero) & limit.gt(t_scaled))
        | (zero.gt(det) & zero.gt(t_scaled) & t_scaled.gt(limit));
    Some(Lanewise {
        v,
        w,
        det,
        t_scaled,
        hit: inside & !outside,
        special: on_edge | !t_scaled.finite(),
    })
}

/// Eight rays' [`RayShear`]s, one per lane of `wide`'s `f32x8`, for rays with the same
/// axis permutation (as neighbouring camera rays have): one triangle against eight rays.
#[derive(Clone, Copy, Debug)]
pub struct RayShear8 {
    /// The origins on the axes `kx, ky, kz`.
    o: [f32x8; 3],
    /// `sx, sy, sz` per lane.
    s: [f32x8; 3],
    k: [usize; 3],
    /// Every origin is `+0.0` on every axis (camera rays from the eye, which the leaves
    /// are relative to): a corner minus the origin is the corner itself, bit for bit.
    at_zero: bool,
    /// `k` and `at_zero` as one number for [`RayShear8::fixed`]: `2 kz`, plus 1 if `kx, ky`
    /// are swapped, plus 6 unless `at_zero`.
    variant: u8,
}

/// What [`RayShear8::triangle`] found, lane by lane.
pub struct Hits8 {
    /// Lanes that hit, all bits set (for `blend`).
    pub mask: f32x8,
    /// The same lanes as bits.
    pub lanes: u32,
    /// Distance, meaningful in the lanes hit.
    pub t: f32x8,
    /// Barycentrics of corners 1 and 2, meaningful in the lanes hit.
    pub b1: f32x8,
    /// See `b1`.
    pub b2: f32x8,
    /// Lanes on an edge or with an overflowing distance: left to [`RayShear::triangle`].
    pub one_by_one: u32,
}

/// Work on a group of rays compiled for its [`RayShear8`]'s axes `KX, KY, KZ` and for
/// whether its origins are all `+0.0` (`AT_ZERO`), so that the corners are read at fixed
/// offsets and not shifted when they need not be ([`RayShear8::fixed`]).
pub trait Fixed {
    /// What the work returns.
    type Out;
    /// Does the work for `group`, whose axes and origins the parameters are.
    fn run<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
        self,
        group: &RayShear8,
    ) -> Self::Out;
}

impl RayShear8 {
    /// The shears of up to eight rays `(origin, dir)` as lanes (lanes past the last ray
    /// repeat it), or `None` unless they share their axis permutation. Each lane holds
    /// what [`RayShear::new`] computes for its ray.
    #[must_use]
    pub fn new(rays: &[(Vec3A, Vec3A)]) -> Option<RayShear8> {
        let last = rays.len() - 1;
        let rays: [(Vec3A, Vec3A); 8] = match rays.try_into() {
            Ok(all) => all,
            Err(_) => std::array::from_fn(|l| rays[l.min(last)]),
        };
        // A ray is one row `[origin, 0, dir, 0]`; its columns are the lanes.
        let row =
            |r: &(Vec3A, Vec3A)| -> f32x8 { bytemuck::cast([r.0.extend(0.0), r.1.extend(0.0)]) };
        let [ox, oy, oz, _, dx, dy, dz, _] = f32x8::transpose(rays.each_ref().map(row));
        let d = [dx, dy, dz];
        // `permutation` lane by lane: its comparisons, and the signs, as bits.
        let [ax, ay, az] = d.map(f32x8::abs);
        let tests = [
            (ax.cmp_ge(ay) & ax.cmp_ge(az)).move_mask(),
            ay.cmp_ge(az).move_mask(),
            d[0].cmp_lt(f32x8::ZERO).move_mask(),
            d[1].cmp_lt(f32x8::ZERO).move_mask(),
            d[2].cmp_lt(f32x8::ZERO).move_mask(),
        ];
        let k = permutation(rays[0].1.to_array());
        // Lane 0 decides `k`; the others must agree on every test that decides it.
        let same = |bits: i32| bits == 0 || bits == 0xff;
        let kz_agrees = same(tests[0]) && (tests[0] != 0 || same(tests[1]));
        if !kz_agrees || !same(tests[2 + k[2]]) {
            return None;
        }
        let bits = |v: f32x8| -> i32x8 { bytemuck::cast(v) };
        let at_zero = (bits(ox) | bits(oy) | bits(oz))
            .cmp_eq(i32x8::ZERO)
            .move_mask()
            == 0xff;
        let o = [ox, oy, oz];
        let o = k.map(|axis| o[axis]);
        let d = k.map(|axis| d[axis]);
        let swapped = k[0] != (k[2] + 1) % 3;
        Some(RayShear8 {
            o,
            s: [d[0] / d[2], d[1] / d[2], f32x8::ONE / d[2]],
            k,
            at_zero,
            variant: (2 * k[2] + usize::from(swapped) + 6 * usize::from(!at_zero)) as u8,
        })
    }

    /// `work.run` with this group's axes and origins as parameters.
    #[inline(always)]
    pub fn fixed<F: Fixed>(&self, work: F) -> F::Out {
        // One jump table (the variants in the order of `variant`).
        match self.variant {
            0 => work.run::<1, 2, 0, true>(self),
            1 => work.run::<2, 1, 0, true>(self),
            2 => work.run::<2, 0, 1, true>(self),
            3 => work.run::<0, 2, 1, true>(self),
            4 => work.run::<0, 1, 2, true>(self),
            5 => work.run::<1, 0, 2, true>(self),
            6 => work.run::<1, 2, 0, false>(self),
            7 => work.run::<2, 1, 0, false>(self),
            8 => work.run::<2, 0, 1, false>(self),
            9 => work.run::<0, 2, 1, false>(self),
            10 => work.run::<0, 1, 2, false>(self),
            11 => work.run::<1, 0, 2, false>(self),
            _ => unreachable!("variant {} of axes {:?}", self.variant, self.k),
        }
    }

    /// [`RayShear::triangles4`] for the ray in lane `l`, whose origin and direction are
    /// `ray` (for the rare one-triangle test); `KX, KY, KZ, AT_ZERO` as in [`Fixed`].
    #[inline(always)]
    #[must_use]
    pub fn triangles4<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
        &self,
        l: usize,
        (origin, dir): (Vec3A, Vec3A),
        c: &Triangles4,
        active: u32,
        tmax: f32,
    ) -> Option<(usize, f32, f32, f32)> {
        debug_assert!(self.k == [KX, KY, KZ] && (self.at_zero || !AT_ZERO));
        let [ox, oy, oz] = self.o.map(|v| Vec4::splat(v.as_array_ref()[l]));
        let s = self.s.map(|v| v.as_array_ref()[l]);
        let rel = |j: usize| {
            let [x, y, z] = [c[3 * j + KX], c[3 * j + KY], c[3 * j + KZ]];
            if AT_ZERO {
                (x, y, z)
            } else {
                (x - ox, y - oy, z - oz)
            }
        };
        triangles4(rel, s, c, active, tmax, |v, tmax| {
            one_triangle(origin, dir, v, tmax)
        })
    }

    /// [`RayShear::triangle`] of lane `lane` of the four triangles `c` against the `active`
    /// rays (lanes with all bits set), each against its own `tmax`; `KX, KY, KZ, AT_ZERO`
    /// as in [`Fixed`]. Bit for bit what each ray's own test gives (the same operations in
    /// the same order as [`RayShear::triangles4`]), but for the rays it leaves to that test
    /// (`one_by_one`).
    #[inline(always)]
    #[must_use]
    pub fn triangle<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
        &self,
        c: &Triangles4,
        lane: usize,
        tmax: f32x8,
        active: f32x8,
    ) -> Hits8 {
        debug_assert!(self.k == [KX, KY, KZ] && (self.at_zero || !AT_ZERO));
        let [ox, oy, oz] = self.o;
        let at = |j: usize| f32x8::splat(c[j].as_ref()[lane]);
        let rel = |j: usize| {
            let [x, y, z] = [at(3 * j + KX), at(3 * j + KY), at(3 * j + KZ)];
            if AT_ZERO {
                (x, y, z)
            } else {
                (x - ox, y - oy, z - oz)
            }
        };
        let zero = f32x8::ZERO;
        let Some(e) = lanewise(rel, self.s, tmax, f32x8::bits(active)) else {
            return Hits8 {
                mask: zero,
                lanes: 0,
                t: zero,
                b1: zero,
                b2: zero,
                one_by_one: 0,
            };
        };
        let mask = e.hit & !e.special & active;
        let lanes = f32x8::bits(mask);
        let one_by_one = f32x8::bits(e.special & active);
        if lanes == 0 {
            return Hits8 {
                mask,
                lanes,
                t: zero,
                b1: zero,
                b2: zero,
                one_by_one,
            };
        }
        let inv = f32x8::ONE / e.det;
        Hits8 {
            mask,
            lanes,
            t: e.t_scaled * inv,
            b1: e.v * inv,
            b2: e.w * inv,
            one_by_one,
        }
    }
}

/// The nearest `t` in `(0, tmax)` where the ray `origin + t dir` (`dir` unit) meets the
/// sphere. Uses the discriminant form of Haines et al., "Precision Improvements for
/// Ray/Sphere Intersection" (Ray Tracing Gems, 2019), which stays accurate far away.
#[inline(always)]
#[must_use]
pub fn sphere<R: Real, V: Vector<R>>(
    origin: V,
    dir: V,
    center: V,
    radius: R,
    tmax: R,
) -> Option<R> {
    let zero = R::zero();
    let f = origin - center;
    let b = -f.dot(dir);
    let perp = f + dir * b;
    let r2 = radius * radius;
    let disc = r2 - perp.dot(perp);
    if disc < zero {
        return None;
    }
    let q = b + disc.sqrt().copysign(b);
    if q == zero {
        return None;
    }
    let c = f.dot(f) - r2;
    let (x, y) = (c / q, q);
    let (t0, t1) = if x <= y { (x, y) } else { (y, x) };
    [t0, t1].into_iter().find(|&t| t > zero && t < tmax)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn shared_edge_is_hit_by_one_of_two_triangles() {
        // Two triangles sharing the diagonal of the unit square in z = 0; rays along the
        // diagonal from above must hit at least one of them.
        let t1 = [
            Vec3A::new(0.0, 0.0, 0.0),
            Vec3A::new(1.0, 0.0, 0.0),
            Vec3A::new(1.0, 1.0, 0.0),
        ];
        let t2 = [
            Vec3A::new(0.0, 0.0, 0.0),
            Vec3A::new(1.0, 1.0, 0.0),
            Vec3A::new(0.0, 1.0, 0.0),
        ];
        for i in 1..1000 {
            let x = i as f32 / 1000.0;
            let r = RayShear::new(Vec3A::new(x, x, 1.0), Vec3A::new(0.0, 0.0, -1.0));
            let hits = r.triangle(&t1, f32::INFINITY).is_some() as u32
                + r.triangle(&t2, f32::INFINITY).is_some() as u32;
            assert!(hits >= 1, "ray at {x} slipped through the shared edge");
        }
    }

    #[test]
    fn barycentrics_and_distance_match_the_plane() {
        let tri = [
            Vec3A::new(-1.0, -1.0, -3.0),
            Vec3A::new(2.0, -1.0, -3.0),
            Vec3A::new(-1.0, 2.0, -3.0),
        ];
        let dir = Vec3A::new(0.1, 0.2, -1.0).normalize();
        let r = RayShear::new(Vec3A::ZERO, dir);
        let (t, b1, b2) = r.triangle(&tri, f32::INFINITY).unwrap();
        let p = dir * t;
        let q = tri[0] * (1.0 - b1 - b2) + tri[1] * b1 + tri[2] * b2;
        assert!((p - q).length() < 1e-5, "{p} vs {q}");
        assert!((p.z + 3.0).abs() < 1e-5);
    }

    #[test]
    fn degenerate_triangles_are_never_hit() {
        let collinear = [
            Vec3A::new(0.0, 0.0, -1.0),
            Vec3A::new(1.0, 1.0, -1.0),
            Vec3A::new(2.0, 2.0, -1.0),
        ];
        let point = [Vec3A::new(0.5, 0.5, -1.0); 3];
        let r = RayShear::new(Vec3A::ZERO, Vec3A::new(0.5, 0.5, -1.0));
        assert!(r.triangle(&collinear, f32::INFINITY).is_none());
        assert!(r.triangle(&point, f32::INFINITY).is_none());
    }

    /// Floats in `[-1, 1)` from `seed` (a linear congruential generator).
    fn uniform(mut seed: u64) -> impl FnMut() -> f32 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        }
    }

    /// Four triangles, and the same as a block of lanes. Small integer-ish corners make
    /// shared edges, vertex hits and ties common. `turn` maps each corner.
    fn random_block(
        rnd: &mut impl FnMut() -> f32,
        turn: impl Fn(Vec3A) -> Vec3A,
    ) -> ([[Vec3A; 3]; 4], Triangles4) {
        let mut corner = || {
            turn(Vec3A::new(
                (rnd() * 3.0).round(),
                (rnd() * 3.0).round(),
                -2.0 - (rnd() * 2.0).round(),
            ))
        };
        let tris: [[Vec3A; 3]; 4] = std::array::from_fn(|_| [corner(), corner(), corner()]);
        let mut c = [Vec4::ZERO; 9];
        for (lane, t) in tris.iter().enumerate() {
            for j in 0..3 {
                for axis in 0..3 {
                    c[3 * j + axis][lane] = t[j][axis];
                }
            }
        }
        (tris, c)
    }

    #[test]
    fn four_lanes_give_the_sequential_result_bit_for_bit() {
        let mut rnd = uniform(7);
        let mut hits = 0;
        for case in 0..20_000 {
            let (tris, c) = random_block(&mut rnd, |v| v);
            let origin =
                Vec3A::new(rnd(), rnd(), 1.0 + rnd()) * if case % 2 == 0 { 0.0 } else { 1.0 };
            // Half the rays aim exactly at a corner.
            let target = if case % 4 < 2 {
                tris[case % 4][case % 3]
            } else {
                Vec3A::new(rnd() * 3.0, rnd() * 3.0, -3.0)
            };
            let dir = target - origin;
            let r = RayShear::new(origin, dir);
            let active = (case as u32 * 7) % 16;
            let tmax = if case % 5 == 0 { 3.0 } else { f32::INFINITY };
            let mut expect = None;
            let mut t_best = tmax;
            for (lane, t) in tris.iter().enumerate() {
                if active & (1 << lane) != 0 {
                    if let Some((t, b1, b2)) = r.triangle(t, t_best) {
                        t_best = t;
                        expect = Some((lane, t, b1, b2));
                    }
                }
            }
            let got = r.triangles4(&c, active, tmax);
            let bits = |h: Option<(usize, f32, f32, f32)>| {
                h.map(|(l, t, b1, b2)| (l, t.to_bits(), b1.to_bits(), b2.to_bits()))
            };
            assert_eq!(bits(got), bits(expect), "case {case}");
            hits += u32::from(got.is_some());
        }
        assert!(hits > 3000, "only {hits} hits");
    }

    /// [`RayShear8::triangle`] of lane `lane` of `c`, through [`RayShear8::fixed`], which
    /// must pass the group's own axes and origin.
    struct Wide<'a> {
        c: &'a Triangles4,
        lane: usize,
        tmax: f32x8,
        active: f32x8,
    }

    impl Fixed for Wide<'_> {
        type Out = Hits8;
        fn run<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
            self,
            group: &RayShear8,
        ) -> Hits8 {
            assert_eq!((group.k, group.at_zero), ([KX, KY, KZ], AT_ZERO));
            group.triangle::<KX, KY, KZ, AT_ZERO>(self.c, self.lane, self.tmax, self.active)
        }
    }

    /// [`RayShear8::triangles4`] of ray `l` against `c`, through [`RayShear8::fixed`], as
    /// `Wide`.
    struct View<'a> {
        l: usize,
        ray: (Vec3A, Vec3A),
        c: &'a Triangles4,
        tmax: f32,
    }

    impl Fixed for View<'_> {
        type Out = Option<(usize, f32, f32, f32)>;
        fn run<const KX: usize, const KY: usize, const KZ: usize, const AT_ZERO: bool>(
            self,
            group: &RayShear8,
        ) -> Self::Out {
            assert_eq!((group.k, group.at_zero), ([KX, KY, KZ], AT_ZERO));
            group.triangles4::<KX, KY, KZ, AT_ZERO>(self.l, self.ray, self.c, 0b1111, self.tmax)
        }
    }

    /// Eight rays against four triangles: each lane of [`RayShear8::triangle`] (and of its
    /// one-ray view, `triangles4`) is bit for bit that ray's own test; lanes it leaves to
    /// the one-ray test are exactly those on an edge; mixed axis permutations give `None`.
    /// Rays from `+0.0` (as camera rays from the eye) take the path without the shift by
    /// the origin, rays from `-0.0` not.
    #[test]
    fn eight_rays_give_each_rays_result_bit_for_bit() {
        let mut rnd = uniform(11);
        let bits = |h: Option<(f32, f32, f32)>| h.map(|(t, b1, b2)| [t, b1, b2].map(f32::to_bits));
        let (mut hits, mut edges, mut mixed, mut at_zero) = (0, 0, 0, 0);
        let mut variants = 0u32;
        for case in 0..4_000 {
            // The scene mirrored in z (`0 - z` keeps `+0.0`) and its axes rotated, so
            // that groups of every axis permutation occur.
            let turn = move |v: Vec3A| {
                let v = if case / 8 % 2 == 0 {
                    v
                } else {
                    Vec3A::new(v.x, v.y, 0.0 - v.z)
                };
                match case / 16 % 3 {
                    0 => v,
                    1 => Vec3A::new(v.z, v.x, v.y),
                    _ => Vec3A::new(v.y, v.z, v.x),
                }
            };
            let (tris, c) = random_block(&mut rnd, turn);
            let shared = match case % 8 {
                0 | 2 => Vec3A::ZERO,
                4 => Vec3A::new(-0.0, 0.0, -0.0),
                _ => turn(Vec3A::new(rnd(), rnd(), 1.0 + rnd())),
            };
            let n = 1 + case % 8;
            let rays: Vec<(Vec3A, Vec3A)> = (0..n)
                .map(|l| {
                    let origin = if case % 2 == 0 {
                        shared
                    } else {
                        turn(Vec3A::new(rnd(), rnd(), 1.0 + rnd()))
                    };
                    // Some rays aim exactly at a corner; every tenth case has one ray
                    // along x, so its permutation differs.
                    let target = if (case + l) % 3 == 0 {
                        tris[l % 4][l % 3]
                    } else {
                        turn(Vec3A::new(rnd() * 3.0, rnd() * 3.0, -3.0))
                    };
                    let dir = if case % 10 == 9 && l == n - 1 && n > 1 {
                        turn(Vec3A::new(1.0, 0.1, 0.2))
                    } else {
                        target - origin
                    };
                    (origin, dir)
                })
                .collect();
            let shears: Vec<RayShear<f32, Vec3A>> =
                rays.iter().map(|&(o, d)| RayShear::new(o, d)).collect();
            let Some(wide) = RayShear8::new(&rays) else {
                assert!(shears.iter().any(|s| s.k != shears[0].k), "case {case}");
                mixed += 1;
                continue;
            };
            assert!(shears.iter().all(|s| s.k == shears[0].k), "case {case}");
            let zero = |o: Vec3A| o.to_array().map(f32::to_bits) == [0; 3];
            assert_eq!(wide.at_zero, rays.iter().all(|r| zero(r.0)), "case {case}");
            at_zero += u32::from(wide.at_zero);
            assert_eq!(wide.k, shears[0].k, "case {case}");
            variants |= 1 << wide.variant;
            let tmax: [f32; 8] =
                std::array::from_fn(|l| if l % 3 == 0 { 3.0 } else { f32::INFINITY });
            let active_bits = ((case as u32 * 37) % 256) & ((1 << n) - 1);
            let active = f32x8::from(std::array::from_fn::<f32, 8, _>(|l| {
                f32::from_bits(if active_bits & (1 << l) != 0 {
                    u32::MAX
                } else {
                    0
                })
            }));
            for (lane, tri) in tris.iter().enumerate() {
                let got = wide.fixed(Wide {
                    c: &c,
                    lane,
                    tmax: f32x8::from(tmax),
                    active,
                });
                assert_eq!(got.one_by_one & !active_bits, 0);
                assert_eq!(got.lanes & !active_bits, 0);
                for l in 0..n {
                    let expect = shears[l].triangle(tri, tmax[l]);
                    if got.one_by_one & (1 << l) != 0 {
                        edges += 1;
                        continue;
                    }
                    let hit = got.lanes & (1 << l) != 0;
                    let found = hit.then(|| {
                        let at = |v: f32x8| v.as_array_ref()[l];
                        (at(got.t), at(got.b1), at(got.b2))
                    });
                    if active_bits & (1 << l) != 0 {
                        assert_eq!(bits(found), bits(expect), "case {case} lane {lane} ray {l}");
                        hits += u32::from(hit);
                    }
                }
            }
            for (l, ray) in rays.iter().enumerate() {
                let view = wide.fixed(View {
                    l,
                    ray: *ray,
                    c: &c,
                    tmax: tmax[l],
                });
                let own = shears[l].triangles4(&c, 0b1111, tmax[l]);
                let key = |h: Option<(usize, f32, f32, f32)>| {
                    h.map(|(k, t, b1, b2)| (k, [t, b1, b2].map(f32::to_bits)))
                };
                assert_eq!(key(view), key(own), "case {case} ray {l}");
            }
        }
        assert!(
            hits > 1500 && edges > 20 && mixed > 100 && at_zero > 500,
            "{hits} hits, {edges} on edges, {mixed} mixed, {at_zero} from +0"
        );
        assert_eq!(variants, 0xfff, "every axis permutation, from +0 and not");
    }

    #[test]
    fn sphere_from_outside_and_inside() {
        let c = Vec3A::new(0.0, 0.0, -5.0);
        let d = Vec3A::new(0.0, 0.0, -1.0);
        assert_eq!(sphere(Vec3A::ZERO, d, c, 1.0, f32::INFINITY), Some(4.0));
        assert_eq!(sphere(c, d, c, 1.0, f32::INFINITY), Some(1.0));
        assert_eq!(sphere(Vec3A::ZERO, -d, c, 1.0, f32::INFINITY), None);
        // far away, tiny sphere: still found
        let far = Vec3A::new(0.0, 0.0, -1.0e5);
        let t = sphere(Vec3A::ZERO, d, far, 0.01, f32::INFINITY).unwrap();
        assert!((t - (1.0e5 - 0.01)).abs() < 0.01);
    }
}
