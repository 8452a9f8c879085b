//! `raylit bench`: speed against error for a suite of scenes.
//!
//! Without a scene named it runs the built-in suite ([`suite`]), which needs no file. For
//! each scene: a float64 reference render (1 sample per pixel) and a 256-sample
//! float64 reference for the multi-sample variants, then one row per variant with its
//! time per frame (median of several renders, BVH build excluded), throughput and error
//! against the matching reference (the `RGBA` layer of [`raylit::compare::compare`]).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use raylit::compare::compare;
use raylit::geometry::BvhPreset;
use raylit::{Film, Precision, Renderer, Scene};
use serde::Serialize;

mod shared;
mod suite;

use suite::{Builtin, SUITE};

/// Where zero errors are drawn on the log-scale plot.
const ERROR_FLOOR: f64 = 1e-9;

const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// Sizes and repetitions of a run.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Image size of the 1-sample variants.
    pub size: (u32, u32),
    /// Image size of the multi-sample variants and their 256-sample reference.
    pub spp_size: (u32, u32),
    /// Samples per pixel of the multi-sample reference.
    pub reference_spp: u32,
    /// Renders per variant; the median time is reported.
    pub repeats: usize,
}

impl Settings {
    /// The full run (`quick = false`) or the short CI run.
    #[must_use]
    pub fn new(quick: bool) -> Settings {
        if quick {
            Settings {
                size: (160, 120),
                spp_size: (64, 48),
                reference_spp: 256,
                repeats: 1,
            }
        } else {
            Settings {
                size: (480, 360),
                spp_size: (240, 180),
                reference_spp: 256,
                repeats: 3,
            }
        }
    }
}

/// One row of the table: the columns of the design's `interface.md`, in order, plus the BVH
/// build time (JSON and the printed table only).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The scene file's stem, or the built-in scene's name.
    pub scene: String,
    /// `f32`, `f64`, `f32-png`, `f32-1thread`, `f32-single-ray`, `spp4`, `spp4-png`, …,
    /// `bvh-<preset>`.
    pub variant: String,
    /// `f32` or `f64`.
    pub precision: String,
    /// Samples per pixel.
    pub samples: u32,
    /// Worker threads.
    pub threads: usize,
    /// Median wall time of one frame, BVH build excluded.
    pub time_s: f64,
    /// Width × height × samples / time / 1e6 (misses included).
    pub mrays_s: f64,
    /// Shaded samples (pixels with a hit × samples) / time / 1e6.
    pub mshades_s: f64,
    /// Largest absolute RGBA difference from the reference.
    pub max_abs: f64,
    /// RMSE of RGBA against the reference.
    pub rmse: f64,
    /// PSNR (peak 1) against the reference; infinite (JSON `null`) when equal.
    pub psnr: f64,
    /// Wall time of the BVH build of this variant's renderer.
    pub bvh_s: f64,
}

/// A scene to benchmark: a file, or one of the built-in suite.
enum Source<'a> {
    File(&'a Path),
    Builtin(&'static Builtin),
}

impl Source<'_> {
    /// The `scene` column: the file's stem, or the built-in scene's name.
    fn name(&self) -> String {
        match self {
            Source::File(path) => path.file_stem().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into(),
            ),
            Source::Builtin(b) => b.name.to_string(),
        }
    }

    /// The scene at `w` x `h` pixels with `spp` samples per pixel.
    fn load(&self, (w, h): (u32, u32), spp: u32) -> Result<Scene> {
        let overrides = [
            ("image.width".to_string(), w.to_string()),
            ("image.height".to_string(), h.to_string()),
            ("image.samples".to_string(), spp.to_string()),
        ];
        Ok(match self {
            Source::File(path) => Scene::load_with(path, &overrides)?,
            Source::Builtin(b) => b.load(&overrides)?,
        })
    }
}

/// Runs the benchmark on `scenes` (the built-in suite when empty), prints the table and,
/// with `out`, writes `bench.csv`, `bench.json` and `bench.png` there.
pub fn run(
    scenes: &[PathBuf],
    out: Option<&Path>,
    quick: bool,
    threads: Option<usize>,
) -> Result<()> {
    let settings = Settings::new(quick);
    let sources: Vec<Source> = if scenes.is_empty() {
        SUITE.iter().map(Source::Builtin).collect()
    } else {
        scenes.iter().map(|p| Source::File(p)).collect()
    };
    // Every scene is loaded once before the minutes of benchmarks: a missing or broken one
    // is an error before any is run.
    for source in &sources {
        source.load(settings.size, 1)?;
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the directory", dir.display()))?;
        crate::output::check_writable(&dir.join("bench.png"))?;
    }
    let all = raylit::render::thread_pool(threads)?;
    let one = raylit::render::thread_pool(Some(1))?;
    let mut rows = Vec::new();
    for source in &sources {
        eprintln!("bench: {}", source.name());
        rows.extend(bench_scene(source, &settings, &all, &one)?);
    }
    print_table(&rows);
    if let Some(dir) = out {
        write_csv(&rows, &dir.join("bench.csv"))?;
        let json = serde_json::to_string_pretty(&rows)?;
        raylit::output::write_atomically(&dir.join("bench.json"), json.as_bytes())?;
        plot(&rows, &dir.join("bench.png"))?;
        eprintln!(
            "bench: wrote {}/bench.csv, bench.json, bench.png",
            dir.display()
        );
    }
    Ok(())
}

/// A renderer's frames: the median time, the first and the last film and the BVH build
/// time.
struct Timed {
    time_s: f64,
    first: Film,
    film: Film,
    bvh_s: f64,
}

fn time_renders(
    scene: &Scene,
    (preset, packets, layers): (Option<BvhPreset>, bool, bool),
    precision: Precision,
    repeats: usize,
    pool: &rayon::ThreadPool,
) -> Timed {
    pool.install(|| {
        let renderer = Renderer::new(scene, preset, precision)
            .with_packets(packets)
            .with_layers(layers);
        let mut times = Vec::with_capacity(repeats);
        let mut films = Vec::with_capacity(2);
        for k in 0..repeats.max(1) {
            let started = Instant::now();
            let f = renderer.render(&|_| {});
            times.push(started.elapsed().as_secs_f64());
            if k == 0 || films.len() < 2 {
                films.push(f);
            } else {
                films[1] = f;
            }
        }
        times.sort_by(f64::total_cmp);
        let first = films.swap_remove(0);
        let film = films.pop().unwrap_or_else(|| first.clone());
        Timed {
            time_s: times[times.len() / 2],
            first,
            film,
            bvh_s: renderer.bvh_time.as_secs_f64(),
        }
    })
}

#[allow(clippy::too_many_arguments)]
fn row(
    scene: &str,
    variant: String,
    precision: Precision,
    samples: u32,
    threads: usize,
    timed: &Timed,
    reference: &Film,
) -> Row {
    let (layers, _) = compare(&timed.film, reference);
    let rgba = layers
        .iter()
        .find(|l| l.layer == "RGBA")
        .expect("compare reports an RGBA layer");
    let pixels = timed.film.color.len() as f64;
    let hits = timed.film.depth.iter().filter(|d| d.is_finite()).count() as f64;
    let spp = f64::from(samples);
    Row {
        scene: scene.to_string(),
        variant,
        precision: precision.name().into(),
        samples,
        threads,
        time_s: timed.time_s,
        mrays_s: pixels * spp / timed.time_s / 1e6,
        mshades_s: hits * spp / timed.time_s / 1e6,
        max_abs: rgba.max_abs,
        rmse: rgba.rmse,
        psnr: rgba.psnr,
        bvh_s: timed.bvh_s,
    }
}

fn bench_scene(
    source: &Source,
    s: &Settings,
    all: &rayon::ThreadPool,
    one: &rayon::ThreadPool,
) -> Result<Vec<Row>> {
    let name = source.name();
    let n = all.current_num_threads();
    let base = source.load(s.size, 1)?;
    let mut rows = Vec::new();

    // The f64 variant is the reference itself: its first render is the reference image,
    // its error is that of a repeated render (0 when rendering is deterministic).
    let f64s = time_renders(&base, (None, true, true), Precision::F64, s.repeats, all);
    let reference = f64s.first.clone();
    let f32s = time_renders(&base, (None, true, true), Precision::F32, s.repeats, all);
    rows.push(row(
        &name,
        "f32".into(),
        Precision::F32,
        1,
        n,
        &f32s,
        &reference,
    ));
    rows.push(row(
        &name,
        "f64".into(),
        Precision::F64,
        1,
        n,
        &f64s,
        &reference,
    ));
    // As for PNG output: no normal or component layers (`lit` then keeps only each hit's
    // colour, eight hits per SIMD pass).
    let png = time_renders(&base, (None, true, false), Precision::F32, s.repeats, all);
    rows.push(row(
        &name,
        "f32-png".into(),
        Precision::F32,
        1,
        n,
        &png,
        &reference,
    ));
    let single = time_renders(&base, (None, true, true), Precision::F32, s.repeats, one);
    rows.push(row(
        &name,
        "f32-1thread".into(),
        Precision::F32,
        1,
        1,
        &single,
        &reference,
    ));

    let rays = time_renders(&base, (None, false, true), Precision::F32, s.repeats, all);
    rows.push(row(
        &name,
        "f32-single-ray".into(),
        Precision::F32,
        1,
        n,
        &rays,
        &reference,
    ));

    let reference_spp = {
        let scene = source.load(s.spp_size, s.reference_spp)?;
        all.install(|| Renderer::new(&scene, None, Precision::F64).render(&|_| {}))
    };
    for spp in [4, 16, 64] {
        let scene = source.load(s.spp_size, spp)?;
        // With EXR layers (the general path), then as for PNG output (the samples of a
        // block traced together and shaded without their terms apart): the same colours.
        for (layers, suffix) in [(true, ""), (false, "-png")] {
            let t = time_renders(&scene, (None, true, layers), Precision::F32, s.repeats, all);
            rows.push(row(
                &name,
                format!("spp{spp}{suffix}"),
                Precision::F32,
                spp,
                n,
                &t,
                &reference_spp,
            ));
        }
    }

    for preset in BvhPreset::ALL {
        let t = time_renders(
            &base,
            (Some(preset), true, true),
            Precision::F32,
            s.repeats,
            all,
        );
        rows.push(row(
            &name,
            format!("bvh-{}", preset.name()),
            Precision::F32,
            1,
            n,
            &t,
            &reference,
        ));
    }
    Ok(rows)
}

const HEADER: [&str; 12] = [
    "scene",
    "variant",
    "precision",
    "samples",
    "threads",
    "time_s",
    "mrays_s",
    "mshades_s",
    "max_abs",
    "rmse",
    "psnr",
    "bvh_s",
];

fn cells(r: &Row) -> [String; 12] {
    [
        r.scene.clone(),
        r.variant.clone(),
        r.precision.clone(),
        r.samples.to_string(),
        r.threads.to_string(),
        format!("{:.4}", r.time_s),
        format!("{:.2}", r.mrays_s),
        format!("{:.2}", r.mshades_s),
        format!("{:.3e}", r.max_abs),
        format!("{:.3e}", r.rmse),
        format!("{:.1}", r.psnr),
        format!("{:.3}", r.bvh_s),
    ]
}

fn print_table(rows: &[Row]) {
    let table: Vec<[String; 12]> = rows.iter().map(cells).collect();
    let mut widths = HEADER.map(str::len);
    for r in &table {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.len());
        }
    }
    let line = |cells: &[String]| {
        let parts: Vec<String> = cells
            .iter()
            .zip(widths)
            .enumerate()
            .map(|(i, (c, w))| {
                if i < 3 {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect();
        parts.join("  ")
    };
    println!("{}", line(&HEADER.map(String::from)));
    for r in &table {
        println!("{}", line(r));
    }
}

/// The CSV has exactly the interface's eleven columns (no BVH time).
fn write_csv(rows: &[Row], path: &Path) -> Result<()> {
    let mut s = HEADER[..11].join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            r.scene,
            r.variant,
            r.precision,
            r.samples,
            r.threads,
            r.time_s,
            r.mrays_s,
            r.mshades_s,
            r.max_abs,
            r.rmse,
            r.psnr
        ));
    }
    Ok(raylit::output::write_atomically(path, s.as_bytes())?)
}

/// Loads DejaVu Sans for plot text; false (with a warning) when it is missing or unusable.
fn register_font() -> bool {
    let bytes = match std::fs::read(FONT) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("warning: {FONT}: {e}; drawing bench.png without text");
            return false;
        }
    };
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    if plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes)
        .is_err()
    {
        eprintln!("warning: {FONT} is not a usable font; drawing bench.png without text");
        return false;
    }
    true
}

/// Time (x, log) against max abs error (y, log); zero errors at [`ERROR_FLOOR`]. One colour
/// per scene; marker per variant family.
fn plot(rows: &[Row], path: &Path) -> Result<()> {
    let text = register_font();
    let tmp = path.with_extension("tmp.png");
    draw(rows, &tmp, text).map_err(|e| anyhow::anyhow!("{}: cannot draw: {e}", path.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(())
}

fn draw(
    rows: &[Row],
    path: &Path,
    text: bool,
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let err = |r: &Row| r.max_abs.max(ERROR_FLOOR);
    let (mut t0, mut t1) = (f64::INFINITY, 0.0f64);
    let mut e1 = ERROR_FLOOR * 10.0;
    for r in rows {
        t0 = t0.min(r.time_s);
        t1 = t1.max(r.time_s);
        e1 = e1.max(err(r));
    }
    if !t0.is_finite() || t0 <= 0.0 {
        t0 = 1e-4;
    }
    if t1 <= t0 {
        t1 = t0 * 10.0;
    }
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20);
    if text {
        builder
            .caption(
                "raylit bench: time against max abs error (o f32/f64/threads, ^ spp, x BVH presets; zero error at 1e-9)",
                ("sans-serif", 18),
            )
            .x_label_area_size(45)
            .y_label_area_size(70);
    }
    let mut chart = builder.build_cartesian_2d(
        (t0 / 1.5..t1 * 1.5).log_scale(),
        (ERROR_FLOOR / 3.0..e1 * 3.0).log_scale(),
    )?;
    if text {
        chart
            .configure_mesh()
            .x_labels(8)
            .y_labels(12)
            .x_desc("time per frame [s] (log)")
            .y_desc("max abs RGBA error vs f64 reference (log)")
            .x_label_formatter(&|x| format!("{x:.3}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()?;
    } else {
        chart
            .configure_mesh()
            .x_labels(0)
            .y_labels(0)
            .disable_x_axis()
            .disable_y_axis()
            .draw()?;
    }
    let mut scenes: Vec<&str> = Vec::new();
    for r in rows {
        if !scenes.contains(&r.scene.as_str()) {
            scenes.push(&r.scene);
        }
    }
    for (i, scene) in scenes.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let pts: Vec<&Row> = rows.iter().filter(|r| r.scene == *scene).collect();
        let series = chart.draw_series(pts.iter().map(|r| {
            let at = (r.time_s, err(r));
            let style = color.filled();
            if r.variant.starts_with("spp") {
                TriangleMarker::new(at, 6, style).into_dyn()
            } else if r.variant.starts_with("bvh") {
                Cross::new(at, 5, color.stroke_width(2)).into_dyn()
            } else {
                Circle::new(at, 5, style).into_dyn()
            }
        }))?;
        if text {
            series
                .label(scene.to_string())
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
            chart.draw_series(
                pts.iter()
                    .filter(|r| !r.variant.starts_with("bvh"))
                    .map(|r| {
                        Text::new(
                            r.variant.clone(),
                            (r.time_s, err(r)),
                            ("sans-serif", 11).into_font().color(&color),
                        )
                    }),
            )?;
        }
    }
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
