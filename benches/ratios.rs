//! The speed targets as ratios measured side by side: each frame alternates with its
//! baseline (bare traversal of the same camera rays, or another mode's frame) `ROUNDS`
//! times, so both see the same machine at the same moments, and the fastest of each is
//! compared (on a shared, noisy machine the minimum is the least disturbed measurement; the
//! medians are printed beside). 1080p, one sample per pixel, no EXR layers, into a reused
//! film, all threads unless stated; the scenes are those of the `frame` bench.
//!
//! Cases 6 to 8 are issue 21's frames: the bunny `lit` by embree-bench's 4 lights over its
//! `depth` frame and that over bare traversal, on one thread (with their Mrays/s, to set
//! beside embree-bench's), and llvmpipe-bench's sphere on two threads (frames/s, beside
//! llvmpipe's).
//!
//! `cargo bench --bench ratios` (`RAYLIT_BENCH_QUICK=1`: 480x270, 3 rounds).

use std::time::Instant;

use raylit::{Precision, Renderer, Scene};

mod scenes;
// Shared with the criterion benches, whose settings (`config`) this one does not use.
#[allow(dead_code)]
mod support;
use scenes::{bunny, bunny_embree, name, size, sphere, sphere_llvmpipe, terrain, traversal};
use support::quick;

/// A frame of `renderer` into a reused film.
fn frame<'a>(renderer: &'a Renderer) -> impl FnMut() + 'a {
    let mut film = renderer.render(&|_| {});
    move || renderer.render_into(&mut film, &|_| {})
}

/// Bare traversal of `scene`'s camera rays on `renderer`'s BVH.
fn bare<'a>(renderer: &'a Renderer, scene: &'a Scene) -> impl FnMut() + 'a {
    let size = (scene.image.width, scene.image.height);
    move || {
        std::hint::black_box(traversal(renderer, scene, size));
    }
}

/// Seconds of each run of `f`, `rounds` of them, alternating with `g`'s.
fn side_by_side(rounds: usize, mut f: impl FnMut(), mut g: impl FnMut()) -> [Vec<f64>; 2] {
    let time = |h: &mut dyn FnMut()| {
        let started = Instant::now();
        h();
        started.elapsed().as_secs_f64()
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        a.push(time(&mut f));
        b.push(time(&mut g));
    }
    [a, b]
}

/// The renderer for PNG output: no EXR layers.
fn lean(scene: &Scene) -> Renderer<'_> {
    Renderer::new(scene, None, Precision::F32).with_layers(false)
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One row: `what` over `over`, both timed side by side, against the issue's `target` for
/// the ratio of the minima, if it sets one.
fn row(what: &str, over: &str, target: Option<f64>, [a, b]: &[Vec<f64>; 2]) {
    let ratio = min(a) / min(b);
    let (target, verdict) = match target {
        // The targets are for 1080p frames: a quick run's are not judged.
        Some(t) if !quick() => (format!("<={t}"), if ratio <= t { "met" } else { "not met" }),
        _ => ("-".to_string(), ""),
    };
    println!(
        "{what:<34} {over:<22} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {ratio:>7.3} {:>7.3} {target:>6} {verdict}",
        1e3 * min(a),
        1e3 * median(a),
        1e3 * min(b),
        1e3 * median(b),
        median(a) / median(b),
    );
}

/// The cases, each run in a process of its own (`--case N`): measured one after another in
/// one process, a later case ran up to 15 % slower, its bare traversal too (the heap the
/// earlier ones left behind), so each starts from a fresh one.
const CASES: usize = 9;

fn main() {
    let case = std::env::args()
        .skip_while(|a| a != "--case")
        .nth(1)
        .and_then(|n| n.parse::<usize>().ok());
    let Some(case) = case else {
        println!(
            "ratios {}x{}, {} rounds side by side, {} threads; ms: min, median of each",
            size().0,
            size().1,
            rounds(),
            rayon::current_num_threads()
        );
        println!(
            "{:<34} {:<22} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>6}",
            "frame", "over", "min", "median", "min", "median", "ratio", "median", "target"
        );
        let exe = std::env::current_exe().expect("the bench's own path");
        for case in 0..CASES {
            let status = std::process::Command::new(&exe)
                .args(["--case", &case.to_string()])
                .status()
                .expect("the bench runs itself");
            assert!(status.success(), "case {case} failed");
        }
        return;
    };
    run(case);
}

fn rounds() -> usize {
    if quick() {
        3
    } else {
        15
    }
}

/// Case `case` of [`CASES`].
fn run(case: usize) {
    let (size, rounds) = (size(), rounds());
    match case {
        0 => {
            if let Some(scene) = terrain(size) {
                let r = lean(&scene);
                let t = side_by_side(rounds, frame(&r), bare(&r, &scene));
                row("terrain depth", "traversal", Some(1.1), &t);
            }
        }
        1 => {
            let (lit, depth) = (bunny("lit", size, 0), bunny("depth", size, 0));
            let (r, depth_r) = (lean(&lit), lean(&depth));
            let t = side_by_side(rounds, frame(&r), frame(&depth_r));
            row(
                &format!("bunny {}", name("lit", &lit)),
                "bunny depth",
                Some(1.25),
                &t,
            );
        }
        2 => {
            let lit = bunny("lit", size, 28);
            let r = lean(&lit);
            let t = side_by_side(rounds, frame(&r), bare(&r, &lit));
            row(
                &format!("bunny {}", name("lit", &lit)),
                "traversal",
                Some(2.0),
                &t,
            );
        }
        3 => {
            let depth = bunny("depth", size, 0);
            let r = lean(&depth);
            let t = side_by_side(rounds, frame(&r), bare(&r, &depth));
            row("bunny depth", "traversal", None, &t);
        }
        4 => {
            let unlit = bunny("unlit", size, 0);
            let r = lean(&unlit);
            let t = side_by_side(rounds, frame(&r), bare(&r, &unlit));
            row("bunny unlit", "traversal", None, &t);
        }
        5 => sphere_case(size, rounds),
        6 | 7 => {
            // The frames against Embree's, on one thread: the lit frame over the
            // depth frame, and the depth frame over bare traversal.
            let depth = bunny_embree("depth", size);
            let depth_r = lean(&depth);
            let pool = pool(1);
            if case == 6 {
                let lit = bunny_embree("lit", size);
                let r = lean(&lit);
                let t = pool.install(|| side_by_side(rounds, frame(&r), frame(&depth_r)));
                row(
                    "bunny lit (Embree's 4), 1 thr.",
                    "bunny depth, 1 thr.",
                    None,
                    &t,
                );
                mrays("bunny lit (Embree's 4), 1 thread", size, &t[0]);
            } else {
                let t =
                    pool.install(|| side_by_side(rounds, frame(&depth_r), bare(&depth_r, &depth)));
                row("bunny depth (range), 1 thr.", "traversal, 1 thr.", None, &t);
                mrays("bunny depth (range), 1 thread", size, &t[0]);
            }
        }
        _ => {
            // llvmpipe-bench's sphere80k on 2 threads, against its frames per second.
            let scene = sphere_llvmpipe(size);
            let r = lean(&scene);
            let t = pool(2).install(|| side_by_side(rounds, frame(&r), bare(&r, &scene)));
            row(
                "sphere80k llvmpipe's lit, 2 thr.",
                "traversal, 2 threads",
                None,
                &t,
            );
            println!(
                "sphere80k llvmpipe's lit, 2 threads: {:.1} frames/s (median {:.1})",
                1.0 / min(&t[0]),
                1.0 / median(&t[0])
            );
        }
    }
}

/// A pool of `threads` worker threads.
fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

/// Prints the camera rays per second of the fastest and the median of `times` (seconds per
/// frame of `size`), to set beside embree-bench's Mrays/s.
fn mrays(what: &str, (w, h): (u32, u32), times: &[f64]) {
    let rays = f64::from(w) * f64::from(h) / 1e6;
    println!(
        "{what}: {:.1} Mrays/s (median {:.1})",
        rays / min(times),
        rays / median(times)
    );
}

/// The sphere on 2 threads: frames per second against the 25 of the target (a frame of at
/// most 40 ms), over its traversal for the overhead.
fn sphere_case(size: (u32, u32), rounds: usize) {
    let scene = sphere(size);
    let r = lean(&scene);
    let t = pool(2).install(|| side_by_side(rounds, frame(&r), bare(&r, &scene)));
    row(
        "sphere80k lit (4 lights), 2 thr.",
        "traversal, 2 threads",
        None,
        &t,
    );
    let fps = 1.0 / min(&t[0]);
    println!(
        "sphere80k lit (4 lights), 2 threads: {fps:.1} frames/s (median {:.1}){}",
        1.0 / median(&t[0]),
        match (quick(), fps >= 25.0) {
            (true, _) => "",
            (false, true) => "; target >= 25: met",
            (false, false) => "; target >= 25: not met",
        }
    );
}
