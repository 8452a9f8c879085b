//! Depth shading without layers (a PNG-only render) keeps only each sample's quantity and
//! its pixel's nearest depth, and with one sample per pixel and a fitted range holds `q`
//! in the film until the range is known. Its colour and depth must be exactly those of
//! the render with every layer, which `tests/modes.rs` checks against the definitions.

use std::path::Path;

use raylit::{Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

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
                    ("image.width", "72"),
                    ("image.height", "40"),
                    ("image.samples", samples),
                    ("shading.mode", "\"depth\""),
                    ("depth_shading.quantity", quantity),
                    ("depth_shading.colormap", colormap),
                ];
                overrides.extend(range.map(|r| ("depth_shading.range", r)));
                let overrides: Vec<(String, String)> = overrides
                    .iter()
                    .map(|&(k, v)| (k.to_string(), v.to_string()))
                    .collect();
                let scene = Scene::load_with(Path::new(ROOT).join("scenes/cow.toml"), &overrides)
                    .expect("scenes/cow.toml loads");
                let render = |layers| {
                    Renderer::new(&scene, None, Precision::F32)
                        .with_layers(layers)
                        .render(&|_| {})
                };
                let (full, lean) = (render(true), render(false));
                let case = format!("{quantity}, range {range:?}, {samples} samples");
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&lean.color.concat()),
                    bits(&full.color.concat()),
                    "{case}"
                );
                assert_eq!(bits(&lean.depth), bits(&full.depth), "{case}");
                let hits = full.depth.iter().filter(|d| d.is_finite()).count();
                assert!(hits > 200 && hits < full.depth.len(), "{case}: {hits} hits");
                let colors: std::collections::HashSet<_> =
                    full.color.iter().map(|c| c.map(f32::to_bits)).collect();
                assert!(colors.len() > 50, "{case}: {} colours", colors.len());
            }
        }
    }
}
