//! Scenes described in Rust and written out as raylit's TOML, OBJ, MTL and PNG files.

use glam::{DMat3, DVec3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub fn v3(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

pub fn grey(c: f64) -> DVec3 {
    DVec3::splat(c)
}

fn toml_num(x: f64) -> String {
    format!("{x:?}")
}

fn toml_vec(v: DVec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn toml_rgba(v: DVec3, a: f64) -> String {
    format!("[{:?}, {:?}, {:?}, {:?}]", v.x, v.y, v.z, a)
}

#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub ambient: DVec3,
    pub diffuse: DVec3,
    /// The alpha of the diffuse colour: the pixel's alpha.
    pub alpha: f64,
    pub specular: DVec3,
    pub emission: DVec3,
    pub shininess: f64,
    pub back: Option<MaterialPatch>,
}

/// The keys given in `back = { ... }`; the others inherit the front material's values.
#[derive(Clone, Debug, Default)]
pub struct MaterialPatch {
    pub ambient: Option<DVec3>,
    pub diffuse: Option<DVec3>,
    pub alpha: Option<f64>,
    pub specular: Option<DVec3>,
    pub emission: Option<DVec3>,
    pub shininess: Option<f64>,
}

impl Material {
    /// OpenGL's default material.
    pub fn new(name: &str) -> Material {
        Material {
            name: name.to_string(),
            ambient: grey(0.2),
            diffuse: grey(0.8),
            alpha: 1.0,
            specular: grey(0.0),
            emission: grey(0.0),
            shininess: 0.0,
            back: None,
        }
    }

    /// The material a back-facing hit uses with `two_sided = true`.
    pub fn back_material(&self) -> Material {
        let Some(p) = &self.back else {
            return self.clone();
        };
        Material {
            name: self.name.clone(),
            ambient: p.ambient.unwrap_or(self.ambient),
            diffuse: p.diffuse.unwrap_or(self.diffuse),
            alpha: p.alpha.unwrap_or(self.alpha),
            specular: p.specular.unwrap_or(self.specular),
            emission: p.emission.unwrap_or(self.emission),
            shininess: p.shininess.unwrap_or(self.shininess),
            back: None,
        }
    }

    fn to_toml(&self) -> String {
        let mut s = format!(
            "[[material]]\nname = {:?}\nambient = {}\ndiffuse = {}\nspecular = {}\nemission = {}\nshininess = {}\n",
            self.name,
            toml_vec(self.ambient),
            toml_rgba(self.diffuse, self.alpha),
            toml_vec(self.specular),
            toml_vec(self.emission),
            toml_num(self.shininess)
        );
        if let Some(p) = &self.back {
            let mut keys = Vec::new();
            if let Some(c) = p.ambient {
                keys.push(format!("ambient = {}", toml_vec(c)));
            }
            if p.diffuse.is_some() || p.alpha.is_some() {
                // Always four components, so that the alpha is never left to a default.
                let d = p.diffuse.unwrap_or(self.diffuse);
                keys.push(format!(
                    "diffuse = {}",
                    toml_rgba(d, p.alpha.unwrap_or(self.alpha))
                ));
            }
            if let Some(c) = p.specular {
                keys.push(format!("specular = {}", toml_vec(c)));
            }
            if let Some(c) = p.emission {
                keys.push(format!("emission = {}", toml_vec(c)));
            }
            if let Some(n) = p.shininess {
                keys.push(format!("shininess = {}", toml_num(n)));
            }
            writeln!(s, "back = {{ {} }}", keys.join(", ")).unwrap();
        }
        s
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Directional,
    Point,
    Spot,
}

#[derive(Clone, Debug)]
pub struct Light {
    pub kind: LightKind,
    pub enabled: bool,
    pub position: DVec3,
    /// Directional: the way the light travels. Spot: the cone axis.
    pub direction: DVec3,
    pub ambient: DVec3,
    pub diffuse: DVec3,
    pub specular: DVec3,
    /// kc, kl, kq
    pub attenuation: [f64; 3],
    pub cutoff: f64,
    pub exponent: f64,
}

impl Light {
    fn new(kind: LightKind, position: DVec3, direction: DVec3) -> Light {
        Light {
            kind,
            enabled: true,
            position,
            direction,
            ambient: grey(0.0),
            diffuse: grey(1.0),
            specular: grey(1.0),
            attenuation: [1.0, 0.0, 0.0],
            cutoff: 180.0,
            exponent: 0.0,
        }
    }

    pub fn directional(direction: DVec3) -> Light {
        Light::new(LightKind::Directional, DVec3::ZERO, direction)
    }

    pub fn point(position: DVec3) -> Light {
        Light::new(LightKind::Point, position, DVec3::ZERO)
    }

    pub fn spot(position: DVec3, direction: DVec3, cutoff: f64, exponent: f64) -> Light {
        Light {
            cutoff,
            exponent,
            ..Light::new(LightKind::Spot, position, direction)
        }
    }

    fn to_toml(&self) -> String {
        let kind = match self.kind {
            LightKind::Directional => "directional",
            LightKind::Point => "point",
            LightKind::Spot => "spot",
        };
        let mut s = format!(
            "[[light]]\ntype = \"{kind}\"\nenabled = {}\nambient = {}\ndiffuse = {}\nspecular = {}\n",
            self.enabled,
            toml_vec(self.ambient),
            toml_vec(self.diffuse),
            toml_vec(self.specular)
        );
        if self.kind != LightKind::Point {
            writeln!(s, "direction = {}", toml_vec(self.direction)).unwrap();
        }
        if self.kind != LightKind::Directional {
            let [kc, kl, kq] = self.attenuation;
            writeln!(s, "position = {}", toml_vec(self.position)).unwrap();
            writeln!(s, "attenuation = {}", toml_vec(v3(kc, kl, kq))).unwrap();
        }
        if self.kind == LightKind::Spot {
            writeln!(s, "cutoff = {}", toml_num(self.cutoff)).unwrap();
            writeln!(s, "exponent = {}", toml_num(self.exponent)).unwrap();
        }
        s
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Model {
    Phong,
    Blinn,
}

#[derive(Clone, Debug)]
pub struct Shading {
    pub model: Model,
    /// Global ambient a_cs (its alpha is written as 1).
    pub ambient: DVec3,
    pub local_viewer: bool,
    pub two_sided: bool,
    pub separate_specular: bool,
}

impl Shading {
    fn to_toml(&self) -> String {
        let model = match self.model {
            Model::Phong => "phong",
            Model::Blinn => "blinn",
        };
        format!(
            "[shading]\nmode = \"lit\"\nmodel = \"{model}\"\nambient = {}\nlocal_viewer = {}\ntwo_sided = {}\nseparate_specular = {}\n",
            toml_rgba(self.ambient, 1.0),
            self.local_viewer,
            self.two_sided,
            self.separate_specular
        )
    }
}

#[derive(Clone, Copy, Debug)]
pub enum Projection {
    Perspective { fov: f64 },
    Orthographic { height: f64 },
}

#[derive(Clone, Debug)]
pub struct Camera {
    pub projection: Projection,
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
}

impl Camera {
    pub fn perspective(position: DVec3, look_at: DVec3, fov: f64) -> Camera {
        Camera {
            projection: Projection::Perspective { fov },
            position,
            look_at,
            up: v3(0.0, 1.0, 0.0),
        }
    }

    pub fn orthographic(position: DVec3, look_at: DVec3, height: f64) -> Camera {
        Camera {
            projection: Projection::Orthographic { height },
            position,
            look_at,
            up: v3(0.0, 1.0, 0.0),
        }
    }

    /// f, r, u of the camera convention.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let f = (self.look_at - self.position).normalize();
        let r = f.cross(self.up).normalize();
        let u = r.cross(f);
        (f, r, u)
    }

    pub fn forward(&self) -> DVec3 {
        self.basis().0
    }

    /// The ray through image position (px, py) in pixels (pixel centres at i + 0.5).
    pub fn ray(&self, width: usize, height: usize, px: f64, py: f64) -> (DVec3, DVec3) {
        let (f, r, u) = self.basis();
        let aspect = width as f64 / height as f64;
        let x = 2.0 * px / width as f64 - 1.0;
        let y = 1.0 - 2.0 * py / height as f64;
        match self.projection {
            Projection::Perspective { fov } => {
                let t = (fov.to_radians() / 2.0).tan();
                (
                    self.position,
                    (f + x * t * aspect * r + y * t * u).normalize(),
                )
            }
            Projection::Orthographic { height } => {
                let hh = height / 2.0;
                (self.position + x * hh * aspect * r + y * hh * u, f)
            }
        }
    }

    /// V: towards the eye for a local viewer with a perspective camera, else -f.
    pub fn viewer(&self, point: DVec3, local_viewer: bool) -> DVec3 {
        match self.projection {
            Projection::Perspective { .. } if local_viewer => (self.position - point).normalize(),
            _ => -self.forward(),
        }
    }

    /// Planar depth: the absolute distance along the view axis.
    pub fn planar_depth(&self, point: DVec3) -> f64 {
        (point - self.position).dot(self.forward()).abs()
    }

    fn to_toml(&self) -> String {
        let projection = match self.projection {
            Projection::Perspective { fov } => {
                format!("type = \"perspective\"\nfov = {}\n", toml_num(fov))
            }
            Projection::Orthographic { height } => {
                format!("type = \"orthographic\"\nheight = {}\n", toml_num(height))
            }
        };
        format!(
            "[camera]\n{projection}position = {}\nlook_at = {}\nup = {}\n",
            toml_vec(self.position),
            toml_vec(self.look_at),
            toml_vec(self.up)
        )
    }
}

#[derive(Clone, Copy, Debug)]
pub enum FogMode {
    Linear { start: f64, end: f64 },
    Exp { density: f64 },
    Exp2 { density: f64 },
}

#[derive(Clone, Debug)]
pub struct DepthCue {
    pub mode: FogMode,
    pub color: DVec3,
    pub radial: bool,
}

impl DepthCue {
    /// The depth-cued colour of `rgb` at `point` (alpha is unchanged).
    pub fn apply(&self, camera: &Camera, point: DVec3, rgb: DVec3) -> DVec3 {
        let z = if self.radial {
            (point - camera.position).length()
        } else {
            camera.planar_depth(point)
        };
        let g = match self.mode {
            FogMode::Linear { start, end } => (end - z) / (end - start),
            FogMode::Exp { density } => (-density * z).exp(),
            FogMode::Exp2 { density } => (-(density * z).powi(2)).exp(),
        }
        .clamp(0.0, 1.0);
        g * rgb + (1.0 - g) * self.color
    }

    fn to_toml(&self) -> String {
        let mode = match self.mode {
            FogMode::Linear { start, end } => format!(
                "mode = \"linear\"\nstart = {}\nend = {}\n",
                toml_num(start),
                toml_num(end)
            ),
            FogMode::Exp { density } => {
                format!("mode = \"exp\"\ndensity = {}\n", toml_num(density))
            }
            FogMode::Exp2 { density } => {
                format!("mode = \"exp2\"\ndensity = {}\n", toml_num(density))
            }
        };
        let distance = if self.radial { "radial" } else { "planar" };
        format!(
            "[depth_cue]\n{mode}color = {}\ndistance = \"{distance}\"\n",
            toml_vec(self.color)
        )
    }
}

#[derive(Clone, Debug)]
pub struct Sphere {
    pub center: DVec3,
    pub radius: f64,
    pub material: String,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Normals {
    Auto,
    Smooth,
    Flat,
}

/// A material of the mesh's MTL file.
#[derive(Clone, Debug)]
pub struct Mtl {
    pub material: Material,
    pub texture: Option<image::RgbaImage>,
    /// `map_Kd -s su sv -o ou ov`: the texture read at `uv * s + o`.
    pub uv_transform: Option<[[f64; 2]; 2]>,
}

#[derive(Clone, Debug)]
pub struct Mesh {
    pub positions: Vec<DVec3>,
    /// Vertex colours (`v x y z r g b`), empty for none.
    pub colors: Vec<DVec3>,
    /// File normals (`vn`), empty for none; indexed like the positions.
    pub normals: Vec<DVec3>,
    /// Texture coordinates (`vt`), empty for none; indexed like the positions.
    pub uvs: Vec<[f64; 2]>,
    /// Counter-clockwise triangles (front side), 0-based indices.
    pub faces: Vec<[usize; 3]>,
    /// The scene material overriding the MTL's.
    pub material: Option<String>,
    pub mtl: Option<Mtl>,
    pub normal_mode: Normals,
    pub translate: DVec3,
    /// Degrees about x, then y, then z.
    pub rotate: DVec3,
    pub scale: DVec3,
}

impl Mesh {
    pub fn new(positions: Vec<DVec3>, faces: Vec<[usize; 3]>, material: &str) -> Mesh {
        Mesh {
            positions,
            colors: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            faces,
            material: Some(material.to_string()),
            mtl: None,
            normal_mode: Normals::Auto,
            translate: DVec3::ZERO,
            rotate: DVec3::ZERO,
            scale: DVec3::ONE,
        }
    }

    /// Two triangles (0, 1, 2) and (0, 2, 3); front side where the corners run
    /// counter-clockwise.
    pub fn quad(corners: [DVec3; 4], material: &str) -> Mesh {
        Mesh::new(corners.to_vec(), vec![[0, 1, 2], [0, 2, 3]], material)
    }

    /// The regular octahedron with vertices at the unit axis points, faces outward.
    pub fn octahedron(material: &str) -> Mesh {
        let positions = vec![
            v3(1.0, 0.0, 0.0),
            v3(-1.0, 0.0, 0.0),
            v3(0.0, 1.0, 0.0),
            v3(0.0, -1.0, 0.0),
            v3(0.0, 0.0, 1.0),
            v3(0.0, 0.0, -1.0),
        ];
        let (px, nx, py, ny, pz, nz) = (0, 1, 2, 3, 4, 5);
        let faces = vec![
            [px, py, pz],
            [py, nx, pz],
            [nx, ny, pz],
            [ny, px, pz],
            [py, px, nz],
            [nx, py, nz],
            [ny, nx, nz],
            [px, ny, nz],
        ];
        Mesh::new(positions, faces, material)
    }

    pub fn rotation(&self) -> DMat3 {
        let r = self.rotate;
        DMat3::from_rotation_z(r.z.to_radians())
            * DMat3::from_rotation_y(r.y.to_radians())
            * DMat3::from_rotation_x(r.x.to_radians())
    }

    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.translate + self.rotation() * (self.scale * p)
    }

    /// Through the inverse transpose of R·S, which is R·S⁻¹, then normalised.
    pub fn transform_normal(&self, n: DVec3) -> DVec3 {
        (self.rotation() * (n / self.scale)).normalize()
    }

    fn obj_text(&self, mtllib: Option<&str>) -> String {
        let mut s = String::new();
        if let (Some(file), Some(mtl)) = (mtllib, &self.mtl) {
            writeln!(s, "mtllib {file}\nusemtl {}", mtl.material.name).unwrap();
        }
        for (k, p) in self.positions.iter().enumerate() {
            write!(s, "v {:?} {:?} {:?}", p.x, p.y, p.z).unwrap();
            if let Some(c) = self.colors.get(k) {
                write!(s, " {:?} {:?} {:?}", c.x, c.y, c.z).unwrap();
            }
            s.push('\n');
        }
        for [u, v] in &self.uvs {
            writeln!(s, "vt {u:?} {v:?}").unwrap();
        }
        for n in &self.normals {
            writeln!(s, "vn {:?} {:?} {:?}", n.x, n.y, n.z).unwrap();
        }
        for face in &self.faces {
            s.push('f');
            for &k in face {
                let k = k + 1;
                match (self.uvs.is_empty(), self.normals.is_empty()) {
                    (true, true) => write!(s, " {k}"),
                    (false, true) => write!(s, " {k}/{k}"),
                    (true, false) => write!(s, " {k}//{k}"),
                    (false, false) => write!(s, " {k}/{k}/{k}"),
                }
                .unwrap();
            }
            s.push('\n');
        }
        s
    }

    fn to_toml(&self, file: &str) -> String {
        let normals = match self.normal_mode {
            Normals::Auto => "auto",
            Normals::Smooth => "smooth",
            Normals::Flat => "flat",
        };
        let mut s = format!(
            "[[mesh]]\nfile = {file:?}\nnormals = \"{normals}\"\ntranslate = {}\nrotate = {}\nscale = {}\n",
            toml_vec(self.translate),
            toml_vec(self.rotate),
            toml_vec(self.scale)
        );
        if let Some(m) = &self.material {
            writeln!(s, "material = {m:?}").unwrap();
        }
        s
    }
}

fn mtl_text(mtl: &Mtl, texture_file: &str) -> String {
    let m = &mtl.material;
    let c = |v: DVec3| format!("{:?} {:?} {:?}", v.x, v.y, v.z);
    let mut s = format!(
        "newmtl {}\nKa {}\nKd {}\nKs {}\nKe {}\nNs {:?}\nd {:?}\n",
        m.name,
        c(m.ambient),
        c(m.diffuse),
        c(m.specular),
        c(m.emission),
        m.shininess,
        m.alpha
    );
    match (&mtl.texture, mtl.uv_transform) {
        (None, _) => {}
        (Some(_), None) => writeln!(s, "map_Kd {texture_file}").unwrap(),
        (Some(_), Some([[su, sv], [ou, ov]])) => writeln!(
            s,
            "map_Kd -s {su:?} {sv:?} 1 -o {ou:?} {ov:?} {texture_file}"
        )
        .unwrap(),
    }
    s
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub width: usize,
    pub height: usize,
    pub background: [f64; 4],
    pub camera: Camera,
    pub shading: Shading,
    pub lights: Vec<Light>,
    pub materials: Vec<Material>,
    pub spheres: Vec<Sphere>,
    pub meshes: Vec<Mesh>,
    pub depth_cue: Option<DepthCue>,
    /// Appended verbatim to the TOML (e.g. an `[output]` section).
    pub extra_toml: String,
}

impl Scene {
    pub fn new(width: usize, height: usize, camera: Camera) -> Scene {
        Scene {
            width,
            height,
            background: [0.0; 4],
            camera,
            shading: Shading {
                model: Model::Phong,
                ambient: grey(0.2),
                local_viewer: true,
                two_sided: false,
                separate_specular: false,
            },
            lights: Vec::new(),
            materials: Vec::new(),
            spheres: Vec::new(),
            meshes: Vec::new(),
            depth_cue: None,
            extra_toml: String::new(),
        }
    }

    pub fn material(&self, name: &str) -> &Material {
        self.materials
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("test scene has no material {name:?}"))
    }

    pub fn sphere(&mut self, center: DVec3, radius: f64, material: &str) {
        self.spheres.push(Sphere {
            center,
            radius,
            material: material.to_string(),
        });
    }

    pub fn to_toml(&self) -> String {
        let [r, g, b, a] = self.background;
        let mut s = format!(
            "[image]\nwidth = {}\nheight = {}\nsamples = 1\nbackground = {}\n\n{}\n{}\n",
            self.width,
            self.height,
            toml_rgba(v3(r, g, b), a),
            self.camera.to_toml(),
            self.shading.to_toml()
        );
        for light in &self.lights {
            writeln!(s, "{}", light.to_toml()).unwrap();
        }
        for m in &self.materials {
            writeln!(s, "{}", m.to_toml()).unwrap();
        }
        for sp in &self.spheres {
            writeln!(
                s,
                "[[sphere]]\ncenter = {}\nradius = {}\nmaterial = {:?}\n",
                toml_vec(sp.center),
                toml_num(sp.radius),
                sp.material
            )
            .unwrap();
        }
        for (k, mesh) in self.meshes.iter().enumerate() {
            writeln!(s, "{}", mesh.to_toml(&format!("models/mesh{k}.obj"))).unwrap();
        }
        if let Some(cue) = &self.depth_cue {
            writeln!(s, "{}", cue.to_toml()).unwrap();
        }
        s.push_str(&self.extra_toml);
        s
    }

    /// Writes `scene.toml` and the meshes' OBJ, MTL and texture files into `dir`.
    /// The meshes go to `models/` and their textures to `models/textures/`, so that
    /// relative paths are exercised.
    pub fn write(&self, dir: &Path) -> PathBuf {
        self.write_as(dir, "scene.toml")
    }

    pub fn write_as(&self, dir: &Path, file_name: &str) -> PathBuf {
        if !self.meshes.is_empty() {
            std::fs::create_dir_all(dir.join("models/textures")).unwrap();
        }
        for (k, mesh) in self.meshes.iter().enumerate() {
            let mtl_file = format!("mesh{k}.mtl");
            let texture_file = format!("textures/tex{k}.png");
            if let Some(mtl) = &mesh.mtl {
                std::fs::write(
                    dir.join("models").join(&mtl_file),
                    mtl_text(mtl, &texture_file),
                )
                .unwrap();
                if let Some(texture) = &mtl.texture {
                    texture
                        .save(dir.join("models").join(&texture_file))
                        .unwrap();
                }
            }
            let obj = mesh.obj_text(Some(&mtl_file));
            std::fs::write(dir.join(format!("models/mesh{k}.obj")), obj).unwrap();
        }
        let path = dir.join(file_name);
        std::fs::write(&path, self.to_toml()).unwrap();
        path
    }
}
