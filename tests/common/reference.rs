//! Ray intersection in f64 and the expected contents of every pixel.

use super::lighting::{lighting, near_light_discontinuity, sample_texture, Components};
use super::scene::{Material, Mesh, Normals, Scene};
use super::v3;
use glam::DVec3;

const T_MIN: f64 = 1e-9;

/// The nearest t > 0 where the ray meets the sphere, and whether the ray starts inside it.
pub fn intersect_sphere(o: DVec3, d: DVec3, center: DVec3, radius: f64) -> Option<(f64, bool)> {
    let oc = o - center;
    let b = oc.dot(d);
    let c = oc.dot(oc) - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    [-b - sq, -b + sq]
        .into_iter()
        .find(|&t| t > T_MIN)
        .map(|t| (t, c < 0.0))
}

/// Möller–Trumbore: t and the barycentric weights of v0, v1, v2.
pub fn intersect_triangle(o: DVec3, d: DVec3, v: &[DVec3; 3]) -> Option<(f64, [f64; 3])> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = o - v[0];
    let b1 = s.dot(p) / det;
    let q = s.cross(e1);
    let b2 = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 && t > T_MIN).then_some((t, [1.0 - b1 - b2, b1, b2]))
}

struct Triangle {
    v: [DVec3; 3],
    n: [DVec3; 3],
    colors: Option<[DVec3; 3]>,
    uvs: Option<[[f64; 2]; 3]>,
}

enum Geometry {
    Sphere { center: DVec3, radius: f64 },
    Triangles(Vec<Triangle>),
}

struct Object {
    geometry: Geometry,
    flat: bool,
    front: Material,
    back: Material,
    texture: Option<image::RgbaImage>,
    /// The texture's `uv * scale + offset` (MTL `-s`, `-o`).
    uv_transform: Option<[[f64; 2]; 2]>,
}

/// What a ray meets: object and face, where, the shading normal before any two-sided
/// reversal, and the interpolated vertex attributes.
pub struct SurfaceHit {
    pub object: usize,
    pub face: usize,
    pub point: DVec3,
    pub normal: DVec3,
    pub back_facing: bool,
    pub color: Option<DVec3>,
    pub uv: Option<[f64; 2]>,
}

/// The expected contents of one pixel (samples = 1).
#[derive(Clone, Debug)]
pub struct Expected {
    /// The hit point (zero for a miss).
    pub point: DVec3,
    pub rgba: [f64; 4],
    pub z: f64,
    pub normal: DVec3,
    pub components: Components,
}

impl Expected {
    pub fn channel(&self, name: &str) -> f64 {
        let c = &self.components;
        let rgb = |v: DVec3, ch: &str| match ch {
            "R" => v.x,
            "G" => v.y,
            "B" => v.z,
            _ => panic!("no channel {name}"),
        };
        match name.split_once('.') {
            None => match name {
                "R" => self.rgba[0],
                "G" => self.rgba[1],
                "B" => self.rgba[2],
                "A" => self.rgba[3],
                "Z" => self.z,
                _ => panic!("no channel {name}"),
            },
            Some(("N", axis)) => match axis {
                "X" => self.normal.x,
                "Y" => self.normal.y,
                "Z" => self.normal.z,
                _ => panic!("no channel {name}"),
            },
            Some(("ambient", ch)) => rgb(c.ambient, ch),
            Some(("diffuse", ch)) => rgb(c.diffuse, ch),
            Some(("specular", ch)) => rgb(c.specular, ch),
            Some(("emission", ch)) => rgb(c.emission, ch),
            _ => panic!("no channel {name}"),
        }
    }
}

pub struct Reference<'a> {
    pub scene: &'a Scene,
    objects: Vec<Object>,
}

impl<'a> Reference<'a> {
    pub fn new(scene: &'a Scene) -> Reference<'a> {
        let mut objects = Vec::new();
        for s in &scene.spheres {
            let front = scene.material(&s.material).clone();
            objects.push(Object {
                geometry: Geometry::Sphere {
                    center: s.center,
                    radius: s.radius,
                },
                flat: false,
                back: front.back_material(),
                front,
                texture: None,
                uv_transform: None,
            });
        }
        for mesh in &scene.meshes {
            let (front, texture, uv_transform) = match (&mesh.material, &mesh.mtl) {
                (Some(name), _) => (scene.material(name).clone(), None, None),
                (None, Some(mtl)) => (mtl.material.clone(), mtl.texture.clone(), mtl.uv_transform),
                (None, None) => panic!("test mesh without material"),
            };
            objects.push(Object {
                geometry: Geometry::Triangles(mesh_triangles(mesh)),
                flat: mesh.normal_mode == Normals::Flat,
                back: front.back_material(),
                front,
                texture,
                uv_transform,
            });
        }
        Reference { scene, objects }
    }

    pub fn trace(&self, o: DVec3, d: DVec3) -> Option<SurfaceHit> {
        let mut best: Option<(f64, SurfaceHit)> = None;
        for (object, obj) in self.objects.iter().enumerate() {
            match &obj.geometry {
                Geometry::Sphere { center, radius } => {
                    let Some((t, inside)) = intersect_sphere(o, d, *center, *radius) else {
                        continue;
                    };
                    if best.as_ref().is_some_and(|(bt, _)| t >= *bt) {
                        continue;
                    }
                    let point = o + t * d;
                    let hit = SurfaceHit {
                        object,
                        face: 0,
                        point,
                        normal: (point - *center) / *radius,
                        back_facing: inside,
                        color: None,
                        uv: None,
                    };
                    best = Some((t, hit));
                }
                Geometry::Triangles(tris) => {
                    for (face, tri) in tris.iter().enumerate() {
                        let Some((t, b)) = intersect_triangle(o, d, &tri.v) else {
                            continue;
                        };
                        if best.as_ref().is_some_and(|(bt, _)| t >= *bt) {
                            continue;
                        }
                        let ng = (tri.v[1] - tri.v[0]).cross(tri.v[2] - tri.v[0]);
                        let interpolated = b[0] * tri.n[0] + b[1] * tri.n[1] + b[2] * tri.n[2];
                        let normal = if interpolated.length() > 1e-12 {
                            interpolated.normalize()
                        } else {
                            ng.normalize()
                        };
                        let hit = SurfaceHit {
                            object,
                            face,
                            point: o + t * d,
                            normal,
                            back_facing: d.dot(ng) > 0.0,
                            color: tri.colors.map(|c| b[0] * c[0] + b[1] * c[1] + b[2] * c[2]),
                            uv: tri.uvs.map(|uv| {
                                std::array::from_fn(|k| {
                                    b[0] * uv[0][k] + b[1] * uv[1][k] + b[2] * uv[2][k]
                                })
                            }),
                        };
                        best = Some((t, hit));
                    }
                }
            }
        }
        best.map(|(_, hit)| hit)
    }

    /// Identifies the smooth patch a hit lies on: the object, and the face for flat meshes.
    fn patch(&self, hit: &SurfaceHit) -> (usize, usize) {
        let flat = self.objects[hit.object].flat;
        (hit.object, if flat { hit.face } else { 0 })
    }

    fn patch_at(&self, px: f64, py: f64) -> Option<(usize, usize)> {
        let s = self.scene;
        let (o, d) = s.camera.ray(s.width, s.height, px, py);
        self.trace(o, d).map(|h| self.patch(&h))
    }

    /// The expected pixel, and whether it is safe to compare: its ray and its
    /// 4-neighbours' rays meet the same patch (or all miss), and it is not near a
    /// discontinuity of the lighting.
    pub fn pixel(&self, i: usize, j: usize) -> (Expected, bool) {
        let s = self.scene;
        let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
        let (o, d) = s.camera.ray(s.width, s.height, px, py);
        let hit = self.trace(o, d);
        let patch = hit.as_ref().map(|h| self.patch(h));
        let stable = [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)]
            .iter()
            .all(|(dx, dy)| self.patch_at(px + dx, py + dy) == patch);
        match hit {
            None => {
                let expected = Expected {
                    point: DVec3::ZERO,
                    rgba: s.background,
                    z: f64::INFINITY,
                    normal: DVec3::ZERO,
                    components: Components::default(),
                };
                (expected, stable)
            }
            Some(h) => {
                let (expected, sensitive) = self.shade(&h);
                (expected, stable && !sensitive)
            }
        }
    }

    fn shade(&self, h: &SurfaceHit) -> (Expected, bool) {
        let s = self.scene;
        let obj = &self.objects[h.object];
        let reversed = s.shading.two_sided && h.back_facing;
        let (mut m, n) = if reversed {
            (obj.back.clone(), -h.normal)
        } else {
            (obj.front.clone(), h.normal)
        };
        if let Some(c) = h.color {
            m.ambient = c;
            m.diffuse = c;
        }
        let v = s.camera.viewer(h.point, s.shading.local_viewer);
        let mut c = lighting(h.point, n, v, &m, &s.lights, &s.shading);
        let mut alpha = m.alpha;
        if let (Some(image), Some([tu, tv])) = (&obj.texture, h.uv) {
            let [[su, sv], [ou, ov]] = obj.uv_transform.unwrap_or([[1.0; 2], [0.0; 2]]);
            let [r, g, b, a] = sample_texture(image, tu * su + ou, tv * sv + ov);
            let t = v3(r, g, b);
            c.emission *= t;
            c.ambient *= t;
            c.diffuse *= t;
            if !s.shading.separate_specular {
                c.specular *= t;
            }
            alpha *= a;
        }
        let mut rgb = c.sum();
        if let Some(cue) = &s.depth_cue {
            rgb = cue.apply(&s.camera, h.point, rgb);
        }
        let expected = Expected {
            point: h.point,
            rgba: [rgb.x, rgb.y, rgb.z, alpha],
            z: (h.point - s.camera.position).dot(s.camera.forward()),
            normal: n,
            components: c,
        };
        (
            expected,
            near_light_discontinuity(h.point, n, &s.lights, 1e-4),
        )
    }
}

fn mesh_triangles(mesh: &Mesh) -> Vec<Triangle> {
    let world: Vec<DVec3> = mesh
        .positions
        .iter()
        .map(|&p| mesh.transform_point(p))
        .collect();
    let face_normal = |f: &[usize; 3]| (world[f[1]] - world[f[0]]).cross(world[f[2]] - world[f[0]]);
    let mut smooth = vec![DVec3::ZERO; world.len()];
    for f in &mesh.faces {
        for &k in f {
            smooth[k] += face_normal(f);
        }
    }
    let file: Vec<DVec3> = mesh
        .normals
        .iter()
        .map(|&n| mesh.transform_normal(n))
        .collect();
    mesh.faces
        .iter()
        .filter(|f| face_normal(f).length() > 0.0)
        .map(|f| {
            let n = match mesh.normal_mode {
                Normals::Flat => [face_normal(f).normalize(); 3],
                Normals::Auto if !file.is_empty() => f.map(|k| file[k]),
                _ => f.map(|k| smooth[k].normalize()),
            };
            Triangle {
                v: f.map(|k| world[k]),
                n,
                colors: (!mesh.colors.is_empty()).then(|| f.map(|k| mesh.colors[k])),
                uvs: (!mesh.uvs.is_empty()).then(|| f.map(|k| mesh.uvs[k])),
            }
        })
        .collect()
}
