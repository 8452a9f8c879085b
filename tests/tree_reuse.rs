//! `Renderer::reusing`: a renderer on the tree of an earlier renderer of the same scene,
//! seen from another eye and in another mode, renders exactly what a renderer that builds
//! its own tree renders.

use std::path::Path;

use raylit::camera::Camera;
use raylit::{Film, Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// `scenes/bunny.toml` at 400x360, one sample: 144,000 rays, at least two a triangle, so
/// that f32 `depth` keeps planes and `lit` whole records.
fn bunny(mode: &str) -> Scene {
    let overrides: Vec<(String, String)> = [
        ("image.width", "400"),
        ("image.height", "360"),
        ("image.samples", "1"),
        ("shading.mode", mode),
        ("depth_shading.range", "[0.2, 0.5]"),
    ]
    .iter()
    .map(|&(k, v)| (k.to_string(), v.to_string()))
    .collect();
    Scene::load_with(Path::new(ROOT).join("scenes/bunny.toml"), &overrides)
        .expect("scenes/bunny.toml loads")
}

/// The scene's camera moved to `eye`, looking at the bunny.
fn camera(scene: &Scene, eye: [f64; 3]) -> Camera {
    let mut desc = scene.camera;
    desc.position = eye;
    Camera::new(&desc, scene.image.width, scene.image.height)
}

/// Colour, depth and normal layers, bit for bit, and how many pixels differ in colour.
fn differing(a: &Film, b: &Film) -> usize {
    let bits = |c: &[f32; 4]| c.map(f32::to_bits);
    assert_eq!(a.color.len(), b.color.len());
    (0..a.color.len())
        .filter(|&i| {
            bits(&a.color[i]) != bits(&b.color[i])
                || a.depth[i].to_bits() != b.depth[i].to_bits()
                || a.normal_at(i).to_array().map(f32::to_bits)
                    != b.normal_at(i).to_array().map(f32::to_bits)
        })
        .count()
}

#[test]
fn a_reused_tree_renders_what_a_new_tree_renders() {
    let eyes = [[-0.017, 0.11, 0.34], [0.2, 0.2, 0.25], [-0.25, 0.05, -0.2]];
    let modes = ["\"lit\"", "\"depth\"", "\"normals\"", "\"unlit\""];
    for precision in [Precision::F32, Precision::F64] {
        // Each render on the tree of the one before: another eye, another mode.
        let mut tree = None;
        for (k, mode) in modes.iter().cycle().take(6).enumerate() {
            let scene = bunny(mode);
            let view = camera(&scene, eyes[k % eyes.len()]);
            let fresh = Renderer::with_camera(&scene, view, None, precision);
            let reused = Renderer::reusing(&scene, view, None, precision, tree.take());
            assert_eq!(reused.preset, fresh.preset);
            let (a, b) = (fresh.render(&|_| {}), reused.render(&|_| {}));
            let hits = b.depth.iter().filter(|d| d.is_finite()).count();
            assert!(hits > 10_000, "{mode}: only {hits} hits");
            let n = differing(&a, &b);
            assert_eq!(n, 0, "{precision:?} {mode} from eye {k}: {n} pixels differ");
            tree = Some(reused.into_accel());
        }
    }
}

#[test]
fn a_tree_of_another_preset_is_built_again() {
    let scene = bunny("\"depth\"");
    let view = camera(&scene, [0.2, 0.2, 0.25]);
    let fastest = Renderer::with_camera(
        &scene,
        view,
        Some(raylit::geometry::BvhPreset::Fastest),
        Precision::F32,
    );
    let tree = fastest.into_accel();
    let reused = Renderer::reusing(&scene, view, None, Precision::F32, Some(tree));
    let fresh = Renderer::with_camera(&scene, view, None, Precision::F32);
    assert_eq!(reused.preset, fresh.preset);
    assert_ne!(reused.preset.preset, raylit::geometry::BvhPreset::Fastest);
    assert_eq!(
        differing(&fresh.render(&|_| {}), &reused.render(&|_| {})),
        0
    );
}

#[test]
fn a_tree_of_another_scene_is_built_again() {
    // The cow at the bunny's image size: a tree of the same preset, of 5,856 faces.
    let size = [
        ("image.width", "400"),
        ("image.height", "360"),
        ("image.samples", "1"),
    ];
    let overrides: Vec<(String, String)> = (size.iter())
        .map(|&(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let cow = Scene::load_with(Path::new(ROOT).join("scenes/cow.toml"), &overrides).expect("loads");
    let other = Renderer::new(&cow, None, Precision::F32).into_accel();
    let scene = bunny("\"lit\"");
    assert_eq!(
        other.preset(),
        Renderer::new(&scene, None, Precision::F32).preset.preset
    );
    let view = camera(&scene, [0.2, 0.2, 0.25]);
    let reused = Renderer::reusing(&scene, view, None, Precision::F32, Some(other));
    let fresh = Renderer::with_camera(&scene, view, None, Precision::F32);
    assert_eq!(
        differing(&fresh.render(&|_| {}), &reused.render(&|_| {})),
        0
    );
}
