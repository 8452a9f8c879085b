//! f32 against the f64 reference for scene files: the table of `docs/accuracy.md`.
//!
//! ```text
//! cargo run --release --example accuracy-table -- [SCENE.toml]... [--tol T]
//! ```
//!
//! Without scenes, every `scenes/*.toml`. Each is rendered in f32 and in f64 at its own
//! size and samples (`raylit::accuracy::f32_against_f64`); a row gives RGBA max abs, RMSE
//! and PSNR over the pixels the f64 render covers, the pixels over T (default 1e-4), how
//! many of those have a sample that met a different primitive in f32 than in f64, and the
//! max abs over the other pixels. A scene that does not load is reported and skipped.

use std::path::PathBuf;
use std::process::exit;

fn main() {
    let mut tol = 1e-4;
    let mut scenes = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--tol" {
            match args.next().and_then(|t| t.parse().ok()) {
                Some(t) => tol = t,
                None => usage(),
            }
        } else if a.starts_with('-') {
            usage();
        } else {
            scenes.push(PathBuf::from(a));
        }
    }
    if scenes.is_empty() {
        let dir = std::fs::read_dir("scenes").unwrap_or_else(|e| {
            eprintln!("scenes/: {e} (run from the repository root, or name the scenes)");
            exit(1)
        });
        scenes = dir
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        scenes.sort();
    }
    println!(
        "| scene | max abs | at | RMSE | PSNR (dB) | pixels > {tol:e} | ambiguous | \
         same-primitive max abs | at |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|---:|---|");
    for path in &scenes {
        let name = path.file_stem().unwrap_or_default().to_string_lossy();
        let scene = match raylit::Scene::load(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("skipped {}: {e}", path.display());
                continue;
            }
        };
        let e = raylit::accuracy::f32_against_f64(&scene, tol);
        let ([x, y], [sx, sy]) = (e.worst, e.same_prim_worst);
        println!(
            "| {name} | {:.2e} | ({x}, {y}) | {:.1e} | {:.1} | {} | {} | {:.2e} | ({sx}, {sy}) |",
            e.max_abs, e.rmse, e.psnr, e.over, e.ambiguous, e.same_prim_max_abs
        );
        if e.coverage > 0 {
            println!(
                "|   {name}: {} pixels hit in one precision only |",
                e.coverage
            );
        }
    }
}

fn usage() -> ! {
    eprintln!("usage: accuracy-table [SCENE.toml]... [--tol T]");
    exit(2)
}
