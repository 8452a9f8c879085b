//! Which reader a mesh file goes to: by its content first, its extension second.

use std::io::Read;
use std::path::{Path, PathBuf};

use glam::DAffine3;

use super::{MemoryBudget, Normals, Scene};
use crate::error::{Error, Result};

/// The formats a `[[mesh]] file` may be in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (with MTL).
    Obj,
    /// glTF 2.0, JSON (`.gltf`) or binary (`.glb`).
    Gltf,
    /// PLY, ASCII or binary.
    Ply,
    /// STL, ASCII or binary.
    Stl,
}

impl MeshFormat {
    /// The format's name as people write it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Obj => "OBJ",
            MeshFormat::Gltf => "glTF",
            MeshFormat::Ply => "PLY",
            MeshFormat::Stl => "STL",
        }
    }

    /// The format a file name's extension (any case) says, if any.
    fn of_extension(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => MeshFormat::Obj,
            "gltf" | "glb" => MeshFormat::Gltf,
            "ply" => MeshFormat::Ply,
            "stl" => MeshFormat::Stl,
            _ => return None,
        })
    }

    /// The format the first bytes of a file (`head`, up to 512) and its length show, where
    /// they show one: GLB's and PLY's magic, a JSON object (glTF), an ASCII STL's `solid`,
    /// a binary STL's length (84 bytes plus 50 a facet, the count at byte 80), an OBJ
    /// statement.
    fn of_content(head: &[u8], len: u64) -> Option<MeshFormat> {
        let text = head.strip_prefix(super::BOM).unwrap_or(head);
        if head.starts_with(b"glTF") {
            return Some(MeshFormat::Gltf);
        }
        if text.starts_with(b"ply\n") || text.starts_with(b"ply\r\n") {
            return Some(MeshFormat::Ply);
        }
        if head.len() >= 84 {
            let facets = u32::from_le_bytes([head[80], head[81], head[82], head[83]]);
            if len == 84 + 50 * facets as u64 {
                return Some(MeshFormat::Stl);
            }
        }
        let trimmed = text.trim_ascii_start();
        if trimmed.starts_with(b"{") {
            return Some(MeshFormat::Gltf);
        }
        if trimmed.starts_with(b"solid") {
            return Some(MeshFormat::Stl);
        }
        // An OBJ file: its first statement (after comments and blank lines) is one of
        // OBJ's, in UTF-8 text.
        let text = std::str::from_utf8(text)
            .unwrap_or_else(|e| std::str::from_utf8(&text[..e.valid_up_to()]).unwrap_or_default());
        let mut lines = text.lines().map(str::trim).peekable();
        while lines
            .next_if(|l| l.is_empty() || l.starts_with('#'))
            .is_some()
        {}
        let keyword = lines.next()?.split_whitespace().next()?;
        const OBJ: [&str; 16] = [
            "v", "vt", "vn", "vp", "f", "l", "p", "o", "g", "s", "mtllib", "usemtl", "cstype",
            "deg", "curv", "surf",
        ];
        OBJ.contains(&keyword).then_some(MeshFormat::Obj)
    }
}

/// What `raylit info` tells of one mesh file.
#[derive(Clone, Debug)]
pub struct MeshInfo {
    /// The file, resolved.
    pub file: PathBuf,
    /// Its format.
    pub format: MeshFormat,
    /// Its objects (OBJ `o`/`g` groups, glTF meshes by node, PLY elements), by name.
    pub objects: Vec<String>,
    /// The triangles of each of its geometries in the scene, in order, one after the other
    /// from the file's first (faces coincident with earlier ones dropped): an OBJ `o`/`g`
    /// group (a tobj model), a glTF node's mesh instance, or the whole file for PLY and
    /// STL.
    pub geometry_faces: Vec<usize>,
    /// The names of the materials it added to the scene.
    pub materials: Vec<String>,
    /// How many lights it added to the scene.
    pub lights: usize,
    /// The scene's faces read from it: indices into the scene's `triangles.faces`.
    pub faces: std::ops::Range<usize>,
}

/// What a reader tells of the file it read (for [`MeshInfo`]).
#[derive(Debug, Default)]
pub(super) struct Summary {
    pub objects: Vec<String>,
    /// [`MeshInfo::geometry_faces`]; empty: the whole file is one.
    pub geometry_faces: Vec<usize>,
    pub materials: Vec<String>,
    pub lights: usize,
}

/// How to place and draw one mesh file.
#[derive(Clone, Copy, Debug)]
pub(super) struct Placement {
    /// The mesh's transform to world space.
    pub transform: DAffine3,
    /// `normals`.
    pub normals: Normals,
    /// A scene material replacing the file's, when given.
    pub material: Option<u32>,
    /// Whether the file's lights (glTF `KHR_lights_punctual`) are added to the scene.
    pub lights: bool,
}

/// Reads the mesh file at `path` into `scene` with the reader its content (else its
/// extension) names; records it in `scene.meshes`.
pub(super) fn load(
    scene: &mut Scene,
    path: &Path,
    placement: Placement,
    budget: &MemoryBudget,
) -> Result<()> {
    let asset = |message: String| Error::Asset {
        path: path.to_path_buf(),
        message,
    };
    let io = |reason: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(asset("not a regular file".into()));
    }
    let mut head = Vec::with_capacity(512);
    std::fs::File::open(path)
        .and_then(|f| f.take(512).read_to_end(&mut head))
        .map_err(io)?;
    let by_content = MeshFormat::of_content(&head, meta.len());
    let by_name = MeshFormat::of_extension(path);
    let format = match (by_content, by_name) {
        (Some(c), Some(n)) if c != n => {
            return Err(asset(format!(
                "the file's content is {} but its name says {}",
                c.name(),
                n.name()
            )))
        }
        (Some(f), _) | (None, Some(f)) => f,
        (None, None) => {
            return Err(asset(
                "not a mesh file raylit reads (OBJ, glTF, GLB, PLY or STL): neither its \
                 content nor its extension is one of them"
                    .into(),
            ))
        }
    };
    let first_face = scene.triangles.faces.len();
    let mut summary = match format {
        MeshFormat::Obj => super::obj::load(
            scene,
            path,
            placement.transform,
            placement.normals,
            placement.material,
            budget,
        )?,
        MeshFormat::Gltf => super::gltf::load(scene, path, placement, budget).map_err(asset)?,
        MeshFormat::Ply => super::ply::load(scene, path, placement, budget).map_err(asset)?,
        MeshFormat::Stl => super::stl::load(scene, path, placement, budget).map_err(asset)?,
    };
    if summary.geometry_faces.is_empty() {
        summary.geometry_faces = vec![scene.triangles.faces.len() - first_face];
    }
    debug_assert_eq!(
        summary.geometry_faces.iter().sum::<usize>(),
        scene.triangles.faces.len() - first_face
    );
    scene.meshes.push(MeshInfo {
        file: path.to_path_buf(),
        format,
        objects: summary.objects,
        geometry_faces: summary.geometry_faces,
        materials: summary.materials,
        lights: summary.lights,
        faces: first_face..scene.triangles.faces.len(),
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_decides_and_the_extension_only_where_content_says_nothing() {
        let of = MeshFormat::of_content;
        assert_eq!(of(b"glTF\x02\0\0\0", 8), Some(MeshFormat::Gltf));
        assert_eq!(of(b" \n{\"asset\":{}}", 14), Some(MeshFormat::Gltf));
        assert_eq!(of(b"ply\nformat ascii 1.0\n", 21), Some(MeshFormat::Ply));
        assert_eq!(of(b"solid x\nfacet", 13), Some(MeshFormat::Stl));
        let mut stl = vec![b's'; 80];
        stl.extend_from_slice(&2u32.to_le_bytes());
        assert_eq!(of(&stl, 184), Some(MeshFormat::Stl));
        assert_eq!(of(&stl, 185), None);
        assert_eq!(of(b"# a comment\n\nv 0 0 0\n", 20), Some(MeshFormat::Obj));
        assert_eq!(of(b"mtllib a.mtl\n", 13), Some(MeshFormat::Obj));
        assert_eq!(of(b"hello world\n", 12), None);
        assert_eq!(of(b"", 0), None);
        let ext = |p: &str| MeshFormat::of_extension(Path::new(p));
        assert_eq!(ext("a/b.GLB"), Some(MeshFormat::Gltf));
        assert_eq!(ext("b.Ply"), Some(MeshFormat::Ply));
        assert_eq!(ext("b.txt"), None);
    }
}
