//! PNG: exposure, tone map, sRGB transfer function, 8 bits per channel, straight alpha.

use std::sync::OnceLock;

use rayon::prelude::*;

use super::Tonemap;
use crate::film::Film;

/// Tone-maps one linear value (after exposure) to `[0, 1]`.
#[must_use]
pub fn tonemap(x: f32, map: Tonemap) -> f32 {
    let x = x.max(0.0);
    match map {
        Tonemap::Clamp => x.min(1.0),
        Tonemap::Reinhard if x.is_infinite() => 1.0,
        Tonemap::Reinhard => x / (1.0 + x),
        Tonemap::Aces => ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0),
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

impl Tables {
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

pub(super) fn encode(film: &Film, map: Tonemap, exposure: f64) -> Result<Vec<u8>, String> {
    let gain = 2f64.powf(exposure) as f32;
    let mut rgba = vec![0u8; film.color.len() * 4];
    (rgba.par_chunks_mut(4 * CHUNK))
        .zip(film.color.par_chunks(CHUNK))
        .for_each(|(out, pixels)| {
            let tables = tables();
            let code = |c: f32| tables.code(tonemap(c * gain, map));
            let convert = |&[r, g, b, a]: &[f32; 4]| {
                [
                    code(r),
                    code(g),
                    code(b),
                    round_255(a.clamp(0.0, 1.0) * 255.0),
                ]
            };
            // Runs of pixels with the same bits (the background, flat regions) are
            // converted once.
            let mut last = pixels[0].map(f32::to_bits);
            let mut bytes = convert(&pixels[0]);
            for (o, pixel) in out.chunks_exact_mut(4).zip(pixels) {
                let bits = pixel.map(f32::to_bits);
                if bits != last {
                    last = bits;
                    bytes = convert(pixel);
                }
                o.copy_from_slice(&bytes);
            }
        });
    let mut bytes = Vec::new();
    let encoder = image::codecs::png::PngEncoder::new(&mut bytes);
    image::ImageEncoder::write_image(
        encoder,
        &rgba,
        film.width,
        film.height,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::{encode_srgb, round_255};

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
