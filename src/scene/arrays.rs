//! Geometry given as arrays (the Python package's meshes) and scenes put together from
//! parts: validated triangles appended to a scene, one scene's geometry appended to
//! another's, and which of the faces and spheres given survive the coincident pass.

use std::ops::Range;
use std::path::Path;

use glam::{DAffine3, DMat3, DVec3, Vec2, Vec3};

use super::validate::MAX_COORD;
use super::{coincident, Scene};
use crate::error::{Error, Result};
use crate::geometry::{Face, NONE};

/// A triangle mesh as arrays, in object space; every per-vertex array has one row per
/// vertex.
#[derive(Clone, Copy, Debug)]
pub struct MeshArrays<'a> {
    /// Vertex positions.
    pub positions: &'a [[f32; 3]],
    /// Corner indices into `positions`, counter-clockwise seen from the front.
    pub faces: &'a [[i64; 3]],
    /// Vertex normals (any length but zero; normalised here), or smooth ones computed from
    /// the faces (area-weighted, as an OBJ file without `vn`).
    pub normals: Option<&'a [[f32; 3]]>,
    /// Texture coordinates (v = 0 at the image's bottom).
    pub uvs: Option<&'a [[f32; 2]]>,
    /// Linear RGB vertex colours, each component >= 0.
    pub colors: Option<&'a [[f32; 3]]>,
    /// Object to world.
    pub transform: DAffine3,
    /// Into the scene's materials.
    pub material: u32,
}

impl Scene {
    /// Appends `mesh`'s triangles after refusing anything it cannot draw: a non-finite or
    /// out-of-range number (`positions[i]`, `normals[i]`, ...), a face index outside the
    /// vertices (`faces[i]`), a per-vertex array of another length, a non-invertible
    /// transform. `what` names the mesh in errors (as a file does). Faces with no area are
    /// kept (and never hit), so indices stay those given. Returns the new faces' indices.
    pub fn append_arrays(&mut self, what: &Path, mesh: &MeshArrays) -> Result<Range<usize>> {
        let invalid = |key: String, message: String| Error::Invalid {
            path: what.to_path_buf(),
            key,
            message,
        };
        let n = mesh.positions.len();
        let t = &mesh.transform;
        if !t.matrix3.is_finite() || !t.translation.is_finite() || t.matrix3.determinant() == 0.0 {
            return Err(invalid(
                "transform".into(),
                "expected a finite, invertible matrix".into(),
            ));
        }
        if mesh.material as usize >= self.materials.len() {
            return Err(invalid("material".into(), "no such material".into()));
        }
        let rows = |name: &str, len: Option<usize>| match len {
            Some(l) if l != n => Err(invalid(
                name.into(),
                format!("{l} rows, but there are {n} vertices: expected one per vertex"),
            )),
            _ => Ok(()),
        };
        rows("normals", mesh.normals.map(<[_]>::len))?;
        rows("uvs", mesh.uvs.map(<[_]>::len))?;
        rows("colors", mesh.colors.map(<[_]>::len))?;
        let world: Vec<DVec3> = mesh
            .positions
            .iter()
            .map(|p| t.transform_point3(DVec3::from(p.map(f64::from))))
            .collect();
        for (i, (p, w)) in mesh.positions.iter().zip(&world).enumerate() {
            let bad = |what: &str| invalid(format!("positions[{i}]"), format!("{what}: {p:?}"));
            if !p.iter().all(|x| x.is_finite()) {
                return Err(bad("not finite numbers"));
            }
            if w.abs().max_element() > MAX_COORD || !w.as_vec3().is_finite() {
                return Err(bad(&format!(
                    "outside ±{MAX_COORD:e} (in f32, after the transform)"
                )));
            }
        }
        for (i, f) in mesh.faces.iter().enumerate() {
            if let Some(&k) = f.iter().find(|&&k| k < 0 || k as usize >= n) {
                return Err(invalid(
                    format!("faces[{i}]"),
                    format!("index {k} is not one of the {n} vertices (0..{n})"),
                ));
            }
        }
        let check = |name: &str, rows: &[[f32; 3]], ok: fn(f32) -> bool, want: &str| match rows
            .iter()
            .position(|r| !r.iter().all(|&x| ok(x)))
        {
            Some(i) => Err(invalid(
                format!("{name}[{i}]"),
                format!("expected {want}, got {:?}", rows[i]),
            )),
            None => Ok(()),
        };
        if let Some(normals) = mesh.normals {
            check("normals", normals, f32::is_finite, "finite numbers")?;
            if let Some(i) = normals.iter().position(|v| v == &[0.0; 3]) {
                return Err(invalid(
                    format!("normals[{i}]"),
                    "a zero normal has no direction".into(),
                ));
            }
        }
        if let Some(colors) = mesh.colors {
            check(
                "colors",
                colors,
                |x| x.is_finite() && x >= 0.0,
                "finite numbers >= 0",
            )?;
        }
        if let Some(uvs) = mesh.uvs {
            if let Some(i) = uvs.iter().position(|r| !r.iter().all(|x| x.is_finite())) {
                return Err(invalid(
                    format!("uvs[{i}]"),
                    format!("expected finite numbers, got {:?}", uvs[i]),
                ));
            }
        }
        let tris = &mut self.triangles;
        let base = tris.positions.len() as u32;
        let normal_matrix: DMat3 = t.matrix3.inverse().transpose();
        let n_base = tris.normals.len() as u32;
        let faces: Vec<[u32; 3]> = mesh.faces.iter().map(|f| f.map(|k| k as u32)).collect();
        match mesh.normals {
            Some(normals) => tris.normals.extend(
                normals
                    .iter()
                    .map(|v| (normal_matrix * DVec3::from(v.map(f64::from))).normalize_or_zero()),
            ),
            None => {
                // Area-weighted, as the OBJ loader's smooth normals.
                let mut acc = vec![DVec3::ZERO; n];
                for f in &faces {
                    let [a, b, c] = f.map(|k| world[k as usize]);
                    let area_normal = (b - a).cross(c - a);
                    for &k in f {
                        acc[k as usize] += area_normal;
                    }
                }
                tris.normals
                    .extend(acc.into_iter().map(DVec3::normalize_or_zero));
            }
        }
        tris.positions.extend(world);
        let uv_base = tris.uvs.len() as u32;
        if let Some(uvs) = mesh.uvs {
            tris.uvs.extend(uvs.iter().map(|&uv| Vec2::from(uv)));
        }
        let colored = mesh.colors.is_some();
        if let Some(colors) = mesh.colors {
            tris.colors.resize(base as usize, Vec3::ZERO);
            tris.colors.extend(colors.iter().map(|&c| Vec3::from(c)));
        }
        let textured = self.materials[mesh.material as usize].texture.is_some();
        let first = tris.faces.len();
        tris.faces.extend(faces.iter().map(|f| Face {
            p: f.map(|k| base + k),
            n: f.map(|k| n_base + k),
            uv: if mesh.uvs.is_some() && textured {
                f.map(|k| uv_base + k)
            } else {
                [NONE; 3]
            },
            colored,
            material: mesh.material,
        }));
        Ok(first..tris.faces.len())
    }

    /// Appends `other`'s triangles (transformed by `transform`), materials, textures,
    /// lights its mesh files bring (transformed too), mesh records and warnings, where
    /// `other` was loaded with the same first `shared_materials` materials,
    /// `shared_textures` textures and `shared_lights` lights as this scene (its
    /// `[[material]]`s and `[[light]]`s): those are this scene's, the rest are appended.
    /// `other`'s spheres and settings are not used. Returns the new faces' indices.
    pub fn append_scene(
        &mut self,
        other: Scene,
        shared_materials: usize,
        shared_textures: usize,
        shared_lights: usize,
        transform: DAffine3,
    ) -> Range<usize> {
        for mut l in other.lights.into_iter().skip(shared_lights) {
            let point =
                |p: &mut [f64; 3]| *p = transform.transform_point3(DVec3::from(*p)).to_array();
            let axis = |d: &mut [f64; 3]| {
                *d = transform
                    .transform_vector3(DVec3::from(*d))
                    .normalize_or(DVec3::from(*d))
                    .to_array();
            };
            match &mut l.kind {
                super::LightType::Directional { direction } => axis(direction),
                super::LightType::Point { position, .. } => point(position),
                super::LightType::Spot {
                    position,
                    direction,
                    ..
                } => {
                    point(position);
                    axis(direction);
                }
            }
            self.lights.push(l);
        }
        let face_base = self.triangles.faces.len();
        self.meshes.extend(other.meshes.into_iter().map(|mut m| {
            m.faces = m.faces.start + face_base..m.faces.end + face_base;
            m
        }));
        let material_base = self.materials.len() as u32;
        let texture_base = self.textures.len();
        let material = |m: u32| {
            if (m as usize) < shared_materials {
                m
            } else {
                material_base + m - shared_materials as u32
            }
        };
        for mut m in other.materials.into_iter().skip(shared_materials) {
            m.texture = m.texture.map(|t| {
                if t < shared_textures {
                    t
                } else {
                    texture_base + t - shared_textures
                }
            });
            self.materials.push(m);
        }
        self.textures
            .extend(other.textures.into_iter().skip(shared_textures));
        self.warnings.extend(other.warnings);
        let o = other.triangles;
        let t = &mut self.triangles;
        let (p_base, n_base, uv_base) = (
            t.positions.len() as u32,
            t.normals.len() as u32,
            t.uvs.len() as u32,
        );
        let identity = transform == DAffine3::IDENTITY;
        let normal_matrix: DMat3 = transform.matrix3.inverse().transpose();
        t.positions.extend(o.positions.iter().map(|&p| {
            if identity {
                p
            } else {
                transform.transform_point3(p)
            }
        }));
        t.normals.extend(o.normals.iter().map(|&v| {
            if identity {
                v
            } else {
                (normal_matrix * v).normalize_or_zero()
            }
        }));
        t.uvs.extend(o.uvs);
        if !o.colors.is_empty() {
            t.colors.resize(p_base as usize, Vec3::ZERO);
            t.colors.extend(o.colors);
        }
        let shift = |k: [u32; 3], base: u32| k.map(|i| if i == NONE { NONE } else { base + i });
        let first = t.faces.len();
        t.faces.extend(o.faces.iter().map(|f| Face {
            p: shift(f.p, p_base),
            n: shift(f.n, n_base),
            uv: shift(f.uv, uv_base),
            colored: f.colored,
            material: material(f.material),
        }));
        first..t.faces.len()
    }

    /// Drops the faces and spheres that coincide with earlier ones, as loading a scene file
    /// does (only the first of each is drawn), warning of them under `what`. Returns, per
    /// face and per sphere before the pass, whether it was kept.
    pub fn drop_coincident(&mut self, what: &Path) -> (Vec<bool>, Vec<bool>) {
        let faces = self.triangles.faces.clone();
        let spheres = self.spheres.clone();
        let (dropped_faces, dropped_spheres) = coincident::drop_coincident(self);
        for (n, thing) in [(dropped_faces, "faces"), (dropped_spheres, "spheres")] {
            if n > 0 {
                self.warnings.push(format!(
                    "{}: {n} {thing} coincide with earlier ones; only the first is drawn",
                    what.display()
                ));
            }
        }
        // The kept ones are a subsequence of the given ones, and a dropped one equals an
        // earlier one, never a later kept one: matched in order.
        fn kept<T: PartialEq>(given: &[T], after: &[T]) -> Vec<bool> {
            let mut keep = vec![false; given.len()];
            let mut i = 0;
            for a in after {
                while given[i] != *a {
                    i += 1;
                }
                keep[i] = true;
                i += 1;
            }
            keep
        }
        (
            kept(&faces, &self.triangles.faces),
            kept(&spheres, &self.spheres),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty() -> Scene {
        let camera = "camera = { position = [0, 0, 5], look_at = [0, 0, 0] }";
        Scene::from_str(camera, Path::new("empty.toml"), &[]).unwrap()
    }

    fn quad() -> ([[f32; 3]; 4], [[i64; 3]; 2]) {
        (
            [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            [[0, 1, 2], [0, 2, 3]],
        )
    }

    fn mesh<'a>(p: &'a [[f32; 3]], f: &'a [[i64; 3]], material: u32) -> MeshArrays<'a> {
        MeshArrays {
            positions: p,
            faces: f,
            normals: None,
            uvs: None,
            colors: None,
            transform: DAffine3::IDENTITY,
            material,
        }
    }

    fn error(scene: &mut Scene, m: &MeshArrays) -> String {
        scene
            .append_arrays(Path::new("add_mesh"), m)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn arrays_are_appended_transformed_with_smooth_normals() {
        let mut scene = empty();
        let m = crate::scene::default_material(&mut scene.materials);
        let (p, f) = quad();
        let mut arrays = mesh(&p, &f, m);
        arrays.transform = DAffine3::from_translation(DVec3::new(0.0, 0.0, 2.0))
            * DAffine3::from_rotation_x(std::f64::consts::FRAC_PI_2);
        let range = scene.append_arrays(Path::new("add_mesh"), &arrays).unwrap();
        assert_eq!(range, 0..2);
        let t = &scene.triangles;
        // (1, 1, 0) rotated a quarter turn about x is (1, 0, 1), then moved by 2 in z.
        assert!((t.positions[2] - DVec3::new(1.0, 0.0, 3.0)).length() < 1e-15);
        // The face normal +z turns to -y.
        for n in &t.normals {
            assert!((*n - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-15, "{n}");
        }
        assert_eq!(t.faces[1].p, [0, 2, 3]);
    }

    #[test]
    fn bad_arrays_are_refused_naming_the_row() {
        let mut scene = empty();
        let m = crate::scene::default_material(&mut scene.materials);
        let (mut p, f) = quad();
        let past = [[0, 1, 4]];
        assert_eq!(
            error(&mut scene, &mesh(&p, &past, m)),
            "add_mesh: faces[0]: index 4 is not one of the 4 vertices (0..4)"
        );
        p[3][1] = f32::NAN;
        assert!(error(&mut scene, &mesh(&p, &f, m))
            .starts_with("add_mesh: positions[3]: not finite numbers"));
        let (p, f) = quad();
        let normals = [[0.0, 0.0, 1.0]; 3];
        let mut arrays = mesh(&p, &f, m);
        arrays.normals = Some(&normals);
        assert_eq!(
            error(&mut scene, &arrays),
            "add_mesh: normals: 3 rows, but there are 4 vertices: expected one per vertex"
        );
        let mut arrays = mesh(&p, &f, m);
        arrays.transform = DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0));
        assert!(error(&mut scene, &arrays).contains("transform: expected a finite, invertible"));
        assert!(scene.triangles.faces.is_empty());
    }

    #[test]
    fn coincident_faces_are_reported_by_their_given_index() {
        let mut scene = empty();
        let m = crate::scene::default_material(&mut scene.materials);
        let (p, f) = quad();
        scene
            .append_arrays(Path::new("a"), &mesh(&p, &f, m))
            .unwrap();
        // The second copy's second face is the first copy's first, corners reordered.
        let g = [[3, 0, 2], [2, 0, 1]];
        scene
            .append_arrays(Path::new("b"), &mesh(&p, &g, m))
            .unwrap();
        let (faces, spheres) = scene.drop_coincident(Path::new("x"));
        assert_eq!(faces, [true, true, false, false]);
        assert!(spheres.is_empty());
        assert_eq!(scene.triangles.faces.len(), 2);
        assert_eq!(scene.warnings.len(), 1);
    }
}
