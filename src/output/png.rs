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
/// code at the start of `v`'s bucket of [`BUCKETS`] (exact, and many times faster than a
/// `powf` per channel). 0 for NaN.
#[must_use]
#[inline]
pub fn encode_srgb(v: f32) -> u8 {
    let Tables { thresholds, start } = tables();
    if v.is_nan() || v <= 0.0 {
        return 0;
    }
    if v >= 1.0 {
        return 255;
    }
    // The bucket's code is at most one or two from `v`'s: step to it (either way, so that a
    // bucket index rounded up by the product costs a step, never a wrong code).
    let mut k = usize::from(start[(v * BUCKETS as f32) as usize]);
    while k < thresholds.len() && thresholds[k] <= v {
        k += 1;
    }
    while k > 0 && thresholds[k - 1] > v {
        k -= 1;
    }
    k as u8
}

/// Buckets of `[0, 1)` of [`Tables::start`]: the OETF's steepest slope (12.92 x 255 codes
/// per unit, at 0) puts at most one code threshold in each.
const BUCKETS: usize = 4096;

/// The tables of [`encode_srgb`].
struct Tables {
    /// `thresholds[k]`: the least f32 whose sRGB code is above `k`, i.e. at or above the
    /// linear value whose OETF is `(k + 0.5) / 255` (computed once, in f64).
    thresholds: [f32; 255],
    /// `start[b]`: the code of `b / BUCKETS`.
    start: [u8; BUCKETS],
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let thresholds: [f32; 255] = std::array::from_fn(|k| {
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

/// Pixels converted per task.
const CHUNK: usize = 8192;

pub(super) fn encode(film: &Film, map: Tonemap, exposure: f64) -> Result<Vec<u8>, String> {
    let gain = 2f64.powf(exposure) as f32;
    let mut rgba = vec![0u8; film.color.len() * 4];
    (rgba.par_chunks_mut(4 * CHUNK))
        .zip(film.color.par_chunks(CHUNK))
        .for_each(|(out, pixels)| {
            for (o, &[r, g, b, a]) in out.chunks_exact_mut(4).zip(pixels) {
                let code = |c: f32| encode_srgb(tonemap(c * gain, map));
                o.copy_from_slice(&[
                    code(r),
                    code(g),
                    code(b),
                    (a.clamp(0.0, 1.0) * 255.0).round() as u8,
                ]);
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
    use super::encode_srgb;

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
        for &t in &super::tables().thresholds {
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
