//! `Renderer::render_into` reuses a film: what it leaves there is exactly a fresh render,
//! whatever the film held before (hits where now there are misses, another mode).

use std::path::Path;

use raylit::{Film, Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// `scenes/components.toml` (a shiny sphere) at 64x48, 2 samples, with `extra` overrides.
fn scene(extra: &[(&str, &str)]) -> Scene {
    let overrides: Vec<(String, String)> = [
        ("image.width", "64"),
        ("image.height", "48"),
        ("image.samples", "2"),
    ]
    .iter()
    .chain(extra)
    .map(|&(k, v)| (k.to_string(), v.to_string()))
    .collect();
    Scene::load_with(Path::new(ROOT).join("scenes/components.toml"), &overrides)
        .expect("scenes/components.toml loads")
}

/// Every layer, bit for bit (NaN-free films: `+inf` depth compares equal).
fn same(a: &Film, b: &Film) -> bool {
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let flat3 = |v: &[glam::Vec3]| bits(&v.iter().flat_map(|c| c.to_array()).collect::<Vec<_>>());
    (a.width, a.height) == (b.width, b.height)
        && bits(&a.color.concat()) == bits(&b.color.concat())
        && bits(&a.depth) == bits(&b.depth)
        && flat3(&a.normal) == flat3(&b.normal)
        && (0..4).all(|k| flat3(&a.components[k]) == flat3(&b.components[k]))
}

#[test]
fn a_reused_film_holds_exactly_a_fresh_render() {
    let before = scene(&[("shading.mode", "\"lit\"")]);
    // The sphere moved right and shrunk: pixels hit before are misses now.
    let moved = [
        ("sphere.0.center", "[0.9, 0.2, 0]"),
        ("sphere.0.radius", "0.4"),
    ];
    for mode in ["\"lit\"", "\"depth\"", "\"normals\""] {
        let after = scene(&[moved[0], moved[1], ("shading.mode", mode)]);
        for layers in [true, false] {
            let first = Renderer::new(&before, None, Precision::F32).with_layers(layers);
            let second = Renderer::new(&after, None, Precision::F32).with_layers(layers);
            let mut film = first.render(&|_| {});
            let fresh = second.render(&|_| {});
            assert!(!same(&film, &fresh), "the two scenes differ");
            second.render_into(&mut film, &|_| {});
            assert!(same(&film, &fresh), "mode {mode}, layers {layers}");
        }
    }
}

#[test]
fn a_film_of_another_size_or_layers_is_replaced() {
    let scene = scene(&[]);
    let renderer = Renderer::new(&scene, None, Precision::F32);
    let fresh = renderer.render(&|_| {});
    for film in [Film::new(10, 10, true), Film::new(64, 48, false)] {
        let mut film = film;
        renderer.render_into(&mut film, &|_| {});
        assert!(same(&film, &fresh));
    }
}
