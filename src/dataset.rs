//! Datasets: a manifest of items (scene files or bare meshes), each rendered from its views
//! into `DIR/<id>/<view>.<output>`, then `DIR/<id>/done.json` written last and atomically;
//! items with `done.json` are skipped, items without it are rendered again from scratch;
//! a shard takes every item whose index modulo N is I; a failing item is one line of
//! `DIR/failed.jsonl` and the run goes on. docs/datasets.md is the user's page.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use glam::DVec3;
use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::film::Film;
use crate::ids::GeometryIds;
use crate::output::{self, Channel};
use crate::render::{Mode, Precision, Renderer};
use crate::scene::{LightDesc, Scene};
use crate::views::{self, View};

/// The file of an item's folder that vouches for it.
pub const DONE: &str = "done.json";
/// The file of `DIR` listing failed items, one JSON object a line.
pub const FAILED: &str = "failed.jsonl";

/// A parsed manifest: one item per non-blank line.
#[derive(Clone, Debug)]
pub struct Manifest {
    /// The manifest file, as given.
    pub path: PathBuf,
    /// The items, in file order.
    pub items: Vec<Item>,
}

/// One item of a manifest.
#[derive(Clone, Debug)]
pub struct Item {
    /// The manifest line (from 1).
    pub line: usize,
    /// `id`: the name of its output folder.
    pub id: String,
    /// `scene` or `mesh`, resolved against the manifest's folder.
    pub source: Source,
    /// `views`, if given.
    pub views: Option<ViewsSpec>,
    /// `outputs`, in the order given (default `color.png`).
    pub outputs: Vec<Output>,
}

/// What an item renders.
#[derive(Clone, Debug)]
pub enum Source {
    /// A scene file.
    Scene(PathBuf),
    /// A mesh file alone, in the default scene ([`Options`]).
    Mesh(PathBuf),
}

/// An item's `views`.
#[derive(Clone, Debug)]
pub enum ViewsSpec {
    /// A views file (resolved against the manifest's folder).
    File(PathBuf),
    /// The cameras themselves, each a views file's line.
    List(Vec<Value>),
}

/// The outputs a view can write, each to `<view name>.<name>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// `color.png`: the PNG the CLI writes.
    ColorPng,
    /// `color.exr`: channels `R G B A`, linear.
    ColorExr,
    /// `depth.exr`: channel `Z`, depth along the view axis, `inf` on a miss.
    DepthExr,
    /// `normal.exr`: channels `N.X N.Y N.Z`, world-space shading normal, 0 on a miss.
    NormalExr,
    /// `ids.exr`: `geometry_id` and `primitive_id` (u32), [`INVALID_ID`] on a miss.
    IdsExr,
    /// `npz`: every array of the Python package's `render` (python.md).
    Npz,
}

pub use crate::ids::INVALID_ID;

impl Output {
    /// Every output, in the order of their names.
    pub const ALL: [Output; 6] = [
        Output::ColorPng,
        Output::ColorExr,
        Output::DepthExr,
        Output::NormalExr,
        Output::IdsExr,
        Output::Npz,
    ];

    /// The name in a manifest, and the end of the file's name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Output::ColorPng => "color.png",
            Output::ColorExr => "color.exr",
            Output::DepthExr => "depth.exr",
            Output::NormalExr => "normal.exr",
            Output::IdsExr => "ids.exr",
            Output::Npz => "npz",
        }
    }
}

impl Manifest {
    /// Reads and checks a manifest file ([`Manifest::parse`]).
    pub fn read(path: &Path) -> Result<Manifest> {
        let text = std::fs::read_to_string(path).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        })?;
        Manifest::parse(&text, path)
    }

    /// The items of `text`, one JSON object per non-blank line: `id` (a non-empty string
    /// without `/`, `\` or control characters, not starting with `.`, unique), exactly one of
    /// `scene` and `mesh` (paths relative to `path`'s folder), optional `views` (a views
    /// file's path or a list of cameras) and `outputs` (names of [`Output`]). Errors name
    /// `path`, the line (from 1) and the key.
    pub fn parse(text: &str, path: &Path) -> Result<Manifest> {
        let base = path.parent().unwrap_or(Path::new(""));
        let mut items: Vec<Item> = Vec::new();
        for (n, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let at = PathBuf::from(format!("{}: line {}", path.display(), n + 1));
            let invalid = |key: &str, message: String| Error::Invalid {
                path: at.clone(),
                key: key.into(),
                message,
            };
            let mut object: Map<String, Value> =
                serde_json::from_str(line).map_err(|e| Error::Syntax {
                    path: at.clone(),
                    message: format!("expected one JSON object: {e}"),
                })?;
            let id = match object.remove("id") {
                Some(Value::String(s)) => s,
                None => return Err(invalid("id", "missing".into())),
                Some(v) => return Err(invalid("id", format!("expected a string, got {v}"))),
            };
            if let Some(problem) = id_problem(&id) {
                return Err(invalid("id", format!("{id:?}: {problem}")));
            }
            if let Some(other) = items.iter().find(|i| i.id == id) {
                return Err(invalid(
                    "id",
                    format!("{id:?} is also the id of line {}", other.line),
                ));
            }
            let file = |v: Value, key: &str| match v {
                Value::String(s) if !s.is_empty() => Ok(base.join(s)),
                v => Err(invalid(key, format!("expected a path, got {v}"))),
            };
            let source = match (object.remove("scene"), object.remove("mesh")) {
                (Some(s), None) => Source::Scene(file(s, "scene")?),
                (None, Some(m)) => Source::Mesh(file(m, "mesh")?),
                (Some(_), Some(_)) => {
                    return Err(invalid(
                        "mesh",
                        "an item has a scene or a mesh, not both".into(),
                    ))
                }
                (None, None) => {
                    return Err(invalid(
                        "scene",
                        "missing: an item needs a scene or a mesh".into(),
                    ))
                }
            };
            let views = match object.remove("views") {
                None => None,
                Some(Value::String(s)) if !s.is_empty() => Some(ViewsSpec::File(base.join(s))),
                Some(Value::Array(list)) if !list.is_empty() => {
                    if let Some(k) = list.iter().position(|c| !c.is_object()) {
                        return Err(invalid(
                            "views",
                            format!(
                                "camera {k} (from 0): expected a JSON object, got {}",
                                list[k]
                            ),
                        ));
                    }
                    Some(ViewsSpec::List(list))
                }
                Some(v) => {
                    return Err(invalid(
                        "views",
                        format!("expected a views file or a non-empty list of cameras, got {v}"),
                    ))
                }
            };
            let outputs = match object.remove("outputs") {
                None => vec![Output::ColorPng],
                Some(v) => outputs(&v).map_err(|m| invalid("outputs", m))?,
            };
            if let Some(key) = object.keys().next() {
                return Err(invalid(
                    key,
                    "unknown key (known: id, scene, mesh, views, outputs)".into(),
                ));
            }
            items.push(Item {
                line: n + 1,
                id,
                source,
                views,
                outputs,
            });
        }
        Ok(Manifest {
            path: path.to_path_buf(),
            items,
        })
    }
}

/// Why `id` cannot name a folder, if it cannot.
fn id_problem(id: &str) -> Option<&'static str> {
    if id.is_empty() {
        Some("must not be empty")
    } else if id.len() > 200 {
        Some("longer than 200 bytes")
    } else if id.starts_with('.') {
        Some("must not start with `.`")
    } else if id.chars().any(|c| c == '/' || c == '\\' || c.is_control()) {
        Some("must not hold `/`, `\\` or control characters (it names a folder)")
    } else {
        None
    }
}

/// The `outputs` list: names of [`Output`], each once.
fn outputs(v: &Value) -> std::result::Result<Vec<Output>, String> {
    let names: Vec<&str> = Output::ALL.iter().map(|o| o.name()).collect();
    let bad = || format!("expected a non-empty list of {names:?}, got {v}");
    let list = v.as_array().filter(|l| !l.is_empty()).ok_or_else(bad)?;
    let mut out = Vec::new();
    for x in list {
        let o = (x.as_str())
            .and_then(|s| Output::ALL.into_iter().find(|o| o.name() == s))
            .ok_or_else(|| format!("unknown output {x}: expected one of {names:?}"))?;
        if out.contains(&o) {
            return Err(format!("{x} is listed twice"));
        }
        out.push(o);
    }
    Ok(out)
}

/// A share of a manifest's items: those whose index (from 0, blank lines not counted)
/// modulo `count` is `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// `I`, `0 <= I < N`.
    pub index: usize,
    /// `N >= 1`.
    pub count: usize,
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Every item.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `I/N` as written on the command line (`what` names it in errors).
    pub fn parse(text: &str, what: &str) -> Result<Shard> {
        let bad = |message: String| Error::Environment {
            variable: what.into(),
            message,
        };
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| bad(format!("expected I/N (e.g. 0/4), got {text:?}")))?;
        let number = |s: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|e| bad(format!("{s:?} in {text:?}: {e}")))
        };
        Shard::new(number(i)?, number(n)?).map_err(bad)
    }

    /// Shard `index` of `count`.
    pub fn new(index: usize, count: usize) -> std::result::Result<Shard, String> {
        if count == 0 || index >= count {
            Err(format!("expected 0 <= I < N, got {index}/{count}"))
        } else {
            Ok(Shard { index, count })
        }
    }

    /// The shard the environment gives, read through `var`: Slurm's array job
    /// (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, default 0, of
    /// `SLURM_ARRAY_TASK_COUNT`), else a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` of
    /// `RAYLIT_SHARDS`), else [`Shard::ALL`].
    pub fn from_env(var: &dyn Fn(&str) -> Option<String>) -> Result<Shard> {
        let number = |name: &str| -> Result<Option<usize>> {
            var(name)
                .map(|v| {
                    v.trim().parse::<usize>().map_err(|e| Error::Environment {
                        variable: name.into(),
                        message: format!("expected a whole number, got {v:?}: {e}"),
                    })
                })
                .transpose()
        };
        let needs = |name: &str, other: &str, hint: &str| Error::Environment {
            variable: name.into(),
            message: format!("is set but {other} is not{hint}"),
        };
        let (id, count) = (
            number("SLURM_ARRAY_TASK_ID")?,
            number("SLURM_ARRAY_TASK_COUNT")?,
        );
        if let Some(id) = id {
            let count =
                count.ok_or_else(|| needs("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", ""))?;
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).ok_or_else(|| Error::Environment {
                variable: "SLURM_ARRAY_TASK_ID".into(),
                message: format!("{id} is below SLURM_ARRAY_TASK_MIN = {min}"),
            })?;
            return Shard::new(index, count).map_err(|message| Error::Environment {
                variable: "SLURM_ARRAY_TASK_ID".into(),
                message: format!(
                    "{message} (an array of consecutive task ids, e.g. --array=0-{})",
                    count.saturating_sub(1)
                ),
            });
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let count = number("RAYLIT_SHARDS")?.ok_or_else(|| {
                needs(
                    "JOB_COMPLETION_INDEX",
                    "RAYLIT_SHARDS",
                    " (set it to the Job's completions)",
                )
            })?;
            return Shard::new(index, count).map_err(|message| Error::Environment {
                variable: "JOB_COMPLETION_INDEX".into(),
                message,
            });
        }
        Ok(Shard::ALL)
    }

    /// Whether item `index` (from 0) is this shard's.
    #[must_use]
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index
    }
}

/// How items render.
#[derive(Clone, Debug)]
pub struct Options {
    /// Orbit views of a bare mesh without `views` (default 8).
    pub views_per_item: usize,
    /// A bare mesh's image size (default 512 x 512).
    pub mesh_size: [u32; 2],
    /// An item still rendering this long after it started fails (checked between the
    /// renderer's tiles and between views; loading a file is not interrupted).
    pub timeout: Option<Duration>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            views_per_item: 8,
            mesh_size: [512, 512],
            timeout: None,
        }
    }
}

/// Seconds an item spent in each step. Writing runs beside the rendering of the next view
/// (on the same pool), so the steps can add up to more than `total`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Reading the scene, its meshes and views, and hashing its file.
    pub load: f64,
    /// Building the BVH.
    pub build: f64,
    /// Rendering the views (and tracing the hits of `ids.exr` and `npz`).
    pub render: f64,
    /// Encoding and writing the files.
    pub write: f64,
    /// Wall time of the item.
    pub total: f64,
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, o: Timings) {
        self.load += o.load;
        self.build += o.build;
        self.render += o.render;
        self.write += o.write;
        self.total += o.total;
    }
}

/// What became of an item.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Rendered now: its view count and timings (as its `done.json` says).
    Rendered {
        /// Views written.
        views: usize,
        /// Where the time went.
        timings: Timings,
    },
    /// It had a `done.json`: nothing was done.
    Skipped,
}

/// The item's view names and cameras, its scene, and the headlight of a bare mesh.
struct Loaded {
    scene: Scene,
    views: Vec<View>,
    headlight: Option<LightDesc>,
    sha256: String,
}

/// Renders `item` into `out/<id>/` unless its `done.json` exists: the folder is emptied
/// first (what an interrupted run left), every view's outputs are written (each file
/// atomically), then `done.json` (`views`, `seconds`, `timings`, `raylit`,
/// `scene_sha256`), atomically, after the folder is synced. On the current rayon pool;
/// `progress` is called with the views written so far. `stop` (e.g. Ctrl-C) abandons the
/// item with an error.
pub fn render_item(
    item: &Item,
    out: &Path,
    options: &Options,
    stop: Option<&AtomicBool>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Outcome> {
    let dir = out.join(&item.id);
    let done = dir.join(DONE);
    if done.is_file() {
        return Ok(Outcome::Skipped);
    }
    let started = Instant::now();
    let expired = AtomicBool::new(false);
    // What the renderer watches between tiles: set by the watchdog, and by `stop` between
    // views.
    let halt = AtomicBool::new(false);
    let finished = (Mutex::new(false), Condvar::new());
    std::thread::scope(|s| {
        if let Some(limit) = options.timeout {
            // A watchdog: sets `expired` at the deadline unless the item finished first.
            let (finished, expired, halt) = (&finished, &expired, &halt);
            s.spawn(move || {
                let (lock, wake) = finished;
                let guard = lock.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = wake
                    .wait_timeout_while(guard, limit, |f| !*f)
                    .unwrap_or_else(|e| e.into_inner());
                if !*guard {
                    expired.store(true, Ordering::Relaxed);
                    halt.store(true, Ordering::Relaxed);
                }
            });
        }
        let result = (|| {
            let loaded = load(item, options)?;
            check_expired(&expired, options)?;
            let flags = Flags {
                expired: &expired,
                halt: &halt,
                stop,
            };
            render_loaded(item, &dir, loaded, started, flags, options, progress)
        })();
        *finished.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
        finished.1.notify_all();
        result
    })
}

fn check_expired(expired: &AtomicBool, options: &Options) -> Result<()> {
    match options.timeout {
        Some(t) if expired.load(Ordering::Relaxed) => Err(Error::Threads {
            message: format!(
                "timed out: still rendering after {} s (--timeout)",
                t.as_secs_f64()
            ),
        }),
        _ => Ok(()),
    }
}

/// An item's stop flags: its time limit passed, the renderer's, the caller's.
#[derive(Clone, Copy)]
struct Flags<'a> {
    expired: &'a AtomicBool,
    halt: &'a AtomicBool,
    stop: Option<&'a AtomicBool>,
}

fn render_loaded(
    item: &Item,
    dir: &Path,
    loaded: Loaded,
    started: Instant,
    Flags {
        expired,
        halt,
        stop,
    }: Flags,
    options: &Options,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Outcome> {
    let Loaded {
        scene,
        views,
        headlight,
        sha256,
    } = loaded;
    let load_seconds = started.elapsed().as_secs_f64();
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |reason| Error::Io { path, reason }
    };
    // From scratch: what an interrupted run left goes.
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(io(dir))?;
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let wants = |o: Output| item.outputs.contains(&o);
    let layers = wants(Output::NormalExr) || wants(Output::Npz);
    let hits = wants(Output::IdsExr) || wants(Output::Npz);
    let built = Instant::now();
    let mut renderer = Renderer::with_camera(&scene, views[0].camera, None, Precision::F32)
        .with_layers(layers)
        .with_hits(hits)
        .with_stop(halt);
    if let Some(light) = headlight {
        renderer = renderer.with_eye_lights(vec![light]);
    }
    let build_seconds = built.elapsed().as_secs_f64();
    let writing = Mutex::new(0.0f64);
    let ids = GeometryIds::of_scene(&scene);
    let halted = || {
        let h = expired.load(Ordering::Relaxed) || stop.is_some_and(|s| s.load(Ordering::Relaxed));
        if h {
            halt.store(true, Ordering::Relaxed);
        }
        h
    };
    let written = AtomicUsize::new(0);
    let render_seconds = views::render_views_with(
        &mut renderer,
        &views,
        Some(halt),
        &|_, _| {
            halted();
        },
        &|i, film, ()| {
            let t = Instant::now();
            let hit = hits.then(|| world_hits(film, views[i].camera.eye, &ids));
            let r = write_view(dir, &views[i], &item.outputs, film, hit.as_deref(), &scene);
            *writing.lock().unwrap_or_else(|e| e.into_inner()) += t.elapsed().as_secs_f64();
            written.fetch_add(1, Ordering::Relaxed);
            r
        },
        &|n| {
            halted();
            progress(n);
        },
    )?;
    // A watchdog or `stop` that fired after the last check.
    halted();
    check_expired(expired, options)?;
    if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
        return Err(Error::Threads {
            message: "interrupted".into(),
        });
    }
    assert_eq!(
        written.load(Ordering::Relaxed),
        views.len(),
        "every view written"
    );
    let timings = Timings {
        load: load_seconds,
        build: build_seconds,
        render: render_seconds,
        write: *writing.lock().unwrap_or_else(|e| e.into_inner()),
        total: started.elapsed().as_secs_f64(),
    };
    // The renames of the views' files reach the disk before done.json vouches for them.
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io(dir))?;
    let record = json!({
        "id": item.id,
        "views": views.len(),
        "seconds": timings.total,
        "timings": timings,
        "raylit": env!("CARGO_PKG_VERSION"),
        "scene_sha256": sha256,
    });
    output::write_atomically(&dir.join(DONE), format!("{record}\n").as_bytes())?;
    Ok(Outcome::Rendered {
        views: views.len(),
        timings,
    })
}

/// The item's scene (a bare mesh's default scene), its views and the hash of its file.
fn load(item: &Item, options: &Options) -> Result<Loaded> {
    let (file, mut scene, headlight) = match &item.source {
        Source::Scene(path) => (path, Scene::load(path)?, None),
        Source::Mesh(path) => {
            let (scene, light) = mesh_scene(path, options.mesh_size)?;
            (path, scene, Some(light))
        }
    };
    let bytes = std::fs::read(file).map_err(|reason| Error::Io {
        path: file.clone(),
        reason,
    })?;
    let sha256: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    if scene.shading.mode == Mode::Components {
        return Err(Error::Invalid {
            path: file.clone(),
            key: "shading.mode".into(),
            message:
                "a dataset does not render components mode (its quadrants use the scene's camera)"
                    .into(),
        });
    }
    let views = match (&item.views, &item.source) {
        (Some(ViewsSpec::File(path)), _) => views::read_views(path, &scene)?,
        (Some(ViewsSpec::List(list)), _) => {
            let text: String = list.iter().map(|c| format!("{c}\n")).collect();
            views::parse_views(&text, Path::new(&format!("{}: views", item.id)), &scene)?
        }
        (None, Source::Scene(_)) => vec![View {
            name: "0".into(),
            camera: Camera::new(&scene.camera, scene.image.width, scene.image.height),
        }],
        (None, Source::Mesh(_)) => {
            let fov = 45.0;
            let (centre, radius) = views::bounding_sphere(&scene).unwrap_or((DVec3::ZERO, 1.0));
            let distance = radius / (fov / 2.0f64).to_radians().sin();
            let lines: String = views::orbit(centre, distance, 20.0, options.views_per_item, fov)
                .iter()
                .map(|l| format!("{l}\n"))
                .collect();
            views::parse_views(&lines, Path::new("orbit"), &scene)?
        }
    };
    if views.is_empty() {
        return Err(Error::Invalid {
            path: file.clone(),
            key: "views".into(),
            message: "no views".into(),
        });
    }
    for (i, v) in views.iter().enumerate() {
        if let Some(problem) = id_problem(&v.name) {
            return Err(Error::Invalid {
                path: PathBuf::from(format!("{}: views", item.id)),
                key: format!("view {i} name"),
                message: format!("{:?}: {problem}", v.name),
            });
        }
        if let Some(j) = views[..i].iter().position(|w| w.name == v.name) {
            return Err(Error::Invalid {
                path: PathBuf::from(format!("{}: views", item.id)),
                key: format!("view {i} name"),
                message: format!(
                    "{:?} is also view {j}'s name: their files would collide",
                    v.name
                ),
            });
        }
    }
    scene.warnings.clear();
    Ok(Loaded {
        scene,
        views,
        headlight,
        sha256,
    })
}

/// A bare mesh's scene: the mesh scaled and centred into the cube [-1, 1]^3 (its bounding
/// box's largest side spans it), `size` pixels, OpenGL's default material where the file
/// has none, and a white point light at the eye (returned apart: it moves with each view;
/// lights the file brings are not used).
pub fn mesh_scene(path: &Path, [width, height]: [u32; 2]) -> Result<(Scene, LightDesc)> {
    // Its own error first: the scene's would name the default scene's key.
    std::fs::metadata(path).map_err(|reason| Error::Io {
        path: path.to_path_buf(),
        reason,
    })?;
    // Relative to the label's folder, the mesh's.
    let name = path.file_name().unwrap_or(path.as_os_str());
    let file = toml::Value::String(name.to_string_lossy().into_owned());
    let text = format!(
        "[image]\nwidth = {width}\nheight = {height}\n\
         [camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n\
         [[light]]\ntype = \"point\"\nposition = [0, 0, 0]\n\
         [[mesh]]\nfile = {file}\n"
    );
    // Named after the mesh, in its folder.
    let label = PathBuf::from(format!("{} (default scene)", path.display()));
    let mut scene = Scene::from_str(&text, &label, &[])?;
    let light = scene.lights[0];
    scene.lights.clear();
    let positions = &mut scene.triangles.positions;
    let (lo, hi) = (positions.iter())
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let half = (hi - lo).max_element() / 2.0;
    if !(half > 0.0 && half.is_finite()) {
        return Err(Error::Asset {
            path: path.to_path_buf(),
            message: "the mesh has no extent (no triangles, or all at one point)".into(),
        });
    }
    let centre = (lo + hi) / 2.0;
    for p in positions.iter_mut() {
        // A uniform scale: the unit normals stay as they are.
        *p = (*p - centre) / half;
    }
    Ok((scene, light))
}

/// What a pixel's nearest sample hit: world-space point and ids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelHit {
    /// The hit point, world space.
    pub position: DVec3,
    /// Its geometry id ([`GeometryIds`]).
    pub geometry: u32,
    /// Its primitive index within the geometry.
    pub primitive: u32,
}

/// Per pixel of `film` (rendered with [`Renderer::with_hits`] by a camera at `eye`), what
/// its nearest sample hit, in world space, with `ids`' numbering.
fn world_hits(film: &Film, eye: DVec3, ids: &GeometryIds) -> Vec<PixelHit> {
    (film.hits.iter())
        .map(|h| {
            if h.prim_id == crate::film::PixelHit::MISS.prim_id {
                PixelHit {
                    position: DVec3::NAN,
                    geometry: INVALID_ID,
                    primitive: INVALID_ID,
                }
            } else {
                let (geometry, primitive) = ids.of(h.prim_id);
                PixelHit {
                    position: eye + h.point,
                    geometry,
                    primitive,
                }
            }
        })
        .collect()
}

/// Writes the outputs of `view` into `dir`, each atomically.
fn write_view(
    dir: &Path,
    view: &View,
    outputs: &[Output],
    film: &Film,
    hits: Option<&[PixelHit]>,
    scene: &Scene,
) -> Result<()> {
    let (name, eye) = (&view.name, view.camera.eye);
    let (w, h) = (film.width, film.height);
    let n = film.depth.len();
    let normals = || -> Vec<f32> { (0..n).flat_map(|i| film.normal_at(i).to_array()).collect() };
    let channel = |k: usize| Channel::F32(film.color.iter().map(|c| c[k]).collect());
    for &o in outputs {
        let path = dir.join(format!("{name}.{}", o.name()));
        let bytes = match o {
            Output::ColorPng => {
                output::png_bytes(film, scene.output.tonemap, scene.output.exposure)
            }
            Output::ColorExr => output::exr_bytes(
                w,
                h,
                vec![
                    ("R", channel(0)),
                    ("G", channel(1)),
                    ("B", channel(2)),
                    ("A", channel(3)),
                ],
            ),
            Output::DepthExr => {
                output::exr_bytes(w, h, vec![("Z", Channel::F32(film.depth.clone()))])
            }
            Output::NormalExr => {
                let axis = |k: usize| Channel::F32((0..n).map(|i| film.normal_at(i)[k]).collect());
                output::exr_bytes(
                    w,
                    h,
                    vec![("N.X", axis(0)), ("N.Y", axis(1)), ("N.Z", axis(2))],
                )
            }
            Output::IdsExr => {
                let hits = hits.expect("hits traced for ids.exr");
                output::exr_bytes(
                    w,
                    h,
                    vec![
                        (
                            "geometry_id",
                            Channel::U32(hits.iter().map(|p| p.geometry).collect()),
                        ),
                        (
                            "primitive_id",
                            Channel::U32(hits.iter().map(|p| p.primitive).collect()),
                        ),
                    ],
                )
            }
            Output::Npz => {
                let hits = hits.expect("hits traced for npz");
                npz(film, hits, eye, &normals)
            }
        }
        .map_err(|message| Error::Output {
            path: path.clone(),
            message,
        })?;
        output::write_atomically(&path, &bytes)?;
    }
    Ok(())
}

/// The `.npz` of a view: python.md's arrays (`color` (H, W, 4), `depth`, `distance` (H,
/// W), `normal`, `position`, the components (H, W, 3) float32; `geometry_id`,
/// `primitive_id` (H, W) int32, -1 on a miss).
fn npz(
    film: &Film,
    hits: &[PixelHit],
    eye: DVec3,
    normals: &dyn Fn() -> Vec<f32>,
) -> std::result::Result<Vec<u8>, String> {
    let (h, w) = (film.height as usize, film.width as usize);
    let n = w * h;
    let mut arrays: Vec<(&str, Vec<usize>, npy::Data)> = vec![
        (
            "color",
            vec![h, w, 4],
            npy::Data::F32(film.color.iter().flatten().copied().collect()),
        ),
        ("depth", vec![h, w], npy::Data::F32(film.depth.clone())),
        (
            "distance",
            vec![h, w],
            npy::Data::F32(
                hits.iter()
                    .map(|p| {
                        if p.geometry == INVALID_ID {
                            f32::INFINITY
                        } else {
                            (p.position - eye).length() as f32
                        }
                    })
                    .collect(),
            ),
        ),
        ("normal", vec![h, w, 3], npy::Data::F32(normals())),
        (
            "position",
            vec![h, w, 3],
            npy::Data::F32(
                hits.iter()
                    .flat_map(|p| p.position.as_vec3().to_array())
                    .collect(),
            ),
        ),
        (
            "geometry_id",
            vec![h, w],
            npy::Data::I32(hits.iter().map(|p| p.geometry as i32).collect()),
        ),
        (
            "primitive_id",
            vec![h, w],
            npy::Data::I32(hits.iter().map(|p| p.primitive as i32).collect()),
        ),
    ];
    for (k, name) in ["emission", "ambient", "diffuse", "specular"]
        .into_iter()
        .enumerate()
    {
        let values = (0..n)
            .flat_map(|i| film.component_at(k, i).to_array())
            .collect();
        arrays.push((name, vec![h, w, 3], npy::Data::F32(values)));
    }
    npy::npz(&arrays)
}

/// `.npy` arrays in a `.npz` (a ZIP archive, stored). Written here rather than with
/// `npyz`/`ndarray-npy`: both reach for the `zip` crate and its dependency tree for what is
/// a header per array and three fixed ZIP records per file.
mod npy {
    /// Little-endian array data.
    pub(super) enum Data {
        F32(Vec<f32>),
        I32(Vec<i32>),
    }

    /// One `.npy` file (format 1.0): magic, header dict padded to 64 bytes, C-order data.
    fn npy(shape: &[usize], data: &Data) -> Vec<u8> {
        let descr = match data {
            Data::F32(_) => "<f4",
            Data::I32(_) => "<i4",
        };
        let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
        let shape = match dims.len() {
            1 => format!("({},)", dims[0]),
            _ => format!("({})", dims.join(", ")),
        };
        let mut header =
            format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        // 10 bytes before the header; the whole header block ends with '\n' at a multiple
        // of 64.
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        match data {
            Data::F32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::I32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
        out
    }

    /// A ZIP archive (no compression, no ZIP64: every size below 4 GiB) of `name.npy` per
    /// array, as `numpy.savez` writes.
    pub(super) fn npz(arrays: &[(&str, Vec<usize>, Data)]) -> Result<Vec<u8>, String> {
        let mut out = Vec::new();
        let mut central = Vec::new();
        let u32_of = |n: usize| {
            u32::try_from(n).map_err(|_| {
                "the arrays exceed 4 GiB: too large for a .npz without ZIP64".to_string()
            })
        };
        for (name, shape, data) in arrays {
            let file = npy(shape, data);
            let name = format!("{name}.npy");
            let crc = crc32fast::hash(&file);
            let size = u32_of(file.len())?;
            let offset = u32_of(out.len())?;
            // Version 2.0, no flags, stored, DOS time 00:00 of 1980-01-01.
            let common = |v: &mut Vec<u8>| {
                v.extend_from_slice(&20u16.to_le_bytes());
                v.extend_from_slice(&0u16.to_le_bytes());
                v.extend_from_slice(&0u16.to_le_bytes());
                v.extend_from_slice(&0u16.to_le_bytes());
                v.extend_from_slice(&0x21u16.to_le_bytes());
                v.extend_from_slice(&crc.to_le_bytes());
                v.extend_from_slice(&size.to_le_bytes());
                v.extend_from_slice(&size.to_le_bytes());
                v.extend_from_slice(&(name.len() as u16).to_le_bytes());
                v.extend_from_slice(&0u16.to_le_bytes());
            };
            out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
            common(&mut out);
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(&file);
            central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
            central.extend_from_slice(&20u16.to_le_bytes());
            common(&mut central);
            // Comment length, disk, internal attributes, external attributes, local offset.
            central.extend_from_slice(&[0; 6]);
            central.extend_from_slice(&0u32.to_le_bytes());
            central.extend_from_slice(&offset.to_le_bytes());
            central.extend_from_slice(name.as_bytes());
        }
        let start = u32_of(out.len())?;
        let count = arrays.len() as u16;
        let central_size = u32_of(central.len())?;
        out.extend_from_slice(&central);
        out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
        out.extend_from_slice(&[0; 4]);
        out.extend_from_slice(&count.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        out.extend_from_slice(&central_size.to_le_bytes());
        out.extend_from_slice(&start.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
        u32_of(out.len())?;
        Ok(out)
    }
}

/// Counts of a run so far ([`run`]'s progress).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Items of the shard.
    pub items: usize,
    /// Items rendered now.
    pub rendered: usize,
    /// Items skipped (a `done.json` was there).
    pub skipped: usize,
    /// Items failed.
    pub failed: usize,
    /// Views written now, the current item's included.
    pub views: usize,
    /// Seconds since the run started.
    pub seconds: f64,
}

impl Progress {
    /// Seconds left, from the time per item rendered or failed so far (`None` before one).
    #[must_use]
    pub fn seconds_left(&self) -> Option<f64> {
        let worked = self.rendered + self.failed;
        let left = self.items - worked - self.skipped;
        (worked > 0).then(|| self.seconds / worked as f64 * left as f64)
    }
}

/// What a run did: its last [`Progress`] and the timings summed over rendered items.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// The final counts.
    pub progress: Progress,
    /// Summed over the items rendered.
    pub timings: Timings,
}

/// Renders the items of `manifest` in `shard` into `out` (created when missing), one after
/// another on the current rayon pool ([`render_item`]); a failing item is appended to
/// `out/failed.jsonl` as `{"id", "error", "shard"}` in one write and the run goes on.
/// `progress` is called after every view and item. Errors only when `out` or
/// `failed.jsonl` cannot be written.
pub fn run(
    manifest: &Manifest,
    out: &Path,
    shard: Shard,
    options: &Options,
    stop: Option<&AtomicBool>,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Summary> {
    std::fs::create_dir_all(out).map_err(|reason| Error::Io {
        path: out.to_path_buf(),
        reason,
    })?;
    let started = Instant::now();
    let mine: Vec<&Item> = (manifest.items.iter().enumerate())
        .filter(|(i, _)| shard.contains(*i))
        .map(|(_, item)| item)
        .collect();
    let counts = Mutex::new(Progress {
        items: mine.len(),
        ..Progress::default()
    });
    let report = |f: &dyn Fn(&mut Progress)| {
        let mut c = counts.lock().unwrap_or_else(|e| e.into_inner());
        f(&mut c);
        c.seconds = started.elapsed().as_secs_f64();
        progress(&c);
    };
    let mut timings = Timings::default();
    for item in mine {
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            break;
        }
        let before = counts.lock().unwrap_or_else(|e| e.into_inner()).views;
        let outcome = render_item(item, out, options, stop, &|n| {
            report(&|c| c.views = before + n);
        });
        match outcome {
            Ok(Outcome::Skipped) => report(&|c| c.skipped += 1),
            Ok(Outcome::Rendered { timings: t, views }) => {
                timings += t;
                report(&|c| {
                    c.rendered += 1;
                    c.views = before + views;
                });
            }
            Err(_) if stop.is_some_and(|s| s.load(Ordering::Relaxed)) => break,
            Err(e) => {
                record_failure(out, &item.id, &e.to_string(), shard)?;
                report(&|c| {
                    c.failed += 1;
                    c.views = before;
                });
            }
        }
    }
    let progress = *counts.lock().unwrap_or_else(|e| e.into_inner());
    Ok(Summary { progress, timings })
}

/// Appends `{"id", "error", "shard"}` to `out/failed.jsonl` in one write (`O_APPEND`:
/// lines of shards writing at once do not interleave).
pub fn record_failure(out: &Path, id: &str, error: &str, shard: Shard) -> Result<()> {
    let path = out.join(FAILED);
    let line = format!(
        "{}\n",
        json!({"id": id, "error": error, "shard": shard.to_string()})
    );
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(&path)
        .and_then(|mut f| f.write_all(line.as_bytes()))
        .map_err(|reason| Error::Io { path, reason })
}
