//! The scenes of the frame benches (`frame` and `ratios`): the bunny with 4 or 32 lights,
//! the 80,000-triangle sphere, the generated terrain, and bare traversal of a frame's
//! camera rays.

use std::f64::consts::{PI, TAU};
use std::fmt::Write as _;
use std::hint::black_box;
use std::path::Path;

use glam::Vec2;
use raylit::camera::Camera;
use raylit::render::contributes;
use raylit::{Renderer, Scene};
use rayon::prelude::*;

use super::support::quick;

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

/// Embree-bench's 4 default point lights as `[[light]]` tables for a mesh whose bounding box
/// has centre `c` and half diagonal `r`: at `c + r L_k`, diffuse = specular = intensity,
/// attenuation `1 / (1 + 0.09 s + 0.032 s²)` of `s = distance / r`.
fn embree_lights(c: [f64; 3], r: f64) -> String {
    const LIGHTS: [[f64; 6]; 4] = [
        [2.0, 3.0, 3.0, 0.90, 0.85, 0.80],
        [-3.0, 2.0, 1.0, 0.30, 0.40, 0.80],
        [1.0, 4.0, -2.0, 0.50, 0.50, 0.40],
        [-1.0, 1.0, 4.0, 0.30, 0.30, 0.30],
    ];
    let mut t = String::new();
    for [x, y, z, red, green, blue] in LIGHTS {
        let p = [c[0] + r * x, c[1] + r * y, c[2] + r * z];
        let i = [red, green, blue];
        let (kl, kq) = (0.09 / r, 0.032 / (r * r));
        writeln!(
            t,
            "[[light]]\ntype = \"point\"\nposition = {p:?}\ndiffuse = {i:?}\nspecular = {i:?}\nattenuation = [1, {kl}, {kq}]"
        )
        .expect("writing to a String");
    }
    t
}

/// The issue's bunny frames against Embree (`embree-bench --lit 16 --smooth`): the
/// traversal bench's camera, embree-bench's 4 attenuated point lights about the bunny's
/// bounding box ([`embree_lights`]), material diffuse = ambient = (0.8, 0.7, 0.6), specular
/// 0.3, shininess 32, global ambient 0.05, Blinn, local viewer, smooth normals. In `depth`
/// the range is `[d - R, d + R]` (d the eye's distance to the box centre, R its half
/// diagonal).
pub fn bunny_embree(mode: &str, size: (u32, u32)) -> Scene {
    let path = Path::new(ROOT).join("scenes/models/stanford-bunny.obj");
    let (eye, at) = ([-0.017, 0.11, 0.22], [-0.017, 0.11, 0.0]);
    let text = |lights: &str, depth: &str| {
        format!(
            r#"
[camera]
position = {eye:?}
look_at = {at:?}
fov = 45

[shading]
mode = "{mode}"
model = "blinn"
local_viewer = true
ambient = [0.05, 0.05, 0.05]
{depth}
{lights}
[[material]]
name = "embree"
ambient = [0.8, 0.7, 0.6]
diffuse = [0.8, 0.7, 0.6]
specular = [0.3, 0.3, 0.3]
shininess = 32

[[mesh]]
file = {:?}
material = "embree"
normals = "smooth"
"#,
            path.display().to_string()
        )
    };
    let toml = Path::new(ROOT).join("scenes/bunny-embree.toml");
    let load = |text: &str| {
        Scene::from_str(text, &toml, &overrides(size, &[])).expect("the bunny scene loads")
    };
    // The box of the mesh as loaded, for the lights and the range.
    let bare = load(&text("", ""));
    let (lo, hi) = bare.triangles.positions.iter().fold(
        (glam::DVec3::INFINITY, glam::DVec3::NEG_INFINITY),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let (c, r) = ((lo + hi) * 0.5, 0.5 * (hi - lo).length());
    let d = glam::DVec3::from(eye).distance(c);
    let range = format!("[depth_shading]\nrange = [{}, {}]\n", d - r, d + r);
    load(&text(&embree_lights(c.to_array(), r), &range))
}

/// Writes a unit UV sphere as an OBJ with exact vertex normals: `slices` around the y
/// axis, `stacks` from pole to pole, `2 slices (stacks - 1)` triangles (fans at the
/// poles), counter-clockwise seen from outside.
fn write_sphere(path: &Path, slices: usize, stacks: usize) -> std::io::Result<()> {
    let mut obj = String::new();
    let mut vertex = |[x, y, z]: [f64; 3]| {
        writeln!(obj, "v {x} {y} {z}\nvn {x} {y} {z}").expect("writing to a String");
    };
    vertex([0.0, 1.0, 0.0]);
    for j in 1..stacks {
        let theta = PI * j as f64 / stacks as f64;
        for i in 0..slices {
            let phi = TAU * i as f64 / slices as f64;
            let s = theta.sin();
            vertex([s * phi.cos(), theta.cos(), s * phi.sin()]);
        }
    }
    vertex([0.0, -1.0, 0.0]);
    // 1-based OBJ indices: the north pole is 1, ring j (1..stacks) starts at 2.
    let ring = |j: usize, i: usize| 2 + (j - 1) * slices + i % slices;
    let south = ring(stacks, 0);
    let mut face = |a: usize, b: usize, c: usize| {
        writeln!(obj, "f {a}//{a} {b}//{b} {c}//{c}").expect("writing to a String");
    };
    for i in 0..slices {
        face(1, ring(1, i + 1), ring(1, i));
        for j in 1..stacks - 1 {
            face(ring(j, i), ring(j + 1, i + 1), ring(j + 1, i));
            face(ring(j, i), ring(j, i + 1), ring(j + 1, i + 1));
        }
        face(south, ring(stacks - 1, i), ring(stacks - 1, i + 1));
    }
    std::fs::write(path, obj)
}

/// The 80,000-triangle sphere lit by 3 point lights and 1 directional, all with specular.
/// The eye distance 2.175 makes the silhouette's radius 0.625 frame heights
/// (`tan asin(1 / 2.175) = 1.25 tan 22.5°`).
pub fn sphere((w, h): (u32, u32)) -> Scene {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let obj = dir.path().join("sphere80k.obj");
    write_sphere(&obj, 400, 101).expect("the sphere's OBJ is written");
    let lights: String = (0..4)
        .map(|i| light(["point", "directional"][i / 3], i, 4, true, [0.0; 3], 4.0))
        .collect();
    let text = format!(
        r#"
[image]
width = {w}
height = {h}
background = [0.03, 0.03, 0.04, 1]

[camera]
position = [0, 0, 2.175]
look_at = [0, 0, 0]
fov = 45

[shading]
mode = "lit"
model = "blinn"
ambient = [0.08, 0.08, 0.08]
{lights}
[[material]]
name = "glossy"
ambient = [0.3, 0.15, 0.1]
diffuse = [0.7, 0.35, 0.2]
specular = [0.6, 0.6, 0.6]
shininess = 40

[[mesh]]
file = {:?}
material = "glossy"
"#,
        obj.display().to_string()
    );
    Scene::from_str(&text, &dir.path().join("sphere80k.toml"), &[]).expect("the sphere scene loads")
}

/// llvmpipe-bench's `sphere80k` (its mesh, camera, lights and material): a unit UV sphere
/// of 200 slices and 201 stacks (the same vertices and triangles as llvmpipe-bench's, exact
/// normals where it interpolates area-weighted ones), the eye at (0, 0, 2.2), fov 45, lit by
/// its 4 point lights without falloff, Blinn-Phong with diffuse (0.8, 0.7, 0.6), specular
/// 0.3, shininess 32 and ambient 0.05 of the diffuse colour, local viewer.
pub fn sphere_llvmpipe((w, h): (u32, u32)) -> Scene {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let obj = dir.path().join("sphere80k.obj");
    write_sphere(&obj, 200, 201).expect("the sphere's OBJ is written");
    let lights: String = [
        ([2.0, 3.0, 3.0], [0.60, 0.55, 0.50]),
        ([-3.0, 2.0, 1.0], [0.20, 0.25, 0.50]),
        ([1.0, 4.0, -2.0], [0.30, 0.30, 0.25]),
        ([-1.0, 1.0, 4.0], [0.15, 0.15, 0.15]),
    ]
    .iter()
    .map(|(p, i)| {
        format!(
            "[[light]]\ntype = \"point\"\nposition = {p:?}\ndiffuse = {i:?}\nspecular = {i:?}\n"
        )
    })
    .collect();
    let text = format!(
        r#"
[image]
width = {w}
height = {h}
samples = 1

[camera]
position = [0, 0, 2.2]
look_at = [0, 0, 0]
fov = 45

[shading]
mode = "lit"
model = "blinn"
local_viewer = true
ambient = [0.05, 0.05, 0.05]
{lights}
[[material]]
name = "llvmpipe"
ambient = [0.8, 0.7, 0.6]
diffuse = [0.8, 0.7, 0.6]
specular = [0.3, 0.3, 0.3]
shininess = 32

[[mesh]]
file = {:?}
material = "llvmpipe"
"#,
        obj.display().to_string()
    );
    Scene::from_str(&text, &dir.path().join("sphere80k.toml"), &[]).expect("the sphere scene loads")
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
