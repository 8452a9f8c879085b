//! The scenes both `raylit bench` (its built-in suite) and the criterion frame benches
//! (`benches/scenes`, which include this file as a module of their own) render: meshes made
//! in code and the scene text of the two 80,000-triangle spheres, one source for both.

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use raylit::geometry::{Face, NONE};
use raylit::Scene;

/// A triangle mesh in world space with one unit normal per vertex.
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Unit vertex normals, indexed like `positions`.
    pub normals: Vec<DVec3>,
    /// Indices into `positions`, counter-clockwise seen from the side the normals face.
    pub faces: Vec<[u32; 3]>,
}

impl Mesh {
    /// Appends the mesh to `scene`'s triangles with material `material`, untextured.
    pub fn add_to(self, scene: &mut Scene, material: usize) {
        let t = &mut scene.triangles;
        let p0 = u32::try_from(t.positions.len()).expect("a built-in scene is small");
        let n0 = u32::try_from(t.normals.len()).expect("a built-in scene is small");
        let material = u32::try_from(material).expect("a built-in scene is small");
        t.positions.extend(self.positions);
        t.normals.extend(self.normals);
        t.faces.extend(self.faces.iter().map(|f| Face {
            p: f.map(|i| p0 + i),
            n: f.map(|i| n0 + i),
            uv: [NONE; 3],
            colored: false,
            material,
        }));
    }
}

/// A unit sphere about the origin: `slices` around the y axis, `stacks` from pole to
/// pole, `2 slices (stacks - 1)` triangles (fans at the poles), exact normals.
pub fn uv_sphere(slices: u32, stacks: u32) -> Mesh {
    let mut positions = vec![DVec3::Y];
    for j in 1..stacks {
        let theta = PI * f64::from(j) / f64::from(stacks);
        for i in 0..slices {
            let phi = TAU * f64::from(i) / f64::from(slices);
            let s = theta.sin();
            positions.push(DVec3::new(s * phi.cos(), theta.cos(), s * phi.sin()));
        }
    }
    positions.push(-DVec3::Y);
    // The north pole is 0, ring j (1..stacks) starts at 1 + (j - 1) slices.
    let ring = |j: u32, i: u32| 1 + (j - 1) * slices + i % slices;
    let south = ring(stacks, 0);
    let mut faces = Vec::new();
    for i in 0..slices {
        faces.push([0, ring(1, i + 1), ring(1, i)]);
        for j in 1..stacks - 1 {
            faces.push([ring(j, i), ring(j + 1, i + 1), ring(j + 1, i)]);
            faces.push([ring(j, i), ring(j, i + 1), ring(j + 1, i + 1)]);
        }
        faces.push([south, ring(stacks - 1, i), ring(stacks - 1, i + 1)]);
    }
    Mesh {
        normals: positions.clone(),
        positions,
        faces,
    }
}

/// The 80,000-triangle sphere of the `ratios` bench: 3 point lights and 1 directional,
/// all with specular, Blinn. The eye distance 2.175 makes the silhouette's radius 0.625
/// frame heights.
pub const SPHERE_MESH: &str = r#"
[image]
width = 480
height = 360
background = [0.03, 0.03, 0.04, 1]

[camera]
position = [0, 0, 2.175]
look_at = [0, 0, 0]
fov = 45

[shading]
model = "blinn"
ambient = [0.08, 0.08, 0.08]

[[light]]
type = "point"
position = [3.2, 0, 2.4]
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]
attenuation = [1, 0, 0.03125]

[[light]]
type = "point"
position = [0, 3.2, 2.4]
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]
attenuation = [1, 0, 0.03125]

[[light]]
type = "point"
position = [-3.2, 0, 2.4]
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]
attenuation = [1, 0, 0.03125]

[[light]]
type = "directional"
direction = [0, 3.2, -2.4]
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]

[[material]]
name = "glossy"
ambient = [0.3, 0.15, 0.1]
diffuse = [0.7, 0.35, 0.2]
specular = [0.6, 0.6, 0.6]
shininess = 40
"#;

/// llvmpipe-bench's `sphere80k` (its mesh as `uv_sphere(200, 201)`: the same vertices and
/// triangles, exact normals; its camera, 4 point lights without falloff and Blinn-Phong
/// material, ambient 0.05 of the diffuse colour, local viewer).
pub const SPHERE80K: &str = r#"
[image]
width = 480
height = 270

[camera]
position = [0, 0, 2.2]
look_at = [0, 0, 0]
fov = 45

[shading]
model = "blinn"
local_viewer = true
ambient = [0.05, 0.05, 0.05]

[[light]]
type = "point"
position = [2, 3, 3]
diffuse = [0.6, 0.55, 0.5]
specular = [0.6, 0.55, 0.5]

[[light]]
type = "point"
position = [-3, 2, 1]
diffuse = [0.2, 0.25, 0.5]
specular = [0.2, 0.25, 0.5]

[[light]]
type = "point"
position = [1, 4, -2]
diffuse = [0.3, 0.3, 0.25]
specular = [0.3, 0.3, 0.25]

[[light]]
type = "point"
position = [-1, 1, 4]
diffuse = [0.15, 0.15, 0.15]
specular = [0.15, 0.15, 0.15]

[[material]]
name = "llvmpipe"
ambient = [0.8, 0.7, 0.6]
diffuse = [0.8, 0.7, 0.6]
specular = [0.3, 0.3, 0.3]
shininess = 32
"#;
