//! Validation: a parsed scene file becomes a [`Scene`], with every value checked (the key
//! of anything out of range named in the error), every default filled in, and its meshes
//! and textures read.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::memory::{available_memory, bytes_text, MemoryBudget};
use super::{
    coincident, default_material, diagnose, file, meshfile, ImageDesc, LightDesc, LightType,
    MaterialDesc, MaterialValues, OutputDesc, Scene, ShadingDesc,
};
use crate::camera::{CameraDesc, Intrinsics, Projection};
use crate::error::{Error, Result};
use crate::geometry::{Sphere, Triangles};
use crate::modes::{DepthCue, DepthShading, FogMode};
use crate::texture::Texture;
use crate::Mode;

/// Validates `file`, the scene file at `path` as parsed (relative paths in it are resolved
/// against `path`'s folder).
pub(super) fn scene(path: &Path, file: file::SceneFile) -> Result<Scene> {
    Validator {
        path,
        budget: MemoryBudget::new(available_memory()?),
    }
    .scene(file)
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
            meshes: Vec::new(),
            warnings: Vec::new(),
        };
        for (i, m) in f.meshes.iter().enumerate() {
            let key = format!("mesh[{i}]");
            let material = find(&format!("{key}.material"), &m.material)?;
            let transform = self.transform(&key, m)?;
            let file = self.resolve(&m.file);
            let placement = meshfile::Placement {
                transform,
                normals: m.normals,
                material,
                lights: m.lights,
            };
            meshfile::load(&mut scene, &file, placement, &self.budget).map_err(|e| {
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
        if c.k.is_some() || c.pose.is_some() || c.convention.is_some() {
            return self.pinhole_camera(c);
        }
        let missing = |key: &str| {
            self.invalid(
                format!("camera.{key}"),
                "missing: a camera needs position and look_at (or K and pose)",
            )
        };
        let position = c.position.ok_or_else(|| missing("position"))?;
        let look_at = c.look_at.ok_or_else(|| missing("look_at"))?;
        let projection = c.projection.unwrap_or(Projection::Perspective);
        let position = self.point("camera.position", position.0)?;
        let look_at = self.point("camera.look_at", look_at.0)?;
        let up = self.vec3("camera.up", c.up.map_or([0.0, 1.0, 0.0], |u| u.0))?;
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
        let fov = match (projection, c.fov) {
            (Projection::Orthographic, Some(_)) => {
                return Err(self.invalid("camera.fov", "an orthographic camera has no fov"))
            }
            (_, fov) => fov.unwrap_or(45.0),
        };
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.invalid("camera.fov", format!("expected 0 < fov < 180, got {fov}")));
        }
        let height = match (projection, c.height) {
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
            projection,
            position,
            look_at,
            up,
            fov,
            height,
            pinhole: None,
        })
    }

    /// A `[camera]` of `K`, `pose` and `convention` (views lines' parser): perspective,
    /// without look-at keys.
    fn pinhole_camera(&self, c: &file::CameraFile) -> Result<CameraDesc> {
        let look_at_keys = [
            ("type", c.projection.is_some()),
            ("position", c.position.is_some()),
            ("look_at", c.look_at.is_some()),
            ("up", c.up.is_some()),
            ("fov", c.fov.is_some()),
            ("height", c.height.is_some()),
        ];
        if let Some((key, _)) = look_at_keys.iter().find(|(_, given)| *given) {
            return Err(self.invalid(
                format!("camera.{key}"),
                "a camera given by K and pose has no look-at keys (position, look_at, up, fov, height, type)",
            ));
        }
        let invalid = |key: &str, message: String| self.invalid(format!("camera.{key}"), message);
        let (eye, pinhole) =
            crate::views::pinhole(c.k.clone(), c.pose.clone(), c.convention.clone(), &invalid)?;
        let position = self.point("camera.pose", eye.to_array())?;
        let [_, down, forward] = pinhole.axes;
        let Intrinsics { focal, center } = pinhole.intrinsics;
        Ok(CameraDesc {
            projection: Projection::Perspective,
            position,
            look_at: (eye + forward).to_array(),
            up: (-down).to_array(),
            fov: 2.0 * (center[1] / focal[1]).atan().to_degrees(),
            height: 2.0,
            pinhole: Some(pinhole),
        })
    }

    fn light(&self, key: &str, l: &file::LightFile) -> Result<LightDesc> {
        use file::LightType as Written;
        let k = |name: &str| format!("{key}.{name}");
        let refuse = |name: &str, what: &str| {
            Err(self.invalid(k(name), format!("{what} lights have no {name}")))
        };
        match l.kind {
            Written::Directional if l.position.is_some() => {
                return refuse("position", "directional")
            }
            Written::Directional if l.attenuation.is_some() => {
                return refuse("attenuation", "directional")
            }
            Written::Point if l.direction.is_some() => return refuse("direction", "point"),
            Written::Directional | Written::Point if l.cutoff.is_some() => {
                return refuse("cutoff", "non-spot")
            }
            Written::Directional | Written::Point if l.exponent.is_some() => {
                return refuse("exponent", "non-spot")
            }
            _ => {}
        }
        let position = match l.position {
            Some(p) => self.point(&k("position"), p.0)?,
            None if l.kind != Written::Directional => {
                return Err(self.invalid(k("position"), "point and spot lights need a position"))
            }
            // A directional light: not kept.
            None => [0.0; 3],
        };
        let direction = match (l.direction, l.kind) {
            (Some(d), _) => self.unit(&k("direction"), d.0)?,
            (None, Written::Directional) => {
                return Err(self.invalid(k("direction"), "directional lights need a direction"))
            }
            // A spot's axis by default; not kept for a point light.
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
            .map_or(Ok(NO_CONE), |c| self.finite(&k("cutoff"), c))?;
        if !((0.0..=90.0).contains(&cutoff) || cutoff == NO_CONE) {
            return Err(self.invalid(
                k("cutoff"),
                format!("expected degrees in 0..=90, or {NO_CONE} for no cone, got {cutoff}"),
            ));
        }
        let ambient = self.rgb(&k("ambient"), &l.ambient, [0.0; 3])?;
        let diffuse = self.rgb(&k("diffuse"), &l.diffuse, [1.0; 3])?;
        let specular = self.rgb(&k("specular"), &l.specular, [1.0; 3])?;
        let exponent = l
            .exponent
            .map_or(Ok(0.0), |x| self.non_negative(&k("exponent"), x))?;
        let kind = match l.kind {
            Written::Directional => LightType::Directional { direction },
            Written::Point => LightType::Point {
                position,
                attenuation,
            },
            // OpenGL's spot factor is 1 without a cone, whatever the axis and exponent: the
            // point light at the same place.
            Written::Spot if cutoff == NO_CONE => LightType::Point {
                position,
                attenuation,
            },
            Written::Spot => LightType::Spot {
                position,
                attenuation,
                direction,
                cutoff,
                exponent,
            },
        };
        Ok(LightDesc {
            kind,
            enabled: l.enabled,
            ambient,
            diffuse,
            specular,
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

/// `"models/x.obj" (resolved: scenes/models/x.obj)`: a path as the scene file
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

/// Bytes per pixel of a render: the film's layers (`4 * (4 + 1 + 3 + 12)`: colour, depth,
/// normal, four components, f32), each tile's pixel sums, kept until the film is put
/// together (100), and the copy of the layers the EXR or PNG encoder makes (88).
const BYTES_PER_PIXEL: u64 = 4 * (4 + 1 + 3 + 12) + 100 + 88;

/// Depth mode keeps every sample's depth quantity (f32) until the range is known.
const DEPTH_BYTES_PER_SAMPLE: u64 = 4;

/// Largest magnitude of a coordinate or length (positions, radii, fog distances): the
/// renderer works in f32, where the square of a distance must stay finite.
pub(super) const MAX_COORD: f64 = 1e18;

/// Largest colour component (of lights, materials, the background): sums of products of
/// colours over lights and samples must stay finite in f32.
pub(super) const MAX_COLOUR: f64 = 1e6;

/// The spot cutoff, in degrees, of a spot without a cone: a scene file's default, and
/// OpenGL's.
const NO_CONE: f64 = 180.0;

/// Largest `output.exposure`, in stops (beyond it, `2^exposure` leaves f32's range).
const MAX_EXPOSURE: f64 = 64.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// The light of a scene with this one `[[light]]` table.
    fn light(table: &str) -> LightDesc {
        let text =
            format!("[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[light]]\n{table}\n");
        let scene = Scene::from_str(&text, Path::new("light.toml"), &[]).unwrap();
        scene.lights[0]
    }

    #[test]
    fn each_light_type_keeps_its_own_data() {
        assert_eq!(
            light("type = \"directional\"\ndirection = [0, 0, -2]").kind,
            LightType::Directional {
                direction: [0.0, 0.0, -1.0]
            }
        );
        assert_eq!(
            light("type = \"point\"\nposition = [1, 2, 3]").kind,
            LightType::Point {
                position: [1.0, 2.0, 3.0],
                attenuation: [1.0, 0.0, 0.0]
            }
        );
        assert_eq!(
            light(
                "type = \"spot\"\nposition = [1, 2, 3]\ndirection = [0, -3, 0]\ncutoff = 30\n\
                 exponent = 4\nattenuation = [0.5, 0.25, 0]"
            )
            .kind,
            LightType::Spot {
                position: [1.0, 2.0, 3.0],
                attenuation: [0.5, 0.25, 0.0],
                direction: [0.0, -1.0, 0.0],
                cutoff: 30.0,
                exponent: 4.0,
            }
        );
    }

    /// OpenGL's spot factor is 1 for a cutoff of 180 whatever the axis and exponent: the
    /// point light at the same place, with the same attenuation.
    #[test]
    fn a_spot_without_a_cone_is_a_point_light() {
        let point = LightType::Point {
            position: [1.0, 2.0, 3.0],
            attenuation: [0.5, 0.25, 0.125],
        };
        for table in [
            "type = \"spot\"\nposition = [1, 2, 3]\ncutoff = 180\nexponent = 20\n\
             direction = [0, 1, 0]\nattenuation = [0.5, 0.25, 0.125]",
            "type = \"spot\"\nposition = [1, 2, 3]\nattenuation = [0.5, 0.25, 0.125]",
        ] {
            assert_eq!(light(table).kind, point, "{table}");
        }
    }

    /// A spot of cutoff 180 is checked like any spot before it becomes a point light.
    #[test]
    fn a_spot_without_a_cone_is_validated_as_a_spot() {
        let text = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[light]]\n\
                    type = \"spot\"\nposition = [1, 2, 3]\ncutoff = 180\nexponent = -1\n";
        let e = Scene::from_str(text, Path::new("light.toml"), &[]).unwrap_err();
        assert!(e.to_string().contains("light[0].exponent"), "{e}");
    }
}
