//! The built-in suite of `raylit bench`: scenes held in the binary, so that the benchmark
//! needs no file and runs from any directory. Each is scene text (two are bundled scenes,
//! included when the binary is built) plus meshes made in code.

use std::f64::consts::TAU;
use std::path::Path;

use glam::DVec3;
use raylit::scene::Overrides;
use raylit::Scene;

use super::shared::{uv_sphere, Mesh, SPHERE80K, SPHERE_MESH};

/// One scene of the suite.
pub struct Builtin {
    /// The name of its rows (`scene` column).
    pub name: &'static str,
    /// The scene text (TOML), naming no file.
    text: fn() -> String,
    /// The meshes made in code, with the name of the `[[material]]` each one uses.
    meshes: fn() -> Vec<(Mesh, &'static str)>,
}

/// The suite, in the order of its rows.
pub const SUITE: [Builtin; 6] = [
    Builtin {
        name: "components",
        text: || include_str!("../../scenes/components.toml").to_string(),
        meshes: Vec::new,
    },
    Builtin {
        name: "lights-spot",
        text: || without_meshes(include_str!("../../scenes/lights-spot.toml")),
        meshes: || vec![(floor(), "floor")],
    },
    Builtin {
        name: "sphere-mesh",
        text: || SPHERE_MESH.to_string(),
        meshes: || vec![(uv_sphere(400, 101), "glossy")],
    },
    Builtin {
        name: "sphere80k",
        text: || SPHERE80K.to_string(),
        meshes: || vec![(uv_sphere(200, 201), "llvmpipe")],
    },
    Builtin {
        name: "torus",
        text: || TORUS.to_string(),
        meshes: || vec![(torus(1.0, 0.4, 192, 64), "brass")],
    },
    Builtin {
        name: "heightfield",
        text: || HEIGHTFIELD.to_string(),
        meshes: || vec![(heightfield(256), "ground")],
    },
];

impl Builtin {
    /// The scene with `overrides` applied to its text, and its meshes added.
    pub fn load(&self, overrides: &Overrides) -> raylit::Result<Scene> {
        let path = Path::new(self.name).with_extension("toml");
        let mut scene = Scene::from_str(&(self.text)(), &path, overrides)?;
        for (mesh, material) in (self.meshes)() {
            let material = scene
                .material_index(material)
                .expect("a built-in mesh names a material of its scene");
            mesh.add_to(&mut scene, material);
        }
        Ok(scene)
    }
}

/// `text` without its `[[mesh]]` tables (each runs from its header to the next header).
fn without_meshes(text: &str) -> String {
    let mut kept = String::new();
    let mut in_mesh = false;
    for line in text.lines() {
        let header = line.trim_start();
        if header.starts_with('[') {
            in_mesh = header.starts_with("[[mesh]]");
        }
        if !in_mesh {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    kept
}

/// `scenes/models/floor.obj` at the scale `scenes/lights-spot.toml` gives it: 30 x 30 in
/// the y = 0 plane, facing +y, two triangles in the file's order.
fn floor() -> Mesh {
    let corner = |x: f64, z: f64| DVec3::new(15.0 * x, 0.0, 15.0 * z);
    Mesh {
        positions: vec![
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        ],
        normals: vec![DVec3::Y; 4],
        faces: vec![[0, 3, 2], [0, 2, 1]],
    }
}

/// A torus about the y axis: tube centre radius `major`, tube radius `minor`, `around`
/// segments along the tube and `across` around it, `2 around across` triangles.
pub fn torus(major: f64, minor: f64, around: u32, across: u32) -> Mesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for i in 0..around {
        let u = TAU * f64::from(i) / f64::from(around);
        for j in 0..across {
            let v = TAU * f64::from(j) / f64::from(across);
            let n = DVec3::new(v.cos() * u.cos(), v.sin(), v.cos() * u.sin());
            let centre = DVec3::new(major * u.cos(), 0.0, major * u.sin());
            positions.push(centre + minor * n);
            normals.push(n);
        }
    }
    let at = |i: u32, j: u32| (i % around) * across + j % across;
    let mut faces = Vec::new();
    for i in 0..around {
        for j in 0..across {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            faces.push([a, c, b]);
            faces.push([a, d, c]);
        }
    }
    Mesh {
        positions,
        normals,
        faces,
    }
}

/// The height of [`heightfield`] at `(x, z)`: hills of a few sines, within `[-0.025, 0.325]`.
fn height(x: f64, z: f64) -> f64 {
    let hills = (2.0 * x).sin() * (1.5 * z).cos() + 0.5 * (3.0 * x + 2.0 * z).sin();
    let ripples = 0.25 * (7.0 * x - 5.0 * z).sin() * (6.0 * z).cos();
    0.15 + 0.1 * (hills + ripples)
}

/// The gradient `(dh/dx, dh/dz)` of [`height`].
fn slope(x: f64, z: f64) -> (f64, f64) {
    let dx = 2.0 * (2.0 * x).cos() * (1.5 * z).cos()
        + 1.5 * (3.0 * x + 2.0 * z).cos()
        + 1.75 * (7.0 * x - 5.0 * z).cos() * (6.0 * z).cos();
    let dz = -1.5 * (2.0 * x).sin() * (1.5 * z).sin()
        + (3.0 * x + 2.0 * z).cos()
        + 0.25
            * (-5.0 * (7.0 * x - 5.0 * z).cos() * (6.0 * z).cos()
                - 6.0 * (7.0 * x - 5.0 * z).sin() * (6.0 * z).sin());
    (0.1 * dx, 0.1 * dz)
}

/// A height field over `[-1, 1]²` in x and z with y up: `cells` x `cells` squares of two
/// triangles each, facing +y, with the surface's exact normals.
pub fn heightfield(cells: u32) -> Mesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for k in 0..=cells {
        let z = -1.0 + 2.0 * f64::from(k) / f64::from(cells);
        for i in 0..=cells {
            let x = -1.0 + 2.0 * f64::from(i) / f64::from(cells);
            positions.push(DVec3::new(x, height(x, z), z));
            let (dx, dz) = slope(x, z);
            normals.push(DVec3::new(-dx, 1.0, -dz).normalize());
        }
    }
    let at = |i: u32, k: u32| k * (cells + 1) + i;
    let mut faces = Vec::new();
    for k in 0..cells {
        for i in 0..cells {
            let (a, b, c, d) = (at(i, k), at(i + 1, k), at(i + 1, k + 1), at(i, k + 1));
            faces.push([a, c, b]);
            faces.push([a, d, c]);
        }
    }
    Mesh {
        positions,
        normals,
        faces,
    }
}

/// A torus of 24,576 triangles under two spot lights and a directional fill, Phong with
/// a viewer at infinity.
const TORUS: &str = r#"
[image]
width = 480
height = 360
background = [0.02, 0.02, 0.03, 1]

[camera]
position = [0, 2.2, 2.6]
look_at = [0, 0, 0]
fov = 45

[shading]
model = "phong"
ambient = [0.1, 0.1, 0.1]
local_viewer = false

[[light]]
type = "spot"
position = [-1.5, 2.5, 1.5]
direction = [1.5, -2.5, -1.5]
diffuse = [1, 0.8, 0.6]
specular = [1, 1, 1]
attenuation = [1, 0.1, 0]
cutoff = 35
exponent = 6

[[light]]
type = "spot"
position = [1.5, 2, -1]
direction = [-1.5, -2, 1]
diffuse = [0.5, 0.6, 1]
specular = [0.6, 0.6, 0.8]
cutoff = 50
exponent = 2

[[light]]
type = "directional"
direction = [0, -1, -0.5]
diffuse = [0.15, 0.15, 0.15]
specular = [0, 0, 0]

[[material]]
name = "brass"
ambient = [0.33, 0.22, 0.03]
diffuse = [0.78, 0.57, 0.11]
specular = [0.99, 0.94, 0.81]
shininess = 28
"#;

/// Elevation shading of a 131,072-triangle height field (`depth` mode, `terrain`
/// colormap, the range fitted to the visible hits): no light is evaluated.
const HEIGHTFIELD: &str = r#"
[image]
width = 480
height = 360
background = [0.55, 0.68, 0.85, 1]

[camera]
position = [1.9, 1.6, 2.2]
look_at = [0, 0, 0]
fov = 40

[shading]
mode = "depth"

[depth_shading]
quantity = "elevation"
axis = [0, 1, 0]
colormap = "terrain"

[[material]]
name = "ground"
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use raylit::{Precision, Renderer};

    /// Every face winds counter-clockwise seen from the side its vertex normals face, the
    /// normals are unit length, and no face is degenerate.
    #[test]
    fn generated_meshes_face_their_normals() {
        for (name, mesh) in [
            ("floor", floor()),
            ("sphere", uv_sphere(40, 11)),
            ("torus", torus(1.0, 0.4, 24, 10)),
            ("heightfield", heightfield(16)),
        ] {
            assert_eq!(mesh.positions.len(), mesh.normals.len(), "{name}");
            for n in &mesh.normals {
                assert!((n.length() - 1.0).abs() < 1e-12, "{name}: {n}");
            }
            for f in &mesh.faces {
                let [a, b, c] = f.map(|i| mesh.positions[i as usize]);
                let ng = (b - a).cross(c - a);
                assert!(ng.length() > 0.0, "{name}: {f:?} is degenerate");
                for i in f {
                    assert!(ng.dot(mesh.normals[*i as usize]) > 0.0, "{name}: {f:?}");
                }
            }
        }
    }

    /// A UV sphere's triangle count is `2 slices (stacks - 1)` and its vertices lie on the
    /// unit sphere; the torus's are `minor` from its tube's centre circle.
    #[test]
    fn generated_meshes_have_their_shape() {
        let sphere = uv_sphere(400, 101);
        assert_eq!(sphere.faces.len(), 80_000);
        assert_eq!(uv_sphere(200, 201).faces.len(), 80_000);
        assert!(sphere
            .positions
            .iter()
            .all(|p| (p.length() - 1.0).abs() < 1e-12));
        let torus = torus(1.0, 0.4, 192, 64);
        assert_eq!(torus.faces.len(), 24_576);
        for p in &torus.positions {
            let ring = (p.x * p.x + p.z * p.z).sqrt() - 1.0;
            assert!((ring.hypot(p.y) - 0.4).abs() < 1e-12, "{p}");
        }
        assert_eq!(heightfield(256).faces.len(), 131_072);
    }

    /// [`slope`] is the derivative of [`height`] (central differences).
    #[test]
    fn slope_is_the_heights_gradient() {
        let h = 1e-6;
        for (x, z) in [(0.0, 0.0), (0.3, -0.7), (-0.9, 0.45), (1.0, 1.0)] {
            let (dx, dz) = slope(x, z);
            let nx = (height(x + h, z) - height(x - h, z)) / (2.0 * h);
            let nz = (height(x, z + h) - height(x, z - h)) / (2.0 * h);
            assert!((dx - nx).abs() < 1e-7 && (dz - nz).abs() < 1e-7, "{x} {z}");
        }
    }

    /// The built-in `lights-spot` is the bundled scene: the same image bit for bit.
    #[test]
    fn builtin_lights_spot_is_the_bundled_scene() {
        let size = [
            ("image.width".to_string(), "96".to_string()),
            ("image.height".to_string(), "72".to_string()),
        ];
        let builtin = SUITE[1].load(&size).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let bundled = Scene::load_with(root.join("scenes/lights-spot.toml"), &size).unwrap();
        let render = |s: &Scene| Renderer::new(s, None, Precision::F32).render(&|_| {});
        let (a, b) = (render(&builtin), render(&bundled));
        assert_eq!(a.color, b.color);
        assert_eq!(builtin.triangles.faces.len(), 2);
    }
}
