//! PLY meshes (ASCII, binary little and big endian), read by ply-rs-bw: the `vertex`
//! element's positions, normals, colours and texture coordinates, the `face` element's
//! polygons (fan-triangulated); other elements are read past.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Encoding, Header, Property, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};

use super::mesh::{fan, reserve, scene_bytes, MeshArrays, MeshLoad};
use super::meshfile::{Placement, Summary};
use super::{default_material, MemoryBudget, Scene};
use crate::texture::srgb_to_linear;

/// The vertex properties read, by name: position, normal, colour, texture coordinates.
const POSITION: [&str; 3] = ["x", "y", "z"];
const NORMAL: [&str; 3] = ["nx", "ny", "nz"];
const COLOR: [&str; 3] = ["red", "green", "blue"];
const UV_NAMES: [[&str; 2]; 3] = [["s", "t"], ["u", "v"], ["texture_u", "texture_v"]];

/// Appends the faces of the PLY file at `path` to `scene`; its vertex colours (display
/// values, sRGB) are decoded to linear.
pub(super) fn load(
    scene: &mut Scene,
    path: &Path,
    placement: Placement,
    budget: &MemoryBudget,
) -> Result<Summary, String> {
    let file = File::open(path).map_err(|e| e.to_string())?;
    let mut reader = Reader::new(BufReader::with_capacity(1 << 16, file));
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| format!("not a valid PLY header: {}", one_line(&e)))?;
    let layout = Layout::of(&header)?;
    let vertex_count = header.elements.get("vertex").map_or(0, |e| e.count) as u64;
    let face_count = header.elements.get("face").map_or(0, |e| e.count) as u64;
    // The parsed vertices and faces, then raylit's copy (at least a triangle a face).
    reserve(
        budget,
        (std::mem::size_of::<Vertex>() as u64 + 40).saturating_mul(vertex_count)
            + (std::mem::size_of::<Polygon>() as u64 + 12).saturating_mul(face_count)
            + scene_bytes(vertex_count, face_count),
    )?;
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for (name, element) in &header.elements {
        let read = |e: ply_rs_bw::parser::ParseError| {
            format!(
                "element `{name}` ({} declared): {}",
                element.count,
                one_line(&e)
            )
        };
        match name.as_str() {
            "vertex" => {
                vertices = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(read)?
            }
            "face" => {
                faces = Parser::<Polygon>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(read)?
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(read)?;
            }
        }
    }
    let mut positions = Vec::with_capacity(3 * vertices.len());
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut colors = Vec::new();
    for v in &vertices {
        positions.extend_from_slice(&v.position);
        if layout.normals {
            normals.extend_from_slice(&v.normal);
        }
        if layout.uvs.is_some() {
            uvs.extend_from_slice(&v.uv);
        }
        if layout.colors {
            colors.extend(v.color.map(srgb_to_linear));
        }
    }
    drop(vertices);
    let count = positions.len() / 3;
    let mut indices = Vec::with_capacity(3 * faces.len());
    for (i, f) in faces.iter().enumerate() {
        if let Some(&bad) = f.indices.iter().find(|&&k| k < 0 || k as usize >= count) {
            return Err(format!(
                "element `face` {i}: vertex index {bad}, but the file has {count} vertices \
                 (0..={})",
                count as i64 - 1
            ));
        }
        let polygon: Vec<u32> = f.indices.iter().map(|&k| k as u32).collect();
        fan(&polygon, &mut indices);
    }
    let short = faces.iter().filter(|f| f.indices.len() < 3).count();
    drop(faces);
    if short > 0 {
        scene.warnings.push(format!(
            "{}: {short} faces of fewer than three vertices; they are left out",
            path.display()
        ));
    }
    let material = match placement.material {
        Some(m) => m,
        None => default_material(&mut scene.materials),
    };
    let part = MeshArrays {
        normals: &normals,
        uvs: &uvs,
        colors: &colors,
        ..MeshArrays::new(&positions, &indices)
    };
    let mut load = MeshLoad::start(scene);
    load.add(
        scene,
        &part,
        placement.transform,
        placement.normals,
        material,
    )?;
    load.finish(scene, path);
    let encoding = match header.encoding {
        Encoding::Ascii => "ASCII",
        Encoding::BinaryLittleEndian => "binary little endian",
        Encoding::BinaryBigEndian => "binary big endian",
    };
    Ok(Summary {
        objects: (header.elements.values())
            .map(|e| format!("{} {} ({encoding})", e.count, e.name))
            .collect(),
        geometry_faces: Vec::new(),
        materials: Vec::new(),
        lights: 0,
    })
}

/// A ply-rs-bw error on one line: its line number and first line, and the text of the
/// line it could not parse (which its message quotes on a line of its own).
fn one_line(e: &ply_rs_bw::parser::ParseError) -> String {
    let text = e.to_string();
    let mut lines = text.lines();
    let first = lines.next().unwrap_or_default().trim_end_matches('.');
    let quoted = lines.find_map(|l| l.trim().strip_prefix("String: '"));
    match quoted {
        Some(q) => format!("{first}: `{}`", q.trim_end_matches('\'').trim()),
        None => first.to_string(),
    }
}

/// Which of the vertex properties raylit reads the file has, checked against the types
/// the contract allows.
struct Layout {
    normals: bool,
    colors: bool,
    /// The texture coordinate pair's names.
    uvs: Option<[&'static str; 2]>,
}

impl Layout {
    fn of(header: &Header) -> Result<Layout, String> {
        let Some(vertex) = header.elements.get("vertex") else {
            return Err("the file has no `vertex` element".into());
        };
        let has = |name: &str| vertex.properties.contains_key(name);
        let scalar = |name: &str, allowed: &[ScalarType], what: &str| -> Result<(), String> {
            match vertex.properties.get(name).map(|p| &p.data_type) {
                Some(PropertyType::Scalar(t)) if allowed.contains(t) => Ok(()),
                Some(t) => Err(format!(
                    "element `vertex` property `{name}` is {t:?}; raylit reads {what}"
                )),
                None => Ok(()),
            }
        };
        const REAL: [ScalarType; 2] = [ScalarType::Float, ScalarType::Double];
        for name in POSITION {
            if !has(name) {
                return Err(format!("element `vertex` has no property `{name}`"));
            }
            scalar(name, &REAL, "float or double")?;
        }
        for name in NORMAL.iter().chain(UV_NAMES.iter().flatten()) {
            scalar(name, &REAL, "float or double")?;
        }
        for name in COLOR.iter().chain(&["alpha"]) {
            scalar(
                name,
                &[ScalarType::UChar, ScalarType::Float, ScalarType::Double],
                "uchar (0..255) or float (0..1)",
            )?;
        }
        if let Some(face) = header.elements.get("face") {
            if !face.properties.keys().any(|n| is_index_list(n)) {
                return Err(
                    "element `face` has no `vertex_indices` (or `vertex_index`) list".into(),
                );
            }
            for (name, p) in &face.properties {
                if let PropertyType::List(_, item) = &p.data_type {
                    if is_index_list(name) && matches!(item, ScalarType::Float | ScalarType::Double)
                    {
                        return Err(format!(
                            "element `face` property `{name}` is a list of {item:?}; \
                             vertex indices are integers"
                        ));
                    }
                }
            }
        }
        Ok(Layout {
            normals: NORMAL.iter().all(|n| has(n)),
            colors: COLOR.iter().all(|n| has(n)),
            uvs: UV_NAMES
                .into_iter()
                .find(|pair| pair.iter().all(|n| has(n))),
        })
    }
}

fn is_index_list(name: &str) -> bool {
    name == "vertex_indices" || name == "vertex_index"
}

/// One `vertex` as read: what it lacks stays 0 (colour: 1).
#[derive(Clone, Copy, Debug)]
struct Vertex {
    position: [f64; 3],
    normal: [f32; 3],
    /// Display values, 0..1.
    color: [f32; 3],
    uv: [f32; 2],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex {
            position: [0.0; 3],
            normal: [0.0; 3],
            color: [1.0; 3],
            uv: [0.0; 2],
        }
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let real = match property {
            Property::Float(x) => x as f64,
            Property::Double(x) => x,
            Property::UChar(x) => x as f64 / 255.0,
            _ => return PropertyAccessResult::Ignored,
        };
        if let Some(k) = POSITION.iter().position(|&n| n == name) {
            self.position[k] = real;
        } else if let Some(k) = NORMAL.iter().position(|&n| n == name) {
            self.normal[k] = real as f32;
        } else if let Some(k) = COLOR.iter().position(|&n| n == name) {
            self.color[k] = real as f32;
        } else if let Some(k) = UV_NAMES
            .iter()
            .find_map(|pair| pair.iter().position(|&n| n == name))
        {
            self.uv[k] = real as f32;
        }
        PropertyAccessResult::Set
    }
}

/// One `face`: its vertex indices (any integer type, widened).
#[derive(Clone, Debug, Default)]
struct Polygon {
    indices: Vec<i64>,
}

impl PropertyAccess for Polygon {
    fn new() -> Self {
        Polygon::default()
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if !is_index_list(name) {
            return PropertyAccessResult::Ignored;
        }
        self.indices = match property {
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return PropertyAccessResult::UnsupportedType,
        };
        PropertyAccessResult::Set
    }
}

/// An element raylit does not read (its values are parsed and dropped).
#[derive(Clone, Copy, Debug)]
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}
