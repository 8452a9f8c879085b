//! The one mesh path every format's reader ends in: a part's arrays, in the file's
//! coordinates, transformed to world space and appended to the scene's triangles, with
//! the same normal, colour and texture coordinate rules and the same warnings for all.

use std::path::Path;

use glam::{DAffine3, DMat3, DVec3, Vec2, Vec3};

use super::{bytes_text, MemoryBudget, Normals, Scene};
use crate::geometry::{Face, NONE};

/// One part of a mesh (triangles of one material) as a reader delivers it, in the file's
/// coordinates. Flat arrays: three numbers a position, normal or colour, two a texture
/// coordinate. Empty `normals`, `uvs` or `colors`: the part has none.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MeshArrays<'a, P> {
    /// x y z per vertex (f32 or f64).
    pub positions: &'a [P],
    /// Three indices into the vertices a triangle, counter-clockwise seen from the front.
    pub indices: &'a [u32],
    /// x y z normals (any length; normalised after the transform).
    pub normals: &'a [f32],
    /// Per triangle corner, into `normals`; `None`: `indices` (one normal a vertex).
    pub normal_indices: Option<&'a [u32]>,
    /// u v texture coordinates (OBJ convention: v = 0 at the image's bottom).
    pub uvs: &'a [f32],
    /// Per triangle corner, into `uvs`; `None`: `indices`.
    pub uv_indices: Option<&'a [u32]>,
    /// Linear RGB per vertex (negative components are taken as 0).
    pub colors: &'a [f32],
}

impl<'a, P> MeshArrays<'a, P> {
    /// A part of positions and triangles only.
    pub(crate) fn new(positions: &'a [P], indices: &'a [u32]) -> Self {
        MeshArrays {
            positions,
            indices,
            normals: &[],
            normal_indices: None,
            uvs: &[],
            uv_indices: None,
            colors: &[],
        }
    }
}

/// What one file added to the scene so far: where its vertices and faces start, and the
/// counts its warnings report.
#[derive(Debug)]
pub(super) struct MeshLoad {
    first_position: usize,
    first_face: usize,
    faces: usize,
    bad_uvs: usize,
    bad_colors: usize,
}

impl MeshLoad {
    /// Starts a file's parts: what `scene` holds now is not counted.
    pub(super) fn start(scene: &Scene) -> Self {
        MeshLoad {
            first_position: scene.triangles.positions.len(),
            first_face: scene.triangles.faces.len(),
            faces: 0,
            bad_uvs: 0,
            bad_colors: 0,
        }
    }

    /// Appends one part to `scene`, transformed by `transform`, its faces of scene
    /// material `material`. `normals`: `Auto` uses the part's normals where it has them,
    /// else smooth ones. An index past its array is an error (the message names it).
    pub(super) fn add<P: Copy + Into<f64>>(
        &mut self,
        scene: &mut Scene,
        part: &MeshArrays<P>,
        transform: DAffine3,
        normals: Normals,
        material: u32,
    ) -> Result<(), String> {
        let t = &mut scene.triangles;
        let p_base = t.positions.len() as u32;
        let vertex_count = (part.positions.len() / 3) as u32;
        check_indices(part.indices, vertex_count, "vertex")?;
        t.positions.extend(part.positions.chunks_exact(3).map(|p| {
            transform.transform_point3(DVec3::new(p[0].into(), p[1].into(), p[2].into()))
        }));
        let colored = !part.colors.is_empty() && part.colors.len() == part.positions.len();
        if colored {
            t.colors.resize(p_base as usize, Vec3::ZERO);
            let bad = &mut self.bad_colors;
            t.colors.extend(part.colors.chunks_exact(3).map(|c| {
                let c = Vec3::new(c[0], c[1], c[2]);
                if c.is_finite() {
                    c.max(Vec3::ZERO)
                } else {
                    *bad += 1;
                    Vec3::ONE
                }
            }));
        }
        let tri_count = part.indices.len() / 3;
        let normal_index = part.normal_indices.unwrap_or(part.indices);
        let file_normals = !part.normals.is_empty() && normal_index.len() == part.indices.len();
        let n_base = t.normals.len() as u32;
        let normal_index: Option<&[u32]> = match normals {
            Normals::Flat => None,
            Normals::Auto if file_normals => {
                check_indices(normal_index, (part.normals.len() / 3) as u32, "normal")?;
                let normal_matrix: DMat3 = transform.matrix3.inverse().transpose();
                t.normals.extend(part.normals.chunks_exact(3).map(|n| {
                    (normal_matrix * DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64))
                        .normalize_or_zero()
                }));
                Some(normal_index)
            }
            Normals::Auto | Normals::Smooth => {
                let mut acc = vec![DVec3::ZERO; vertex_count as usize];
                for tri in part.indices.chunks_exact(3) {
                    let [a, b, c] = [0, 1, 2].map(|k| t.positions[(p_base + tri[k]) as usize]);
                    let area_normal = (b - a).cross(c - a);
                    if area_normal.is_finite() {
                        for &k in tri {
                            acc[k as usize] += area_normal;
                        }
                    }
                }
                t.normals
                    .extend(acc.into_iter().map(DVec3::normalize_or_zero));
                Some(part.indices)
            }
        };
        let uv_index = part.uv_indices.unwrap_or(part.indices);
        let uvs = !part.uvs.is_empty() && uv_index.len() == part.indices.len();
        let uv_base = t.uvs.len() as u32;
        if uvs {
            check_indices(uv_index, (part.uvs.len() / 2) as u32, "texture")?;
            let bad = &mut self.bad_uvs;
            t.uvs.extend(part.uvs.chunks_exact(2).map(|uv| {
                let uv = Vec2::new(uv[0], uv[1]);
                if uv.is_finite() {
                    uv
                } else {
                    *bad += 1;
                    Vec2::ZERO
                }
            }));
        }
        t.faces.reserve(tri_count);
        for i in 0..tri_count {
            let corner = |idx: &[u32], base: u32| [0, 1, 2].map(|k| base + idx[3 * i + k]);
            t.faces.push(Face {
                p: corner(part.indices, p_base),
                n: normal_index.map_or([NONE; 3], |idx| corner(idx, n_base)),
                uv: if uvs {
                    corner(uv_index, uv_base)
                } else {
                    [NONE; 3]
                },
                colored,
                material,
            });
        }
        self.faces += tri_count;
        Ok(())
    }

    /// Warns of what the file's parts held that is left out or replaced: no faces at all,
    /// faces without area, vertices, texture coordinates and colours that are not finite.
    pub(super) fn finish(self, scene: &mut Scene, path: &Path) {
        if self.faces == 0 {
            scene
                .warnings
                .push(format!("{}: the file has no faces", path.display()));
        }
        let bad = scene.triangles.positions[self.first_position..]
            .iter()
            .filter(|p| !p.as_vec3().is_finite())
            .count();
        let t = &scene.triangles;
        let degenerate = t.faces[self.first_face..]
            .iter()
            .filter(|f| {
                let [a, b, c] = t.corners(f);
                let n = (b - a).cross(c - a);
                a.is_finite() && b.is_finite() && c.is_finite() && n.length_squared() == 0.0
            })
            .count();
        if degenerate > 0 {
            scene.warnings.push(format!(
                "{}: {degenerate} faces have no area (repeated or collinear vertices); they are left out",
                path.display()
            ));
        }
        if bad > 0 {
            scene.warnings.push(format!(
                "{}: {bad} vertices are not finite numbers (in f32, after the mesh's transform); \
                 their faces are left out",
                path.display()
            ));
        }
        if self.bad_uvs > 0 {
            scene.warnings.push(format!(
                "{}: {} texture coordinates are not finite numbers; (0, 0) is used instead",
                path.display(),
                self.bad_uvs
            ));
        }
        if self.bad_colors > 0 {
            scene.warnings.push(format!(
                "{}: {} vertex colours are not finite numbers; white is used instead",
                path.display(),
                self.bad_colors
            ));
        }
    }
}

fn check_indices(indices: &[u32], count: u32, what: &str) -> Result<(), String> {
    match indices.iter().find(|&&i| i >= count) {
        Some(i) => Err(format!(
            "a face refers to {what} {} but the file has only {count}",
            i + 1
        )),
        None => Ok(()),
    }
}

/// About how many bytes raylit's copy of a mesh takes once loaded and rendered: its
/// vertices (positions, normals, colours, texture coordinates), faces and BVH.
pub(super) fn scene_bytes(vertices: u64, triangles: u64) -> u64 {
    100u64
        .saturating_mul(vertices)
        .saturating_add(200u64.saturating_mul(triangles))
}

/// Sets `need` bytes aside from `budget`, or says that the mesh does not fit.
pub(super) fn reserve(budget: &MemoryBudget, need: u64) -> Result<(), String> {
    let available = budget.remaining();
    if need > available {
        return Err(format!(
            "the mesh needs about {}, more than the {} of memory available",
            bytes_text(need),
            bytes_text(available)
        ));
    }
    budget.take(need);
    Ok(())
}

/// `(a, b, c)` corners of the triangles of a fan around `polygon[0]`; the polygon's
/// winding is kept.
pub(super) fn fan(polygon: &[u32], out: &mut Vec<u32>) {
    for k in 1..polygon.len().saturating_sub(1) {
        out.extend_from_slice(&[polygon[0], polygon[k], polygon[k + 1]]);
    }
}
