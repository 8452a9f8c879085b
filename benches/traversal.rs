//! Closest-hit primary rays per second at 1920x1080 from a fixed camera, 1 thread and all
//! threads, on the Stanford bunny and, when present, the big meshes under `models/big/`
//! (skipped with a message when absent); and the BVH build time of every preset on the
//! bunny. Rays are generated up front; one element is one ray.
//!
//! `RAYLIT_BENCH_QUICK=1` traces a 480x270 image and shortens the measurement.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Vec2, Vec3A};
use raylit::camera::Camera;
use raylit::geometry::{Accel, BvhPreset};
use raylit::Scene;
use rayon::prelude::*;

mod support;
use support::{config, quick};

fn size() -> (u32, u32) {
    if quick() {
        (480, 270)
    } else {
        (1920, 1080)
    }
}

struct Mesh {
    name: &'static str,
    file: &'static str,
    eye: [f64; 3],
    at: [f64; 3],
}

const MESHES: [Mesh; 3] = [
    Mesh {
        name: "bunny",
        file: "scenes/models/stanford-bunny.obj",
        eye: [-0.017, 0.11, 0.22],
        at: [-0.017, 0.11, 0.0],
    },
    Mesh {
        name: "dragon",
        file: "models/big/dragon_vrip.obj",
        eye: [-0.006, 0.125, 0.22],
        at: [-0.006, 0.125, 0.0],
    },
    Mesh {
        name: "terrain2m",
        file: "models/big/terrain2m.obj",
        eye: [0.0, 0.9, 0.6],
        at: [0.0, 0.0, 0.0],
    },
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scene of one mesh seen from `eye`, or `None` (with a message) when the file is absent.
fn load(mesh: &Mesh, (w, h): (u32, u32)) -> Option<Scene> {
    let file = root().join(mesh.file);
    if !file.exists() {
        println!(
            "traversal: skipping {} ({} not found)",
            mesh.name,
            file.display()
        );
        return None;
    }
    let text = format!(
        r#"
[image]
width = {w}
height = {h}

[camera]
position = {:?}
look_at = {:?}
fov = 45

[[material]]
name = "m"
diffuse = [0.8, 0.8, 0.8]

[[mesh]]
file = {:?}
material = "m"
"#,
        mesh.eye,
        mesh.at,
        file.display().to_string()
    );
    match Scene::from_str(&text, &root().join("bench.toml"), &[]) {
        Ok(s) => Some(s),
        Err(e) => {
            println!("traversal: skipping {}: {e}", mesh.name);
            None
        }
    }
}

fn rays(scene: &Scene) -> Vec<(Vec3A, Vec3A)> {
    let (w, h) = (scene.image.width, scene.image.height);
    let camera = Camera::new(&scene.camera, w, h);
    let centres: Vec<Vec2> = (0..h)
        .flat_map(|y| (0..w).map(move |x| Vec2::new(x as f32 + 0.5, y as f32 + 0.5)))
        .collect();
    let mut rays = Vec::with_capacity(centres.len());
    camera.rays(&centres, |o, d| rays.push((o, d)));
    rays
}

/// The same rays reordered in blocks of 8 x 8 pixels, as the renderer traces them.
fn blocked(rays: &[(Vec3A, Vec3A)], (w, h): (u32, u32)) -> Vec<(Vec3A, Vec3A)> {
    let (w, h) = (w as usize, h as usize);
    (0..h.div_ceil(8))
        .flat_map(|by| (0..w.div_ceil(8)).map(move |bx| (bx, by)))
        .flat_map(|(bx, by)| {
            (8 * by..(8 * by + 8).min(h))
                .flat_map(move |y| (8 * bx..(8 * bx + 8).min(w)).map(move |x| y * w + x))
        })
        .map(|i| rays[i])
        .collect()
}

/// Packets of up to 64 rays (`Accel::closest_hits`), over rays in blocks of 8 x 8.
fn trace_packets(accel: &Accel, rays: &[(Vec3A, Vec3A)]) -> usize {
    rays.par_chunks(4096)
        .map(|chunk| {
            let mut hits = vec![None; chunk.len()];
            accel.closest_hits(chunk, &mut hits);
            hits.iter().filter(|h| h.is_some()).count()
        })
        .sum()
}

fn trace_all(accel: &Accel, rays: &[(Vec3A, Vec3A)]) -> usize {
    rays.par_chunks(4096)
        .map(|chunk| {
            chunk
                .iter()
                .filter(|&&(o, d)| accel.closest_hit(o, d).is_some())
                .count()
        })
        .sum()
}

/// The baseline: obvhs's own `ray_traverse` over the same tree and leaf tests.
fn trace_all_stock(accel: &Accel, rays: &[(Vec3A, Vec3A)]) -> usize {
    rays.par_chunks(4096)
        .map(|chunk| {
            chunk
                .iter()
                .filter(|&&(o, d)| accel.closest_hit_stock(o, d).is_some())
                .count()
        })
        .sum()
}

fn traversal(c: &mut Criterion) {
    let (w, h) = size();
    let threads = rayon::current_num_threads();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    let mut group = c.benchmark_group(format!("traversal/closest_hit {w}x{h}"));
    group.throughput(Throughput::Elements(u64::from(w) * u64::from(h)));
    for mesh in &MESHES {
        let Some(scene) = load(mesh, (w, h)) else {
            continue;
        };
        let camera = Camera::new(&scene.camera, w, h);
        let faces = scene.triangles.faces.len();
        // The tree for tracing a great many rays: what a caller rendering frame after
        // frame gets by asking for it.
        let preset = BvhPreset::auto(faces, u64::MAX);
        let accel = Accel::build(&scene.triangles, &scene.spheres, camera.eye, preset);
        let rays = rays(&scene);
        let blocks = blocked(&rays, (w, h));
        let hits = trace_all(&accel, &rays);
        assert_eq!(
            hits,
            trace_packets(&accel, &blocks),
            "packets hit as many rays"
        );
        println!(
            "traversal: {} {faces} triangles, bvh {preset:?}, {hits} of {} rays hit",
            mesh.name,
            rays.len()
        );
        group.bench_function(BenchmarkId::new(mesh.name, "1thread"), |b| {
            b.iter(|| one.install(|| trace_all(black_box(&accel), black_box(&rays))));
        });
        group.bench_function(BenchmarkId::new(mesh.name, "packets-1thread"), |b| {
            b.iter(|| one.install(|| trace_packets(black_box(&accel), black_box(&blocks))));
        });
        group.bench_function(BenchmarkId::new(mesh.name, "obvhs-stock-1thread"), |b| {
            b.iter(|| one.install(|| trace_all_stock(black_box(&accel), black_box(&rays))));
        });
        group.bench_function(
            BenchmarkId::new(mesh.name, format!("{threads}threads")),
            |b| {
                b.iter(|| trace_all(black_box(&accel), black_box(&rays)));
            },
        );
        group.bench_function(
            BenchmarkId::new(mesh.name, format!("packets-{threads}threads")),
            |b| {
                b.iter(|| trace_packets(black_box(&accel), black_box(&blocks)));
            },
        );
        if preset != BvhPreset::VerySlow {
            // The best tree obvhs builds (`--bvh very_slow`), as Embree's HIGH build is.
            let best = Accel::build(
                &scene.triangles,
                &scene.spheres,
                camera.eye,
                BvhPreset::VerySlow,
            );
            group.bench_function(
                BenchmarkId::new(mesh.name, "packets-1thread-very_slow"),
                |b| {
                    b.iter(|| one.install(|| trace_packets(black_box(&best), black_box(&blocks))));
                },
            );
        }
    }
    group.finish();
}

fn build(c: &mut Criterion) {
    let Some(scene) = load(&MESHES[0], (64, 64)) else {
        return;
    };
    let camera = Camera::new(&scene.camera, 64, 64);
    let mut group = c.benchmark_group("traversal/bvh_build bunny");
    group.throughput(Throughput::Elements(scene.triangles.faces.len() as u64));
    for preset in BvhPreset::ALL {
        group.bench_function(format!("{preset:?}"), |b| {
            b.iter(|| {
                Accel::build(
                    black_box(&scene.triangles),
                    &scene.spheres,
                    camera.eye,
                    preset,
                )
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = config();
    targets = traversal, build
}
criterion_main!(benches);
