//! Scene description and loading: the file is parsed (`file`), validated into plain
//! settings with every value checked and every default filled in (this module), and its
//! meshes are read into world-space triangles (`obj`).

pub mod arrays;
mod coincident;
mod diagnose;
mod file;
mod memory;
mod obj;

use diagnose::{explain, line_column, name_override, ParseError};
pub use memory::available_memory;
pub(crate) use memory::bytes_text;
use memory::MemoryBudget;

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::camera::{CameraDesc, Projection};
use crate::error::{Error, Result};
use crate::geometry::{Sphere, Triangles};
use crate::modes::{DepthCue, DepthShading, FogMode};
use crate::output::Tonemap;
use crate::real::{Real, Vector};
use crate::render::Mode;
use crate::shade::{self, Emitter, SpecularModel};
use crate::texture::Texture;

pub use file::{LightType, Normals};

/// A loaded, validated scene: settings plus world-space geometry.
#[derive(Debug)]
pub struct Scene {
    /// The scene file, as given.
    pub path: PathBuf,
    /// `[image]`.
    pub image: ImageDesc,
    /// `[output]`.
    pub output: OutputDesc,
    /// `[camera]`.
    pub camera: CameraDesc,
    /// `[shading]`.
    pub shading: ShadingDesc,
    /// Every `[[light]]`, enabled or not, in file order.
    pub lights: Vec<LightDesc>,
    /// The scene's `[[material]]`s in file order, then the MTL materials of each mesh.
    pub materials: Vec<MaterialDesc>,
    /// Diffuse textures, indexed by [`MaterialDesc::texture`].
    pub textures: Vec<Texture>,
    /// All mesh triangles, in world space.
    pub triangles: Triangles,
    /// All analytic spheres, in world space.
    pub spheres: Vec<Sphere>,
    /// `[depth_cue]`, if present.
    pub depth_cue: Option<DepthCue>,
    /// `[depth_shading]`.
    pub depth_shading: DepthShading,
    /// Things that were odd but not fatal (missing MTL, skipped degenerate faces, ...).
    pub warnings: Vec<String>,
}

/// `[image]`: size in pixels, samples per pixel, background RGBA (linear).
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc {
    /// Width in pixels, 1..=32768.
    pub width: u32,
    /// Height in pixels, 1..=32768.
    pub height: u32,
    /// Samples per pixel, 1..=4096.
    pub samples: u32,
    /// RGBA where no surface is hit.
    pub background: [f32; 4],
}

/// `[output]`.
#[derive(Clone, Debug)]
pub struct OutputDesc {
    /// PNG path, resolved against the scene file's folder.
    pub png: Option<PathBuf>,
    /// EXR path, resolved against the scene file's folder.
    pub exr: Option<PathBuf>,
    /// The PNG tone map.
    pub tonemap: Tonemap,
    /// Exposure in stops, applied before tone mapping.
    pub exposure: f64,
}

/// `[shading]`.
#[derive(Clone, Copy, Debug)]
pub struct ShadingDesc {
    /// The render mode.
    pub mode: Mode,
    /// Phong or Blinn.
    pub model: SpecularModel,
    /// Global ambient `a_cs`, RGBA.
    pub ambient: [f64; 4],
    /// `V = normalize(E - P)` when true, else the reverse view direction.
    pub local_viewer: bool,
    /// Back faces get the back material and the reversed normal.
    pub two_sided: bool,
    /// Specular is added after texturing.
    pub separate_specular: bool,
}

/// One `[[light]]`, validated; world space, degrees, linear RGB.
#[derive(Clone, Copy, Debug)]
pub struct LightDesc {
    /// Directional, point or spot.
    pub kind: LightType,
    /// Disabled lights are kept (for `info`) but never evaluated.
    pub enabled: bool,
    /// Point and spot: the position.
    pub position: [f64; 3],
    /// Directional: the way the light travels; spot: the cone axis. Unit length.
    pub direction: [f64; 3],
    /// `a_cl`.
    pub ambient: [f64; 3],
    /// `d_cl`.
    pub diffuse: [f64; 3],
    /// `s_cl`.
    pub specular: [f64; 3],
    /// `[kc, kl, kq]`; `[1, 0, 0]` for directional lights.
    pub attenuation: [f64; 3],
    /// Spot half-angle in degrees, 0..=90, or 180 (no cone; also for point lights).
    pub cutoff: f64,
    /// Spot exponent, >= 0.
    pub exponent: f64,
}

impl LightDesc {
    /// The light as the shading kernel takes it, in precision `R`.
    #[must_use]
    pub fn to_light<R: Real>(&self) -> shade::Light<R> {
        let v = R::V3::of;
        let emitter = match self.kind {
            LightType::Directional => Emitter::Directional {
                to_light: -v(self.direction),
            },
            LightType::Point => Emitter::Point {
                position: v(self.position),
            },
            LightType::Spot if self.cutoff == 180.0 => Emitter::Point {
                position: v(self.position),
            },
            LightType::Spot => Emitter::Spot {
                position: v(self.position),
                axis: v(self.direction),
                cos_cutoff: R::of(cos_degrees(self.cutoff)),
                exponent: R::of(self.exponent),
            },
        };
        shade::Light {
            emitter,
            ambient: v(self.ambient),
            diffuse: v(self.diffuse),
            specular: v(self.specular),
            attenuation: self.attenuation.map(R::of),
        }
    }
}

/// `cos` of an angle in degrees, exact at 90 (so a 90° cone's edge is the plane `t = 0`).
fn cos_degrees(deg: f64) -> f64 {
    if deg == 90.0 {
        0.0
    } else {
        deg.to_radians().cos()
    }
}

/// The values of one side of a material; linear RGB, OpenGL's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialValues {
    /// `e_cm`.
    pub emission: [f64; 3],
    /// `a_cm`.
    pub ambient: [f64; 3],
    /// `d_cm` and alpha.
    pub diffuse: [f64; 4],
    /// `s_cm`.
    pub specular: [f64; 3],
    /// `n`, >= 0.
    pub shininess: f64,
}

impl Default for MaterialValues {
    fn default() -> Self {
        MaterialValues {
            emission: [0.0; 3],
            ambient: [0.2, 0.2, 0.2],
            diffuse: [0.8, 0.8, 0.8, 1.0],
            specular: [0.0; 3],
            shininess: 0.0,
        }
    }
}

impl MaterialValues {
    /// The material as the shading kernel takes it, in precision `R`.
    #[must_use]
    pub fn to_material<R: Real>(&self) -> shade::Material<R> {
        let [r, g, b, a] = self.diffuse;
        shade::Material {
            emission: R::V3::of(self.emission),
            ambient: R::V3::of(self.ambient),
            diffuse: R::V3::of([r, g, b]),
            alpha: R::of(a),
            specular: R::V3::of(self.specular),
            shininess: R::of(self.shininess),
        }
    }
}

/// A named material with its front and back sides.
#[derive(Clone, Debug)]
pub struct MaterialDesc {
    /// The name (unique among the scene's `[[material]]`s; MTL names may repeat).
    pub name: String,
    /// The front side.
    pub front: MaterialValues,
    /// The back side (two-sided lighting); the front's values where not given.
    pub back: MaterialValues,
    /// Index into [`Scene::textures`] of the diffuse texture (`map_Kd`).
    pub texture: Option<usize>,
    /// `map_Kd`'s `-s` and `-o`: the texture is read at `uv * scale + offset`; `None`: at
    /// `uv`.
    pub uv_transform: Option<[glam::Vec2; 2]>,
}

/// Changes to the scene file applied before validation: `(key path, value)` pairs such
/// as `("light.0.cutoff", "20")` or `("image.width", "64")`. A numeric segment indexes an
/// array of tables; a value is read as TOML (`20`, `[1, 0, 0]`, `true`), else as a string.
pub type Overrides = [(String, String)];

impl Scene {
    /// Loads and validates a scene file (`.toml`, or `.json` with the same structure), and
    /// reads its meshes and textures.
    ///
    /// ```
    /// let scene = raylit::Scene::load("scenes/components.toml").unwrap();
    /// assert!(scene.image.width > 0);
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Scene> {
        Scene::load_with(path, &[])
    }

    /// [`Scene::load`] with overrides applied before validation.
    pub fn load_with(path: impl AsRef<Path>, overrides: &Overrides) -> Result<Scene> {
        let path = path.as_ref();
        let io = |reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        };
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_SCENE_FILE + 1).read_to_end(&mut bytes))
            .map_err(io)?;
        if bytes.len() as u64 > MAX_SCENE_FILE {
            return Err(Error::Syntax {
                path: path.to_path_buf(),
                message: format!(
                    "the file is larger than {}: not a scene file",
                    bytes_text(MAX_SCENE_FILE)
                ),
            });
        }
        let bytes = bytes.strip_prefix(BOM).unwrap_or(&bytes);
        let text = std::str::from_utf8(bytes).map_err(|e| {
            let (line, column) = line_column(bytes, e.valid_up_to());
            Error::Syntax {
                path: path.to_path_buf(),
                message: format!("line {line}, column {column}: not UTF-8 text"),
            }
        })?;
        Scene::from_str(text, path, overrides)
    }

    /// Parses scene text (a leading byte-order mark is skipped); `path` names it in errors,
    /// picks TOML or JSON by extension, and is the base for relative paths.
    pub fn from_str(text: &str, path: &Path, overrides: &Overrides) -> Result<Scene> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let syntax = |message: String| Error::Syntax {
            path: path.to_path_buf(),
            message,
        };
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let parse_error = |e: ParseError| explain(path, text, e);
        // The file as written, without the overrides.
        let parse = || -> std::result::Result<file::SceneFile, ParseError> {
            if is_json {
                // Through serde_path_to_error: serde_json's errors say where, not which key.
                let mut json = serde_json::Deserializer::from_str(text);
                serde_path_to_error::deserialize(&mut json).map_err(|e| {
                    let key = e.path().to_string();
                    ParseError::Json(e.into_inner(), key)
                })
            } else {
                toml::from_str(text).map_err(ParseError::Toml)
            }
        };
        let file: file::SceneFile = if overrides.is_empty() {
            parse().map_err(parse_error)?
        } else {
            let mut value: toml::Value = if is_json {
                let json: serde_json::Value = serde_json::from_str(text)
                    .map_err(|e| parse_error(ParseError::Json(e, String::new())))?;
                toml::Value::try_from(json).map_err(|e| syntax(e.to_string()))?
            } else {
                toml::from_str(text).map_err(|e| parse_error(ParseError::Toml(e)))?
            };
            for (key, raw) in overrides {
                set(&mut value, key, raw).map_err(|message| Error::Invalid {
                    path: path.to_path_buf(),
                    key: format!("--set {key}"),
                    message,
                })?;
            }
            value.try_into().map_err(|e| {
                let e = ParseError::Overrides(e, overrides);
                // An error the file has without the overrides too is shown in the file.
                match parse() {
                    Err(own) if own.message() == e.message() => parse_error(own),
                    _ => parse_error(e),
                }
            })?
        };
        Validator {
            path,
            budget: MemoryBudget::new(available_memory()?),
        }
        .scene(file)
        .map_err(|e| name_override(e, overrides))
    }

    /// The enabled lights, in precision `R`.
    #[must_use]
    pub fn enabled_lights<R: Real>(&self) -> Vec<shade::Light<R>> {
        self.lights
            .iter()
            .filter(|l| l.enabled)
            .map(LightDesc::to_light)
            .collect()
    }

    /// Index of the scene material called `name` (MTL materials are not searched).
    #[must_use]
    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.iter().position(|m| m.name == name)
    }
}

/// Turns a parsed file into a [`Scene`], naming the key of anything out of range.
struct Validator<'a> {
    path: &'a Path,
    /// What is left of the memory available, as the image and each mesh take their share.
    budget: MemoryBudget,
}

impl Validator<'_> {
    fn invalid(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Invalid {
            path: self.path.to_path_buf(),
            key: key.into(),
            message: message.into(),
        }
    }

    fn finite(&self, key: &str, x: f64) -> Result<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.invalid(key, format!("expected a finite number, got {x}")))
        }
    }

    fn non_negative(&self, key: &str, x: f64) -> Result<f64> {
        if self.finite(key, x)? >= 0.0 {
            Ok(x)
        } else {
            Err(self.invalid(key, format!("expected a number >= 0, got {x}")))
        }
    }

    /// A coordinate or a length: finite and within `±MAX_COORD`, so that the renderer's
    /// f32 arithmetic (squares of distances) stays finite.
    fn coord(&self, key: &str, x: f64) -> Result<f64> {
        if self.finite(key, x)?.abs() <= MAX_COORD {
            Ok(x)
        } else {
            Err(self.invalid(
                key,
                format!("expected a number within ±{MAX_COORD:e}, got {x}"),
            ))
        }
    }

    /// A point: three coordinates.
    fn point(&self, key: &str, v: [f64; 3]) -> Result<[f64; 3]> {
        for x in v {
            self.coord(key, x)?;
        }
        Ok(v)
    }

    fn vec3(&self, key: &str, v: [f64; 3]) -> Result<[f64; 3]> {
        for x in v {
            self.finite(key, x)?;
        }
        Ok(v)
    }

    fn unit(&self, key: &str, v: [f64; 3]) -> Result<[f64; 3]> {
        let d = glam::DVec3::from(self.vec3(key, v)?);
        let len = d.length();
        if len > 0.0 && len.is_finite() {
            Ok((d / len).to_array())
        } else {
            Err(self.invalid(key, "expected a non-zero direction of finite length"))
        }
    }

    /// A colour `[r, g, b]` or `[r, g, b, a]`: components in `0..=MAX_COLOUR`, alpha in
    /// 0..=1.
    fn color(&self, key: &str, v: &[f64]) -> Result<[f64; 4]> {
        if v.len() != 3 && v.len() != 4 {
            return Err(self.invalid(
                key,
                format!(
                    "expected [r, g, b] or [r, g, b, a], got {} numbers",
                    v.len()
                ),
            ));
        }
        for &x in v {
            if self.non_negative(key, x)? > MAX_COLOUR {
                return Err(self.invalid(
                    key,
                    format!("expected components in 0..={MAX_COLOUR:e}, got {x}"),
                ));
            }
        }
        let a = v.get(3).copied().unwrap_or(1.0);
        if a > 1.0 {
            return Err(self.invalid(key, format!("alpha must be in 0..=1, got {a}")));
        }
        Ok([v[0], v[1], v[2], a])
    }

    fn rgb(&self, key: &str, v: &Option<Vec<f64>>, default: [f64; 3]) -> Result<[f64; 3]> {
        match v {
            Some(v) => self.color(key, v).map(|[r, g, b, _]| [r, g, b]),
            None => Ok(default),
        }
    }

    fn size(&self, key: &str, x: i64, max: i64) -> Result<u32> {
        if (1..=max).contains(&x) {
            Ok(x as u32)
        } else {
            Err(self.invalid(key, format!("expected an integer in 1..={max}, got {x}")))
        }
    }

    /// Refuses an image whose buffers would not fit in the memory available, before any
    /// of them is allocated, and sets their memory aside.
    fn image_memory(&self, image: &ImageDesc, mode: Mode) -> Result<()> {
        let pixels = image.width as u64 * image.height as u64;
        let per_sample = if mode == Mode::Depth {
            DEPTH_BYTES_PER_SAMPLE
        } else {
            0
        };
        let need = pixels * (BYTES_PER_PIXEL + per_sample * image.samples as u64);
        let available = self.budget.remaining();
        if need > available {
            let spp = if per_sample > 0 {
                format!(" with {} samples per pixel in depth mode", image.samples)
            } else {
                String::new()
            };
            return Err(self.invalid(
                "image.width, image.height",
                format!(
                    "a {}x{} image{spp} needs about {} of memory for its buffers, but only {} \
                     is available: make it smaller",
                    image.width,
                    image.height,
                    bytes_text(need),
                    bytes_text(available)
                ),
            ));
        }
        self.budget.take(need);
        Ok(())
    }

    /// An `[output]` file, resolved; its name must end in `.extension` (any case).
    fn output_file(
        &self,
        key: &str,
        file: &Option<String>,
        extension: &str,
    ) -> Result<Option<PathBuf>> {
        let Some(file) = file else {
            return Ok(None);
        };
        let path = self.resolve(file);
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case(extension))
        {
            Ok(Some(path))
        } else {
            Err(self.invalid(
                key,
                format!("expected a file name ending in .{extension}, got \"{file}\""),
            ))
        }
    }

    fn resolve(&self, file: &str) -> PathBuf {
        let base = self.path.parent().unwrap_or(Path::new(""));
        base.join(file)
    }

    fn scene(&self, f: file::SceneFile) -> Result<Scene> {
        let image = ImageDesc {
            width: self.size("image.width", f.image.width, 32768)?,
            height: self.size("image.height", f.image.height, 32768)?,
            samples: self.size("image.samples", f.image.samples, 4096)?,
            background: self
                .color("image.background", &f.image.background)?
                .map(|x| x as f32),
        };
        self.image_memory(&image, f.shading.mode)?;
        let output = OutputDesc {
            png: self.output_file("output.png", &f.output.png, "png")?,
            exr: self.output_file("output.exr", &f.output.exr, "exr")?,
            tonemap: f.output.tonemap,
            exposure: match self.finite("output.exposure", f.output.exposure)? {
                x if x.abs() <= MAX_EXPOSURE => x,
                x => {
                    return Err(self.invalid(
                        "output.exposure",
                        format!("expected stops in -{MAX_EXPOSURE}..={MAX_EXPOSURE}, got {x}"),
                    ))
                }
            },
        };
        let camera = self.camera(&f.camera)?;
        let shading = ShadingDesc {
            mode: f.shading.mode,
            model: f.shading.model,
            ambient: self.color("shading.ambient", &f.shading.ambient)?,
            local_viewer: f.shading.local_viewer,
            two_sided: f.shading.two_sided,
            separate_specular: f.shading.separate_specular,
        };
        let lights = f
            .lights
            .iter()
            .enumerate()
            .map(|(i, l)| self.light(&format!("light[{i}]"), l))
            .collect::<Result<Vec<_>>>()?;
        let mut materials = Vec::with_capacity(f.materials.len());
        let mut textures = Vec::new();
        let mut names = HashMap::new();
        for (i, m) in f.materials.iter().enumerate() {
            let key = format!("material[{i}]");
            if let Some(first) = names.insert(m.name.clone(), i) {
                return Err(self.invalid(
                    format!("{key}.name"),
                    format!(
                        "material \"{}\" is already defined by material[{first}]",
                        m.name
                    ),
                ));
            }
            let mut desc = self.material(&key, m)?;
            if let Some(file) = &m.texture {
                let resolved = self.resolve(file);
                let texture = Texture::load(&resolved).map_err(|e| {
                    self.invalid(
                        format!("{key}.texture"),
                        format!("{}: {}", written_and_resolved(file, &resolved), cause(&e)),
                    )
                })?;
                textures.push(texture);
                desc.texture = Some(textures.len() - 1);
            }
            materials.push(desc);
        }
        let find = |key: &str, name: &Option<String>| -> Result<Option<u32>> {
            match name {
                None => Ok(None),
                Some(n) => names.get(n).map(|&i| Some(i as u32)).ok_or_else(|| {
                    let known: Vec<&str> = f.materials.iter().map(|m| m.name.as_str()).collect();
                    let hint = diagnose::closest(n, &known)
                        .map(|k| format!("did you mean \"{k}\"? "))
                        .unwrap_or_default();
                    self.invalid(
                        key,
                        format!("no [[material]] is named \"{n}\" ({hint}defined: {known:?})"),
                    )
                }),
            }
        };
        let mut spheres = Vec::with_capacity(f.spheres.len());
        for (i, s) in f.spheres.iter().enumerate() {
            let key = format!("sphere[{i}]");
            let radius = self.coord(&format!("{key}.radius"), s.radius)?;
            if radius <= 0.0 {
                return Err(self.invalid(
                    format!("{key}.radius"),
                    format!("expected a radius > 0, got {radius}"),
                ));
            }
            let material = match find(&format!("{key}.material"), &s.material)? {
                Some(m) => m,
                None => default_material(&mut materials),
            };
            spheres.push(Sphere {
                center: self.point(&format!("{key}.center"), s.center.0)?.into(),
                radius,
                material,
            });
        }
        let mut scene = Scene {
            path: self.path.to_path_buf(),
            image,
            output,
            camera,
            shading,
            lights,
            materials,
            textures,
            triangles: Triangles::default(),
            spheres,
            depth_cue: f
                .depth_cue
                .as_ref()
                .map(|d| self.depth_cue(d))
                .transpose()?,
            depth_shading: self.depth_shading(&f.depth_shading)?,
            warnings: Vec::new(),
        };
        for (i, m) in f.meshes.iter().enumerate() {
            let key = format!("mesh[{i}]");
            let material = find(&format!("{key}.material"), &m.material)?;
            let transform = self.transform(&key, m)?;
            let file = self.resolve(&m.file);
            obj::load(
                &mut scene,
                &file,
                transform,
                m.normals,
                material,
                &self.budget,
            )
            .map_err(|e| {
                self.invalid(
                    format!("{key}.file"),
                    format!("{}: {}", written_and_resolved(&m.file, &file), cause(&e)),
                )
            })?;
        }
        let (faces, spheres) = coincident::drop_coincident(&mut scene);
        for (n, what) in [
            (
                faces,
                "faces have the same three corners as an earlier face",
            ),
            (
                spheres,
                "spheres have the same centre and radius as an earlier sphere",
            ),
        ] {
            if n > 0 {
                let path = self.path.display();
                (scene.warnings).push(format!("{path}: {n} {what}; only the first is drawn"));
            }
        }
        // Only textured materials read texture coordinates: the others interpolate none.
        let textured: Vec<bool> = scene
            .materials
            .iter()
            .map(|m| m.texture.is_some())
            .collect();
        let mut bare = 0;
        for face in &mut scene.triangles.faces {
            if !textured[face.material as usize] {
                face.uv = [crate::geometry::NONE; 3];
            } else if face.uv[0] == crate::geometry::NONE {
                bare += 1;
            }
        }
        if bare > 0 {
            scene.warnings.push(format!(
                "{}: {bare} faces of a textured material have no texture coordinates (`vt`); they are drawn untextured",
                self.path.display()
            ));
        }
        Ok(scene)
    }

    fn camera(&self, c: &file::CameraFile) -> Result<CameraDesc> {
        let position = self.point("camera.position", c.position.0)?;
        let look_at = self.point("camera.look_at", c.look_at.0)?;
        let up = self.vec3("camera.up", c.up.0)?;
        let forward = glam::DVec3::from(look_at) - glam::DVec3::from(position);
        let distance = forward.length();
        if distance == 0.0 {
            return Err(self.invalid("camera.look_at", "must differ from camera.position"));
        }
        if !distance.is_finite() {
            return Err(self.invalid(
                "camera.look_at",
                "is too far from camera.position (the distance is not a finite number)",
            ));
        }
        let up_v = glam::DVec3::from(up);
        let up_len = up_v.length();
        let sine = if up_len > 0.0 && up_len.is_finite() {
            (forward / distance).cross(up_v / up_len).length()
        } else {
            0.0
        };
        // NaN is refused too.
        if sine.is_nan() || sine < 1e-6 {
            return Err(self.invalid(
                "camera.up",
                "must not be zero or parallel to the view direction (look_at - position)",
            ));
        }
        let fov = match (c.projection, c.fov) {
            (Projection::Orthographic, Some(_)) => {
                return Err(self.invalid("camera.fov", "an orthographic camera has no fov"))
            }
            (_, fov) => fov.unwrap_or(45.0),
        };
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.invalid("camera.fov", format!("expected 0 < fov < 180, got {fov}")));
        }
        let height = match (c.projection, c.height) {
            (Projection::Perspective, Some(_)) => {
                return Err(self.invalid(
                    "camera.height",
                    "a perspective camera has no height (did you mean fov?)",
                ))
            }
            (_, h) => h.unwrap_or(2.0),
        };
        if !(height > 0.0 && height <= MAX_COORD) {
            return Err(self.invalid("camera.height", format!("expected > 0, got {height}")));
        }
        Ok(CameraDesc {
            projection: c.projection,
            position,
            look_at,
            up,
            fov,
            height,
        })
    }

    fn light(&self, key: &str, l: &file::LightFile) -> Result<LightDesc> {
        let k = |name: &str| format!("{key}.{name}");
        let refuse = |name: &str, what: &str| {
            Err(self.invalid(k(name), format!("{what} lights have no {name}")))
        };
        let positional = l.kind != LightType::Directional;
        match l.kind {
            LightType::Directional if l.position.is_some() => {
                return refuse("position", "directional")
            }
            LightType::Directional if l.attenuation.is_some() => {
                return refuse("attenuation", "directional")
            }
            LightType::Point if l.direction.is_some() => return refuse("direction", "point"),
            LightType::Directional | LightType::Point if l.cutoff.is_some() => {
                return refuse("cutoff", "non-spot")
            }
            LightType::Directional | LightType::Point if l.exponent.is_some() => {
                return refuse("exponent", "non-spot")
            }
            _ => {}
        }
        let position = match l.position {
            Some(p) => self.point(&k("position"), p.0)?,
            None if positional => {
                return Err(self.invalid(k("position"), "point and spot lights need a position"))
            }
            None => [0.0; 3],
        };
        let direction = match (l.direction, l.kind) {
            (Some(d), _) => self.unit(&k("direction"), d.0)?,
            (None, LightType::Directional) => {
                return Err(self.invalid(k("direction"), "directional lights need a direction"))
            }
            (None, _) => [0.0, 0.0, -1.0],
        };
        let attenuation = match l.attenuation {
            Some(file::Numbers(a)) => {
                for x in a {
                    self.non_negative(&k("attenuation"), x)?;
                    self.coord(&k("attenuation"), x)?;
                }
                if a == [0.0; 3] {
                    return Err(self.invalid(
                        k("attenuation"),
                        "kc + kl d + kq d^2 must be positive: not all of [kc, kl, kq] may be 0",
                    ));
                }
                a
            }
            None => [1.0, 0.0, 0.0],
        };
        let cutoff = l
            .cutoff
            .map_or(Ok(180.0), |c| self.finite(&k("cutoff"), c))?;
        if !((0.0..=90.0).contains(&cutoff) || cutoff == 180.0) {
            return Err(self.invalid(
                k("cutoff"),
                format!("expected degrees in 0..=90, or 180 for no cone, got {cutoff}"),
            ));
        }
        Ok(LightDesc {
            kind: l.kind,
            enabled: l.enabled,
            position,
            direction,
            ambient: self.rgb(&k("ambient"), &l.ambient, [0.0; 3])?,
            diffuse: self.rgb(&k("diffuse"), &l.diffuse, [1.0; 3])?,
            specular: self.rgb(&k("specular"), &l.specular, [1.0; 3])?,
            attenuation,
            cutoff,
            exponent: l
                .exponent
                .map_or(Ok(0.0), |x| self.non_negative(&k("exponent"), x))?,
        })
    }

    fn material_values(
        &self,
        key: &str,
        base: &MaterialValues,
        m: &file::MaterialKeys,
    ) -> Result<MaterialValues> {
        let k = |name: &str| format!("{key}.{name}");
        Ok(MaterialValues {
            emission: self.rgb(&k("emission"), &m.emission, base.emission)?,
            ambient: self.rgb(&k("ambient"), &m.ambient, base.ambient)?,
            diffuse: match &m.diffuse {
                Some(d) => self.color(&k("diffuse"), d)?,
                None => base.diffuse,
            },
            specular: self.rgb(&k("specular"), &m.specular, base.specular)?,
            shininess: m.shininess.map_or(Ok(base.shininess), |n| {
                self.non_negative(&k("shininess"), n)
            })?,
        })
    }

    fn material(&self, key: &str, m: &file::MaterialFile) -> Result<MaterialDesc> {
        let keys = file::MaterialKeys {
            ambient: m.ambient.clone(),
            diffuse: m.diffuse.clone(),
            specular: m.specular.clone(),
            emission: m.emission.clone(),
            shininess: m.shininess,
        };
        let front = self.material_values(key, &MaterialValues::default(), &keys)?;
        let back = match &m.back {
            None => front,
            Some(b) => self.material_values(&format!("{key}.back"), &front, b)?,
        };
        Ok(MaterialDesc {
            name: m.name.clone(),
            front,
            back,
            texture: None,
            uv_transform: None,
        })
    }

    fn transform(&self, key: &str, m: &file::MeshFile) -> Result<glam::DAffine3> {
        let k = |name: &str| format!("{key}.{name}");
        let t = self.point(&k("translate"), m.translate.0)?;
        let r = self.vec3(&k("rotate"), m.rotate.0)?;
        let s = match m.scale {
            file::Scale::Uniform(s) => [s; 3],
            file::Scale::Axes(s) => s.0,
        };
        for x in self.vec3(&k("scale"), s)? {
            if x == 0.0 {
                return Err(self.invalid(k("scale"), "scale factors must be non-zero"));
            }
        }
        let rotation = glam::DQuat::from_euler(
            glam::EulerRot::ZYX,
            r[2].to_radians(),
            r[1].to_radians(),
            r[0].to_radians(),
        );
        Ok(glam::DAffine3::from_scale_rotation_translation(
            s.into(),
            rotation,
            t.into(),
        ))
    }

    fn depth_cue(&self, d: &file::DepthCueFile) -> Result<DepthCue> {
        let k = |name: &str| format!("depth_cue.{name}");
        let need = |name: &str, v: Option<f64>| {
            v.ok_or_else(|| self.invalid(k(name), format!("{:?} fog needs {name}", d.mode)))
        };
        let unused = |name: &str, v: Option<f64>| match v {
            Some(_) => Err(self.invalid(k(name), format!("{:?} fog does not use {name}", d.mode))),
            None => Ok(()),
        };
        let (start, end, density) = match d.mode {
            FogMode::Linear => {
                unused("density", d.density)?;
                let start = self.coord(&k("start"), need("start", d.start)?)?;
                let end = self.coord(&k("end"), need("end", d.end)?)?;
                if start == end {
                    return Err(self.invalid(k("end"), "linear fog needs start != end"));
                }
                (start, end, 0.0)
            }
            FogMode::Exp | FogMode::Exp2 => {
                unused("start", d.start)?;
                unused("end", d.end)?;
                (
                    0.0,
                    0.0,
                    self.non_negative(&k("density"), need("density", d.density)?)?,
                )
            }
        };
        Ok(DepthCue {
            mode: d.mode,
            start,
            end,
            density,
            color: d
                .color
                .as_ref()
                .map(|c| self.color(&k("color"), c).map(|[r, g, b, _]| [r, g, b]))
                .transpose()?,
            distance: d.distance,
        })
    }

    fn depth_shading(&self, d: &file::DepthShadingFile) -> Result<DepthShading> {
        let range = match d.range {
            Some(file::Numbers([lo, hi])) => {
                self.coord("depth_shading.range", lo)?;
                self.coord("depth_shading.range", hi)?;
                if lo == hi {
                    return Err(self.invalid("depth_shading.range", "expected lo != hi"));
                }
                Some([lo, hi])
            }
            None => None,
        };
        Ok(DepthShading {
            quantity: d.quantity,
            axis: self.unit("depth_shading.axis", d.axis.0)?,
            range,
            colormap: d.colormap,
        })
    }
}

/// Sets `key` (dotted path; numbers index arrays) in `root` to `raw` read as one TOML value,
/// else as a string.
fn set(root: &mut toml::Value, key: &str, raw: &str) -> std::result::Result<(), String> {
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => match (t.remove("v"), t.is_empty()) {
            (Some(v), true) => v,
            _ => {
                return Err(format!(
                    "the value must be one TOML value (`20`, `[1, 0, 0]`, `\"text\"`), but \
                     {raw:?} holds more after it"
                ))
            }
        },
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let segments: Vec<&str> = key.split('.').collect();
    let mut here = root;
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        here = match here {
            toml::Value::Table(t) => {
                if last {
                    t.insert(seg.to_string(), value);
                    return Ok(());
                }
                t.entry(seg.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let n = a.len();
                let k: usize = seg
                    .parse()
                    .map_err(|_| format!("\"{seg}\" is not an index into an array"))?;
                let slot = a
                    .get_mut(k)
                    .ok_or_else(|| format!("index {k} is out of range: there are {n}"))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return Err(format!("\"{}\" is not a table", segments[..i].join("."))),
        };
    }
    Err("empty key".into())
}

/// `"models/x.obj" (resolved: /home/me/scenes/models/x.obj)`: a path as the scene file
/// gives it and as it was looked for.
fn written_and_resolved(written: &str, resolved: &Path) -> String {
    let absolute = std::path::absolute(resolved).unwrap_or_else(|_| resolved.to_path_buf());
    format!("\"{written}\" (resolved: {})", absolute.display())
}

/// What went wrong with an asset, without its path (the caller names it).
fn cause(e: &Error) -> String {
    match e {
        Error::Io { reason, .. } => reason.to_string(),
        Error::Asset { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

/// Index of the OpenGL default material, appended on first use.
pub(crate) fn default_material(materials: &mut Vec<MaterialDesc>) -> u32 {
    const NAME: &str = "(default)";
    if let Some(i) = materials.iter().position(|m| m.name == NAME) {
        return i as u32;
    }
    materials.push(MaterialDesc {
        name: NAME.to_string(),
        front: MaterialValues::default(),
        back: MaterialValues::default(),
        texture: None,
        uv_transform: None,
    });
    (materials.len() - 1) as u32
}

/// Bytes per pixel of a render: the film's layers (`4 * (4 + 1 + 3 + 12)`: colour, depth,
/// normal, four components, f32), each tile's pixel sums, kept until the film is put
/// together (100), and the copy of the layers the EXR or PNG encoder makes (88).
const BYTES_PER_PIXEL: u64 = 4 * (4 + 1 + 3 + 12) + 100 + 88;

/// Depth mode keeps every sample's depth quantity (f32) until the range is known.
const DEPTH_BYTES_PER_SAMPLE: u64 = 4;

/// Largest magnitude of a coordinate or length (positions, radii, fog distances): the
/// renderer works in f32, where the square of a distance must stay finite.
const MAX_COORD: f64 = 1e18;

/// Largest colour component (of lights, materials, the background): sums of products of
/// colours over lights and samples must stay finite in f32.
const MAX_COLOUR: f64 = 1e6;

/// Largest `output.exposure`, in stops (beyond it, `2^exposure` leaves f32's range).
const MAX_EXPOSURE: f64 = 64.0;

/// The UTF-8 byte-order mark, which some editors write at the start of a text file.
const BOM: &[u8] = b"\xef\xbb\xbf";

/// Largest scene file read: scene files are a few kilobytes.
const MAX_SCENE_FILE: u64 = 64 << 20;
