//! Error metrics of an image against a reference: max abs, RMSE and PSNR per layer, over
//! the pixels the reference covers.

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
    /// `10 log10(1 / mse)` (peak 1); infinite when equal.
    pub psnr: f64,
    /// Pixels compared.
    pub pixels: usize,
    /// Pixel index of the largest difference.
    pub worst: usize,
}

/// Compares `test` with `reference` (same size). RGBA, N and the components are compared
/// where the reference has a hit; Z where both have one. `coverage` in the result counts
/// the pixels where exactly one of them has a hit.
pub fn compare(test: &Film, reference: &Film) -> (Vec<LayerError>, usize) {
    assert_eq!(
        (test.width, test.height),
        (reference.width, reference.height)
    );
    let covered: Vec<usize> = (0..reference.depth.len())
        .filter(|&i| reference.depth[i].is_finite())
        .collect();
    let coverage = (0..reference.depth.len())
        .filter(|&i| reference.depth[i].is_finite() != test.depth[i].is_finite())
        .count();
    let both: Vec<usize> = covered
        .iter()
        .copied()
        .filter(|&i| test.depth[i].is_finite())
        .collect();
    let (w, h) = (reference.width as usize, reference.height as usize);
    let near = |a: f32, b: f32| (a - b).abs() <= 1e-2 * a.abs().max(b.abs());
    // Away from silhouettes: the reference's depth is smooth around the pixel, and the
    // test saw the same surface there.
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
    let v3 = |v: &Vec3| v.to_array().map(f64::from).to_vec();
    let mut out = vec![
        layer("RGBA", &covered, rgba),
        layer("RGBA-in", &interior, rgba),
        layer("Z", &both, |i| {
            vec![(test.depth[i] as f64 - reference.depth[i] as f64).abs()]
        }),
        layer("N", &covered, |i| {
            diff(&v3(&test.normal_at(i)), &v3(&reference.normal_at(i)))
        }),
    ];
    for (k, name) in ["emission", "ambient", "diffuse", "specular"]
        .into_iter()
        .enumerate()
    {
        out.push(layer(name, &covered, |i| {
            diff(
                &v3(&test.component_at(k, i)),
                &v3(&reference.component_at(k, i)),
            )
        }));
    }
    (out, coverage)
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).collect()
}

fn layer(name: &'static str, pixels: &[usize], d: impl Fn(usize) -> Vec<f64>) -> LayerError {
    let (mut max, mut sum, mut n, mut worst) = (0.0f64, 0.0, 0usize, 0);
    for &i in pixels {
        for e in d(i) {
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
        worst,
    }
}

/// Reads an EXR written by raylit (or any EXR with its channel names; missing channels
/// read as 0, a missing `Z` as infinity) back into a film.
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
    let channel = |name: &str| -> Option<Vec<f32>> {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .map(|c| c.sample_data.values_as_f32().collect())
    };
    let get = |name: &str, default: f32| channel(name).unwrap_or_else(|| vec![default; w * h]);
    let rgba = ["R", "G", "B", "A"].map(|c| get(c, 0.0));
    let vec3 = |prefix: &str| {
        let [x, y, z] = ["R", "G", "B"].map(|c| get(&format!("{prefix}.{c}"), 0.0));
        (0..w * h)
            .map(|i| Vec3::new(x[i], y[i], z[i]))
            .collect::<Vec<_>>()
    };
    let [nx, ny, nz] = ["N.X", "N.Y", "N.Z"].map(|c| get(c, 0.0));
    Ok(Film {
        width: w as u32,
        height: h as u32,
        color: (0..w * h)
            .map(|i| [rgba[0][i], rgba[1][i], rgba[2][i], rgba[3][i]])
            .collect(),
        depth: get("Z", f32::INFINITY),
        normal: (0..w * h).map(|i| Vec3::new(nx[i], ny[i], nz[i])).collect(),
        components: ["emission", "ambient", "diffuse", "specular"].map(vec3),
        quantity: Vec::new(),
    })
}
