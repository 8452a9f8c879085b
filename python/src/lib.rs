//! The native half of the `raylit` Python package: a scene built from its document and
//! parts, cameras, renders, ray casts and shading, arrays in and out. The friendly API
//! (dicts, dtype conversion, trimesh) is `raylit/__init__.py`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use glam::{DAffine3, DMat3, DVec3, Vec3A};
use numpy::ndarray::{Array1, Array2, ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

mod pool;

use raylit::camera::{Camera as LibCamera, CameraDesc, Intrinsics, Projection};
use raylit::film::PixelHit;
use raylit::geometry::{Accel, BvhPreset, Hit, PACKET};
use raylit::ids::{Geometry, GeometryIds};
use raylit::output::Tonemap;
use raylit::render::{Bounds, GeometryLayers};
use raylit::scene::arrays::MeshArrays;
use raylit::views::View;
use raylit::{Error, Mode, Precision, Renderer, Scene};

create_exception!(
    _raylit,
    SceneError,
    PyValueError,
    "A scene, mesh, camera or array raylit refuses; the message names the file or argument and the key, line or row."
);

/// A scene file of a camera alone.
const EMPTY: &str = "camera = { position = [0, 0, 5], look_at = [0, 0, 0] }";

/// `INVALID_ID`: the id of a miss in `cast_rays` (Open3D's `RaycastingScene.INVALID_ID`).
const INVALID_ID: u32 = u32::MAX;

fn to_py(e: Error) -> PyErr {
    match e {
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => SceneError::new_err(e.to_string()),
    }
}

fn scene_error(message: impl Into<String>) -> PyErr {
    SceneError::new_err(message.into())
}

/// Runs `f` with the GIL released, turning a panic into a `RuntimeError` (a defect).
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .unwrap_or_else(|panic| {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(PyRuntimeError::new_err(format!(
                "raylit panicked (a defect, please report it): {what}"
            )))
        })
}

/// Runs `f` on a pool of `threads` workers (all cores for `None`), started on the first
/// call with that count and kept for the next ones (no threads started per call).
fn on_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    type Pools = Mutex<Vec<(Option<usize>, Arc<rayon::ThreadPool>)>>;
    static POOLS: Pools = Mutex::new(Vec::new());
    let pool = {
        let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
        match pools.iter().find(|(n, _)| *n == threads) {
            Some((_, pool)) => Arc::clone(pool),
            None => {
                let pool = Arc::new(raylit::render::thread_pool(threads).map_err(to_py)?);
                pools.push((threads, Arc::clone(&pool)));
                pool
            }
        }
    };
    Ok(pool.install(f))
}

/// A 4x4 row-major matrix as an affine map, refusing a projective last row.
fn affine(what: &str, m: &[[f64; 4]; 4]) -> PyResult<DAffine3> {
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(scene_error(format!(
            "{what}: the last row must be [0, 0, 0, 1], got {:?}",
            m[3]
        )));
    }
    let col = |j: usize| DVec3::new(m[0][j], m[1][j], m[2][j]);
    Ok(DAffine3::from_mat3_translation(
        DMat3::from_cols(col(0), col(1), col(2)),
        col(3),
    ))
}

/// The scene-file document as text for `Scene::from_str`: JSON as it is, else TOML.
fn document_text(json: &serde_json::Value, path: &Path) -> PyResult<String> {
    let is_json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        return Ok(json.to_string());
    }
    let value =
        toml::Value::try_from(json).map_err(|e| scene_error(format!("{}: {e}", path.display())))?;
    toml::to_string(&value).map_err(|e| scene_error(format!("{}: {e}", path.display())))
}

/// What one geometry id stands for.
enum Part {
    /// `mesh[i]` of the document.
    DocMesh(usize),
    /// A mesh file added by `add_file`.
    File {
        path: PathBuf,
        material: Option<String>,
        transform: DAffine3,
    },
    /// Arrays added by `add_mesh`.
    Arrays(OwnedMesh),
    /// `sphere[i]` of the document.
    Sphere(usize),
}

struct OwnedMesh {
    positions: Vec<[f32; 3]>,
    faces: Vec<[i64; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    uvs: Option<Vec<[f32; 2]>>,
    colors: Option<Vec<[f32; 3]>>,
    transform: DAffine3,
    material: Option<String>,
}

impl OwnedMesh {
    fn arrays(&self, material: u32) -> MeshArrays<'_> {
        MeshArrays {
            positions: &self.positions,
            faces: &self.faces,
            normals: self.normals.as_deref(),
            uvs: self.uvs.as_deref(),
            colors: self.colors.as_deref(),
            transform: self.transform,
            material,
        }
    }
}

fn rows<const N: usize, T: numpy::Element + Copy>(
    what: &str,
    a: &PyReadonlyArray2<'_, T>,
) -> PyResult<Vec<[T; N]>> {
    let v = a.as_array();
    if v.ncols() != N {
        return Err(scene_error(format!(
            "{what}: expected shape (n, {N}), got {:?}",
            v.shape()
        )));
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| std::array::from_fn(|k| r[k]))
        .collect())
}

/// The loaded scene with, per face and per sphere, its geometry id and its index within
/// the geometry as given; the ray-cast BVH once built.
struct Built {
    scene: Scene,
    ids: GeometryIds,
    /// How many geometry ids each part has, in part order.
    part_ids: Vec<usize>,
    /// The ray-cast BVH and a box around the scene, world space.
    cast: Option<(Accel, Bounds)>,
    /// The last render's tree, for the next render to rebase rather than build
    /// ([`Renderer::reusing`]).
    tree: Option<Accel>,
}

impl Built {
    /// Geometry id and primitive index of the renderer's `prim_id`.
    fn ids(&self, prim: u32) -> (u32, u32) {
        self.ids.of(prim)
    }
}

/// A scene ready to render: built by `raylit.Scene` from its document and parts.
#[pyclass(module = "raylit._raylit", frozen)]
struct NativeScene {
    state: Mutex<Built>,
    geometry_count: usize,
}

fn material_named(scene: &Scene, what: &str, name: &Option<String>) -> PyResult<Option<u32>> {
    match name {
        None => Ok(None),
        Some(n) => scene
            .material_index(n)
            .map(|i| Some(i as u32))
            .ok_or_else(|| {
                let known: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
                scene_error(format!(
                    "{what}: material: no material is named \"{n}\" (defined: {known:?})"
                ))
            }),
    }
}

/// The document of one mesh entry `entry` with the document's materials.
fn mesh_document(doc: &serde_json::Value, entry: serde_json::Value) -> serde_json::Value {
    let mut one = serde_json::Map::new();
    for key in ["camera", "material"] {
        if let Some(m) = doc.get(key) {
            one.insert(key.into(), m.clone());
        }
    }
    one.insert("mesh".into(), serde_json::Value::Array(vec![entry]));
    serde_json::Value::Object(one)
}

fn build(
    doc: serde_json::Value,
    path: &Path,
    overrides: &[(String, String)],
    parts: &[Part],
) -> raylit::Result<Result<Built, PyErr>> {
    let mut base_doc = doc.clone();
    let meshes: Vec<serde_json::Value> =
        match base_doc.as_object_mut().and_then(|o| o.remove("mesh")) {
            Some(serde_json::Value::Array(m)) => m,
            Some(other) => vec![other],
            None => Vec::new(),
        };
    let (mesh_overrides, base_overrides): (Vec<_>, Vec<_>) = overrides
        .iter()
        .cloned()
        .partition(|(k, _)| k == "mesh" || k.starts_with("mesh."));
    let text = match document_text(&base_doc, path) {
        Ok(t) => t,
        Err(e) => return Ok(Err(e)),
    };
    let mut scene = Scene::from_str(&text, path, &base_overrides)?;
    let shared_materials = scene.materials.len();
    let shared_textures = scene.textures.len();
    // A part's document has no `[[light]]` (`mesh_document`): all its lights are its mesh's.
    let shared_lights = 0;
    // Materials added by the meshes come after the shared ones, spheres' default material
    // included: `append_scene` maps indices below `shared_materials` to themselves.
    // Per part, its faces and its geometries' face counts (one after the other).
    let mut ranges: Vec<(std::ops::Range<usize>, Vec<usize>)> = Vec::new();
    let mut part_ids = Vec::with_capacity(parts.len());
    // The geometries of a part loaded as a scene: those of its mesh files.
    let geometries = |part: &Scene| -> Vec<usize> {
        (part.meshes.iter())
            .flat_map(|m| m.geometry_faces.iter().copied())
            .collect()
    };
    for part in parts {
        match part {
            Part::DocMesh(i) => {
                let Some(entry) = meshes.get(*i) else {
                    return Ok(Err(scene_error(format!("mesh[{i}]: no such mesh"))));
                };
                let one = mesh_document(&doc, entry.clone());
                let prefix = format!("mesh.{i}.");
                let mine: Vec<(String, String)> = base_overrides
                    .iter()
                    .filter(|(k, _)| k.starts_with("material"))
                    .cloned()
                    .chain(mesh_overrides.iter().filter_map(|(k, v)| {
                        k.strip_prefix(&prefix)
                            .map(|rest| (format!("mesh.0.{rest}"), v.clone()))
                    }))
                    .collect();
                let text = match document_text(&one, path) {
                    Ok(t) => t,
                    Err(e) => return Ok(Err(e)),
                };
                let part = Scene::from_str(&text, path, &mine)
                    .map_err(|e| rename_key(e, "mesh[0]", &format!("mesh[{i}]")))?;
                let faces = geometries(&part);
                part_ids.push(faces.len());
                ranges.push((
                    scene.append_scene(
                        part,
                        shared_materials,
                        shared_textures,
                        shared_lights,
                        DAffine3::IDENTITY,
                    ),
                    faces,
                ));
            }
            Part::File {
                path: file,
                material,
                transform,
            } => {
                let mut entry = serde_json::Map::new();
                entry.insert(
                    "file".into(),
                    serde_json::Value::String(file.to_string_lossy().into_owned()),
                );
                if let Some(m) = material {
                    entry.insert("material".into(), serde_json::Value::String(m.clone()));
                }
                let one = mesh_document(&doc, serde_json::Value::Object(entry));
                let text = match document_text(&one, path) {
                    Ok(t) => t,
                    Err(e) => return Ok(Err(e)),
                };
                let part = Scene::from_str(&text, path, &[]).map_err(|e| {
                    rename_key(e, "mesh[0]", &format!("add_file({})", file.display()))
                })?;
                let faces = geometries(&part);
                part_ids.push(faces.len());
                ranges.push((
                    scene.append_scene(
                        part,
                        shared_materials,
                        shared_textures,
                        shared_lights,
                        *transform,
                    ),
                    faces,
                ));
            }
            Part::Arrays(mesh) => {
                let material = match material_named(&scene, "add_mesh", &mesh.material) {
                    Ok(Some(m)) => m,
                    Ok(None) => default_material(&mut scene),
                    Err(e) => return Ok(Err(e)),
                };
                let range = scene.append_arrays(Path::new("add_mesh"), &mesh.arrays(material))?;
                part_ids.push(1);
                ranges.push((range.clone(), vec![range.len()]));
            }
            Part::Sphere(_) => part_ids.push(1),
        }
    }
    // Ids in part order, each part's geometries in turn.
    let mut geometries = Vec::new();
    let mut ranges = ranges.into_iter();
    for part in parts {
        if let Part::Sphere(i) = part {
            geometries.push(Geometry::Sphere(*i));
            continue;
        }
        let (range, faces) = ranges.next().expect("a range per mesh part");
        let mut f = range.start;
        for &count in &faces {
            geometries.push(Geometry::Faces(f..f + count));
            f += count;
        }
        debug_assert_eq!(f, range.end);
    }
    let (faces, spheres) = (scene.triangles.faces.len(), scene.spheres.len());
    let mut ids = GeometryIds::new(faces, spheres, geometries);
    let (kept_faces, kept_spheres) = scene.drop_coincident(path);
    ids.retain(&kept_faces, &kept_spheres);
    Ok(Ok(Built {
        ids,
        part_ids,
        scene,
        cast: None,
        tree: None,
    }))
}

fn default_material(scene: &mut Scene) -> u32 {
    const NAME: &str = "(default)";
    if let Some(i) = scene.materials.iter().position(|m| m.name == NAME) {
        return i as u32;
    }
    scene.materials.push(raylit::scene::MaterialDesc {
        name: NAME.into(),
        front: Default::default(),
        back: Default::default(),
        texture: None,
        uv_transform: None,
    });
    (scene.materials.len() - 1) as u32
}

/// An error of a one-mesh document named as the caller knows it.
fn rename_key(e: Error, from: &str, to: &str) -> Error {
    match e {
        Error::Invalid { path, key, message } => Error::Invalid {
            path,
            key: key.replacen(from, to, 1),
            message,
        },
        other => other,
    }
}

#[pymethods]
impl NativeScene {
    /// Builds the scene: `doc` the scene-file document as JSON text, `path` the file it is
    /// (or stands for: its folder resolves relative paths, its extension picks TOML or JSON
    /// for messages), `overrides` as the CLI's `--set`, `parts` the geometry in id order.
    #[new]
    #[pyo3(signature = (doc, path, overrides, parts, original=None))]
    fn new(
        py: Python<'_>,
        doc: &str,
        path: PathBuf,
        overrides: Vec<(String, String)>,
        parts: Vec<Bound<'_, PyAny>>,
        original: Option<String>,
    ) -> PyResult<Self> {
        let doc: serde_json::Value = serde_json::from_str(doc)
            .map_err(|e| scene_error(format!("{}: {e}", path.display())))?;
        let mut owned = Vec::with_capacity(parts.len());
        for p in &parts {
            let kind: String = p.get_item(0)?.extract()?;
            owned.push(match kind.as_str() {
                "doc_mesh" => Part::DocMesh(p.get_item(1)?.extract()?),
                "sphere" => Part::Sphere(p.get_item(1)?.extract()?),
                "file" => Part::File {
                    path: p.get_item(1)?.extract()?,
                    material: p.get_item(2)?.extract()?,
                    transform: affine("transform", &p.get_item(3)?.extract()?)?,
                },
                "arrays" => {
                    let positions: PyReadonlyArray2<f32> = p.get_item(1)?.extract()?;
                    let faces: PyReadonlyArray2<i64> = p.get_item(2)?.extract()?;
                    let opt3 = |k: usize, what: &str| -> PyResult<Option<Vec<[f32; 3]>>> {
                        let item = p.get_item(k)?;
                        if item.is_none() {
                            return Ok(None);
                        }
                        let a: PyReadonlyArray2<f32> = item.extract()?;
                        rows::<3, f32>(what, &a).map(Some)
                    };
                    let uvs = {
                        let item = p.get_item(4)?;
                        if item.is_none() {
                            None
                        } else {
                            let a: PyReadonlyArray2<f32> = item.extract()?;
                            Some(rows::<2, f32>("uvs", &a)?)
                        }
                    };
                    Part::Arrays(OwnedMesh {
                        positions: rows::<3, f32>("vertices", &positions)?,
                        faces: rows::<3, i64>("faces", &faces)?,
                        normals: opt3(3, "normals")?,
                        uvs,
                        colors: opt3(5, "colors")?,
                        transform: affine("transform", &p.get_item(6)?.extract()?)?,
                        material: p.get_item(7)?.extract()?,
                    })
                }
                other => return Err(PyValueError::new_err(format!("unknown part {other}"))),
            });
        }
        let path2 = path.clone();
        let built = detached(py, move || {
            match build(doc, &path2, &overrides, &owned) {
                Ok(b) => b,
                Err(e) => {
                    // The file as the CLI reads it gives the CLI's message (line, column).
                    if let Some(text) = original {
                        if let Err(own) = Scene::from_str(&text, &path2, &overrides) {
                            return Err(to_py(own));
                        }
                    }
                    Err(to_py(e))
                }
            }
        })?;
        Ok(NativeScene {
            geometry_count: built.part_ids.iter().sum(),
            state: Mutex::new(built),
        })
    }

    /// Number of geometry ids.
    #[getter]
    fn geometry_count(&self) -> usize {
        self.geometry_count
    }

    /// How many geometry ids each part has (a mesh file one per geometry in it), in part
    /// order.
    #[getter]
    fn part_ids(&self) -> Vec<usize> {
        self.state.lock().unwrap().part_ids.clone()
    }

    /// The warnings of loading (missing MTL, faces without area, ...).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.state.lock().unwrap().scene.warnings.clone()
    }

    /// `(width, height, samples)` of the scene's `[image]`.
    #[getter]
    fn image(&self) -> (u32, u32, u32) {
        let s = &self.state.lock().unwrap().scene;
        (s.image.width, s.image.height, s.image.samples)
    }

    /// The scene file's camera with its image size.
    fn camera(&self) -> Camera {
        let s = &self.state.lock().unwrap().scene;
        Camera::from_desc(s.camera, s.image.width, s.image.height)
    }

    /// Triangles and spheres in the scene.
    #[getter]
    fn counts(&self) -> (usize, usize) {
        let s = &self.state.lock().unwrap().scene;
        (s.triangles.faces.len(), s.spheres.len())
    }

    /// Renders through `camera` (the scene's when None); returns a dict of arrays.
    #[pyo3(signature = (camera, outputs, samples=None, mode=None, threads=None, precision="f32"))]
    #[allow(clippy::too_many_arguments)] // the Python signature
    fn render<'py>(
        &self,
        py: Python<'py>,
        camera: Option<PyRef<'py, Camera>>,
        outputs: Vec<String>,
        samples: Option<u32>,
        mode: Option<String>,
        threads: Option<usize>,
        precision: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let cams = vec![camera.map(|c| c.clone())];
        self.render_many(py, cams, &outputs, samples, mode, threads, precision)?
            .into_dict(py, false)
    }

    /// Renders through each camera; returns a dict of arrays with a leading batch axis.
    #[pyo3(signature = (cameras, outputs, samples=None, mode=None, threads=None, precision="f32"))]
    #[allow(clippy::too_many_arguments)] // the Python signature
    fn render_batch<'py>(
        &self,
        py: Python<'py>,
        cameras: Vec<PyRef<'py, Camera>>,
        outputs: Vec<String>,
        samples: Option<u32>,
        mode: Option<String>,
        threads: Option<usize>,
        precision: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        if cameras.is_empty() {
            return Err(scene_error("render_batch: no cameras"));
        }
        let (w, h) = (cameras[0].width, cameras[0].height);
        if let Some(c) = cameras.iter().find(|c| (c.width, c.height) != (w, h)) {
            return Err(scene_error(format!(
                "render_batch: every camera must have one image size: {w}x{h} and {}x{}",
                c.width, c.height
            )));
        }
        let cams = cameras.iter().map(|c| Some(Camera::clone(c))).collect();
        self.render_many(py, cams, &outputs, samples, mode, threads, precision)?
            .into_dict(py, true)
    }

    /// Open3D's `cast_rays`: `rays` (n, 6) float32, an image of rows of `width` rays (n
    /// itself when they are not) -> dict of arrays (n, ...).
    #[pyo3(signature = (rays, width, threads=None))]
    fn cast_rays<'py>(
        &self,
        py: Python<'py>,
        rays: PyReadonlyArray2<'py, f32>,
        width: usize,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let view = rays.as_array();
        if view.ncols() != 6 {
            return Err(scene_error(format!(
                "rays: expected shape (..., 6), got (..., {})",
                view.ncols()
            )));
        }
        let rays: &[f32] = rays
            .as_slice()
            .map_err(|_| scene_error("rays: not contiguous"))?;
        let n = rays.len() / 6;
        let out = detached(py, || {
            let mut guard = self.state.lock().unwrap();
            let state: &mut Built = &mut guard;
            on_pool(threads, || {
                cast_accel(state);
                let state: &Built = state;
                cast(state, state.cast.as_ref().expect("built"), rays, width)
            })
        })?;
        let d = PyDict::new(py);
        d.set_item("t_hit", pool::array(py, out.t, &[n])?)?;
        d.set_item("geometry_ids", pool::array(py, out.geometry, &[n])?)?;
        d.set_item("primitive_ids", pool::array(py, out.primitive, &[n])?)?;
        d.set_item("primitive_uvs", pool::array(py, out.uvs, &[n, 2])?)?;
        d.set_item("primitive_normals", pool::array(py, out.normals, &[n, 3])?)?;
        Ok(d)
    }

    /// The shading query of `raylit shade` at each point: positions and normals (n, 3)
    /// float64.
    #[pyo3(signature = (positions, normals, material, back=false, precision="f32"))]
    fn shade<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArray2<'py, f64>,
        normals: PyReadonlyArray2<'py, f64>,
        material: String,
        back: bool,
        precision: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = rows::<3, f64>("positions", &positions)?;
        let nrm = rows::<3, f64>("normals", &normals)?;
        if p.len() != nrm.len() {
            return Err(scene_error(format!(
                "normals: {} rows, but there are {} positions",
                nrm.len(),
                p.len()
            )));
        }
        let precision = parse_precision(precision)?;
        let (values, invalid) = detached(py, || {
            let state = self.state.lock().unwrap();
            let scene = &state.scene;
            if scene.material_index(&material).is_none() {
                let known: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
                return Err(scene_error(format!(
                    "material: no [[material]] is named \"{material}\" (defined: {known:?})"
                )));
            }
            Ok(shade_points(scene, &p, &nrm, &material, back, precision))
        })?;
        let n = p.len();
        let d = PyDict::new(py);
        for (k, (name, width)) in SHADE_KEYS.iter().enumerate() {
            let a: Vec<f32> = values
                .iter()
                .flat_map(|v| v[k][..*width].to_vec())
                .collect();
            d.set_item(
                *name,
                Array2::from_shape_vec((n, *width), a)
                    .unwrap()
                    .into_pyarray(py),
            )?;
        }
        d.set_item("invalid", Array1::from_vec(invalid).into_pyarray(py))?;
        Ok(d)
    }
}

const SHADE_KEYS: [(&str, usize); 5] = [
    ("color", 4),
    ("emission", 3),
    ("ambient", 3),
    ("diffuse", 3),
    ("specular", 3),
];

/// Each point's answer of the shading query (exactly `raylit shade`'s), NaN where the
/// query refuses the point; and the indices of those.
fn shade_points(
    scene: &Scene,
    p: &[[f64; 3]],
    n: &[[f64; 3]],
    material: &str,
    back: bool,
    precision: Precision,
) -> (Vec<[[f32; 4]; 5]>, Vec<i64>) {
    let answer: Box<dyn Fn(&str) -> String + Sync + '_> = match precision {
        Precision::F32 => {
            let s = raylit::query::Shader::<f32>::new(scene);
            Box::new(move |l| s.answer(l))
        }
        Precision::F64 => {
            let s = raylit::query::Shader::<f64>::new(scene);
            Box::new(move |l| s.answer(l))
        }
    };
    let values: Vec<Option<[[f32; 4]; 5]>> = p
        .par_iter()
        .zip(n)
        .map(|(p, n)| {
            let line =
                serde_json::json!({"position": p, "normal": n, "material": material, "back": back});
            let out: serde_json::Value = serde_json::from_str(&answer(&line.to_string())).ok()?;
            let mut v = [[f32::NAN; 4]; 5];
            for (k, (name, width)) in SHADE_KEYS.iter().enumerate() {
                let a = out.get(name)?.as_array()?;
                if a.len() != *width {
                    return None;
                }
                for (slot, x) in v[k].iter_mut().zip(a) {
                    *slot = x.as_f64()? as f32;
                }
            }
            Some(v)
        })
        .collect();
    let invalid = values
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_none())
        .map(|(i, _)| i as i64)
        .collect();
    (
        values
            .into_iter()
            .map(|v| v.unwrap_or([[f32::NAN; 4]; 5]))
            .collect(),
        invalid,
    )
}

/// The ray-cast BVH of `state` and a box around the scene, built on first use.
fn cast_accel(state: &mut Built) -> &(Accel, Bounds) {
    state.cast.get_or_insert_with(|| {
        let s = &state.scene;
        let prims = s.triangles.faces.len() + s.spheres.len();
        let preset = BvhPreset::auto(prims, 1920 * 1080);
        (
            Accel::build(&s.triangles, &s.spheres, DVec3::ZERO, preset),
            Bounds::new(&s.triangles, &s.spheres, DVec3::ZERO),
        )
    })
}

/// `cast_rays`' arrays, one entry (of 1, 2 or 3 numbers) per ray.
struct CastOut {
    t: Vec<f32>,
    geometry: Vec<u32>,
    primitive: Vec<u32>,
    uvs: Vec<f32>,
    normals: Vec<f32>,
}

/// Rows of rays traced per task, and the rays of a packet: 16 x 16 from as many rows
/// where the rays are an image of rows of `width` (neighbours in both directions are
/// alike; the renderer's blocks), else 256 along one row.
fn packet_shape(width: usize, height: usize) -> (usize, usize) {
    let side = (PACKET as f64).sqrt() as usize;
    if width >= side && height >= side {
        (side, side)
    } else {
        (PACKET, 1)
    }
}

/// `n` copies of `v`, written in parallel by the pool's threads into a pooled buffer
/// ([`pool::reuse`]) or else a new one: no serial pass (calloc clears reused memory in the
/// calling thread: 66 MB for a 1080p cast) and each new page first touched by a worker.
fn filled<T: bytemuck::Pod + Send + Sync>(n: usize, v: T) -> Vec<T> {
    match pool::reuse(n) {
        Some(mut a) => {
            a.par_chunks_mut(PIXELS).for_each(|c| c.fill(v));
            a
        }
        None => {
            let mut a = Vec::with_capacity(n);
            a.par_extend(rayon::iter::repeat_n(v, n));
            a
        }
    }
}

/// The closest hit of each of the `rays` (origin, direction: 6 floats each), the rays an
/// image of rows of `width`: packets of neighbouring rays traced together (not at all when
/// none of them meets the box around the scene), each task a band of rows written straight
/// into the arrays, which start as misses.
fn cast(state: &Built, (accel, bounds): &(Accel, Bounds), rays: &[f32], width: usize) -> CastOut {
    let n = rays.len() / 6;
    let width = width.clamp(1, n.max(1));
    let (tw, th) = packet_shape(width, n / width);
    let mut out = CastOut {
        t: filled(n, f32::INFINITY),
        geometry: filled(n, INVALID_ID),
        primitive: filled(n, INVALID_ID),
        uvs: filled(2 * n, 0.0),
        normals: filled(3 * n, 0.0),
    };
    let band = th * width;
    let (tris, spheres) = (&state.scene.triangles, &state.scene.spheres);
    type Packet = (
        Vec<(Vec3A, Vec3A)>,
        Vec<(usize, f32)>,
        Vec<Option<Hit<f32>>>,
    );
    out.t
        .par_chunks_mut(band)
        .zip(out.geometry.par_chunks_mut(band))
        .zip(out.primitive.par_chunks_mut(band))
        .zip(out.uvs.par_chunks_mut(2 * band))
        .zip(out.normals.par_chunks_mut(3 * band))
        .zip(rays.par_chunks(6 * band))
        .for_each_init(
            || -> Packet { (Vec::new(), Vec::new(), Vec::new()) },
            |(traced, which, hits), (((((t, g), p), uv), nrm), rays)| {
                let rays: &[[f32; 6]] = bytemuck::cast_slice(rays);
                let count = rays.len();
                let rows = count.div_ceil(width);
                for x0 in (0..width).step_by(tw) {
                    traced.clear();
                    which.clear();
                    for y in 0..rows {
                        let row = y * width;
                        let end = (row + width).min(count);
                        let start = (row + x0).min(end);
                        let end = (row + x0 + tw).min(end);
                        for (k, r) in (start..end).zip(&rays[start..end]) {
                            let o = Vec3A::new(r[0], r[1], r[2]);
                            let d = Vec3A::new(r[3], r[4], r[5]);
                            let len = d.length();
                            // A zero or non-finite ray stays a miss (one SIMD comparison per
                            // vector, not one branch per coordinate).
                            let finite = (o.is_finite_mask() & d.is_finite_mask()).all();
                            if finite && len > 0.0 && len.is_finite() {
                                traced.push((o, d / len));
                                which.push((k, len));
                            }
                        }
                    }
                    if traced.is_empty() || !bounds.meets_any(traced) {
                        continue;
                    }
                    hits.clear();
                    hits.resize(traced.len(), None);
                    accel.closest_hits(traced, hits);
                    for ((&(o, d), hit), &(k, len)) in traced.iter().zip(&*hits).zip(&*which) {
                        let Some(hit) = hit else { continue };
                        let (geometry, index) = state.ids(accel.prim_id(hit));
                        let ng = accel.geometric_normal(hit, o, d, tris, spheres);
                        t[k] = hit.t / len;
                        g[k] = geometry;
                        p[k] = index;
                        uv[2 * k..2 * k + 2].copy_from_slice(&hit.b);
                        nrm[3 * k..3 * k + 3].copy_from_slice(&ng.to_array());
                    }
                }
            },
        );
    out
}

fn parse_precision(p: &str) -> PyResult<Precision> {
    Precision::ALL
        .into_iter()
        .find(|x| x.name() == p)
        .ok_or_else(|| scene_error(format!("precision: expected \"f32\" or \"f64\", got {p:?}")))
}

/// The arrays of a batch of renders, `views` of `height` x `width` pixels, each `None`
/// when not asked for; view `b` is the `b`-th block of each. Allocated once.
#[derive(Default)]
struct Frames {
    views: usize,
    width: usize,
    height: usize,
    color: Option<Vec<f32>>,
    depth: Option<Vec<f32>>,
    distance: Option<Vec<f32>>,
    normal: Option<Vec<f32>>,
    position: Option<Vec<f32>>,
    geometry_id: Option<Vec<i32>>,
    primitive_id: Option<Vec<i32>>,
    components: [Option<Vec<f32>>; 4],
}

const COMPONENTS: [&str; 4] = ["emission", "ambient", "diffuse", "specular"];
const OUTPUTS: [&str; 11] = [
    "color",
    "depth",
    "distance",
    "normal",
    "position",
    "geometry_id",
    "primitive_id",
    "ambient",
    "diffuse",
    "specular",
    "emission",
];

/// A pixel's primitive id where it hit nothing ([`PixelHit::MISS`]).
const MISS: u32 = PixelHit::MISS.prim_id;

/// Pixels per task where a film's layers are copied into a batch.
const PIXELS: usize = 1 << 14;

/// A buffer of `n` values for arrays the render writes whole: pooled ([`pool::reuse`]),
/// else new and zeroed (fresh pages for a large one, first touched by the workers that
/// write them).
fn buffer<T: bytemuck::Pod>(n: usize) -> Vec<T> {
    pool::reuse(n).unwrap_or_else(|| bytemuck::zeroed_vec(n))
}

/// `src` as the whole of `dst` (one view), without a copy.
fn take<S: bytemuck::Pod, T: bytemuck::Pod>(dst: &mut Option<Vec<T>>, src: &mut Vec<S>) {
    if let Some(all) = dst {
        *all = bytemuck::cast_vec(std::mem::take(src));
    }
}

/// `src` into view `b`'s block of `dst`.
fn copy_view<S: bytemuck::Pod, T: bytemuck::Pod + Send + Sync>(
    dst: &mut Option<Vec<T>>,
    src: &[S],
    b: usize,
) {
    let Some(all) = dst else { return };
    let src: &[T] = bytemuck::cast_slice(src);
    let n = src.len();
    all[b * n..(b + 1) * n]
        .par_chunks_mut(PIXELS)
        .zip(src.par_chunks(PIXELS))
        .for_each(|(d, s)| d.copy_from_slice(s));
}

impl Frames {
    /// Room for `views` renders of `width` x `height` pixels of the outputs `want` says.
    fn new(views: usize, width: usize, height: usize, want: impl Fn(&str) -> bool) -> Frames {
        let n = views * width * height;
        let f32s = |k: &str, c: usize| want(k).then(|| buffer::<f32>(n * c));
        let ids = |k: &str| want(k).then(|| buffer::<i32>(n));
        Frames {
            views,
            width,
            height,
            color: f32s("color", 4),
            depth: f32s("depth", 1),
            distance: f32s("distance", 1),
            normal: f32s("normal", 3),
            position: f32s("position", 3),
            geometry_id: ids("geometry_id"),
            primitive_id: ids("primitive_id"),
            components: COMPONENTS.map(|k| f32s(k, 3)),
        }
    }

    /// `film` as view `b`: taken when there is one view ([`Frames::take`]), else copied.
    fn put(&mut self, b: usize, film: &mut raylit::Film, eye: DVec3, built: &Built) {
        if self.views == 1 {
            self.take(film, eye, built);
        } else {
            self.copy(b, film, eye, built);
        }
    }

    /// Takes `film`'s arrays as those of the one view, and the arrays of its hits
    /// ([`Frames::put_hits`]).
    fn take(&mut self, film: &mut raylit::Film, eye: DVec3, built: &Built) {
        take(&mut self.color, &mut film.color);
        take(&mut self.depth, &mut film.depth);
        take(&mut self.normal, &mut film.normal);
        for (k, c) in film.components.iter_mut().enumerate() {
            take(&mut self.components[k], c);
        }
        self.put_hits(0, &film.hits, eye, built);
    }

    /// Copies `film` into view `b`: its layers, and the arrays of its hits
    /// ([`Frames::put_hits`]).
    fn copy(&mut self, b: usize, film: &raylit::Film, eye: DVec3, built: &Built) {
        copy_view(&mut self.color, &film.color, b);
        copy_view(&mut self.depth, &film.depth, b);
        copy_view(&mut self.normal, &film.normal, b);
        for (k, c) in film.components.iter().enumerate() {
            copy_view(&mut self.components[k], c, b);
        }
        self.put_hits(b, &film.hits, eye, built);
    }

    /// View `b`'s arrays of `hits` (points relative to `eye`, primitive ids mapped to
    /// geometry ids by `built`).
    fn put_hits(&mut self, b: usize, hits: &[PixelHit], eye: DVec3, built: &Built) {
        let n = hits.len();
        if n == 0 {
            return;
        }
        let at = |c: usize| b * n * c..(b + 1) * n * c;
        if let Some(d) = &mut self.distance {
            (d[at(1)].par_iter_mut().zip(hits)).for_each(|(d, h)| {
                *d = if h.prim_id == MISS {
                    f32::INFINITY
                } else {
                    h.point.length() as f32
                };
            });
        }
        if let Some(p) = &mut self.position {
            (p[at(3)].par_chunks_mut(3).zip(hits))
                .for_each(|(p, h)| p.copy_from_slice(&(eye + h.point).as_vec3().to_array()));
        }
        let ids = |h: &PixelHit| match h.prim_id {
            MISS => (-1, -1),
            prim => {
                let (g, k) = built.ids(prim);
                (g as i32, k as i32)
            }
        };
        match (&mut self.geometry_id, &mut self.primitive_id) {
            (Some(g), Some(p)) => (g[at(1)].par_iter_mut().zip(&mut p[at(1)]).zip(hits))
                .for_each(|((g, p), h)| (*g, *p) = ids(h)),
            (Some(g), None) => (g[at(1)].par_iter_mut().zip(hits)).for_each(|(g, h)| *g = ids(h).0),
            (None, Some(p)) => (p[at(1)].par_iter_mut().zip(hits)).for_each(|(p, h)| *p = ids(h).1),
            (None, None) => {}
        }
    }

    /// Each view's geometry layers ([`GeometryLayers`]), in view order.
    fn geometry_views(&mut self) -> Vec<GeometryLayers<'_>> {
        fn vectors(v: Option<&mut Vec<f32>>) -> Option<&mut [[f32; 3]]> {
            v.map(|v| bytemuck::cast_slice_mut(v))
        }
        GeometryLayers {
            depth: self.depth.as_deref_mut(),
            distance: self.distance.as_deref_mut(),
            normal: vectors(self.normal.as_mut()),
            position: vectors(self.position.as_mut()),
            geometry_id: self.geometry_id.as_deref_mut(),
            primitive_id: self.primitive_id.as_deref_mut(),
        }
        .split(self.width * self.height, self.views)
    }

    /// The arrays as NumPy arrays, without a copy: (H, W, ...) for one render, with a
    /// leading batch axis (B, H, W, ...) when `batch`.
    fn into_dict(self, py: Python<'_>, batch: bool) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        let (h, w) = (self.height, self.width);
        let lead: Vec<usize> = if batch { vec![self.views] } else { Vec::new() };
        let shape = |c: usize| -> Vec<usize> {
            let mut s = lead.clone();
            s.extend([h, w]);
            if c > 0 {
                s.push(c);
            }
            s
        };
        fn put<'py, T: numpy::Element + bytemuck::Pod>(
            py: Python<'py>,
            d: &Bound<'py, PyDict>,
            key: &str,
            v: Option<Vec<T>>,
            shape: Vec<usize>,
        ) -> PyResult<()> {
            if let Some(v) = v {
                d.set_item(key, pool::array(py, v, &shape)?)?;
            }
            Ok(())
        }
        put(py, &d, "color", self.color, shape(4))?;
        put(py, &d, "depth", self.depth, shape(0))?;
        put(py, &d, "distance", self.distance, shape(0))?;
        put(py, &d, "normal", self.normal, shape(3))?;
        put(py, &d, "position", self.position, shape(3))?;
        put(py, &d, "geometry_id", self.geometry_id, shape(0))?;
        put(py, &d, "primitive_id", self.primitive_id, shape(0))?;
        for (k, c) in self.components.into_iter().enumerate() {
            put(py, &d, COMPONENTS[k], c, shape(3))?;
        }
        Ok(d)
    }
}

impl NativeScene {
    /// Renders through each camera (the scene's for `None`; all of one image size) into
    /// one set of arrays: the BVH built once and rebased to each eye, the GIL released
    /// throughout.
    #[allow(clippy::too_many_arguments)]
    fn render_many(
        &self,
        py: Python<'_>,
        cameras: Vec<Option<Camera>>,
        outputs: &[String],
        samples: Option<u32>,
        mode: Option<String>,
        threads: Option<usize>,
        precision: &str,
    ) -> PyResult<Frames> {
        for o in outputs {
            if !OUTPUTS.contains(&o.as_str()) {
                return Err(scene_error(format!(
                    "outputs: unknown output {o:?} (known: {OUTPUTS:?})"
                )));
            }
        }
        let want = |k: &str| outputs.iter().any(|o| o == k);
        let precision = parse_precision(precision)?;
        let mode =
            match mode {
                None => None,
                Some(m) => Some(Mode::ALL.into_iter().find(|x| x.name() == m).ok_or_else(
                    || {
                        let names: Vec<&str> = Mode::ALL.iter().map(|m| m.name()).collect();
                        scene_error(format!("mode: expected one of {names:?}, got {m:?}"))
                    },
                )?),
            };
        if let Some(s) = samples {
            if !(1..=4096).contains(&s) {
                return Err(scene_error(format!(
                    "samples: expected an integer in 1..=4096, got {s}"
                )));
            }
        }
        let layers = want("normal") || COMPONENTS.iter().any(|c| want(c));
        let hits =
            want("distance") || want("position") || want("geometry_id") || want("primitive_id");
        let colour = want("color") || COMPONENTS.iter().any(|c| want(c));
        detached(py, move || {
            let mut guard = self.state.lock().unwrap();
            let state: &mut Built = &mut guard;
            // The render's settings, put back afterwards.
            let kept = (
                state.scene.image,
                state.scene.camera,
                state.scene.shading.mode,
            );
            let scene = &mut state.scene;
            if let Some(Some(c)) = cameras.first() {
                scene.image.width = c.width;
                scene.image.height = c.height;
            }
            if let Some(s) = samples {
                scene.image.samples = s;
            }
            if let Some(m) = mode {
                scene.shading.mode = m;
            }
            // Components mode's quadrants see through the scene's `[camera]`: each view
            // with its own renderer.
            let per_view = scene.shading.mode == Mode::Components;
            if !colour && scene.shading.mode != Mode::Depth && !per_view {
                // Depth, normal and hits are those of every mode but depth and components
                // (the same surface point and normal); unlit computes no light.
                scene.shading.mode = Mode::Unlit;
            }
            let result = on_pool(threads, || {
                let (w, h) = (state.scene.image.width, state.scene.image.height);
                let mut frames = Frames::new(cameras.len(), w as usize, h as usize, want);
                let lib_camera = |scene: &Scene, cam: &Option<Camera>| match cam {
                    Some(c) => c.camera,
                    None => LibCamera::new(&scene.camera, w, h),
                };
                if per_view {
                    for (b, cam) in cameras.iter().enumerate() {
                        if let Some(desc) = cam.as_ref().and_then(|c| c.desc) {
                            state.scene.camera = desc;
                        }
                        let built: &Built = state;
                        let view = lib_camera(&built.scene, cam);
                        let renderer = Renderer::with_camera(&built.scene, view, None, precision)
                            .with_layers(layers)
                            .with_color(colour)
                            .with_hits(hits);
                        frames.put(b, &mut renderer.render(&|_| {}), view.eye, built);
                    }
                    return (frames, None);
                }
                let tree = state.tree.take();
                let built: &Built = state;
                let first = lib_camera(&built.scene, &cameras[0]);
                let mut renderer = Renderer::reusing(&built.scene, first, None, precision, tree)
                    .with_layers(layers)
                    .with_color(colour)
                    .with_hits(hits);
                let views: Vec<LibCamera> = (cameras.iter())
                    .map(|c| lib_camera(&built.scene, c))
                    .collect();
                if !colour && renderer.renders_geometry() {
                    geometry_views(&mut renderer, &views, &built.ids, frames.geometry_views());
                    return (frames, Some(renderer.into_accel()));
                }
                if cameras.len() == 1 {
                    frames.put(0, &mut renderer.render(&|_| {}), first.eye, built);
                    return (frames, Some(renderer.into_accel()));
                }
                // Each view copied into the arrays beside the rendering of the next, the
                // BVH rebased for the next beside the rendering of this one.
                let views: Vec<View> = (views.into_iter())
                    .map(|camera| View {
                        name: String::new(),
                        camera,
                    })
                    .collect();
                let frames = Mutex::new(frames);
                let wrote = raylit::views::render_views_with(
                    &mut renderer,
                    &views,
                    None,
                    &|_, _| (),
                    &|b, film, ()| {
                        let mut frames = frames.lock().unwrap();
                        frames.copy(b, film, views[b].camera.eye, built);
                        Ok(())
                    },
                    &|_| {},
                );
                wrote.expect("the copies cannot fail");
                (frames.into_inner().unwrap(), Some(renderer.into_accel()))
            });
            let result = result.map(|(frames, tree)| {
                if tree.is_some() {
                    state.tree = tree;
                }
                frames
            });
            let scene = &mut state.scene;
            (scene.image, scene.camera, scene.shading.mode) = kept;
            result
        })
    }
}

/// Renders the geometry of each of `views` into its `layers` ([`Renderer::render_geometry`])
/// with `renderer`, which sees through `views[0]`: with two threads or more, a second
/// renderer rebases the BVH to the next view beside each render.
fn geometry_views(
    renderer: &mut Renderer,
    views: &[LibCamera],
    ids: &GeometryIds,
    layers: Vec<GeometryLayers<'_>>,
) {
    let mut second =
        (rayon::current_num_threads() > 1 && views.len() > 1).then(|| renderer.clone());
    for (i, out) in layers.into_iter().enumerate() {
        let wrote = match second.as_mut() {
            None => {
                if i > 0 {
                    renderer.set_camera(views[i]);
                }
                renderer.render_geometry(ids, out)
            }
            Some(r) => {
                // View `i`'s renderer, and the other, for view `i + 1`.
                let (current, other) = match i % 2 {
                    0 => (&mut *renderer, r),
                    _ => (r, &mut *renderer),
                };
                let current = &*current;
                let next = views.get(i + 1);
                let (wrote, ()) = rayon::join(
                    || current.render_geometry(ids, out),
                    || next.into_iter().for_each(|v| other.set_camera(*v)),
                );
                wrote
            }
        };
        assert!(wrote, "a geometry render");
    }
}

/// A camera and the image size it renders: `look_at`, `orthographic` (the scene file's
/// `[camera]`) or `from_intrinsics` (a pinhole `K` and a camera-to-world pose).
#[pyclass(module = "raylit._raylit", frozen)]
#[derive(Clone)]
struct Camera {
    camera: LibCamera,
    /// The scene-file camera, when it is one.
    desc: Option<CameraDesc>,
    /// Image width in pixels.
    #[pyo3(get)]
    width: u32,
    /// Image height in pixels.
    #[pyo3(get)]
    height: u32,
}

impl Camera {
    fn from_desc(desc: CameraDesc, width: u32, height: u32) -> Camera {
        Camera {
            camera: LibCamera::new(&desc, width, height),
            desc: Some(desc),
            width,
            height,
        }
    }

    /// Validated as the scene file's `[camera]` and `[image]` are, with their messages.
    fn validated(camera: serde_json::Value, width: i64, height: i64) -> PyResult<Camera> {
        let doc = serde_json::json!({
            "camera": camera,
            "image": {"width": width, "height": height},
        });
        let scene =
            Scene::from_str(&doc.to_string(), Path::new("camera.json"), &[]).map_err(to_py)?;
        Ok(Camera::from_desc(
            scene.camera,
            scene.image.width,
            scene.image.height,
        ))
    }
}

fn check_size(width: i64, height: i64) -> PyResult<(u32, u32)> {
    for (what, v) in [("width", width), ("height", height)] {
        if !(1..=32768).contains(&v) {
            return Err(scene_error(format!(
                "{what}: expected an integer in 1..=32768, got {v}"
            )));
        }
    }
    Ok((width as u32, height as u32))
}

#[pymethods]
impl Camera {
    /// A perspective camera at `position` looking at `look_at`, `fov` the vertical field
    /// of view in degrees (0 < fov < 180), `width` x `height` pixels.
    #[staticmethod]
    #[pyo3(signature = (position, look_at, up=[0.0, 1.0, 0.0], fov=45.0, width=640, height=480))]
    fn look_at(
        position: [f64; 3],
        look_at: [f64; 3],
        up: [f64; 3],
        fov: f64,
        width: i64,
        height: i64,
    ) -> PyResult<Camera> {
        Camera::validated(
            serde_json::json!({"position": position, "look_at": look_at, "up": up, "fov": fov}),
            width,
            height,
        )
    }

    /// An orthographic camera: parallel rays along `look_at - position`, the view
    /// `view_height` world units tall (the `[camera]` key `height`).
    #[staticmethod]
    #[pyo3(signature = (position, look_at, up=[0.0, 1.0, 0.0], view_height=2.0, width=640, height=480))]
    fn orthographic(
        position: [f64; 3],
        look_at: [f64; 3],
        up: [f64; 3],
        view_height: f64,
        width: i64,
        height: i64,
    ) -> PyResult<Camera> {
        Camera::validated(
            serde_json::json!({"type": "orthographic", "position": position,
                               "look_at": look_at, "up": up, "height": view_height}),
            width,
            height,
        )
    }

    /// A pinhole camera from the 3x3 matrix `K` (pixels, no skew) and the 4x4
    /// camera-to-world `pose` (rigid) in `convention` "opencv" (x right, y down, z
    /// forward) or "opengl" (x right, y up, looking along -z).
    #[staticmethod]
    #[pyo3(signature = (k, width, height, pose, convention="opencv"))]
    fn from_intrinsics(
        k: [[f64; 3]; 3],
        width: i64,
        height: i64,
        pose: [[f64; 4]; 4],
        convention: &str,
    ) -> PyResult<Camera> {
        let (width, height) = check_size(width, height)?;
        if !k.iter().flatten().all(|x| x.is_finite()) {
            return Err(scene_error(format!(
                "K: expected finite numbers, got {k:?}"
            )));
        }
        if k[1][0] != 0.0 || k[2] != [0.0, 0.0, 1.0] {
            return Err(scene_error(format!(
                "K: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {k:?}"
            )));
        }
        if k[0][1] != 0.0 {
            return Err(scene_error(format!(
                "K: a skew K[0][1] = {} is not supported (expected 0)",
                k[0][1]
            )));
        }
        if !(k[0][0] > 0.0 && k[1][1] > 0.0) {
            return Err(scene_error(format!(
                "K: the focal lengths fx = K[0][0] and fy = K[1][1] must be > 0, got {} and {}",
                k[0][0], k[1][1]
            )));
        }
        if k[0][2] == 0.0 || k[1][2] == 0.0 {
            return Err(scene_error(
                "K: a principal point on the image's left or top edge (cx or cy = 0) is not supported",
            ));
        }
        if !pose.iter().flatten().all(|x| x.is_finite()) {
            return Err(scene_error("pose: expected finite numbers"));
        }
        let m = affine("pose", &pose)?;
        let r = m.matrix3;
        let err = (r.transpose() * r - DMat3::IDENTITY)
            .to_cols_array()
            .iter()
            .fold(0.0f64, |a, x| a.max(x.abs()));
        if err > 1e-6 || r.determinant() < 0.0 {
            return Err(scene_error(format!(
                "pose: the rotation part must be a rotation (orthonormal, determinant +1): \
                 |R^T R - I| = {err:.3e}, det R = {:.6}; pose is camera-to-world, without scale",
                r.determinant()
            )));
        }
        let (right, y, z) = (r.x_axis, r.y_axis, r.z_axis);
        let [down, forward] = match convention {
            "opencv" => [y, z],
            "opengl" => [-y, -z],
            other => {
                return Err(scene_error(format!(
                    "convention: expected \"opencv\" or \"opengl\", got {other:?}"
                )))
            }
        };
        let camera = LibCamera::from_intrinsics(
            Intrinsics {
                focal: [k[0][0], k[1][1]],
                center: [k[0][2], k[1][2]],
            },
            m.translation,
            [right, down, forward],
        );
        Ok(Camera {
            camera,
            desc: None,
            width,
            height,
        })
    }

    /// The eye, world space.
    #[getter]
    fn position(&self) -> [f64; 3] {
        self.camera.eye.to_array()
    }

    /// Unit view direction, world space.
    #[getter]
    fn forward(&self) -> [f64; 3] {
        self.camera.forward.to_array()
    }

    /// Whether the projection is orthographic.
    #[getter]
    fn is_orthographic(&self) -> bool {
        self.camera.projection() == Projection::Orthographic
    }

    /// The (origin, unit direction) of the ray through image position (x, y) in pixels, f64.
    fn ray(&self, x: f64, y: f64) -> ([f64; 3], [f64; 3]) {
        let (o, d) = self.camera.ray_f64(x, y);
        ((o + self.camera.eye).to_array(), d.to_array())
    }

    fn __repr__(&self) -> String {
        let [x, y, z] = self.camera.eye.to_array();
        format!(
            "Camera({}x{}, eye=({x}, {y}, {z}){})",
            self.width,
            self.height,
            if self.desc.is_some() {
                ""
            } else {
                ", intrinsics"
            }
        )
    }
}

/// Checks mesh arrays as `add_mesh` will use them, raising a `SceneError` naming the
/// first bad row.
#[pyfunction]
#[pyo3(signature = (vertices, faces, normals=None, uvs=None, colors=None, transform=None))]
fn check_mesh(
    vertices: PyReadonlyArray2<'_, f32>,
    faces: PyReadonlyArray2<'_, i64>,
    normals: Option<PyReadonlyArray2<'_, f32>>,
    uvs: Option<PyReadonlyArray2<'_, f32>>,
    colors: Option<PyReadonlyArray2<'_, f32>>,
    transform: Option<[[f64; 4]; 4]>,
) -> PyResult<()> {
    let positions = rows::<3, f32>("vertices", &vertices)?;
    let faces = rows::<3, i64>("faces", &faces)?;
    let normals = normals.map(|a| rows::<3, f32>("normals", &a)).transpose()?;
    let uvs = uvs.map(|a| rows::<2, f32>("uvs", &a)).transpose()?;
    let colors = colors.map(|a| rows::<3, f32>("colors", &a)).transpose()?;
    let transform = match transform {
        Some(t) => affine("transform", &t)?,
        None => DAffine3::IDENTITY,
    };
    let mut scene = Scene::from_str(EMPTY, Path::new("add_mesh.toml"), &[]).map_err(to_py)?;
    let material = default_material(&mut scene);
    let mesh = MeshArrays {
        positions: &positions,
        faces: &faces,
        normals: normals.as_deref(),
        uvs: uvs.as_deref(),
        colors: colors.as_deref(),
        transform,
        material,
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        scene
            .append_arrays(Path::new("add_mesh"), &mesh)
            .map(|_| ())
    }));
    match result {
        Ok(r) => r.map_err(|e| scene_error(e.to_string().replacen("positions[", "vertices[", 1))),
        Err(_) => Err(PyRuntimeError::new_err(
            "raylit panicked checking a mesh (a defect)",
        )),
    }
}

/// `color` (..., 4) float32 linear RGBA as the PNG's 8-bit sRGB RGBA.
#[pyfunction]
#[pyo3(signature = (color, tonemap="clamp", exposure=0.0))]
fn to_srgb8<'py>(
    py: Python<'py>,
    color: PyReadonlyArrayDyn<'py, f32>,
    tonemap: &str,
    exposure: f64,
) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
    let map = parse_tonemap(tonemap)?;
    let shape = color.as_array().shape().to_vec();
    if shape.last() != Some(&4) {
        return Err(scene_error(format!(
            "color: expected shape (..., 4), got {shape:?}"
        )));
    }
    let v: Vec<f32> = color.as_array().iter().copied().collect();
    let gain = 2f64.powf(exposure) as f32;
    let out = detached(py, || {
        Ok(v.par_chunks(4)
            .flat_map_iter(|c| {
                let rgb = [0, 1, 2].map(|k| {
                    raylit::output::encode_srgb(raylit::output::tonemap(c[k] * gain, map))
                });
                [
                    rgb[0],
                    rgb[1],
                    rgb[2],
                    (c[3].clamp(0.0, 1.0) * 255.0).round() as u8,
                ]
            })
            .collect::<Vec<u8>>())
    })?;
    Ok(ArrayD::from_shape_vec(IxDyn(&shape), out)
        .expect("sized")
        .into_pyarray(py))
}

fn parse_tonemap(t: &str) -> PyResult<Tonemap> {
    match t {
        "clamp" => Ok(Tonemap::Clamp),
        "reinhard" => Ok(Tonemap::Reinhard),
        "aces" => Ok(Tonemap::Aces),
        other => Err(scene_error(format!(
            "tonemap: expected \"clamp\", \"reinhard\" or \"aces\", got {other:?}"
        ))),
    }
}

/// Writes one render (H, W) as `.exr` (every layer given) or `.png` (colour), atomically.
#[pyfunction]
#[pyo3(signature = (path, color, depth=None, normal=None, components=None, tonemap="clamp", exposure=0.0))]
#[allow(clippy::too_many_arguments)]
fn write(
    py: Python<'_>,
    path: PathBuf,
    color: PyReadonlyArrayDyn<'_, f32>,
    depth: Option<PyReadonlyArrayDyn<'_, f32>>,
    normal: Option<PyReadonlyArrayDyn<'_, f32>>,
    components: Option<[PyReadonlyArrayDyn<'_, f32>; 4]>,
    tonemap: &str,
    exposure: f64,
) -> PyResult<()> {
    let map = parse_tonemap(tonemap)?;
    let shape = color.as_array().shape().to_vec();
    if shape.len() != 3 || shape[2] != 4 {
        return Err(scene_error(format!(
            "color: expected shape (H, W, 4), got {shape:?}"
        )));
    }
    let (h, w) = (shape[0], shape[1]);
    let layers = normal.is_some() || components.is_some();
    let mut film = raylit::Film::new(w as u32, h as u32, layers);
    let flat = |a: &PyReadonlyArrayDyn<'_, f32>, what: &str, c: usize| -> PyResult<Vec<f32>> {
        let want: Vec<usize> = if c == 1 { vec![h, w] } else { vec![h, w, c] };
        if a.as_array().shape() != want.as_slice() {
            return Err(scene_error(format!(
                "{what}: expected shape {want:?}, got {:?}",
                a.as_array().shape()
            )));
        }
        Ok(a.as_array().iter().copied().collect())
    };
    let c = flat(&color, "color", 4)?;
    for (px, v) in film.color.iter_mut().zip(c.chunks_exact(4)) {
        *px = [v[0], v[1], v[2], v[3]];
    }
    match &depth {
        Some(d) => film.depth = flat(d, "depth", 1)?,
        None => film.depth.fill(f32::INFINITY),
    }
    let vec3s = |v: Vec<f32>| -> Vec<glam::Vec3> {
        v.chunks_exact(3).map(glam::Vec3::from_slice).collect()
    };
    if let Some(n) = &normal {
        film.normal = vec3s(flat(n, "normal", 3)?);
    }
    if let Some(cs) = &components {
        for (k, c) in cs.iter().enumerate() {
            film.components[k] = vec3s(flat(c, COMPONENTS[k], 3)?);
        }
    }
    detached(py, move || {
        raylit::output::write_all(&film, &[path], map, exposure).map_err(to_py)
    })
}

/// Reads a scene file as the CLI does: its document as JSON text, and its text.
#[pyfunction]
fn read_document(py: Python<'_>, path: PathBuf) -> PyResult<(String, String)> {
    detached(py, || {
        let failed = || match Scene::load(&path) {
            Err(e) => to_py(e),
            Ok(_) => scene_error(format!("{}: cannot be read as a document", path.display())),
        };
        let bytes = std::fs::read(&path).map_err(|_| failed())?;
        let text = std::str::from_utf8(&bytes).map_err(|_| failed())?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(text).to_string();
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let json = if is_json {
            serde_json::from_str::<serde_json::Value>(&text).map_err(|_| failed())?
        } else {
            let value: toml::Value = toml::from_str(&text).map_err(|_| failed())?;
            serde_json::to_value(value).map_err(|_| failed())?
        };
        Ok((json.to_string(), text))
    })
}

// ---- Datasets (`raylit.ray.render_dataset`) ----------------------------------------------

/// A dataset manifest, parsed and checked once: the items `raylit dataset` renders, each
/// rendered by `render_item` exactly as the CLI renders it.
#[pyclass(module = "raylit._raylit", frozen)]
struct Manifest {
    manifest: raylit::dataset::Manifest,
}

#[pymethods]
impl Manifest {
    /// Reads `path` (JSON lines); a bad line raises `SceneError` naming it.
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Manifest> {
        detached(py, || {
            let manifest = raylit::dataset::Manifest::read(&path).map_err(to_py)?;
            Ok(Manifest { manifest })
        })
    }

    /// The items' ids, in manifest order.
    fn ids(&self) -> Vec<String> {
        self.manifest.items.iter().map(|i| i.id.clone()).collect()
    }

    fn __len__(&self) -> usize {
        self.manifest.items.len()
    }

    /// Renders item `index` into `out_dir/<id>/` as `raylit dataset` does (skipped when its
    /// done.json exists), with the GIL released, on `threads` threads (None: all cores).
    /// Returns {"id", "status": "rendered" | "skipped" | "failed", "views", "timings",
    /// "error"}; a failed item is also appended to `out_dir/failed.jsonl` (`shard` names
    /// the caller's share there).
    #[pyo3(signature = (index, out_dir, *, views_per_item=8, width=512, height=512,
                        timeout=None, threads=None, shard="0/1"))]
    #[allow(clippy::too_many_arguments)]
    fn render_item<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        out_dir: PathBuf,
        views_per_item: usize,
        width: u32,
        height: u32,
        timeout: Option<f64>,
        threads: Option<usize>,
        shard: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        use raylit::dataset::{self, Options, Outcome, Shard};
        let item = self.manifest.items.get(index).ok_or_else(|| {
            scene_error(format!(
                "index {index}: the manifest has {} items",
                self.manifest.items.len()
            ))
        })?;
        let shard = Shard::parse(shard, "shard").map_err(to_py)?;
        let timeout = match timeout {
            None => None,
            Some(s) if s > 0.0 && s.is_finite() => Some(std::time::Duration::from_secs_f64(s)),
            Some(s) => {
                return Err(scene_error(format!(
                    "timeout: expected seconds > 0, got {s}"
                )))
            }
        };
        if views_per_item == 0 {
            return Err(scene_error("views_per_item: expected at least 1"));
        }
        let (width, height) = check_size(width.into(), height.into())?;
        let options = Options {
            views_per_item,
            mesh_size: [width, height],
            timeout,
        };
        let result = detached(py, || {
            on_pool(threads, || -> PyResult<Result<Outcome, String>> {
                std::fs::create_dir_all(&out_dir)
                    .map_err(|e| PyOSError::new_err(format!("{}: {e}", out_dir.display())))?;
                match dataset::render_item(item, &out_dir, &options, None, &|_| {}) {
                    Ok(outcome) => Ok(Ok(outcome)),
                    Err(e) => {
                        let message = e.to_string();
                        dataset::record_failure(&out_dir, &item.id, &message, shard)
                            .map_err(to_py)?;
                        Ok(Err(message))
                    }
                }
            })?
        })?;
        let d = PyDict::new(py);
        d.set_item("id", &item.id)?;
        match result {
            Ok(Outcome::Rendered { views, timings }) => {
                d.set_item("status", "rendered")?;
                d.set_item("views", views)?;
                let t = PyDict::new(py);
                for (k, v) in [
                    ("load", timings.load),
                    ("build", timings.build),
                    ("render", timings.render),
                    ("write", timings.write),
                    ("total", timings.total),
                ] {
                    t.set_item(k, v)?;
                }
                d.set_item("timings", t)?;
            }
            Ok(Outcome::Skipped) => d.set_item("status", "skipped")?,
            Err(message) => {
                d.set_item("status", "failed")?;
                d.set_item("error", message)?;
            }
        }
        Ok(d)
    }
}

/// The native module; `raylit` re-exports what users call.
/// Keeps at most `limit` bytes of the memory of freed output arrays for later calls to
/// reuse (0: none, and frees what is kept); returns the limit before.
#[pyfunction]
fn set_pool_limit(limit: usize) -> usize {
    pool::set_limit(limit)
}

/// Bytes of freed output arrays kept for reuse now.
#[pyfunction]
fn pool_bytes() -> usize {
    pool::held()
}

#[pymodule]
fn _raylit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("INVALID_ID", INVALID_ID)?;
    m.add_class::<NativeScene>()?;
    m.add_class::<Camera>()?;
    m.add_class::<Manifest>()?;
    m.add_function(wrap_pyfunction!(check_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(set_pool_limit, m)?)?;
    m.add_function(wrap_pyfunction!(pool_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(to_srgb8, m)?)?;
    m.add_function(wrap_pyfunction!(write, m)?)?;
    m.add_function(wrap_pyfunction!(read_document, m)?)?;
    Ok(())
}
