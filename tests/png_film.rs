//! A film for PNG alone (`Film::for_png`, what `raylit render` uses when it writes no EXR):
//! its PNG is byte for byte the PNG of a film of linear colour, in every mode, for a crop,
//! with several samples per pixel, with each tone map and exposure, and for depth shading
//! with a fitted range (which needs the linear film and replaces it).

use std::path::Path;

use raylit::output::{png_bytes, Tonemap};
use raylit::{Film, Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A bundled scene at 203x151 (odd sizes: bands and pairs of pixels end part-way).
fn scene(file: &str, extra: &[(&str, &str)]) -> Scene {
    let overrides: Vec<(String, String)> = [("image.width", "203"), ("image.height", "151")]
        .iter()
        .chain(extra)
        .map(|&(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scene::load_with(Path::new(ROOT).join("scenes").join(file), &overrides)
        .unwrap_or_else(|e| panic!("scenes/{file} loads: {e}"))
}

/// The PNG of `region` of `scene` through a linear film and through a film for PNG.
fn both(scene: &Scene, region: [u32; 4], tonemap: Tonemap, exposure: f64) -> (Vec<u8>, Vec<u8>) {
    let renderer = Renderer::new(scene, None, Precision::F32).with_layers(false);
    let (w, h) = (region[2] - region[0], region[3] - region[1]);
    let mut linear = Film::new(w, h, false);
    renderer.render_region_into(region, &mut linear, &|_| {});
    let mut png = Film::for_png(w, h, tonemap, exposure);
    renderer.render_region_into(region, &mut png, &|_| {});
    let bytes = |f: &Film| png_bytes(f, tonemap, exposure).expect("PNG encodes");
    (bytes(&linear), bytes(&png))
}

#[test]
fn a_film_for_png_gives_the_png_of_linear_colour() {
    let whole = [0, 0, 203, 151];
    let cases: [(&str, &[(&str, &str)]); 7] = [
        ("lit.toml", &[]),
        ("bunny.toml", &[("image.samples", "1")]),
        ("bunny.toml", &[("image.samples", "4")]),
        ("cornell.toml", &[("shading.mode", "\"normals\"")]),
        ("wireframe.toml", &[]),
        ("depth-cue.toml", &[]),
        (
            "bunny.toml",
            &[("image.samples", "1"), ("shading.mode", "\"depth\"")],
        ),
    ];
    let mut compared = 0;
    for (file, extra) in cases {
        let s = scene(file, extra);
        let (linear, png) = both(&s, whole, Tonemap::Clamp, 0.0);
        assert_eq!(linear, png, "{file} {extra:?}");
        compared += 1;
    }
    // Other tone maps and exposures, and a crop whose rows start part-way into a band.
    let s = scene("lights-point.toml", &[]);
    for (map, exposure) in [(Tonemap::Reinhard, 1.5), (Tonemap::Aces, -0.5)] {
        let (linear, png) = both(&s, whole, map, exposure);
        assert_eq!(linear, png, "{map:?} {exposure}");
        let (linear, png) = both(&s, [17, 9, 190, 140], map, exposure);
        assert_eq!(linear, png, "crop, {map:?} {exposure}");
        compared += 2;
    }
    assert_eq!(compared, 11);
}

#[test]
fn depth_shading_with_a_fitted_range_replaces_a_film_for_png() {
    let s = scene(
        "bunny.toml",
        &[("image.samples", "1"), ("shading.mode", "\"depth\"")],
    );
    assert!(
        s.depth_shading.range.is_none(),
        "the bunny's depth shading fits its range to the image"
    );
    let (linear, png) = both(&s, [0, 0, 203, 151], Tonemap::Clamp, 0.0);
    assert_eq!(linear, png);
}
