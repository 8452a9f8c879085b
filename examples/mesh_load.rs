//! Times scene loading (mesh files read, transformed, checked; no BVH, no render), the
//! scenes taken in turn so that each round measures them side by side.
//!
//! ```text
//! cargo run --release --example mesh_load -- ROUNDS SCENE.toml [SCENE.toml ...]
//! ```
//!
//! Prints each scene's median, fastest and slowest load in seconds, and its median as a
//! ratio of the first scene's.

use std::process::exit;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(rounds), true) = (
        args.first().and_then(|r| r.parse::<usize>().ok()),
        args.len() > 1,
    ) else {
        eprintln!("usage: mesh_load ROUNDS SCENE.toml [SCENE.toml ...]");
        exit(2)
    };
    let scenes = &args[1..];
    let mut times = vec![Vec::new(); scenes.len()];
    for _ in 0..rounds.max(1) {
        for (k, s) in scenes.iter().enumerate() {
            let start = Instant::now();
            let scene = raylit::Scene::load(s).unwrap_or_else(|e| {
                eprintln!("{e}");
                exit(1)
            });
            times[k].push(start.elapsed().as_secs_f64());
            drop(scene);
        }
    }
    let median = |t: &mut Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let first = median(&mut times[0]);
    for (s, t) in scenes.iter().zip(&mut times) {
        let m = median(t);
        println!(
            "{s}: median {m:.3} s (fastest {:.3}, slowest {:.3}), {:.2} x the first",
            t[0],
            t[t.len() - 1],
            m / first
        );
    }
}
