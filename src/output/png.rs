//! PNG: exposure, tone map, sRGB transfer function, 8 bits per channel, straight alpha.

use std::sync::OnceLock;

use rayon::prelude::*;
use wide::{f32x8, i32x8, CmpEq, CmpGe, CmpGt, CmpLe};

use crate::real::{Lanes, One};

use super::Tonemap;
use crate::film::Film;

/// Tone-maps one linear value (after exposure) to `[0, 1]` (NaN only for ACES of an
/// infinity).
#[must_use]
pub fn tonemap(x: f32, map: Tonemap) -> f32 {
    tonemap_lanes(One(x), map).0
}

/// [`tonemap`] of each lane: negatives and NaN to 0, then the map.
#[inline(always)]
fn tonemap_lanes<L: Lanes<f32>>(x: L, map: Tonemap) -> L {
    let s = L::splat;
    let x = L::select(x.gt(s(0.0)), x, s(0.0));
    // At most 1, NaN kept (`clamp`'s).
    let at_most_one = |y: L| L::select(y.gt(s(1.0)), s(1.0), y);
    match map {
        Tonemap::Clamp => at_most_one(x),
        Tonemap::Reinhard => L::select(x.eq(s(f32::INFINITY)), s(1.0), x / (s(1.0) + x)),
        Tonemap::Aces => {
            at_most_one((x * (s(2.51) * x + s(0.03))) / (x * (s(2.43) * x + s(0.59)) + s(0.14)))
        }
    }
}

/// The sRGB OETF (IEC 61966-2-1) of `v` in `[0, 1]`, quantised to 8 bits (round to
/// nearest, halves up): the number of code thresholds at or below `v`, counted from the
/// code at the start of `v`'s bucket of `BUCKETS` (exact, and many times faster than a
/// `powf` per channel). 0 for NaN.
#[must_use]
#[inline]
pub fn encode_srgb(v: f32) -> u8 {
    tables().code(v)
}

/// Buckets of `[0, 1)` of [`Tables::start`]: the OETF's steepest slope (12.92 x 255 codes
/// per unit, at 0) puts code thresholds 1 / 3295 apart at least, so at most one in each.
const BUCKETS: usize = 4096;

/// The tables of [`encode_srgb`].
struct Tables {
    /// `thresholds[k]`: the least f32 whose sRGB code is above `k`, i.e. at or above the
    /// linear value whose OETF is `(k + 0.5) / 255` (computed once, in f64); infinity for
    /// `k = 255`.
    thresholds: [f32; 256],
    /// `start[b]`: the code of `b / BUCKETS`.
    start: [u8; BUCKETS],
}

/// Whether lane `l` of a pair of RGBA pixels in an `f32x8` is an alpha (3 and 7).
#[inline(always)]
const fn is_alpha(l: usize) -> bool {
    l % 4 == 3
}

impl Tables {
    /// [`Tables::code`] of each lane (as an integer) but lanes 3 and 7 (two pixels' alpha,
    /// which take no code: 0 there), whose table lookups are skipped.
    #[inline]
    fn codes(&self, v: f32x8) -> i32x8 {
        // `v * BUCKETS` is exact; lanes outside (0, 1) or NaN take any bucket (their code
        // is set below).
        let b = ((v * f32x8::splat(BUCKETS as f32)).trunc_int() & i32x8::splat(BUCKETS as i32 - 1))
            .to_array();
        let k: [i32; 8] = std::array::from_fn(|l| match is_alpha(l) {
            false => i32::from(self.start[b[l] as usize]),
            true => 0,
        });
        let t = f32x8::from(std::array::from_fn::<f32, 8, _>(|l| match is_alpha(l) {
            false => self.thresholds[k[l] as usize],
            true => 0.0,
        }));
        let k = i32x8::from(k) - bytemuck::cast::<f32x8, i32x8>(t.cmp_le(v));
        let low: i32x8 = bytemuck::cast(!v.cmp_gt(f32x8::ZERO));
        let high: i32x8 = bytemuck::cast(v.cmp_ge(f32x8::ONE));
        high.blend(i32x8::splat(255), low.blend(i32x8::ZERO, k))
    }

    /// [`encode_srgb`] with the tables at hand.
    #[inline]
    fn code(&self, v: f32) -> u8 {
        if v.is_nan() || v <= 0.0 {
            return 0;
        }
        if v >= 1.0 {
            return 255;
        }
        // `v * BUCKETS` is exact (a power of two): `b` is `v`'s bucket, below `BUCKETS`.
        // Thresholds are further apart than a bucket is wide, so at most one lies between
        // the bucket's start and `v`.
        let b = (v * BUCKETS as f32) as i32 as usize & (BUCKETS - 1);
        let k = self.start[b];
        k + u8::from(self.thresholds[usize::from(k)] <= v)
    }
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let thresholds: [f32; 256] = std::array::from_fn(|k| {
            if k == 255 {
                return f32::INFINITY;
            }
            let e = (k as f64 + 0.5) / 255.0;
            let t = if e <= 12.92 * 0.003_130_8 {
                e / 12.92
            } else {
                ((e + 0.055) / 1.055).powf(2.4)
            };
            let f = t as f32;
            if f64::from(f) < t {
                // The next float up (`t` is positive).
                f32::from_bits(f.to_bits() + 1)
            } else {
                f
            }
        });
        let start = std::array::from_fn(|b| {
            let v = b as f32 / BUCKETS as f32;
            thresholds.partition_point(|&t| t <= v) as u8
        });
        Tables { thresholds, start }
    })
}

/// `x.round() as u8` (halves away from zero) for `x` in `[0, 255]` or NaN (0), without
/// the `roundf` call: `x - trunc(x)` is exact there.
#[inline]
fn round_255(x: f32) -> u8 {
    let i = x as u8;
    i + u8::from(x - f32::from(i) >= 0.5)
}

/// Pixels converted per task.
const CHUNK: usize = 8192;

/// The 8-bit sRGB RGBA of the linear RGBA `pixels` into `out` (as many): exposure `gain`
/// (a factor), `map`, the sRGB OETF; alpha clamped and rounded. Two pixels at a time
/// (`f32x8`), bit for bit [`convert_one`]'s codes.
pub(crate) fn convert(pixels: &[[f32; 4]], out: &mut [[u8; 4]], map: Tonemap, gain: f32) {
    match map {
        Tonemap::Clamp => convert_with::<0>(pixels, out, gain),
        Tonemap::Reinhard => convert_with::<1>(pixels, out, gain),
        Tonemap::Aces => convert_with::<2>(pixels, out, gain),
    }
}

/// [`convert`] with the tone map `MAP` (0 clamp, 1 Reinhard, 2 ACES): the map known at
/// compile time, no branch per pixel.
fn convert_with<const MAP: usize>(pixels: &[[f32; 4]], out: &mut [[u8; 4]], gain: f32) {
    let map = [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces][MAP];
    let tables = tables();
    let (zero, one) = (f32x8::ZERO, f32x8::ONE);
    let alpha: f32x8 = bytemuck::cast(i32x8::from(std::array::from_fn::<i32, 8, _>(|l| {
        -i32::from(is_alpha(l))
    })));
    let gain = f32x8::splat(gain);
    // The bits of the last pair converted and its bytes; no pair yet (`fresh`).
    let (mut last, mut bytes, mut fresh) = (i32x8::ZERO, [0u8; 8], true);
    let even = pixels.len() & !1;
    let pairs: &[[f32; 8]] = bytemuck::cast_slice(&pixels[..even]);
    let outs: &mut [[u8; 8]] = bytemuck::cast_slice_mut(&mut out[..even]);
    for (&two, o) in pairs.iter().zip(outs) {
        let v = f32x8::from(two);
        let bits: i32x8 = bytemuck::cast(v);
        // Runs of pixels with the same bits (the background, flat regions) are converted
        // once: one comparison of the pair's bits with the last pair's.
        if fresh || bits.cmp_eq(last).move_mask() != 0xff {
            (last, fresh) = (bits, false);
            let codes = tables.codes(tonemap_lanes(v * gain, map));
            // Alpha: `round_255(a.clamp(0.0, 1.0) * 255.0)`, 0 for NaN.
            let a = v.is_nan().blend(zero, v.fast_max(zero).fast_min(one)) * f32x8::splat(255.0);
            let whole = a.trunc_int();
            let up = (a - whole.round_float()).cmp_ge(f32x8::splat(0.5));
            let rounded = whole - bytemuck::cast::<f32x8, i32x8>(up);
            let lanes = bytemuck::cast::<f32x8, i32x8>(alpha).blend(rounded, codes);
            bytes = lanes.to_array().map(|c| c as u8);
        }
        *o = bytes;
    }
    if pixels.len() % 2 == 1 {
        let last = pixels.len() - 1;
        out[last] = convert_one(&pixels[last], map, gain.as_array_ref()[0]);
    }
}

/// The 8-bit sRGB RGBA of one linear RGBA pixel: `encode_srgb(tonemap(c * gain, map))`
/// per colour channel, alpha clamped to [0, 1], times 255, rounded.
#[must_use]
pub(crate) fn convert_one(&[r, g, b, a]: &[f32; 4], map: Tonemap, gain: f32) -> [u8; 4] {
    let code = |c: f32| encode_srgb(tonemap(c * gain, map));
    [
        code(r),
        code(g),
        code(b),
        round_255(a.clamp(0.0, 1.0) * 255.0),
    ]
}

/// The exposure in stops as the factor [`convert`] takes.
pub(crate) fn gain(exposure: f64) -> f32 {
    2f64.powf(exposure) as f32
}

pub(super) fn encode(film: &Film, map: Tonemap, exposure: f64) -> Result<Vec<u8>, String> {
    let converted;
    let rgba: &[[u8; 4]] = match film.srgb8() {
        // Converted as the film was rendered, with these settings.
        Some((rgba, settings)) if settings == (map, exposure) => rgba,
        Some(_) => {
            return Err("the film was converted for PNG with another tone map or exposure".into())
        }
        None => {
            let gain = gain(exposure);
            let mut out = vec![[0u8; 4]; film.color.len()];
            (out.par_chunks_mut(CHUNK))
                .zip(film.color.par_chunks(CHUNK))
                .for_each(|(out, pixels)| convert(pixels, out, map, gain));
            converted = out;
            &converted
        }
    };
    let rgba: &[u8] = bytemuck::cast_slice(rgba);
    let mut bytes = Vec::new();
    let encoder = image::codecs::png::PngEncoder::new(&mut bytes);
    image::ImageEncoder::write_image(
        encoder,
        rgba,
        film.width,
        film.height,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::{convert, convert_one, encode_srgb, round_255, tonemap, Tonemap};

    /// Two pixels at a time give each pixel's own codes: every tone map, random colours
    /// over and under [0, 1], every code threshold, NaN, infinities, negative zero, odd
    /// lengths and runs of equal pixels.
    #[test]
    fn pixels_converted_two_at_a_time_are_those_converted_one_by_one() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let mut values: Vec<f32> = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            1e-40,
            0.999_999_94,
            1.000_000_1,
            3.0e38,
        ];
        for &t in &super::tables().thresholds[..255] {
            for bits in t.to_bits() - 2..=t.to_bits() + 2 {
                values.push(f32::from_bits(bits));
            }
        }
        for _ in 0..20_000 {
            // Mostly [0, 2), some anywhere in f32.
            let r = next();
            values.push(if r % 8 == 0 {
                f32::from_bits((r >> 32) as u32)
            } else {
                (r >> 40) as f32 / (1u64 << 23) as f32
            });
        }
        let mut pixels: Vec<[f32; 4]> = (0..values.len())
            .map(|i| std::array::from_fn(|k| values[(i * 7 + k * 13) % values.len()]))
            .collect();
        // Runs: the run cache must not keep a pair's codes for another pair.
        pixels.extend([[0.25, 0.5, 0.75, 1.0]; 5]);
        pixels.push([0.25, 0.5, 0.75, 0.5]);
        for map in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
            for gain in [1.0, 0.5, 4.0] {
                for len in [pixels.len(), pixels.len() - 1, 1, 0] {
                    let mut out = vec![[0u8; 4]; len];
                    convert(&pixels[..len], &mut out, map, gain);
                    for (i, (p, got)) in pixels.iter().zip(&out).enumerate() {
                        assert_eq!(
                            *got,
                            convert_one(p, map, gain),
                            "{map:?} {gain} pixel {i} {p:?}"
                        );
                    }
                }
            }
        }
    }

    /// The tone maps against their formulas in f64: clamp, Reinhard `x / (1 + x)` and
    /// Narkowicz's ACES fit, of `max(x, 0)` (0 for NaN), within f32 rounding; the infinities.
    #[test]
    fn tone_maps_follow_their_formulas() {
        let reference = |x: f64, map: Tonemap| {
            let x = if x > 0.0 { x } else { 0.0 };
            match map {
                Tonemap::Clamp => x.min(1.0),
                Tonemap::Reinhard => x / (1.0 + x),
                Tonemap::Aces => {
                    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).min(1.0)
                }
            }
        };
        let mut checked = 0;
        for k in -2000..=20_000 {
            let x = k as f32 / 1000.0;
            for map in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
                let (got, want) = (f64::from(tonemap(x, map)), reference(f64::from(x), map));
                assert!(
                    (got - want).abs() <= 1e-6,
                    "{map:?}({x}) = {got}, want {want}"
                );
                assert!((0.0..=1.0).contains(&got));
                checked += 1;
            }
        }
        assert!(checked > 60_000);
        for map in [Tonemap::Clamp, Tonemap::Reinhard, Tonemap::Aces] {
            assert_eq!(tonemap(f32::NAN, map), 0.0, "{map:?}");
            assert_eq!(tonemap(f32::NEG_INFINITY, map), 0.0, "{map:?}");
        }
        assert_eq!(tonemap(f32::INFINITY, Tonemap::Clamp), 1.0);
        assert_eq!(tonemap(f32::INFINITY, Tonemap::Reinhard), 1.0);
        // inf x inf / inf: NaN, which the sRGB code takes as 0.
        assert!(tonemap(f32::INFINITY, Tonemap::Aces).is_nan());
        assert_eq!(encode_srgb(tonemap(f32::INFINITY, Tonemap::Aces)), 0);
    }

    /// Every f32 in [0.25, 255], every 997th below, and NaN round as `f32::round` does.
    #[test]
    fn alpha_rounds_halves_away_from_zero() {
        let low = 0.25f32.to_bits();
        for bits in (0..low).step_by(997).chain(low..=255f32.to_bits()) {
            let x = f32::from_bits(bits);
            assert_eq!(round_255(x), x.round() as u8, "{x}");
        }
        assert_eq!(round_255(f32::NAN), 0);
    }

    /// The 8-bit code of `v` from the OETF in f64.
    fn reference(v: f32) -> u8 {
        let v = f64::from(v);
        let e = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (e.clamp(0.0, 1.0) * 255.0 + 0.5).floor() as u8
    }

    /// Every code's threshold and the floats next to it, and a dense sweep of `[0, 1]`,
    /// give the f64 OETF's code; out-of-range and NaN inputs clamp.
    #[test]
    fn srgb_codes_are_those_of_the_f64_transfer_function() {
        let mut checked = 0;
        for k in 0..=4_000_000u32 {
            let v = k as f32 / 4_000_000.0;
            assert_eq!(encode_srgb(v), reference(v), "{v}");
            checked += 1;
        }
        for &t in &super::tables().thresholds[..255] {
            // The 4 floats below `t` (all positive), `t` and the 4 above.
            for bits in t.to_bits() - 4..=t.to_bits() + 4 {
                let v = f32::from_bits(bits);
                assert_eq!(encode_srgb(v), reference(v), "{v} near {t}");
                checked += 1;
            }
        }
        // The floats about each bucket's start.
        for b in 1..super::BUCKETS {
            let start = (b as f32 / super::BUCKETS as f32).to_bits();
            for bits in start - 4..=start + 4 {
                let v = f32::from_bits(bits);
                assert_eq!(encode_srgb(v), reference(v), "{v} at bucket {b}");
                checked += 1;
            }
        }
        assert!(checked > 4_000_000);
        assert_eq!(encode_srgb(-1.0), 0);
        assert_eq!(encode_srgb(0.0), 0);
        assert_eq!(encode_srgb(1.0), 255);
        assert_eq!(encode_srgb(7.5), 255);
        assert_eq!(encode_srgb(f32::NAN), 0);
    }
}
