//! The `raylit` command: a thin shell over the library.

use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::builder::TypedValueParser;
use clap::{Parser, Subcommand};
use raylit::geometry::BvhPreset;
use raylit::query::{self, Shader};
use raylit::scene::{LightType, Overrides, Scene};
use raylit::{output, Film, Mode, Precision, Renderer};

mod bench;

/// A CPU ray caster for local illumination (OpenGL's fixed-function lighting, per hit).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to PNG and/or EXR.
    Render(RenderArgs),
    /// Shade surface points given as JSON lines, without tracing rays.
    Shade {
        /// The scene file (.toml or .json).
        scene: PathBuf,
        /// JSON lines to answer; `-` or absent: standard input.
        #[arg(long)]
        input: Option<PathBuf>,
        /// Float precision of the evaluation.
        #[arg(long, default_value = "f32", value_parser = named(&Precision::ALL, Precision::name))]
        precision: Precision,
    },
    /// Error of an EXR against a reference EXR: max abs, RMSE, PSNR per layer.
    Compare {
        /// The image to measure.
        test: PathBuf,
        /// The reference (e.g. rendered with --precision f64).
        reference: PathBuf,
    },
    /// Print what a scene holds: triangles, lights, materials, BVH statistics.
    Info {
        /// The scene file (.toml or .json).
        scene: PathBuf,
        /// BVH build preset (default: chosen by primitive count).
        #[arg(long, value_parser = named(&BvhPreset::ALL, BvhPreset::name))]
        bvh: Option<BvhPreset>,
    },
    /// Generate views files (JSON lines of cameras) for `render --views`.
    #[command(subcommand)]
    Views(ViewsCommand),
    /// Render a manifest of scenes and meshes (JSON lines) into DIR/<id>/, resumably.
    Dataset(DatasetArgs),
    /// Speed against error: time, Mrays/s and error against the f64 reference per variant.
    Bench {
        /// Scene files (default: the built-in suite, which needs no file).
        scenes: Vec<PathBuf>,
        /// Write bench.csv, bench.json and bench.png into this directory.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// A short run (small images, one render per variant), e.g. for CI.
        #[arg(long)]
        quick: bool,
        /// Worker threads of the multi-threaded variants (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
}

#[derive(Subcommand)]
enum ViewsCommand {
    /// A turntable: views evenly spaced around a centre, on stdout.
    Orbit {
        /// The scene file (.toml or .json): its bounds give the default centre and radius.
        scene: PathBuf,
        /// Number of views.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
        count: u32,
        /// Degrees above the horizontal (y-up) plane, -90 < DEG < 90.
        #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
        elevation: f64,
        /// Distance from the centre (default: the bounding sphere just fills the fov).
        #[arg(long)]
        radius: Option<f64>,
        /// The point looked at (default: the centre of the scene's bounding box).
        #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_negative_numbers = true)]
        center: Option<[f64; 3]>,
        /// Vertical field of view in degrees (default: the scene camera's, else 45).
        #[arg(long)]
        fov: Option<f64>,
    },
}

#[derive(clap::Args)]
struct DatasetArgs {
    /// One JSON object a line: {"id": ..., "scene": ... | "mesh": ..., "views"?, "outputs"?}.
    manifest: PathBuf,
    /// Output folder (created when missing): DIR/<id>/<view>.<output>, DIR/<id>/done.json.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Render items whose index modulo N is I (default: from SLURM_ARRAY_TASK_ID and
    /// SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX and RAYLIT_SHARDS, else 0/1).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Orbit views of a bare mesh without "views".
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    views_per_item: u32,
    /// Image width of a bare mesh's default scene.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=32768))]
    width: u32,
    /// Image height of a bare mesh's default scene.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(1..=32768))]
    height: u32,
    /// An item still rendering S seconds after it started fails (checked between tiles and
    /// views; reading its files is not interrupted).
    #[arg(long, value_name = "S")]
    timeout: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress and no summary line.
    #[arg(short, long)]
    quiet: bool,
    /// Also print where the time went (loading, BVH, rendering, writing).
    #[arg(short, long)]
    verbose: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// The scene file (.toml or .json).
    scene: PathBuf,
    /// Output file, .png or .exr; may be given several times. With --views a template:
    /// `{index}`, `{index:04}` (zero-padded) and `{name}` are the view's.
    #[arg(short, long = "output")]
    output: Vec<PathBuf>,
    /// Render every camera of this JSON-lines file (one BVH build); -o gives templates.
    #[arg(long, value_name = "VIEWS.jsonl", conflicts_with_all = ["crop", "pixel"])]
    views: Option<PathBuf>,
    /// Image width in pixels (overrides [image] width).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides [image] height).
    #[arg(long)]
    height: Option<u32>,
    /// Samples per pixel (overrides [image] samples).
    #[arg(long)]
    samples: Option<u32>,
    /// Render mode (overrides [shading] mode).
    #[arg(long, value_parser = named(&Mode::ALL, Mode::name))]
    mode: Option<Mode>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// BVH build preset (default: chosen by primitive count).
    #[arg(long, value_parser = named(&BvhPreset::ALL, BvhPreset::name))]
    bvh: Option<BvhPreset>,
    /// Float precision of intersection and shading (f64: the reference).
    #[arg(long, default_value = "f32", value_parser = named(&Precision::ALL, Precision::name))]
    precision: Precision,
    /// Set any scene key, e.g. `--set light.0.cutoff=20` (repeatable; validated like the file).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Render only pixels x0 <= x < x1, y0 <= y < y1 (an image of that size).
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop)]
    crop: Option<[u32; 4]>,
    /// Trace the centre of one pixel and print what it hits, its normal and components.
    #[arg(long, value_name = "X,Y", value_parser = parse_pixel, conflicts_with = "crop")]
    pixel: Option<[u32; 2]>,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    quiet: bool,
}

/// A parser of one of the library's named values (`--mode`, `--bvh`, `--precision`), by
/// the names the scene file uses; clap lists them in `--help` and in its errors.
fn named<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    clap::builder::PossibleValuesParser::new(all.iter().map(|&v| name(v)))
        .map(move |s| *all.iter().find(|&&v| name(v) == s).expect("a listed name"))
}

fn numbers<const N: usize>(s: &str) -> Result<[u32; N], String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|x| x.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}"))?;
    v.try_into()
        .map_err(|_| format!("{s:?}: expected {N} comma-separated integers"))
}

fn parse_crop(s: &str) -> Result<[u32; 4], String> {
    let c = numbers::<4>(s)?;
    if c[0] < c[2] && c[1] < c[3] {
        Ok(c)
    } else {
        Err(format!("{s:?}: expected x0 < x1 and y0 < y1"))
    }
}

fn parse_pixel(s: &str) -> Result<[u32; 2], String> {
    numbers::<2>(s)
}

fn parse_point(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}"))?;
    match <[f64; 3]>::try_from(v) {
        Ok(p) if p.iter().all(|x| x.is_finite()) => Ok(p),
        _ => Err(format!("{s:?}: expected 3 comma-separated finite numbers")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(&args),
        Command::Shade {
            scene,
            input,
            precision,
        } => shade(&scene, input.as_deref(), precision),
        Command::Compare { test, reference } => compare(&test, &reference),
        Command::Info { scene, bvh } => info(&scene, bvh),
        Command::Views(ViewsCommand::Orbit {
            scene,
            count,
            elevation,
            radius,
            center,
            fov,
        }) => orbit(&scene, count, elevation, radius, center, fov),
        Command::Dataset(args) => dataset(&args),
        Command::Bench {
            scenes,
            out,
            quick,
            threads,
        } => bench::run(&scenes, out.as_deref(), quick, threads),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn load(path: &Path, overrides: &Overrides) -> Result<Scene> {
    let scene = Scene::load_with(path, overrides)?;
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}

fn render(args: &RenderArgs) -> Result<()> {
    let mut overrides: Vec<(String, String)> = Vec::new();
    for (key, value) in [
        ("image.width", args.width),
        ("image.height", args.height),
        ("image.samples", args.samples),
    ] {
        if let Some(v) = value {
            overrides.push((key.into(), v.to_string()));
        }
    }
    if let Some(mode) = args.mode {
        overrides.push(("shading.mode".into(), format!("\"{}\"", mode.name())));
    }
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set {kv}: expected KEY=VALUE"))?;
        overrides.push((k.trim().into(), v.trim().into()));
    }
    let scene = load(&args.scene, &overrides)?;
    if let Some(views) = &args.views {
        return render_views(args, &scene, views);
    }
    let (w, h) = (scene.image.width, scene.image.height);
    let region = match (args.crop, args.pixel) {
        (Some(c), _) => c,
        (None, Some([x, y])) => [x, y, x + 1, y + 1],
        (None, None) => [0, 0, w, h],
    };
    anyhow::ensure!(
        region[2] <= w && region[3] <= h,
        "--crop/--pixel {region:?} reaches outside the {w}x{h} image"
    );
    let mut outputs = args.output.clone();
    // `--pixel` alone prints its pixel; it writes a (one-pixel) image only where `-o` asks.
    if outputs.is_empty() && args.pixel.is_none() {
        outputs.extend(scene.output.png.iter().chain(&scene.output.exr).cloned());
        if outputs.is_empty() {
            outputs.push(args.scene.with_extension("png"));
        }
    }
    let inputs: Vec<&Path> = std::iter::once(args.scene.as_path())
        .chain(scene.textures.iter().map(|t| t.path.as_path()))
        .collect();
    for path in &outputs {
        output::check_writable(path)?;
        if let Some(input) = inputs.iter().find(|i| output::same_file(path, i)) {
            anyhow::bail!(
                "{}: the output would replace {}, which the scene reads",
                path.display(),
                input.display()
            );
        }
    }
    // Ctrl-C: finish no more tiles, write nothing, exit non-zero (outputs are only ever
    // renamed into place whole, so an interrupted run leaves earlier files intact).
    static STOP: AtomicBool = AtomicBool::new(false);
    // Failing to install it (another handler exists) only costs the clean stop.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    let pool = raylit::render::thread_pool(args.threads)?;
    let spp = scene.image.samples;
    let pixels = (region[2] - region[0]) as u64 * (region[3] - region[1]) as u64;
    let (renderer, film, seconds) = pool.install(|| {
        let exr = outputs
            .iter()
            .any(|p| output::Format::of(p).is_ok_and(|f| f == output::Format::Exr));
        let renderer = Renderer::new(&scene, args.bvh, args.precision)
            .with_layers(exr)
            .with_stop(&STOP);
        let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
            indicatif::ProgressBar::new(pixels).with_style(
                indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed} / {eta}")
                    .expect("valid template"),
            )
        });
        let (w, h) = (region[2] - region[0], region[3] - region[1]);
        // PNG alone: a film of its 8-bit pixels (a fifth of the memory of linear colour and
        // depth), converted band by band.
        let mut film = match exr {
            true => Film::new(w, h, true),
            false => Film::for_png(w, h, scene.output.tonemap, scene.output.exposure),
        };
        let started = Instant::now();
        renderer.render_region_into(region, &mut film, &|n| {
            if let Some(b) = &bar {
                b.inc(n);
            }
        });
        let seconds = started.elapsed().as_secs_f64();
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        if let Some([x, y]) = args.pixel {
            print_probe(&renderer, &scene, x, y);
        }
        (renderer, film, seconds)
    });
    anyhow::ensure!(
        !STOP.load(Ordering::Relaxed),
        "interrupted: nothing was written"
    );
    let written = Instant::now();
    // On the render's pool: the PNG's colour conversion is parallel.
    pool.install(|| {
        output::write_all(&film, &outputs, scene.output.tonemap, scene.output.exposure)
    })?;
    let written = written.elapsed().as_secs_f64();
    if !args.quiet {
        let lights = scene.lights.iter().filter(|l| l.enabled).count();
        eprintln!(
            "rendered {}x{}, {spp} spp, {} triangles, {lights} light{}, bvh {} {:.3} s, render {seconds:.3} s, {:.2} Mrays/s, write {written:.3} s",
            region[2] - region[0],
            region[3] - region[1],
            renderer.triangle_count(),
            if lights == 1 { "" } else { "s" },
            renderer.preset.preset.name(),
            renderer.bvh_time.as_secs_f64(),
            (pixels * spp as u64) as f64 / seconds / 1e6,
        );
    }
    Ok(())
}

/// `render --views`: every view checked and every output path known before the first
/// renders; one renderer (one BVH build) for all.
fn render_views(args: &RenderArgs, scene: &Scene, views_path: &Path) -> Result<()> {
    use raylit::views;
    anyhow::ensure!(
        scene.shading.mode != Mode::Components,
        "{}: --views does not render components mode (its quadrants use the scene's camera)",
        args.scene.display()
    );
    let views = views::read_views(views_path, scene)?;
    anyhow::ensure!(!views.is_empty(), "{}: no views", views_path.display());
    anyhow::ensure!(
        !args.output.is_empty(),
        "--views needs at least one -o template, e.g. -o 'out/{{index:04}}.png'"
    );
    let templates = (args.output.iter())
        .map(|t| views::Template::parse(&t.to_string_lossy()))
        .collect::<raylit::Result<Vec<_>>>()?;
    let paths = views::output_paths(&templates, &views)?;
    let inputs: Vec<&Path> = [args.scene.as_path(), views_path]
        .into_iter()
        .chain(scene.textures.iter().map(|t| t.path.as_path()))
        .collect();
    for path in paths.iter().flatten() {
        output::check_writable(path)?;
        if let Some(input) = inputs.iter().find(|i| output::same_file(path, i)) {
            anyhow::bail!(
                "{}: the output would replace {}, which the render reads",
                path.display(),
                input.display()
            );
        }
    }
    static STOP: AtomicBool = AtomicBool::new(false);
    // Failing to install it (another handler exists) only costs the clean stop.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    let pool = raylit::render::thread_pool(args.threads)?;
    let exr = (paths.iter().flatten())
        .any(|p| output::Format::of(p).is_ok_and(|f| f == output::Format::Exr));
    let started = Instant::now();
    let (bvh, rendering, triangles) = pool.install(|| -> Result<_> {
        let mut renderer = Renderer::with_camera(scene, views[0].camera, args.bvh, args.precision)
            .with_layers(exr)
            .with_stop(&STOP);
        let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
            indicatif::ProgressBar::new(views.len() as u64).with_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} views {elapsed} / {eta}",
                )
                .expect("valid template"),
            )
        });
        let rendering = views::render_views(
            &mut renderer,
            &views,
            &paths,
            (scene.output.tonemap, scene.output.exposure),
            Some(&STOP),
            &|n| {
                if let Some(b) = &bar {
                    b.set_position(n as u64);
                }
            },
        )?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        Ok((renderer.bvh_time, rendering, renderer.triangle_count()))
    })?;
    anyhow::ensure!(
        !STOP.load(Ordering::Relaxed),
        "interrupted: the views rendered before the interruption are written, no others"
    );
    if !args.quiet {
        let seconds = started.elapsed().as_secs_f64();
        eprintln!(
            "rendered {} views of {}x{}, {} spp, {triangles} triangles, bvh {:.3} s (built once), render {rendering:.3} s, total {seconds:.3} s, {:.1} views/s",
            views.len(),
            scene.image.width,
            scene.image.height,
            scene.image.samples,
            bvh.as_secs_f64(),
            views.len() as f64 / seconds,
        );
    }
    Ok(())
}

/// `dataset`: the manifest checked whole first, then this shard's items.
fn dataset(args: &DatasetArgs) -> Result<()> {
    use raylit::dataset::{self, Manifest, Options, Shard};
    let shard = match &args.shard {
        Some(s) => Shard::parse(s, "--shard")?,
        None => Shard::from_env(&|name| std::env::var(name).ok())?,
    };
    let timeout = match args.timeout {
        None => None,
        Some(s) if s > 0.0 && s.is_finite() => Some(std::time::Duration::from_secs_f64(s)),
        Some(s) => anyhow::bail!("--timeout {s}: expected a number of seconds > 0"),
    };
    let manifest = Manifest::read(&args.manifest)?;
    let options = Options {
        views_per_item: args.views_per_item as usize,
        mesh_size: [args.width, args.height],
        timeout,
    };
    static STOP: AtomicBool = AtomicBool::new(false);
    // Failing to install it (another handler exists) only costs the clean stop.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    let pool = raylit::render::thread_pool(args.threads)?;
    let terminal = std::io::stderr().is_terminal();
    let bar = (!args.quiet && terminal).then(|| {
        indicatif::ProgressBar::new(0).with_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} items {msg}")
                .expect("valid template"),
        )
    });
    let line = |p: &dataset::Progress| {
        let rate = p.views as f64 / p.seconds.max(1e-9);
        let left = p.seconds_left().map_or("?".into(), |s| format!("{s:.0} s"));
        format!(
            "{} views, {rate:.1} views/s, {} skipped, {} failed, {left} left",
            p.views, p.skipped, p.failed
        )
    };
    let last_line = std::sync::Mutex::new(Instant::now());
    let summary = pool.install(|| {
        dataset::run(&manifest, &args.out, shard, &options, Some(&STOP), &|p| {
            if let Some(b) = &bar {
                b.set_length(p.items as u64);
                b.set_position((p.rendered + p.skipped + p.failed) as u64);
                b.set_message(line(p));
            } else if !args.quiet {
                // Not a terminal (a batch job's log): a line every 10 s at most.
                let mut last = last_line.lock().unwrap_or_else(|e| e.into_inner());
                if last.elapsed().as_secs_f64() >= 10.0 {
                    *last = Instant::now();
                    let done = p.rendered + p.skipped + p.failed;
                    eprintln!("{done}/{} items, {}", p.items, line(p));
                }
            }
        })
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let p = summary.progress;
    anyhow::ensure!(
        !STOP.load(Ordering::Relaxed),
        "interrupted: items with done.json are complete; a rerun renders the others"
    );
    if !args.quiet {
        eprintln!(
            "shard {shard}: {} items, {} rendered, {} skipped (done before), {} failed; {} views in {:.3} s, {:.1} views/s",
            p.items, p.rendered, p.skipped, p.failed, p.views, p.seconds,
            p.views as f64 / p.seconds.max(1e-9)
        );
    }
    if args.verbose {
        let t = summary.timings;
        let share = |x: f64| 100.0 * x / t.total.max(1e-9);
        eprintln!(
            "time in rendered items {:.3} s: load {:.3} s ({:.1} %), bvh {:.3} s ({:.1} %), render {:.3} s ({:.1} %), write {:.3} s ({:.1} %, beside rendering)",
            t.total, t.load, share(t.load), t.build, share(t.build), t.render, share(t.render), t.write, share(t.write)
        );
    }
    anyhow::ensure!(
        p.failed == 0,
        "{} of {} items failed: see {}",
        p.failed,
        p.items,
        args.out.join(dataset::FAILED).display()
    );
    Ok(())
}

/// `views orbit`: a turntable's views file on stdout.
fn orbit(
    path: &Path,
    count: u32,
    elevation: f64,
    radius: Option<f64>,
    center: Option<[f64; 3]>,
    fov: Option<f64>,
) -> Result<()> {
    anyhow::ensure!(
        elevation.abs() < 90.0,
        "--elevation {elevation}: expected -90 < DEG < 90 (up is +y)"
    );
    let scene = load(path, &[])?;
    let fov = fov.unwrap_or(match scene.camera.projection {
        raylit::camera::Projection::Perspective => scene.camera.fov,
        raylit::camera::Projection::Orthographic => 45.0,
    });
    anyhow::ensure!(
        fov > 0.0 && fov < 180.0,
        "--fov {fov}: expected 0 < fov < 180"
    );
    let bounds = raylit::views::bounding_sphere(&scene);
    let centre = match (center, bounds) {
        (Some(c), _) => glam::DVec3::from(c),
        (None, Some((c, _))) => c,
        (None, None) => anyhow::bail!(
            "{}: no geometry to orbit: give --center and --radius",
            path.display()
        ),
    };
    let radius = match (radius, bounds) {
        (Some(r), _) => r,
        // The bounding sphere around the centre just inside the vertical field of view.
        (None, Some((c, r))) => (r + c.distance(centre)) / (fov.to_radians() / 2.0).sin(),
        (None, None) => anyhow::bail!("{}: no geometry: give --radius", path.display()),
    };
    anyhow::ensure!(
        radius > 0.0 && radius.is_finite(),
        "--radius {radius}: expected a finite distance > 0"
    );
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    for view in raylit::views::orbit(centre, radius, elevation, count as usize, fov) {
        writeln!(out, "{view}")?;
    }
    out.flush()?;
    Ok(())
}

/// `--pixel`: what the ray through the pixel's centre meets, on stdout.
fn print_probe(renderer: &Renderer, scene: &Scene, x: u32, y: u32) {
    let Some((sp, sample)) = renderer.probe(x, y) else {
        println!(
            "pixel ({x}, {y}): no hit (background {:?})",
            scene.image.background
        );
        return;
    };
    let h = sample.hit.expect("a hit has hit layers");
    let [e, a, d, s] = h.components;
    println!(
        "pixel ({x}, {y}): hit primitive {} at {:?}",
        sp.prim_id,
        sp.p.to_array()
    );
    // The primitive above counts the scene's faces, then its spheres; the ids are those of
    // python.md, `ids.exr` and `npz`.
    let (geometry, primitive) = raylit::ids::GeometryIds::of_scene(scene).of(sp.prim_id);
    println!("  ids      geometry_id {geometry}, primitive_id {primitive}");
    println!(
        "  material \"{}\"{}",
        scene.materials[sp.material as usize].name,
        if sp.back_facing { ", back face" } else { "" }
    );
    println!("  depth    {:?}", h.depth);
    println!(
        "  normal   {:?} (geometric {:?})",
        h.normal.to_array(),
        sp.ng.to_array()
    );
    println!("  emission {:?}", e.to_array());
    println!("  ambient  {:?}", a.to_array());
    println!("  diffuse  {:?}", d.to_array());
    println!("  specular {:?}", s.to_array());
    println!("  colour   {:?}", sample.color);
}

fn shade(scene: &Path, input: Option<&Path>, precision: Precision) -> Result<()> {
    let scene = load(scene, &[])?;
    let (mut reader, name): (Box<dyn BufRead>, String) = match input {
        Some(p) if p != Path::new("-") => (
            Box::new(std::io::BufReader::new(
                std::fs::File::open(p).with_context(|| format!("{}: cannot open", p.display()))?,
            )),
            p.display().to_string(),
        ),
        _ => (Box::new(std::io::stdin().lock()), "standard input".into()),
    };
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    let f32s = Shader::<f32>::new(&scene);
    let f64s = Shader::<f64>::new(&scene);
    let mut line = Vec::new();
    while let Some(text) =
        query::next_line(&mut reader, &mut line).with_context(|| format!("{name}: cannot read"))?
    {
        let answer = match (text, precision) {
            (Ok(text), Precision::F32) => f32s.answer(text),
            (Ok(text), Precision::F64) => f64s.answer(text),
            (Err(message), _) => query::error_line(&message),
        };
        writeln!(out, "{answer}")?;
    }
    out.flush()?;
    Ok(())
}

fn compare(test: &Path, reference: &Path) -> Result<()> {
    let a = raylit::compare::read_exr(test)?;
    let b = raylit::compare::read_exr(reference)?;
    anyhow::ensure!(
        (a.width, a.height) == (b.width, b.height),
        "{} is {}x{} but {} is {}x{}",
        test.display(),
        a.width,
        a.height,
        reference.display(),
        b.width,
        b.height
    );
    for (path, film, other, other_path) in [(test, &a, &b, reference), (reference, &b, &a, test)] {
        let missing = raylit::compare::missing_channels(film, other);
        anyhow::ensure!(
            missing.is_empty(),
            "{}: missing channels {}, which {} has",
            path.display(),
            missing.join(" "),
            other_path.display()
        );
    }
    let (layers, coverage) = raylit::compare::compare(&a, &b);
    println!(
        "{:<10} {:>12} {:>12} {:>8} {:>9} {:>9}  worst at",
        "layer", "max_abs", "rmse", "psnr", "pixels", "nan"
    );
    for l in &layers {
        let (x, y) = (l.worst % a.width as usize, l.worst / a.width as usize);
        println!(
            "{:<10} {:>12.3e} {:>12.3e} {:>8.1} {:>9} {:>9}  ({x}, {y})",
            l.layer, l.max_abs, l.rmse, l.psnr, l.pixels, l.nan
        );
    }
    println!("coverage differs at {coverage} pixels");
    Ok(())
}

fn info(path: &Path, bvh: Option<BvhPreset>) -> Result<()> {
    let scene = load(path, &[])?;
    let started = Instant::now();
    let renderer = Renderer::new(&scene, bvh, Precision::F32);
    let build = started.elapsed().as_secs_f64();
    let (nodes, leaves, bytes) = renderer.accel().stats();
    let t = &scene.triangles;
    let mesh_bytes = t.positions.len() * 24
        + t.normals.len() * 24
        + t.uvs.len() * 8
        + t.colors.len() * 12
        + t.faces.len() * std::mem::size_of::<raylit::geometry::Face>();
    let tris = renderer.triangle_count().max(1);
    println!("scene       {}", scene.path.display());
    println!(
        "image       {}x{}, {} spp, mode {:?}",
        scene.image.width, scene.image.height, scene.image.samples, scene.shading.mode
    );
    println!(
        "triangles   {} ({} in the BVH), {} vertices, {} normals, {} uvs, {} colours",
        t.faces.len(),
        renderer.triangle_count(),
        t.positions.len(),
        t.normals.len(),
        t.uvs.len(),
        t.colors.len()
    );
    println!("spheres     {}", scene.spheres.len());
    for (i, m) in scene.meshes.iter().enumerate() {
        let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
        println!(
            "mesh[{i}]     {} {}: {}, {}, {}",
            m.format.name(),
            m.file.display(),
            count(m.objects.len(), "object"),
            count(m.materials.len(), "material"),
            count(m.lights, "light")
        );
        // A long list (an OBJ of thousands of groups) is cut after its first ten; material
        // names are quoted, objects are descriptions (which quote their names).
        let materials: Vec<String> = m.materials.iter().map(|n| format!("{n:?}")).collect();
        for (what, names) in [("objects", &m.objects), ("materials", &materials)] {
            if names.is_empty() {
                continue;
            }
            let shown: Vec<&str> = names.iter().take(10).map(String::as_str).collect();
            let more = match names.len() {
                n if n > 10 => format!(" and {} more", n - 10),
                _ => String::new(),
            };
            println!("  {what:<9} {}{more}", shown.join(", "));
        }
    }
    println!(
        "lights      {} ({} enabled)",
        scene.lights.len(),
        scene.lights.iter().filter(|l| l.enabled).count()
    );
    for (i, l) in scene.lights.iter().enumerate() {
        println!(
            "  light[{i}] {}{}",
            l.kind.name(),
            if l.enabled { "" } else { " (disabled)" }
        );
    }
    let evaluated: Vec<_> = scene
        .lights
        .iter()
        .filter(|l| raylit::render::contributes(l))
        .collect();
    let unattenuated = evaluated
        .iter()
        .filter(|l| match l.kind {
            LightType::Directional { .. } => true,
            LightType::Point { attenuation, .. } | LightType::Spot { attenuation, .. } => {
                attenuation[1] == 0.0 && attenuation[2] == 0.0
            }
        })
        .count();
    let no_ambient = evaluated.iter().filter(|l| l.ambient == [0.0; 3]).count();
    let no_light_specular = evaluated.iter().filter(|l| l.specular == [0.0; 3]).count();
    let halves = renderer.lights().precomputed_halves();
    let (groups, alone) = renderer.lights().groups();
    let no_specular = scene
        .materials
        .iter()
        .filter(|m| m.front.specular == [0.0; 3] && m.back.specular == [0.0; 3])
        .count();
    println!(
        "specialised {} of {} lights evaluated (disabled and colourless ones dropped), {unattenuated} without distance attenuation, {no_ambient} without an ambient and {no_light_specular} without a specular colour (those terms skipped), {halves} directional with Blinn's half vector computed once (viewer at infinity), hits lit four at a time, eight where only their colour is kept (lit, PNG only, no texture in the scene; at one sample traced straight into the film; one per SIMD lane, the lights one after another; the shading query evaluates {groups} groups of up to 4 lights side by side and {alone} alone); {no_specular} of {} materials without specular (no V, R or H); mode {:?}{}",
        evaluated.len(),
        scene.lights.len(),
        scene.materials.len(),
        scene.shading.mode,
        match scene.shading.mode {
            Mode::Lit | Mode::Components => "",
            Mode::Depth => " evaluates no light, and without EXR output nothing but depth or elevation per hit (at one sample, traced straight into the film)",
            _ => " evaluates no light",
        }
    );
    println!(
        "simd        {}",
        if cfg!(target_feature = "avx2") {
            "AVX2 build (x86-64-v3): eight lanes per operation"
        } else {
            "baseline build (no AVX2): eight lanes as two SSE operations"
        }
    );
    println!("materials   {}", scene.materials.len());
    for m in &scene.materials {
        let tex = m.texture.map_or(String::new(), |i| {
            format!(", texture {}", scene.textures[i].path.display())
        });
        println!("  {:?}{tex}", m.name);
    }
    let raylit::render::PresetChoice { preset, automatic } = renderer.preset;
    let image = &scene.image;
    let rays = u64::from(image.width) * u64::from(image.height) * u64::from(image.samples);
    let primitives = (scene.triangles.faces.len() + scene.spheres.len()).max(1) as u64;
    let chosen = if automatic {
        format!(
            "automatic: one render traces {} rays per primitive, very_slow from {} up to 300000 primitives",
            rays / primitives,
            BvhPreset::VERY_SLOW_RAYS_PER_PRIMITIVE
        )
    } else {
        "--bvh".to_string()
    };
    println!(
        "bvh         {} ({chosen}), {nodes} nodes, {leaves} leaf references, built in {build:.3} s, {bytes} bytes ({:.1} B/triangle)",
        preset.name(),
        bytes as f64 / tris as f64
    );
    println!(
        "mesh data   {mesh_bytes} bytes ({:.1} B/triangle)",
        mesh_bytes as f64 / tris as f64
    );
    Ok(())
}
