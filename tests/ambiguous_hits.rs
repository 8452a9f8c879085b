//! `raylit::accuracy::f32_against_f64` on a scene built so that some pixel rays run
//! exactly (in f64) through shared edges between faces of different flat normals: the
//! pixels where f32 and f64 meet different faces must be told apart, and every other
//! pixel must agree within 1e-4.
//!
//! A cone of `SPOKES` flat triangles around an apex near the view axis: spoke `k` (the edge
//! from the apex to base corner `k`, shared by faces `k - 1` and `k`) has its midpoint on
//! the ray through the centre of pixel `SPOKE_PIXELS[k]`, so that ray meets the edge
//! within f64 rounding and f32 and f64 pick a side each.

mod common;

use std::f64::consts::TAU;

use common::*;
use glam::{DVec3, Vec2};
use raylit::{Precision, Renderer};

const SPOKES: usize = 16;
const SIZE: usize = 48;
const TOL: f64 = 1e-4;

/// The pixel whose centre ray passes through the midpoint of spoke `k`.
fn spoke_pixel(k: usize) -> (usize, usize) {
    let a = TAU * (k as f64 + 0.3) / SPOKES as f64;
    let r = 0.3 * SIZE as f64;
    let c = SIZE as f64 / 2.0;
    ((c + r * a.cos()) as usize, (c - r * a.sin()) as usize)
}

fn cone_scene() -> Scene {
    let camera = Camera::perspective(v3(0.13, 0.21, 3.7), v3(0.02, -0.03, 0.0), 40.0);
    let (f, r, u) = camera.basis();
    // Off the view axis by a fraction of a pixel, so that no other pixel centre lies on
    // a spoke's image (as it would with the apex at the image centre, a pixel corner).
    let apex = camera.position + f * 2.9 + r * 0.0137 + u * 0.0093;
    let mut positions = vec![apex];
    for k in 0..SPOKES {
        let (i, j) = spoke_pixel(k);
        let (o, d) = camera.ray(SIZE, SIZE, i as f64 + 0.5, j as f64 + 0.5);
        // The midpoint 3.3 along the ray, behind the apex: the base corner is twice as
        // far from the apex.
        let mid = o + d * 3.3;
        positions.push(2.0 * mid - apex);
    }
    // Face k: apex, corner k, corner k + 1 (counter-clockwise towards the eye, since the
    // corners go counter-clockwise in the image).
    let faces = (0..SPOKES)
        .map(|k| [0, 1 + k, 1 + (k + 1) % SPOKES])
        .collect();
    let mut mesh = Mesh::new(positions, faces, "matte");
    mesh.normal_mode = Normals::Flat;
    let mut s = Scene::new(SIZE, SIZE, camera);
    s.background = [0.1, 0.1, 0.1, 1.0];
    let mut matte = Material::new("matte");
    matte.diffuse = v3(0.8, 0.7, 0.6);
    s.materials.push(matte);
    s.lights.push(Light::point(v3(1.5, 2.5, 4.0)));
    s.meshes.push(mesh);
    s
}

/// The f64 colour of face `k` at `point`, from its flat normal (`docs/lighting.md`).
fn face_colour(s: &Scene, k: usize, point: DVec3) -> DVec3 {
    let m = &s.meshes[0];
    let [a, b, c] = m.faces[k].map(|i| m.positions[i]);
    let n = (b - a).cross(c - a).normalize();
    let v = s.camera.viewer(point, s.shading.local_viewer);
    lighting(point, n, v, &s.materials[0], &s.lights, &s.shading).sum()
}

#[test]
fn hits_on_the_other_side_of_a_crease_are_told_apart() {
    let dir = tempfile::tempdir().unwrap();
    let scene = cone_scene();
    let loaded = raylit::Scene::load(scene.write(dir.path())).unwrap();
    let report = raylit::accuracy::f32_against_f64(&loaded, TOL);

    // Which spoke rays meet different faces in the two precisions, traced one by one.
    let r32 = Renderer::new(&loaded, None, Precision::F32);
    let r64 = Renderer::new(&loaded, None, Precision::F64);
    let centre = Vec2::splat(0.5);
    let mut flipped = Vec::new();
    for k in 0..SPOKES {
        let (i, j) = spoke_pixel(k);
        let prim = |r: &Renderer| r.surface_at(i as u32, j as u32, centre).unwrap().prim_id;
        let (p32, p64) = (prim(&r32) as usize, prim(&r64) as usize);
        let sides = [(k + SPOKES - 1) % SPOKES, k];
        assert!(
            sides.contains(&p32) && sides.contains(&p64),
            "spoke {k}: faces {p32} (f32), {p64} (f64), expected {sides:?}"
        );
        if p32 != p64 {
            flipped.push(k);
        }
    }
    assert!(
        !flipped.is_empty(),
        "no spoke ray met different faces in f32 and f64"
    );
    // Each flip changes its pixel by the difference of the two faces' colours, far more
    // than the tolerance (the faces differ in normal by 22.5 degrees around the axis).
    let steps: Vec<f64> = flipped
        .iter()
        .map(|&k| {
            let m = &scene.meshes[0];
            let mid = (m.positions[0] + m.positions[1 + k]) / 2.0;
            let left = face_colour(&scene, (k + SPOKES - 1) % SPOKES, mid);
            (left - face_colour(&scene, k, mid)).abs().max_element()
        })
        .collect();
    let (lo, hi) = steps.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &s| {
        (lo.min(s), hi.max(s))
    });
    assert!(
        lo > 10.0 * TOL,
        "colour steps at the flipped spokes: {steps:?}"
    );

    println!("spokes meeting different faces: {flipped:?}; {report:?}");
    assert_eq!(
        report.ambiguous,
        flipped.len(),
        "{report:?}, flipped {flipped:?}"
    );
    assert_eq!(report.over, report.ambiguous, "{report:?}");
    assert!(report.same_prim_max_abs <= TOL, "{report:?}");
    assert!(
        (report.max_abs - hi).abs() < 1e-4,
        "max abs {} against the largest colour step {hi}",
        report.max_abs
    );
    assert_eq!(report.coverage, 0);
    assert!(report.pixels > SIZE * SIZE / 4, "{report:?}");
}
