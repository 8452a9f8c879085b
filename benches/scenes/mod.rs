//! The scenes of the frame benches (`frame` and `ratios`): the bunny with 4 or 32 lights,
//! the 80,000-triangle sphere, the generated terrain, and bare traversal of a frame's
//! camera rays.

use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;

use glam::Vec2;
use raylit::camera::Camera;
use raylit::render::contributes;
use raylit::{Renderer, Scene};
use rayon::prelude::*;

use super::support::quick;

#[path = "../../src/bench/shared.rs"]
mod shared;

use shared::{uv_sphere, Mesh, SPHERE80K, SPHERE_MESH};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

pub fn size() -> (u32, u32) {
    if quick() {
        (480, 270)
    } else {
        (1920, 1080)
    }
}

/// Scene overrides: the image size, one sample per pixel, and `extra` (key, TOML value).
fn overrides((w, h): (u32, u32), extra: &[(&str, &str)]) -> Vec<(String, String)> {
    let image = [
        ("image.width", w.to_string()),
        ("image.height", h.to_string()),
        ("image.samples", "1".to_string()),
    ];
    image
        .into_iter()
        .chain(extra.iter().map(|&(k, v)| (k, v.to_string())))
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

/// Light `i` of `n` as a `[[light]]` table of type `kind`: placed on a circle of radius
/// `0.8 r` at `0.6 r` in front of `at` (towards +z, the camera's side), aimed at `at`,
/// with `2 / n` of white diffuse (and as much specular with `specular`). Point and spot
/// lights fall off as `1 / (1 + 0.5 d² / r²)`; spots have a 40° cone, exponent 4.
fn light(kind: &str, i: usize, n: usize, specular: bool, at: [f64; 3], r: f64) -> String {
    let phi = TAU * i as f64 / n as f64;
    let p = [
        at[0] + 0.8 * r * phi.cos(),
        at[1] + 0.8 * r * phi.sin(),
        at[2] + 0.6 * r,
    ];
    let d = [at[0] - p[0], at[1] - p[1], at[2] - p[2]];
    let c = 2.0 / n as f64;
    let s = if specular { c } else { 0.0 };
    let mut t = format!(
        "\n[[light]]\ntype = \"{kind}\"\ndiffuse = [{c}, {c}, {c}]\nspecular = [{s}, {s}, {s}]\n"
    );
    let attenuation = format!("attenuation = [1, 0, {}]", 0.5 / (r * r));
    match kind {
        "directional" => writeln!(t, "direction = {d:?}"),
        "point" => writeln!(t, "position = {p:?}\n{attenuation}"),
        _ => writeln!(
            t,
            "position = {p:?}\ndirection = {d:?}\n{attenuation}\ncutoff = 40\nexponent = 4"
        ),
    }
    .expect("writing to a String");
    t
}

/// `scenes/bunny.toml` in `mode`, from the traversal bench's camera, with `extra`
/// generated lights (directional, point and spot in turn) after its own 4.
pub fn bunny(mode: &str, size: (u32, u32), extra: usize) -> Scene {
    let path = Path::new(ROOT).join("scenes/bunny.toml");
    let mut text = std::fs::read_to_string(&path).expect("scenes/bunny.toml is readable");
    let kinds = ["directional", "point", "spot"];
    let at = [-0.017, 0.11, 0.0];
    text.extend((0..extra).map(|i| light(kinds[i % 3], i, extra, i % 2 == 0, at, 0.3)));
    let mode = format!("\"{mode}\"");
    let extra = [
        ("shading.mode", mode.as_str()),
        ("camera.position", "[-0.017, 0.11, 0.22]"),
    ];
    Scene::from_str(&text, &path, &overrides(size, &extra)).expect("the bunny scene loads")
}

/// The bunny frames against Embree, `benches/peers/bunny-lit.toml` (`mode` "lit":
/// embree-bench's 4 attenuated point lights, smooth normals) or `bunny-depth.toml` ("depth":
/// its fixed range), at `size` (their scenes and derivation: `benches/peers/README.md`).
pub fn bunny_embree(mode: &str, size: (u32, u32)) -> Scene {
    let path = Path::new(ROOT).join(format!("benches/peers/bunny-{mode}.toml"));
    Scene::load_with(&path, &overrides(size, &[])).expect("the bunny's peer scene loads")
}

/// Scene text `text` (named `name`, for messages) at `size` with `mesh` of material
/// `material` added.
fn with_mesh(text: &str, name: &str, size: (u32, u32), mesh: Mesh, material: &str) -> Scene {
    let mut scene =
        Scene::from_str(text, Path::new(name), &overrides(size, &[])).expect("the scene loads");
    let material = scene
        .material_index(material)
        .expect("the mesh's material is in the scene");
    mesh.add_to(&mut scene, material);
    scene
}

/// `raylit bench`'s `sphere-mesh`: a UV sphere of 80,000 triangles (400 slices, 101 stacks,
/// exact normals) lit by 3 point lights and 1 directional, all with specular.
pub fn sphere(size: (u32, u32)) -> Scene {
    with_mesh(
        SPHERE_MESH,
        "sphere-mesh.toml",
        size,
        uv_sphere(400, 101),
        "glossy",
    )
}

/// `raylit bench`'s `sphere80k`: llvmpipe-bench's sphere (its vertices and triangles, exact
/// normals), camera, 4 point lights without falloff and Blinn-Phong material.
pub fn sphere_llvmpipe(size: (u32, u32)) -> Scene {
    with_mesh(
        SPHERE80K,
        "sphere80k.toml",
        size,
        uv_sphere(200, 201),
        "llvmpipe",
    )
}

/// Bare traversal: the renderer's BVH and the same camera rays (pixel centres), traced as
/// the renderer traces them, in packets of 8 x 8 pixels, with nothing but the closest hit.
/// Returns the number of hits.
pub fn traversal(renderer: &Renderer, scene: &Scene, (w, h): (u32, u32)) -> usize {
    let camera = Camera::new(&scene.camera, w, h);
    let accel = renderer.accel();
    (0..h.div_ceil(8))
        .into_par_iter()
        .map(|by| {
            let (mut rays, mut hits, mut found) = (Vec::with_capacity(64), vec![None; 64], 0);
            let mut centres = Vec::with_capacity(64);
            for bx in 0..w.div_ceil(8) {
                centres.clear();
                for y in 8 * by..(8 * by + 8).min(h) {
                    for x in 8 * bx..(8 * bx + 8).min(w) {
                        centres.push(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                    }
                }
                rays.clear();
                camera.rays(&centres, |o, d| rays.push((o, d)));
                let hits = &mut hits[..rays.len()];
                black_box(accel).closest_hits(&rays, hits);
                found += hits.iter().filter(|h| h.is_some()).count();
            }
            found
        })
        .sum()
}

/// `scenes/terrain.toml` at `size`, one sample per pixel; `None`, with a message, when its
/// mesh has not been generated (`cargo run --release --example terrain --
/// scenes/models/generated/terrain.obj`).
pub fn terrain(size: (u32, u32)) -> Option<Scene> {
    let terrain = Path::new(ROOT).join("scenes/terrain.toml");
    let mesh = Path::new(ROOT).join("scenes/models/generated/terrain.obj");
    if !mesh.exists() {
        println!(
            "skipping the terrain frame: {} is absent (see scenes/terrain.toml)",
            mesh.display()
        );
        return None;
    }
    Some(Scene::load_with(terrain, &overrides(size, &[])).expect("scenes/terrain.toml loads"))
}

/// `lit (N lights)` with N the lights that contribute, else the mode.
pub fn name(mode: &str, scene: &Scene) -> String {
    if mode == "lit" {
        let lights = scene.lights.iter().filter(|l| contributes(l)).count();
        format!("lit ({lights} lights)")
    } else {
        mode.to_string()
    }
}
