//! Conversions between four f32 and four f64 lanes: one instruction each with AVX (what
//! `f64::from` and `as f32` lane by lane compile to is one per lane), the same values; and
//! transposes of eight-lane rows.

use glam::Vec3A;
use wide::{f32x4, f32x8, f64x4};

/// The lanes of `v` widened to f64 (exact).
#[inline(always)]
#[must_use]
pub(crate) fn widen(v: f32x4) -> f64x4 {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        bytemuck::cast(safe_arch::convert_to_m256d_from_m128(bytemuck::cast(v)))
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        f64x4::from(v.to_array().map(f64::from))
    }
}

/// The lanes of `v` rounded to f32 (to nearest, as `as f32`).
#[inline(always)]
#[must_use]
pub(crate) fn narrow(v: f64x4) -> f32x4 {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        bytemuck::cast(safe_arch::convert_to_m128_from_m256d(bytemuck::cast(v)))
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        f32x4::from(v.to_array().map(|x| x as f32))
    }
}

/// The transpose of the 4 x 4 matrix whose rows are `m`: lane `j` of row `i` becomes lane
/// `i` of row `j`.
#[inline(always)]
#[must_use]
pub(crate) fn transpose4(m: [f64x4; 4]) -> [f64x4; 4] {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use safe_arch::{m256d, permute2z_m256d, unpack_hi_m256d, unpack_lo_m256d};
        let [a, b, c, d] = m.map(bytemuck::cast::<f64x4, m256d>);
        // Lanes 0 and 2, then 1 and 3, of two rows interleaved; then their halves paired.
        let (ab0, ab1) = (unpack_lo_m256d(a, b), unpack_hi_m256d(a, b));
        let (cd0, cd1) = (unpack_lo_m256d(c, d), unpack_hi_m256d(c, d));
        [
            permute2z_m256d::<0x20>(ab0, cd0),
            permute2z_m256d::<0x20>(ab1, cd1),
            permute2z_m256d::<0x31>(ab0, cd0),
            permute2z_m256d::<0x31>(ab1, cd1),
        ]
        .map(bytemuck::cast)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        let rows = m.map(f64x4::to_array);
        std::array::from_fn(|j| f64x4::from(rows.map(|r| r[j])))
    }
}

/// The transpose of the 8 x 8 matrix whose rows are `m`: lane `j` of row `i` becomes lane
/// `i` of row `j` (with AVX 24 shuffles).
#[inline(always)]
#[must_use]
pub(crate) fn transpose8(m: [f32x8; 8]) -> [f32x8; 8] {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use safe_arch::{m256, permute2z_m256, shuffle_m256, unpack_hi_m256, unpack_lo_m256};
        let r = m.map(bytemuck::cast::<f32x8, m256>);
        // Lanes 0, 1 then 2, 3 of two rows interleaved, per half; then four rows' lanes
        // side by side per half; then the halves paired.
        let lo = |a: usize| unpack_lo_m256(r[a], r[a + 1]);
        let hi = |a: usize| unpack_hi_m256(r[a], r[a + 1]);
        let t = [lo(0), hi(0), lo(2), hi(2), lo(4), hi(4), lo(6), hi(6)];
        let s = [
            shuffle_m256::<0x44>(t[0], t[2]),
            shuffle_m256::<0xEE>(t[0], t[2]),
            shuffle_m256::<0x44>(t[1], t[3]),
            shuffle_m256::<0xEE>(t[1], t[3]),
            shuffle_m256::<0x44>(t[4], t[6]),
            shuffle_m256::<0xEE>(t[4], t[6]),
            shuffle_m256::<0x44>(t[5], t[7]),
            shuffle_m256::<0xEE>(t[5], t[7]),
        ];
        [
            permute2z_m256::<0x20>(s[0], s[4]),
            permute2z_m256::<0x20>(s[1], s[5]),
            permute2z_m256::<0x20>(s[2], s[6]),
            permute2z_m256::<0x20>(s[3], s[7]),
            permute2z_m256::<0x31>(s[0], s[4]),
            permute2z_m256::<0x31>(s[1], s[5]),
            permute2z_m256::<0x31>(s[2], s[6]),
            permute2z_m256::<0x31>(s[3], s[7]),
        ]
        .map(bytemuck::cast)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        let rows = m.map(f32x8::to_array);
        std::array::from_fn(|j| f32x8::from(rows.map(|r| r[j])))
    }
}

/// The x, y and z of eight vectors in lanes, lane `i` vector `i`'s.
#[inline(always)]
#[must_use]
pub(crate) fn lanes8(v: [Vec3A; 8]) -> [f32x8; 3] {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use safe_arch::{m128, set_m128_m256, shuffle_m256, unpack_hi_m256, unpack_lo_m256};
        let m = v.map(|v| m128(std::arch::x86_64::__m128::from(v)));
        // Vectors `i` and `i + 4` in the two halves, then a 4 x 4 transpose in each.
        let p: [_; 4] = std::array::from_fn(|i| set_m128_m256(m[i + 4], m[i]));
        let (t0, t1) = (unpack_lo_m256(p[0], p[1]), unpack_lo_m256(p[2], p[3]));
        let (t2, t3) = (unpack_hi_m256(p[0], p[1]), unpack_hi_m256(p[2], p[3]));
        [
            shuffle_m256::<0x44>(t0, t1),
            shuffle_m256::<0xEE>(t0, t1),
            shuffle_m256::<0x44>(t2, t3),
        ]
        .map(bytemuck::cast)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        std::array::from_fn(|k| f32x8::from(v.map(|v| v[k])))
    }
}

/// Lanes neither infinite nor NaN: `f64x4::is_finite` as `|x| < inf`.
#[inline(always)]
#[must_use]
pub(crate) fn finite(v: f64x4) -> f64x4 {
    use wide::CmpLt;
    v.abs().cmp_lt(f64x4::splat(f64::INFINITY))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane by lane against `f64::from` and `as f32`: exact, halfway cases rounded to even,
    /// out of range to infinity, NaN kept NaN; the transposes element by element.
    #[test]
    fn conversions_are_those_of_each_lane() {
        let halfway = 1.0 + f64::from(f32::EPSILON) / 2.0;
        let f64s = [
            [0.1, -0.0, 1e300, -1e-320],
            [halfway, -halfway, f64::NAN, f64::INFINITY],
            [3.0e38, 3.5e38, 1.0 / 3.0, -7.25],
        ];
        for v in f64s {
            let got = narrow(f64x4::from(v)).to_array();
            for (g, x) in got.iter().zip(v) {
                let want = x as f32;
                assert!(
                    g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                    "{x}"
                );
            }
        }
        let rows = [0.0, 4.0, 8.0, 12.0].map(|r| f64x4::from([r, r + 1.0, r + 2.0, r + 3.0]));
        let t = transpose4(rows).map(f64x4::to_array);
        for (j, row) in t.iter().enumerate() {
            assert_eq!(*row, [0.0, 4.0, 8.0, 12.0].map(|r| r + j as f64));
        }
        let rows: [f32x8; 8] =
            std::array::from_fn(|i| f32x8::from(std::array::from_fn(|j| (8 * i + j) as f32)));
        for (j, row) in transpose8(rows).iter().enumerate() {
            let want: [f32; 8] = std::array::from_fn(|i| (8 * i + j) as f32);
            assert_eq!(row.to_array(), want, "row {j}");
        }
        let v: [Vec3A; 8] =
            std::array::from_fn(|i| Vec3A::new(i as f32, -(i as f32), 0.5 + i as f32));
        for (k, axis) in lanes8(v).iter().enumerate() {
            assert_eq!(axis.to_array(), v.map(|v| v[k]), "axis {k}");
        }
        let odd = f64x4::from([1.0, -f64::INFINITY, f64::NAN, f64::MAX]).to_array();
        let got = finite(f64x4::from(odd)).to_array();
        for (g, x) in got.iter().zip(odd) {
            assert_eq!(g.to_bits() != 0, x.is_finite(), "{x}");
        }
        let f32s = [
            [0.1f32, -0.0, f32::MAX, f32::MIN_POSITIVE / 8.0],
            [1.5, -2.0, f32::NAN, f32::NEG_INFINITY],
        ];
        for v in f32s {
            let got = widen(f32x4::from(v)).to_array();
            for (g, x) in got.iter().zip(v) {
                let want = f64::from(x);
                assert!(
                    g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                    "{x}"
                );
            }
        }
    }
}
