//! A render without layers (PNG only) takes shortcuts: depth shading keeps only each
//! sample's quantity and its pixel's nearest depth (with one sample per pixel and a fitted
//! range, `q` waits in the film until the range is known); with one sample per pixel,
//! the other modes resolve each pixel from its sample at once, without sums, and with
//! several samples sum a block's samples pixel by pixel; `lit`, where no texture is seen,
//! keeps only each hit's colour, not its terms, at any sample count. Its colour
//! and depth must be exactly those of the render with every layer, which
//! `tests/modes.rs` checks against the definitions.

use std::path::Path;

use raylit::{Film, Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// `scene` (a file in `scenes/`) at 72x40 with `overrides` (key, TOML value).
fn load(scene: &str, overrides: &[(&str, &str)]) -> Scene {
    let mut all = vec![("image.width", "72"), ("image.height", "40")];
    all.extend_from_slice(overrides);
    let all: Vec<(String, String)> = all
        .iter()
        .map(|&(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scene::load_with(Path::new(ROOT).join("scenes").join(scene), &all).expect("the scene loads")
}

/// Renders `scene` with and without layers and asserts colour and depth agree bit for
/// bit; returns the render with layers.
fn same_without_layers(scene: &Scene, case: &str) -> Film {
    let render = |layers| {
        Renderer::new(scene, None, Precision::F32)
            .with_layers(layers)
            .render(&|_| {})
    };
    let (full, lean) = (render(true), render(false));
    // The first pixel whose colour or depth differs in any bit, if one does.
    let differs = (0..full.depth.len()).find(|&i| {
        let bits = |f: &Film| (f.color[i].map(f32::to_bits), f.depth[i].to_bits());
        bits(&lean) != bits(&full)
    });
    if let Some(i) = differs {
        panic!(
            "{case}: pixel {i} without layers {:?} depth {}, with {:?} depth {}",
            lean.color[i], lean.depth[i], full.color[i], full.depth[i]
        );
    }
    let hits = full.depth.iter().filter(|d| d.is_finite()).count();
    assert!(hits > 200 && hits < full.depth.len(), "{case}: {hits} hits");
    let colors: std::collections::HashSet<_> =
        full.color.iter().map(|c| c.map(f32::to_bits)).collect();
    assert!(colors.len() > 50, "{case}: {} colours", colors.len());
    full
}

#[test]
fn every_mode_without_layers_gives_the_colour_and_depth_of_a_render_with_layers() {
    for mode in [
        "lit",
        "unlit",
        "normals",
        "primid",
        "wireframe",
        "components",
    ] {
        for samples in ["1", "3", "4"] {
            let m = format!("\"{mode}\"");
            // The cow: a texture with lit and unlit, misses around it.
            let scene = load(
                "cow.toml",
                &[("image.samples", samples), ("shading.mode", &m)],
            );
            same_without_layers(&scene, &format!("{mode}, {samples} samples"));
        }
    }
}

#[test]
fn lit_colour_alone_is_the_colour_of_a_render_with_layers() {
    // Untextured: only the colour of each hit is computed, at one sample per pixel or
    // several (summed per pixel in their order, misses among them at the silhouettes; 4
    // and 16 take the pattern's eight-pixel path, 5 its pixel-by-pixel one). Materials
    // that differ in shininess side by side (lights-spot, unlit.toml's four lit),
    // translucent and two-sided, depth cueing, spot lights.
    let lit = ("shading.mode", "\"lit\"");
    let translucent = ("material.0.diffuse", "[0.8, 0.33, 0.07, 0.5]");
    let back = ("material.0.back", "{ diffuse = [0.1, 0.2, 0.9] }");
    for (scene, overrides) in [
        ("lit.toml", vec![]),
        (
            "lit.toml",
            vec![translucent, ("shading.two_sided", "true"), back],
        ),
        ("lights-spot.toml", vec![]),
        ("unlit.toml", vec![lit]),
        ("depth-cue.toml", vec![]),
        ("depth-cue.toml", vec![("depth_cue.distance", "\"planar\"")]),
    ] {
        for samples in ["1", "4", "5", "16"] {
            let mut all = vec![("image.samples", samples), lit];
            all.extend_from_slice(&overrides);
            let case = format!("{scene} {overrides:?}, {samples} samples");
            same_without_layers(&load(scene, &all), &case);
        }
    }
}

#[test]
fn depth_shading_without_layers_gives_the_colour_and_depth_of_a_render_with_layers() {
    // Each quantity with its colormap and a fixed range that clamps some hits.
    let cases = [
        ("\"depth\"", "\"gray\"", "[3.0, 4.2]"),
        ("\"elevation\"", "\"terrain\"", "[-0.3, 0.5]"),
    ];
    for (quantity, colormap, fixed) in cases {
        for range in [None, Some(fixed)] {
            for samples in ["1", "3"] {
                let mut overrides = vec![
                    ("image.samples", samples),
                    ("shading.mode", "\"depth\""),
                    ("depth_shading.quantity", quantity),
                    ("depth_shading.colormap", colormap),
                ];
                overrides.extend(range.map(|r| ("depth_shading.range", r)));
                let case = format!("{quantity}, range {range:?}, {samples} samples");
                same_without_layers(&load("cow.toml", &overrides), &case);
            }
        }
    }
}
