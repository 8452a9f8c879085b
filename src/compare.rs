//! Error metrics of an image against a reference: max abs, RMSE and PSNR per layer, over
//! the pixels the reference covers. A NaN against a number is an infinite difference, NaN
//! against NaN none.

use std::path::Path;

use glam::Vec3;

use crate::error::{Error, Result};
use crate::film::Film;

/// The error of one layer.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LayerError {
    /// `RGBA`, `RGBA-in` (away from silhouettes: where the reference's depth is smooth
    /// across the 4 neighbours and the test's depth agrees within 1 %), `Z`, `N`,
    /// `emission`, `ambient`, `diffuse` or `specular`.
    pub layer: &'static str,
    /// Largest absolute difference of any channel.
    pub max_abs: f64,
    /// Root mean square difference over all channels of the compared pixels.
    pub rmse: f64,
    /// `10 log10(1 / mse)` (peak 1); infinite when equal, `-inf` when `max_abs` is.
    pub psnr: f64,
    /// Pixels compared.
    pub pixels: usize,
    /// Samples (channels of compared pixels) NaN in one image only.
    pub nan: usize,
    /// Pixel index of the largest difference.
    pub worst: usize,
}

/// The layers beyond colour and depth, in film order: the normal, then the components.
const LAYERS: [&str; 5] = ["N", "emission", "ambient", "diffuse", "specular"];

/// The EXR channels of `LAYERS[k]`: `N.X N.Y N.Z`, `emission.R emission.G emission.B`...
fn channels(k: usize) -> [String; 3] {
    let axes = if k == 0 {
        ["X", "Y", "Z"]
    } else {
        ["R", "G", "B"]
    };
    axes.map(|a| format!("{}.{a}", LAYERS[k]))
}

/// `LAYERS[k]` of `film` (empty when the film lacks it).
fn layer_of(film: &Film, k: usize) -> &[Vec3] {
    if k == 0 {
        &film.normal
    } else {
        &film.components[k - 1]
    }
}

/// The EXR channels of the layers `other` has and `film` lacks.
#[must_use]
pub fn missing_channels(film: &Film, other: &Film) -> Vec<String> {
    (0..LAYERS.len())
        .filter(|&k| layer_of(film, k).is_empty() && !layer_of(other, k).is_empty())
        .flat_map(channels)
        .collect()
}

/// Compares `test` with `reference` (same size). A pixel has a hit unless its depth is
/// `+inf` (a NaN depth is a hit, so that it is compared). RGBA, N and the components are
/// compared where the reference has a hit; Z where both have one. N and the components
/// are compared when both films have them, and left out otherwise ([`missing_channels`]
/// names those only one has). `coverage` in the result counts the pixels where exactly
/// one of them has a hit.
pub fn compare(test: &Film, reference: &Film) -> (Vec<LayerError>, usize) {
    assert_eq!(
        (test.width, test.height),
        (reference.width, reference.height)
    );
    let hit = |z: f32| z != f32::INFINITY;
    let covered: Vec<usize> = (0..reference.depth.len())
        .filter(|&i| hit(reference.depth[i]))
        .collect();
    let coverage = (0..reference.depth.len())
        .filter(|&i| hit(reference.depth[i]) != hit(test.depth[i]))
        .count();
    let both: Vec<usize> = covered
        .iter()
        .copied()
        .filter(|&i| hit(test.depth[i]))
        .collect();
    let (w, h) = (reference.width as usize, reference.height as usize);
    let near = |a: f32, b: f32| {
        a.is_finite() && b.is_finite() && (a - b).abs() <= 1e-2 * a.abs().max(b.abs())
    };
    // Away from silhouettes: the reference's depth is smooth around the pixel (no miss
    // beside it), and the test saw the same surface there.
    let interior: Vec<usize> = both
        .iter()
        .copied()
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            let z = reference.depth[i];
            let around = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            near(z, test.depth[i])
                && around
                    .iter()
                    .flatten()
                    .all(|&j| near(z, reference.depth[j]))
        })
        .collect();
    let rgba = |i: usize| {
        diff(
            &test.color[i].map(f64::from),
            &reference.color[i].map(f64::from),
        )
    };
    let mut out = vec![
        layer("RGBA", &covered, rgba),
        layer("RGBA-in", &interior, rgba),
        layer("Z", &both, |i| {
            diff(&[test.depth[i].into()], &[reference.depth[i].into()])
        }),
    ];
    let v3 = |v: Vec3| v.to_array().map(f64::from);
    for (k, name) in LAYERS.into_iter().enumerate() {
        let (t, r) = (layer_of(test, k), layer_of(reference, k));
        if !t.is_empty() && !r.is_empty() {
            out.push(layer(name, &covered, |i| diff(&v3(t[i]), &v3(r[i]))));
        }
    }
    (out, coverage)
}

/// Absolute differences, channel by channel: 0 where equal (the same infinity too) or
/// both NaN, NaN where one only is NaN.
fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            if x == y || (x.is_nan() && y.is_nan()) {
                0.0
            } else {
                (x - y).abs()
            }
        })
        .collect()
}

/// The error of one layer over `pixels`, from each pixel's differences ([`diff`]); a NaN
/// difference counts as infinite.
fn layer(name: &'static str, pixels: &[usize], d: impl Fn(usize) -> Vec<f64>) -> LayerError {
    let (mut max, mut sum, mut n, mut worst, mut nan) = (0.0f64, 0.0, 0usize, 0, 0);
    for &i in pixels {
        for e in d(i) {
            let e = if e.is_nan() {
                nan += 1;
                f64::INFINITY
            } else {
                e
            };
            if e > max {
                max = e;
                worst = i;
            }
            sum += e * e;
            n += 1;
        }
    }
    let mse = if n > 0 { sum / n as f64 } else { 0.0 };
    LayerError {
        layer: name,
        max_abs: max,
        rmse: mse.sqrt(),
        psnr: if mse > 0.0 {
            -10.0 * mse.log10()
        } else {
            f64::INFINITY
        },
        pixels: pixels.len(),
        nan,
        worst,
    }
}

/// Reads an EXR written by raylit (or any EXR with its channel names) back into a film.
/// `R G B A Z` must be there; the normal and each component have all three of their
/// channels or none (the film's layer is then empty).
pub fn read_exr(path: &Path) -> Result<Film> {
    let err = |message: String| Error::Asset {
        path: path.to_path_buf(),
        message,
    };
    let image = exr::prelude::read_all_flat_layers_from_file(path)
        .map_err(|e| err(format!("cannot read EXR: {e}")))?;
    let layer = image
        .layer_data
        .first()
        .ok_or_else(|| err("the EXR has no layers".into()))?;
    let (w, h) = (layer.size.width(), layer.size.height());
    let get = |name: &str| -> Option<Vec<f32>> {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| c.sample_data.values_as_f32().collect())
    };
    // All of `names` (`Some`), or none of them when `optional` (`None`).
    let read = |names: &[String], optional: bool| -> Result<Option<Vec<Vec<f32>>>> {
        let found: Vec<Option<Vec<f32>>> = names.iter().map(|n| get(n)).collect();
        let missing: Vec<&str> = names
            .iter()
            .zip(&found)
            .filter(|(_, c)| c.is_none())
            .map(|(n, _)| n.as_str())
            .collect();
        if missing.is_empty() {
            return Ok(found.into_iter().collect());
        }
        if optional && missing.len() == names.len() {
            return Ok(None);
        }
        let expected = if optional { "all or none of" } else { "all of" };
        Err(err(format!(
            "missing channels {} (expected {expected} {})",
            missing.join(" "),
            names.join(" ")
        )))
    };
    let required = read(&["R", "G", "B", "A", "Z"].map(String::from), false)?;
    let Some([r, g, b, a, depth]) = required.as_deref() else {
        unreachable!("a required channel is missing")
    };
    let vec3 = |k: usize| -> Result<Vec<Vec3>> {
        Ok(match read(&channels(k), true)?.as_deref() {
            Some([x, y, z]) => (0..w * h).map(|i| Vec3::new(x[i], y[i], z[i])).collect(),
            _ => Vec::new(),
        })
    };
    Ok(Film {
        width: w as u32,
        height: h as u32,
        color: (0..w * h).map(|i| [r[i], g[i], b[i], a[i]]).collect(),
        depth: depth.clone(),
        normal: vec3(0)?,
        components: [vec3(1)?, vec3(2)?, vec3(3)?, vec3(4)?],
        ..Film::new(0, 0, false)
    })
}
