//! Whole 1080p frames (`Renderer::render`: rays, shading and film), each group next to bare
//! closest-hit traversal of the same camera rays, so the overhead over traversal is visible:
//!
//! - `frame/bunny`: `scenes/bunny.toml` in `lit` with its 4 lights and with 32 (its 4 and 28
//!   generated directional, point and spot lights, half of them with specular), in `depth`
//!   (as for PNG output, and with the EXR layers) and in `unlit`, on the global pool. The
//!   camera is the traversal bench's: eye (-0.017, 0.11, 0.22), looking at (-0.017, 0.11,
//!   0), fov 45.
//! - `frame/sphere80k`: a unit UV sphere of 80,000 triangles with exact vertex normals
//!   (`raylit bench`'s `sphere-mesh`, made in code), `lit` by 4 specular lights (3 point, 1
//!   directional) on a shiny material, on a 2-thread and a 1-thread pool. Its silhouette is
//!   1.25 frame heights across: about 62 % of the pixels hit it.
//! - `frame/issue21`: issue 21's frames against its peers, the bunny `lit` by embree-bench's
//!   4 attenuated point lights and its fixed-range `depth` frame on one thread, and
//!   llvmpipe-bench's 80k sphere `lit` on two (the scenes of the `ratios` bench's cases 6
//!   to 8).
//! - `frame/terrain`: the terrain scene's depth frame, when its mesh has been generated
//!   (`cargo run --release --example terrain -- scenes/models/generated/terrain.obj`).
//!
//! Frames render into one film reused from frame to frame (`Renderer::render_into`), as a
//! viewer reuses its frame buffer; `new film` rows allocate a film per frame
//! (`Renderer::render`), whose pages the system then zeroes as they are first written.
//!
//! `RAYLIT_BENCH_QUICK=1` renders 480x270 and shortens the measurement.

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use raylit::{Precision, Renderer};

mod scenes;
mod support;
use scenes::{bunny, bunny_embree, name, size, sphere, sphere_llvmpipe, terrain, traversal};
use support::config;

/// A group `frame/{name} {w}x{h}` whose element is one pixel.
fn group<'a>(c: &'a mut Criterion, name: &str, (w, h): (u32, u32)) -> BenchmarkGroup<'a, WallTime> {
    let mut group = c.benchmark_group(format!("frame/{name} {w}x{h}"));
    group.throughput(Throughput::Elements(u64::from(w) * u64::from(h)));
    group
}

/// Frames of `renderer` into one reused film.
fn frames(b: &mut criterion::Bencher, renderer: &Renderer) {
    let mut film = renderer.render(&|_| {});
    b.iter(|| renderer.render_into(&mut film, &|_| {}));
}

fn bunny_frames(c: &mut Criterion) {
    let size = size();
    let mut group = group(c, "bunny", size);
    for (mode, extra) in [("lit", 0), ("lit", 28), ("depth", 0), ("unlit", 0)] {
        let scene = bunny(mode, size, extra);
        let renderer = Renderer::new(&scene, None, Precision::F32).with_layers(false);
        group.bench_function(name(mode, &scene), |b| frames(b, &renderer));
        if mode == "depth" {
            let layered = Renderer::new(&scene, None, Precision::F32);
            group.bench_function("depth + EXR layers", |b| frames(b, &layered));
            group.bench_function("depth, new film", |b| b.iter(|| renderer.render(&|_| {})));
            group.bench_function("traversal only", |b| {
                b.iter(|| traversal(&renderer, &scene, size))
            });
        }
    }
    group.finish();
}

fn sphere_frames(c: &mut Criterion) {
    let size = size();
    let scene = sphere(size);
    let renderer = Renderer::new(&scene, None, Precision::F32).with_layers(false);
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
    };
    let (two, one) = (pool(2), pool(1));
    println!(
        "frame: sphere80k {} triangles, {} of {} rays hit",
        renderer.triangle_count(),
        traversal(&renderer, &scene, size),
        size.0 * size.1
    );
    let lit = name("lit", &scene);
    let mut group = group(c, "sphere80k", size);
    group.bench_function(format!("{lit}, 2 threads"), |b| {
        two.install(|| frames(b, &renderer))
    });
    group.bench_function(format!("{lit}, 1 thread"), |b| {
        one.install(|| frames(b, &renderer))
    });
    group.bench_function("traversal only, 2 threads", |b| {
        b.iter(|| two.install(|| traversal(&renderer, &scene, size)))
    });
    group.finish();
}

/// Issue 21's frames against its peers: the bunny under embree-bench's 4 lights and its
/// fixed-range `depth` frame on one thread, llvmpipe-bench's sphere on two.
fn issue_frames(c: &mut Criterion) {
    let size = size();
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
    };
    let (two, one) = (pool(2), pool(1));
    let mut group = group(c, "issue21", size);
    for mode in ["lit", "depth"] {
        let scene = bunny_embree(mode, size);
        let renderer = Renderer::new(&scene, None, Precision::F32).with_layers(false);
        group.bench_function(format!("bunny {mode}, Embree's lights, 1 thread"), |b| {
            one.install(|| frames(b, &renderer))
        });
    }
    let scene = sphere_llvmpipe(size);
    let renderer = Renderer::new(&scene, None, Precision::F32).with_layers(false);
    group.bench_function("sphere80k llvmpipe's lit, 2 threads", |b| {
        two.install(|| frames(b, &renderer))
    });
    group.finish();
}

fn terrain_frames(c: &mut Criterion) {
    let size = size();
    let Some(scene) = terrain(size) else {
        return;
    };
    let renderer = Renderer::new(&scene, None, Precision::F32).with_layers(false);
    let mut group = group(c, "terrain", size);
    group.bench_function("depth", |b| frames(b, &renderer));
    group.bench_function("depth, new film", |b| b.iter(|| renderer.render(&|_| {})));
    group.bench_function("traversal only", |b| {
        b.iter(|| traversal(&renderer, &scene, size))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = config();
    targets = bunny_frames, sphere_frames, issue_frames, terrain_frames
}
criterion_main!(benches);
