//! An f32 render against the f64 reference, with the pixels that differ because a sample
//! met a different primitive in the two precisions (a ray within rounding of an edge or a
//! silhouette) told apart from the others.

use crate::camera::SamplePattern;
use crate::compare::compare;
use crate::render::{Precision, Renderer};
use crate::scene::Scene;

/// The RGBA error of an f32 render against the f64 one, over the pixels the f64 render
/// covers.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PrecisionError {
    /// Largest absolute difference of any channel.
    pub max_abs: f64,
    /// Pixel `[x, y]` of `max_abs`.
    pub worst: [u32; 2],
    /// Root mean square difference over all channels.
    pub rmse: f64,
    /// `10 log10(1 / mse)`; infinite when equal.
    pub psnr: f64,
    /// Pixels compared.
    pub pixels: usize,
    /// Pixels hit in one precision only (not compared).
    pub coverage: usize,
    /// Pixels that differ by more than the tolerance.
    pub over: usize,
    /// Of those, the pixels where some sample met a different primitive in f32 than in
    /// f64, or hit in one precision only.
    pub ambiguous: usize,
    /// Largest difference over the other pixels: those within the tolerance and those
    /// over it whose samples all met the same primitive in both precisions.
    pub same_prim_max_abs: f64,
    /// Pixel `[x, y]` of `same_prim_max_abs`.
    pub same_prim_worst: [u32; 2],
}

/// Renders `scene` in f32 and in f64 and compares them; every pixel that differs by more
/// than `tol` has its samples traced again in both precisions to see whether they meet the
/// same primitives.
#[must_use]
pub fn f32_against_f64(scene: &Scene, tol: f64) -> PrecisionError {
    let r32 = Renderer::new(scene, None, Precision::F32);
    let r64 = Renderer::new(scene, None, Precision::F64);
    let (f32_film, f64_film) = (r32.render(&|_| {}), r64.render(&|_| {}));
    let (layers, coverage) = compare(&f32_film, &f64_film);
    let rgba = layers
        .iter()
        .find(|l| l.layer == "RGBA")
        .expect("compare measures RGBA");
    let (w, spp) = (scene.image.width, scene.image.samples);
    let pattern = SamplePattern::new(spp);
    let same_prims = |x: u32, y: u32| {
        (0..spp).all(|k| {
            let o = pattern.offset(x, y, k);
            let prim = |r: &Renderer| r.surface_at(x, y, o).map(|s| s.prim_id);
            prim(&r32) == prim(&r64)
        })
    };
    let mut out = PrecisionError {
        max_abs: rgba.max_abs,
        worst: [rgba.worst as u32 % w, rgba.worst as u32 / w],
        rmse: rgba.rmse,
        psnr: rgba.psnr,
        pixels: rgba.pixels,
        coverage,
        over: 0,
        ambiguous: 0,
        same_prim_max_abs: 0.0,
        same_prim_worst: [0, 0],
    };
    for (i, (a, b)) in f32_film.color.iter().zip(&f64_film.color).enumerate() {
        if !f64_film.depth[i].is_finite() {
            continue;
        }
        let d = (0..4)
            .map(|c| (a[c] as f64 - b[c] as f64).abs())
            .fold(0.0, f64::max);
        let (x, y) = (i as u32 % w, i as u32 / w);
        if d > tol {
            out.over += 1;
            if !same_prims(x, y) {
                out.ambiguous += 1;
                continue;
            }
        }
        if d > out.same_prim_max_abs {
            out.same_prim_max_abs = d;
            out.same_prim_worst = [x, y];
        }
    }
    out
}
