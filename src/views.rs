//! Many views of one scene: a views file (JSON lines, one camera each), output templates
//! (`{index}`, `{index:04}`, `{name}`) and the batch render that builds the BVH once and
//! writes each view while the next renders; turntable views (`orbit`).

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::{DMat3, DVec3};
use serde_json::{Map, Value};

use crate::camera::{Camera, Intrinsics, Pinhole};
use crate::error::{Error, Result};
use crate::film::Film;
use crate::output::{self, Tonemap};
use crate::render::Renderer;
use crate::scene::Scene;

/// One view: its name and its camera for the scene's image size.
#[derive(Clone, Debug)]
pub struct View {
    /// `name` of its line, else its index (from 0) in decimal.
    pub name: String,
    /// The camera, ready for the scene's image.
    pub camera: Camera,
}

/// The keys of a look-at line (the `[camera]` table's).
const LOOK_AT_KEYS: [&str; 6] = ["type", "position", "look_at", "up", "fov", "height"];

/// Reads a views file for `scene` ([`parse_views`]).
pub fn read_views(path: &Path, scene: &Scene) -> Result<Vec<View>> {
    let text = std::fs::read_to_string(path).map_err(|reason| Error::Io {
        path: path.to_path_buf(),
        reason,
    })?;
    parse_views(&text, path, scene)
}

/// The views of `text`, one JSON object per non-blank line: a `[camera]` table (its keys,
/// its defaults, its checks) or `K` (3x3 pixels, no skew), `pose` (4x4 camera-to-world,
/// rigid) and `convention` (`"opencv"`, the default, or `"opengl"`); optional `name` (a
/// string) and `image` (`{"width", "height"}`, which must be the scene's). Errors name
/// `path` and the line (from 1).
pub fn parse_views(text: &str, path: &Path, scene: &Scene) -> Result<Vec<View>> {
    let mut views = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = format!("{}: line {}", path.display(), n + 1);
        let invalid = |key: &str, message: String| Error::Invalid {
            path: PathBuf::from(&at),
            key: key.into(),
            message,
        };
        let mut object: Map<String, Value> =
            serde_json::from_str(line).map_err(|e| Error::Syntax {
                path: PathBuf::from(&at),
                message: format!("expected one JSON object: {e}"),
            })?;
        let index = views.len();
        let name = match object.remove("name") {
            None => index.to_string(),
            Some(Value::String(s)) if !s.is_empty() => s,
            Some(v) => {
                return Err(invalid(
                    "name",
                    format!("expected a non-empty string, got {v}"),
                ))
            }
        };
        if let Some(image) = object.remove("image") {
            let (w, h) = (scene.image.width, scene.image.height);
            let size = |k: &str| image.get(k).and_then(Value::as_u64);
            let keys = image.as_object().map_or(0, Map::len);
            if keys != 2 || size("width") != Some(w.into()) || size("height") != Some(h.into()) {
                return Err(invalid(
                    "image",
                    format!("expected {{\"width\": {w}, \"height\": {h}}} (a view renders at the scene's image size), got {image}"),
                ));
            }
        }
        let camera = if object.contains_key("K") || object.contains_key("pose") {
            intrinsics_view(&mut object, &invalid)?
        } else {
            look_at_view(object, &at, scene)?
        };
        views.push(View { name, camera });
    }
    Ok(views)
}

/// A `[camera]` table checked as the scene file's, for the scene's image size.
fn look_at_view(object: Map<String, Value>, at: &str, scene: &Scene) -> Result<Camera> {
    let doc = serde_json::json!({
        "camera": object,
        "image": {"width": scene.image.width, "height": scene.image.height},
    });
    // A scene of this camera alone: the scene file's validation and messages.
    let only = Scene::from_str(&doc.to_string(), Path::new("view.json"), &[]).map_err(|e| {
        let path = PathBuf::from(at);
        match e {
            Error::Syntax { message, .. } => Error::Syntax { path, message },
            Error::Invalid { key, message, .. } => Error::Invalid { path, key, message },
            other => other,
        }
    })?;
    Ok(Camera::new(
        &only.camera,
        scene.image.width,
        scene.image.height,
    ))
}

/// A `K` + `pose` line (python.md's conventions).
fn intrinsics_view(
    object: &mut Map<String, Value>,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<Camera> {
    let (k, pose, convention) = (
        object.remove("K"),
        object.remove("pose"),
        object.remove("convention"),
    );
    if let Some(key) = object.keys().next() {
        let hint = if LOOK_AT_KEYS.contains(&key.as_str()) {
            "a K + pose view has no look-at keys"
        } else {
            "unknown key"
        };
        return Err(invalid(key, hint.into()));
    }
    let (eye, pinhole) = pinhole(k, pose, convention, invalid)?;
    Ok(Camera::from_intrinsics(
        pinhole.intrinsics,
        eye,
        pinhole.axes,
    ))
}

/// The eye and the pinhole of the keys `K` (3x3 pixels, no skew), `pose` (4x4
/// camera-to-world, rigid) and `convention` (`"opencv"`, the default, or `"opengl"`): a
/// views line's and the scene file's `[camera]`'s. Errors name the key through `invalid`.
pub(crate) fn pinhole(
    k: Option<Value>,
    pose: Option<Value>,
    convention: Option<Value>,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<(DVec3, Pinhole)> {
    let k: [[f64; 3]; 3] = matrix(k, "K", invalid)?;
    let pose: [[f64; 4]; 4] = matrix(pose, "pose", invalid)?;
    let convention = match convention {
        None => "opencv".to_string(),
        Some(Value::String(s)) => s,
        Some(v) => return Err(invalid("convention", format!("expected a string, got {v}"))),
    };
    if k[1][0] != 0.0 || k[2] != [0.0, 0.0, 1.0] || k[0][1] != 0.0 {
        return Err(invalid(
            "K",
            format!("expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {k:?}"),
        ));
    }
    if !(k[0][0] > 0.0 && k[1][1] > 0.0 && k[0][2] > 0.0 && k[1][2] > 0.0) {
        return Err(invalid(
            "K",
            format!(
                "expected fx, fy, cx, cy > 0, got fx = {}, fy = {}, cx = {}, cy = {}",
                k[0][0], k[1][1], k[0][2], k[1][2]
            ),
        ));
    }
    if pose[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(invalid(
            "pose",
            format!("expected a last row [0, 0, 0, 1], got {:?}", pose[3]),
        ));
    }
    let column = |j: usize| DVec3::new(pose[0][j], pose[1][j], pose[2][j]);
    let r = DMat3::from_cols(column(0), column(1), column(2));
    let err = (r.transpose() * r - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    if err > 1e-6 || r.determinant() < 0.0 {
        return Err(invalid(
            "pose",
            format!(
                "the rotation part must be a rotation (orthonormal, determinant +1): |R^T R - I| = {err:.3e}, det R = {:.6}; pose is camera-to-world, without scale",
                r.determinant()
            ),
        ));
    }
    let [down, forward] = match convention.as_str() {
        "opencv" => [r.y_axis, r.z_axis],
        "opengl" => [-r.y_axis, -r.z_axis],
        other => {
            return Err(invalid(
                "convention",
                format!("expected \"opencv\" or \"opengl\", got {other:?}"),
            ))
        }
    };
    let intrinsics = Intrinsics {
        focal: [k[0][0], k[1][1]],
        center: [k[0][2], k[1][2]],
    };
    Ok((
        column(3),
        Pinhole {
            intrinsics,
            axes: [r.x_axis, down, forward],
        },
    ))
}

/// A required N x M matrix of finite numbers (rows).
fn matrix<const N: usize, const M: usize>(
    value: Option<Value>,
    key: &str,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<[[f64; M]; N]> {
    let value = value.ok_or_else(|| invalid(key, "missing (K and pose go together)".into()))?;
    let bad = || {
        invalid(
            key,
            format!("expected {N}x{M} finite numbers (rows), got {value}"),
        )
    };
    let rows: Vec<Vec<f64>> = serde_json::from_value(value.clone()).map_err(|_| bad())?;
    let mut m = [[0.0; M]; N];
    if rows.len() != N || rows.iter().any(|r| r.len() != M) {
        return Err(bad());
    }
    for (to, from) in m.iter_mut().zip(&rows) {
        to.copy_from_slice(from);
    }
    if m.iter().flatten().all(|x| x.is_finite()) {
        Ok(m)
    } else {
        Err(bad())
    }
}

/// An output path template: `{index}`, `{index:0N}` (zero-padded to N digits) and
/// `{name}` are replaced per view; other text is kept.
#[derive(Clone, Debug)]
pub struct Template {
    text: String,
    parts: Vec<Part>,
}

#[derive(Clone, Debug)]
enum Part {
    Text(String),
    Index(usize),
    Name,
}

impl Template {
    /// Parses `text`; a `{` or `}` outside the three fields is an error.
    pub fn parse(text: &str) -> Result<Template> {
        let err = |message: String| Error::Output {
            path: PathBuf::from(text),
            message,
        };
        let mut parts = Vec::new();
        let mut rest = text;
        while let Some(open) = rest.find(['{', '}']) {
            if rest[open..].starts_with('}') {
                return Err(err("a `}` without its `{`".into()));
            }
            parts.push(Part::Text(rest[..open].into()));
            let close = rest[open..]
                .find('}')
                .ok_or_else(|| err("a `{` without its `}`".into()))?;
            let field = &rest[open + 1..open + close];
            parts.push(match field {
                "index" => Part::Index(0),
                "name" => Part::Name,
                _ => match field.strip_prefix("index:0").map(str::parse::<usize>) {
                    Some(Ok(width)) if (1..=9).contains(&width) => Part::Index(width),
                    _ => {
                        return Err(err(format!(
                            "unknown field {{{field}}}: expected {{index}}, {{index:0N}} (N in 1..=9) or {{name}}"
                        )))
                    }
                },
            });
            rest = &rest[open + close + 1..];
        }
        parts.push(Part::Text(rest.into()));
        Template::of(text, parts)
    }

    fn of(text: &str, parts: Vec<Part>) -> Result<Template> {
        let t = Template {
            text: text.into(),
            parts,
        };
        output::Format::of(&t.path(0, "x"))?;
        Ok(t)
    }

    /// The path of view `index` named `name`.
    #[must_use]
    pub fn path(&self, index: usize, name: &str) -> PathBuf {
        let mut s = String::new();
        for p in &self.parts {
            match p {
                Part::Text(t) => s.push_str(t),
                Part::Index(width) => s.push_str(&format!("{index:0width$}")),
                Part::Name => s.push_str(name),
            }
        }
        PathBuf::from(s)
    }
}

/// Every view's output paths (one per template, in order); two views (or two templates)
/// given one path is an error naming both.
pub fn output_paths(templates: &[Template], views: &[View]) -> Result<Vec<Vec<PathBuf>>> {
    let mut seen: HashMap<PathBuf, (usize, usize)> = HashMap::new();
    let mut all = Vec::with_capacity(views.len());
    for (i, view) in views.iter().enumerate() {
        let mut paths = Vec::with_capacity(templates.len());
        for (t, template) in templates.iter().enumerate() {
            let path = template.path(i, &view.name);
            // `./a.png` and `a.png` are one file.
            let key: PathBuf = (path.components())
                .filter(|c| *c != Component::CurDir)
                .collect();
            if let Some(&(j, u)) = seen.get(&key) {
                return Err(Error::Output {
                    path,
                    message: format!(
                        "views {j} and {i} (names {:?} and {:?}) both write this file (templates {:?} and {:?}); use {{index}} or distinct names",
                        views[j].name, view.name, templates[u].text, template.text
                    ),
                });
            }
            seen.insert(key, (i, t));
            paths.push(path);
        }
        all.push(paths);
    }
    Ok(all)
}

/// Renders every view through `renderer` (on the current rayon pool) and writes view `i`
/// to `outputs[i]` ([`output::write_all`]) on the pool while view `i + 1` renders
/// ([`render_views_with`]). Returns the seconds spent rendering (writing not counted).
pub fn render_views(
    renderer: &mut Renderer,
    views: &[View],
    outputs: &[Vec<PathBuf>],
    (tonemap, exposure): (Tonemap, f64),
    stop: Option<&AtomicBool>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<f64> {
    assert_eq!(views.len(), outputs.len(), "one list of outputs per view");
    render_views_with(
        renderer,
        views,
        stop,
        &|_, _| (),
        &|i, film, ()| output::write_all(film, &outputs[i], tonemap, exposure),
        progress,
    )
}

/// Renders every view through `renderer`, all on the current rayon pool (its threads are
/// the only ones working): after view `i` renders, `extra(renderer, view)` runs while the
/// renderer still sees that view, and then `write(i, film, extra)` runs as a task beside
/// the rendering of view `i + 1`. With more than one thread, a clone of `renderer` (a second
/// copy of the BVH) takes view `i + 1`'s camera while view `i` renders, so that the rebase
/// ([`Renderer::set_camera`]: the BVH rebased to the eye, not rebuilt) never
/// holds up the render; films are reused from view to view. `progress` is called with the
/// number of views written. Stops at the first failed write, or before the next view once
/// `stop` is set (earlier views stay written). Returns the seconds spent rendering and in
/// `extra` (writing and the set-up beside rendering not counted).
pub fn render_views_with<T: Send>(
    renderer: &mut Renderer,
    views: &[View],
    stop: Option<&AtomicBool>,
    extra: &(dyn Fn(&Renderer, &View) -> T + Sync),
    write: &(dyn Fn(usize, &Film, T) -> Result<()> + Sync),
    progress: &(dyn Fn(usize) + Sync),
) -> Result<f64> {
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let camera = |r: &mut Renderer, i: usize| {
        if let Some(v) = views.get(i) {
            r.set_camera(v.camera);
        }
    };
    let mut second =
        (rayon::current_num_threads() > 1 && views.len() > 1).then(|| renderer.clone());
    let started = Instant::now();
    match second.as_mut() {
        Some(r) => drop(rayon::join(|| camera(renderer, 0), || camera(r, 1))),
        None => camera(renderer, 0),
    }
    let mut rendering = started.elapsed().as_secs_f64();
    // The last view rendered, waiting to be written; a film written, to render into.
    let mut pending: Option<(usize, Film, T)> = None;
    let mut spare: Option<Film> = None;
    let mut written = 0;
    let mut done = |result: Result<()>| -> Result<()> {
        result?;
        written += 1;
        progress(written);
        Ok(())
    };
    for (i, view) in views.iter().enumerate() {
        if stopped() {
            break;
        }
        // View `i`'s renderer, and the one that rendered view `i - 1`.
        let (current, other) = match second.as_mut() {
            None => (&mut *renderer, None),
            Some(r) if i % 2 == 0 => (&mut *renderer, Some(r)),
            Some(r) => (r, Some(&mut *renderer)),
        };
        let started = Instant::now();
        if other.is_none() && i > 0 {
            camera(current, i);
        }
        let current = &*current;
        let (rendered, wrote) = rayon::join(
            || {
                let film = match spare.take() {
                    Some(mut film) => {
                        current.render_into(&mut film, &|_| {});
                        film
                    }
                    None => current.render(&|_| {}),
                };
                // Set during the render: the film may be incomplete.
                let more = (!stopped()).then(|| extra(current, view));
                (film, more, started.elapsed().as_secs_f64())
            },
            || {
                if let Some(r) = other.filter(|_| i > 0) {
                    camera(r, i + 1);
                }
                (pending.take()).map(|(j, film, more)| (write(j, &film, more), film))
            },
        );
        let (film, more, seconds) = rendered;
        rendering += seconds;
        if let Some((result, film)) = wrote {
            done(result)?;
            spare = Some(film);
        }
        match more {
            Some(more) => pending = Some((i, film, more)),
            None => break,
        }
    }
    if let Some((j, film, more)) = pending {
        done(write(j, &film, more))?;
    }
    Ok(rendering)
}

/// `count` views evenly spaced in azimuth on a circle around `center` at `distance`,
/// `elevation` degrees above its horizontal (y-up) plane, each looking at `center` with up
/// +y and vertical field of view `fov` degrees: view `k` at azimuth `360 k / count`
/// degrees from +z towards +x. One JSON object per view, a views file's lines.
pub fn orbit(center: DVec3, distance: f64, elevation: f64, count: usize, fov: f64) -> Vec<Value> {
    let e = elevation.to_radians();
    (0..count)
        .map(|k| {
            let a = (360.0 * k as f64 / count as f64).to_radians();
            let dir = DVec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos());
            serde_json::json!({
                "name": format!("{k:04}"),
                "position": (center + dir * distance).to_array(),
                "look_at": center.to_array(),
                "up": [0.0, 1.0, 0.0],
                "fov": fov,
            })
        })
        .collect()
}

/// The centre and radius of a sphere around every triangle vertex and sphere of `scene`
/// (the centre of their bounding box); `None` for a scene without geometry.
#[must_use]
pub fn bounding_sphere(scene: &Scene) -> Option<(DVec3, f64)> {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in &scene.triangles.positions {
        (lo, hi) = (lo.min(*p), hi.max(*p));
    }
    for s in &scene.spheres {
        (lo, hi) = (lo.min(s.center - s.radius), hi.max(s.center + s.radius));
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let c = (lo + hi) / 2.0;
    let r = (scene.triangles.positions.iter())
        .map(|p| p.distance(c))
        .chain(
            scene
                .spheres
                .iter()
                .map(|s| s.center.distance(c) + s.radius),
        )
        .fold(0.0, f64::max);
    Some((c, r))
}
