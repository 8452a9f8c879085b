//! Scene description and loading: the file is parsed (`file`), changed by the `--set`
//! overrides (`overrides`), validated into plain settings with every value checked and
//! every default filled in (`validate`, into the types of `desc` and `light`), and its
//! meshes are read into world-space triangles (`meshfile` picks the reader: `obj`, `gltf`,
//! `ply`, `stl`; each fills the arrays through `mesh`).

pub mod arrays;
mod coincident;
mod desc;
mod diagnose;
mod file;
mod gltf;
mod light;
mod memory;
mod mesh;
mod meshfile;
mod obj;
mod overrides;
mod ply;
mod stl;
mod validate;

pub(crate) use desc::default_material;
pub use desc::{ImageDesc, MaterialDesc, MaterialValues, OutputDesc, Scene, ShadingDesc};
use diagnose::{explain, line_column, name_override, ParseError};
pub use file::Normals;
pub use light::{LightDesc, LightType};
pub use memory::available_memory;
pub(crate) use memory::bytes_text;
use memory::MemoryBudget;
pub use meshfile::{MeshFormat, MeshInfo};
pub use overrides::Overrides;

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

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
            overrides::apply(&mut value, overrides, path)?;
            value.try_into().map_err(|e| {
                let e = ParseError::Overrides(e, overrides);
                // An error the file has without the overrides too is shown in the file.
                match parse() {
                    Err(own) if own.message() == e.message() => parse_error(own),
                    _ => parse_error(e),
                }
            })?
        };
        validate::scene(path, file).map_err(|e| name_override(e, overrides))
    }
}

/// The UTF-8 byte-order mark, which some editors write at the start of a text file.
const BOM: &[u8] = b"\xef\xbb\xbf";

/// Largest scene file read: scene files are a few kilobytes.
const MAX_SCENE_FILE: u64 = 64 << 20;
