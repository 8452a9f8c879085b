//! Wavefront OBJ + MTL meshes, read by tobj, transformed to world space.
//!
//! The OBJ file is streamed to tobj through [`ObjStream`], which checks every line before
//! tobj sees it (so that a broken file is refused with its line number, never with a
//! panic inside tobj), counts what the file holds, and stops as soon as the memory the
//! mesh will need exceeds what is left ([`super::MemoryBudget`]). MTL files are small:
//! they are read whole, checked line by line the same way, and handed to tobj.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use glam::{DAffine3, Vec2};

use super::mesh::{MeshArrays, MeshLoad};
use super::meshfile::Summary;
use super::{
    bytes_text, default_material, MaterialDesc, MaterialValues, MemoryBudget, Normals, Scene, BOM,
};
use crate::error::{Error, Result};
use crate::texture::Texture;

/// Longest line accepted in an OBJ or MTL file. Real files have lines of tens of bytes; a
/// longer one means the file is not text (or not OBJ), and reading it would be unbounded.
const MAX_LINE: usize = 1 << 20;

/// Largest MTL file read (it is read whole).
const MAX_MTL: u64 = 64 << 20;

/// Appends the triangles of the OBJ file at `path` to `scene`, transformed by `transform`.
/// `material` (a scene material index) replaces the file's MTL materials when given.
/// A missing or broken MTL or texture is a warning and falls back (default material, no
/// texture); everything wrong with the OBJ file itself is an error.
pub(super) fn load(
    scene: &mut Scene,
    path: &Path,
    transform: DAffine3,
    normals: Normals,
    material: Option<u32>,
    budget: &MemoryBudget,
) -> Result<Summary> {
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
    let available = budget.remaining();
    if meta.len() > available {
        return Err(asset(format!(
            "the file is {}, more than the {} of memory available: it cannot be loaded",
            bytes_text(meta.len()),
            bytes_text(available)
        )));
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let mut stream = ObjStream::new(BufReader::with_capacity(1 << 16, file), available);
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let folder = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mtl_problems = RefCell::new(Vec::new());
    // The names each `mtllib` line's MTL defines, in file order (`None`: it is broken).
    let libraries = RefCell::new(Vec::new());
    let loaded = tobj::load_obj_buf(&mut stream, &options, |mtl| {
        let name = format!(
            "its MTL \"{}\" (resolved: {})",
            mtl.display(),
            folder.join(mtl).display()
        );
        let parsed = read_mtl(&folder, mtl)
            .map_err(|e| (e, tobj::LoadError::OpenFileFailed))
            .and_then(|text| {
                tobj::load_mtl_buf(&mut text.as_bytes()).map_err(|e| (e.to_string(), e))
            });
        libraries.borrow_mut().push(
            parsed
                .as_ref()
                .ok()
                .map(|(_, names)| names.keys().cloned().collect::<Vec<_>>()),
        );
        parsed.map_err(|(message, e)| {
            mtl_problems.borrow_mut().push(format!("{name}: {message}"));
            e
        })
    });
    if let Some(message) = stream.error.take() {
        return Err(asset(message));
    }
    let (models, mtl) = loaded.map_err(|e| asset(stream.explain(&e)))?;
    budget.take(stream.counts.bytes());
    let mtl_base = scene.materials.len() as u32;
    if material.is_none() {
        if let Ok(mtl) = mtl {
            for m in &mtl {
                let desc = mtl_material(scene, path, m);
                scene.materials.push(desc);
            }
        }
    }
    for problem in mtl_problems.into_inner() {
        let fallback = if material.is_none() {
            "its materials are drawn with the default material"
        } else {
            "the scene's material is used anyway"
        };
        scene
            .warnings
            .push(format!("{}: {problem}; {fallback}", path.display()));
    }
    if material.is_none() {
        unknown_materials(scene, path, &stream.usemtl, &libraries.into_inner());
    }
    for (lines, what) in [
        (&stream.polylines, "a polyline (`l`) is not a surface"),
        (&stream.short_faces, "a face of fewer than three vertices"),
    ] {
        if let Some(first) = lines.first() {
            let more = match lines.len() {
                1 => String::new(),
                n => format!(" (and {} more like it)", n - 1),
            };
            scene.warnings.push(format!(
                "{}: line {first}: {what}; it is left out{more}",
                path.display()
            ));
        }
    }
    let mtl_count = scene.materials.len() as u32 - mtl_base;
    let mut load = MeshLoad::start(scene);
    for model in &models {
        let m = &model.mesh;
        let face_material = match (material, m.material_id) {
            (Some(id), _) => id,
            (None, Some(id)) if (id as u32) < mtl_count => mtl_base + id as u32,
            _ => default_material(&mut scene.materials),
        };
        let part = MeshArrays {
            positions: &m.positions,
            indices: &m.indices,
            normals: &m.normals,
            normal_indices: Some(&m.normal_indices),
            uvs: &m.texcoords,
            uv_indices: Some(&m.texcoord_indices),
            colors: &m.vertex_color,
        };
        load.add(scene, &part, transform, normals, face_material)
            .map_err(&asset)?;
    }
    load.finish(scene, path);
    let summary = Summary {
        objects: models.iter().map(|m| m.name.clone()).collect(),
        geometry_faces: models.iter().map(|m| m.mesh.indices.len() / 3).collect(),
        materials: scene.materials[mtl_base as usize..]
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        lights: 0,
    };
    Ok(summary)
}

/// Warns of each material name `usemtl` gives (`ObjStream::usemtl`) that the MTL
/// files named before it (`names`, one list per `mtllib` line) do not define, once a name;
/// not where one of those files is broken (that has its own warning).
fn unknown_materials(
    scene: &mut Scene,
    path: &Path,
    usemtl: &HashMap<(String, usize), u64>,
    names: &[Option<Vec<String>>],
) {
    let mut uses: Vec<(u64, &str, usize)> = usemtl
        .iter()
        .map(|((name, before), &line)| (line, name.as_str(), *before))
        .collect();
    uses.sort_unstable();
    let mut warned: Vec<&str> = Vec::new();
    for (line, name, before) in uses {
        let libraries = &names[..before.min(names.len())];
        if libraries.iter().any(Option::is_none)
            || libraries.iter().flatten().flatten().any(|n| n == name)
            || warned.contains(&name)
        {
            continue;
        }
        warned.push(name);
        let why = if libraries.is_empty() {
            "no MTL file is named (`mtllib`) before it"
        } else {
            "its MTL defines no material of that name"
        };
        scene.warnings.push(format!(
            "{}: line {line}: `usemtl {name}`: {why}; the default material is used",
            path.display()
        ));
    }
}

/// What an OBJ file holds so far, for the memory estimate and the index checks.
#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    /// `v` lines, and those of them with a colour.
    positions: u64,
    colored: u64,
    /// `vt` lines.
    texcoords: u64,
    /// `vn` lines.
    normals: u64,
    /// `f` lines.
    faces: u64,
    /// Vertex references in `f` lines.
    corners: u64,
    /// Triangles after fan triangulation.
    triangles: u64,
}

impl Counts {
    /// About how many bytes loading and rendering the mesh takes at most: tobj's copies
    /// of the file's numbers and of its faces, then raylit's vertices, faces and BVH.
    fn bytes(&self) -> u64 {
        let vertices = self.corners.min(self.positions);
        12 * (self.positions + self.colored + self.normals)
            + 8 * self.texcoords
            + 112 * self.faces
            + 48 * self.corners
            + 100 * vertices
            + 200 * self.triangles
    }
}

/// One past the largest index of each kind (`v`, `vt`, `vn`) that a face refers to, and the
/// line where it does.
#[derive(Clone, Copy, Debug, Default)]
struct Reference {
    count: u64,
    line: u64,
}

/// The OBJ file as tobj reads it: line by line, each line checked first. A line tobj would
/// choke on (or panic on) stops the stream with `error` set to what is wrong with it; so
/// does the memory estimate passing `budget`. Polylines are blanked out (tobj would make
/// triangles of those with three points or more).
struct ObjStream<R> {
    inner: R,
    line: Vec<u8>,
    pos: usize,
    line_no: u64,
    counts: Counts,
    budget: u64,
    /// The largest reference of each kind: positions, texture coordinates, normals.
    refs: [Reference; 3],
    /// Lines of the polylines left out.
    polylines: Vec<u64>,
    /// Lines of the faces of one or two vertices left out.
    short_faces: Vec<u64>,
    /// The first line of each `usemtl` of a name after so many `mtllib` lines.
    usemtl: HashMap<(String, usize), u64>,
    /// `mtllib` lines so far.
    mtllibs: usize,
    error: Option<String>,
}

impl<R: BufRead> ObjStream<R> {
    fn new(inner: R, budget: u64) -> Self {
        ObjStream {
            inner,
            line: Vec::new(),
            pos: 0,
            line_no: 0,
            counts: Counts::default(),
            budget,
            refs: [Reference::default(); 3],
            polylines: Vec::new(),
            short_faces: Vec::new(),
            usemtl: HashMap::new(),
            mtllibs: 0,
            error: None,
        }
    }

    /// Reads the next line into `self.line` and checks it; `Ok(false)` at the end.
    fn next_line(&mut self) -> std::io::Result<bool> {
        self.line.clear();
        self.pos = 0;
        let n = (&mut self.inner)
            .take(MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut self.line)?;
        if n == 0 {
            return Ok(false);
        }
        self.line_no += 1;
        if self.line_no == 1 && self.line.starts_with(BOM) {
            self.line.drain(..BOM.len());
        }
        let checked = if self.line.len() > MAX_LINE {
            Err(format!(
                "the line is longer than {}: this is not an OBJ text file",
                bytes_text(MAX_LINE as u64)
            ))
        } else {
            self.check()
        };
        match checked {
            Ok(()) => Ok(true),
            Err(message) => {
                let message = format!("line {}: {message}", self.line_no);
                self.error = Some(message.clone());
                Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    message,
                ))
            }
        }
    }

    /// Checks `self.line` the way tobj will read it, and counts what it adds.
    fn check(&mut self) -> std::result::Result<(), String> {
        let text = match std::str::from_utf8(&self.line) {
            Ok(t) => t,
            Err(e) => {
                return Err(format!(
                    "not UTF-8 text (byte {} of the line): is this a Wavefront OBJ file?",
                    e.valid_up_to() + 1
                ))
            }
        };
        let mut words = text.split_whitespace();
        let c = &mut self.counts;
        match words.next() {
            Some("v") => {
                numbers(&mut words, 3, "a vertex `v` needs three numbers x y z")?;
                // What follows x y z: up to four words kept (four or more is an error).
                let mut rest = [""; 4];
                let mut more = 0;
                for (slot, word) in rest.iter_mut().zip(&mut words) {
                    *slot = word;
                    more += 1;
                }
                match more {
                    0 => {}
                    1 => {
                        let w = number(rest[0], "a vertex's w must be a number")?;
                        if w == 0.0 {
                            return Err("a vertex has w = 0".into());
                        }
                    }
                    3 => {
                        for r in &rest[..3] {
                            number(r, "a vertex colour needs three numbers r g b")?;
                        }
                        c.colored += 1;
                    }
                    _ => {
                        return Err(
                            "a vertex `v` takes x y z, then nothing, w, or a colour r g b".into(),
                        )
                    }
                }
                c.positions += 1;
                if c.colored != 0 && c.colored != c.positions {
                    return Err(
                        "some vertices have a colour and some do not: give every vertex one, or none"
                            .into(),
                    );
                }
            }
            Some("vt") => {
                numbers(
                    &mut words,
                    2,
                    "a texture coordinate `vt` needs two numbers u v",
                )?;
                c.texcoords += 1;
            }
            Some("vn") => {
                numbers(&mut words, 3, "a normal `vn` needs three numbers x y z")?;
                c.normals += 1;
            }
            Some("l") => {
                // tobj would make a triangle of a polyline of three points or more: blank
                // the line out (keeping the line count), unchecked, as tobj ignores it.
                if words.count() >= 3 {
                    self.polylines.push(self.line_no);
                }
                self.line.clear();
                self.line.push(b'\n');
            }
            Some("f") => {
                let sizes = [c.positions, c.texcoords, c.normals];
                let mut corners = 0u64;
                for word in words {
                    corner(&mut self.refs, self.line_no, word, sizes)?;
                    corners += 1;
                }
                let c = &mut self.counts;
                match corners {
                    0 => return Err("a face `f` with no vertices".into()),
                    1 | 2 => self.short_faces.push(self.line_no),
                    n => {
                        c.faces += 1;
                        c.corners += n;
                        c.triangles += n - 2;
                    }
                }
            }
            Some("usemtl") if argument(text).is_empty() => {
                return Err("`usemtl` needs a material name".into());
            }
            Some("usemtl") => {
                self.usemtl
                    .entry((argument(text).to_string(), self.mtllibs))
                    .or_insert(self.line_no);
            }
            Some("mtllib") => self.mtllibs += 1,
            _ => {}
        }
        let need = self.counts.bytes();
        if need > self.budget {
            return Err(format!(
                "the mesh needs more than the {} of memory available (about {} up to here)",
                bytes_text(self.budget),
                bytes_text(need)
            ));
        }
        Ok(())
    }

    /// Turns a tobj error into a message with the line it is about, where one is known.
    fn explain(&self, e: &tobj::LoadError) -> String {
        let sizes = [
            self.counts.positions,
            self.counts.texcoords,
            self.counts.normals,
        ];
        const KIND: [&str; 3] = ["vertex", "texture coordinate", "normal"];
        for k in 0..3 {
            let r = self.refs[k];
            // tobj ignores texture and normal indices where the file has none at all.
            if r.count > sizes[k] && (k == 0 || sizes[k] > 0) {
                return format!(
                    "line {}: a face refers to {} {} but the file has only {}",
                    r.line, KIND[k], r.count, sizes[k]
                );
            }
        }
        format!("not a valid OBJ file: {e}")
    }
}

impl<R: BufRead> Read for ObjStream<R> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(out.len());
        out[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for ObjStream<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        if self.pos >= self.line.len() && !self.next_line()? {
            return Ok(&[]);
        }
        Ok(&self.line[self.pos..])
    }

    fn consume(&mut self, n: usize) {
        self.pos += n;
    }
}

/// Checks one vertex reference `v`, `v/vt`, `v//vn` or `v/vt/vn` of a face, given how
/// many positions, texture coordinates and normals precede it.
fn corner(
    refs: &mut [Reference; 3],
    line_no: u64,
    word: &str,
    sizes: [u64; 3],
) -> std::result::Result<(), String> {
    const KIND: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    if word.bytes().filter(|&b| b == b'/').count() > 2 {
        return Err(format!(
            "`{word}` is not a face vertex (v, v/vt, v//vn or v/vt/vn)"
        ));
    }
    if word.starts_with('/') {
        return Err(format!("`{word}`: a face vertex needs a position index"));
    }
    for (k, part) in word.split('/').enumerate() {
        if part.is_empty() {
            continue;
        }
        let i: i64 = part
            .parse()
            .map_err(|_| format!("`{word}`: `{part}` is not a {} index", KIND[k]))?;
        let absolute = match i {
            0 => return Err(format!("`{word}`: index 0 (OBJ counts from 1)")),
            i if i < 0 => {
                let back = i.unsigned_abs();
                if back > sizes[k] {
                    return Err(format!(
                        "`{word}`: the relative {} index {i} reaches before the first one \
                         ({} defined so far)",
                        KIND[k], sizes[k]
                    ));
                }
                sizes[k] - back + 1
            }
            i => i as u64,
        };
        if absolute > u32::MAX as u64 / 4 {
            return Err(format!(
                "`{word}`: {} index {absolute} is out of range",
                KIND[k]
            ));
        }
        let r = &mut refs[k];
        if absolute > r.count {
            *r = Reference {
                count: absolute,
                line: line_no,
            };
        }
    }
    Ok(())
}

/// Parses `n` numbers from `words` as tobj does (Rust's `f32` syntax).
fn numbers(
    words: &mut std::str::SplitWhitespace,
    n: usize,
    what: &str,
) -> std::result::Result<(), String> {
    for _ in 0..n {
        let word = words.next().ok_or_else(|| what.to_string())?;
        number(word, what)?;
    }
    Ok(())
}

fn number(word: &str, what: &str) -> std::result::Result<f32, String> {
    word.parse::<f32>()
        .map_err(|_| format!("{what}; `{word}` is not a number"))
}

/// What follows the keyword of a line, as tobj takes it (after the first space, trimmed).
fn argument(line: &str) -> &str {
    line.trim_end()
        .split_once(' ')
        .map_or("", |(_, rest)| rest.trim())
}

/// Reads the MTL file `mtl` (relative to the OBJ's folder) and checks it line by line;
/// the error says what is wrong.
fn read_mtl(folder: &Path, mtl: &Path) -> std::result::Result<String, String> {
    if mtl.as_os_str().is_empty() {
        return Err("`mtllib` names no file".into());
    }
    let path: PathBuf = folder.join(mtl);
    let meta = std::fs::metadata(&path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    if meta.len() > MAX_MTL {
        return Err(format!(
            "the file is {}, more than an MTL file can be ({})",
            bytes_text(meta.len()),
            bytes_text(MAX_MTL)
        ));
    }
    let bytes = std::fs::read(&path).map_err(|e| e.to_string())?;
    check_mtl(&bytes)
}

/// Checks an MTL file the way tobj will read it; returns its text, with a colour given as
/// one number (`Kd 0.5`, which the MTL format allows) spelled out as three.
fn check_mtl(bytes: &[u8]) -> std::result::Result<String, String> {
    let bytes = bytes.strip_prefix(BOM).unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        format!("line {line}: not UTF-8 text: is this an MTL file?")
    })?;
    let mut out = String::with_capacity(text.len());
    for (i, line) in text.lines().enumerate() {
        let err = |what: &str| format!("line {}: {what}", i + 1);
        let mut words = line.split_whitespace();
        let keyword = words.next();
        let args: Vec<&str> = words.collect();
        let is_number = |w: &&&str| w.parse::<f32>().is_ok();
        match keyword {
            Some(k @ ("Ka" | "Kd" | "Ks" | "Ke")) => {
                let n = args.iter().take_while(is_number).count();
                match n {
                    1 if args.len() == 1 => {
                        out.push_str(&format!("{k} {0} {0} {0}\n", args[0]));
                        continue;
                    }
                    n if n >= 3 => {}
                    _ => {
                        return Err(err(&format!(
                            "`{k}` needs a colour r g b (spectral and xyz colours are not \
                             supported)"
                        )))
                    }
                }
            }
            Some(k @ ("Ns" | "Ni" | "d")) if !args.first().is_some_and(|w| is_number(&w)) => {
                return Err(err(&format!("`{k}` needs a number")));
            }
            Some("illum") if args.first().is_none_or(|w| w.parse::<u8>().is_err()) => {
                return Err(err("`illum` needs an integer in 0..=255"));
            }
            Some("newmtl") if line.trim().len() <= "newmtl".len() => {
                return Err(err("`newmtl` needs a material name"));
            }
            Some(k) if (k.starts_with("map_") || k == "bump") && args.is_empty() => {
                return Err(err(&format!("`{k}` needs a file name")));
            }
            _ => {}
        }
        out.push_str(line);
        out.push('\n');
    }
    Ok(out)
}

/// An MTL material: `Ka Kd Ks Ke Ns d map_Kd`; what the file leaves out, or gives as a
/// number that is not finite, is OpenGL's default.
fn mtl_material(scene: &mut Scene, obj: &Path, m: &tobj::Material) -> MaterialDesc {
    let d = MaterialValues::default();
    let mut odd = Vec::new();
    let mut rgb = |key: &str, c: Option<[f32; 3]>, default: [f64; 3]| match c {
        Some(c) if c.iter().all(|x| x.is_finite()) => c.map(|x| (x as f64).max(0.0)),
        Some(_) => {
            odd.push(key.to_string());
            default
        }
        None => default,
    };
    let kd = rgb("Kd", m.diffuse, [d.diffuse[0], d.diffuse[1], d.diffuse[2]]);
    let emission = rgb("Ke", m.emissive, d.emission);
    let ambient = rgb("Ka", m.ambient, d.ambient);
    let specular = rgb("Ks", m.specular, d.specular);
    let mut scalar = |key: &str, x: Option<f32>, default: f64| match x {
        Some(x) if x.is_finite() => x as f64,
        Some(_) => {
            odd.push(key.to_string());
            default
        }
        None => default,
    };
    let alpha = scalar("d", m.dissolve, 1.0).clamp(0.0, 1.0);
    let shininess = scalar("Ns", m.shininess, 0.0).max(0.0);
    if !odd.is_empty() {
        scene.warnings.push(format!(
            "{}: material \"{}\": {} not finite; OpenGL's default is used",
            obj.display(),
            m.name,
            odd.join(", ")
        ));
    }
    let values = MaterialValues {
        emission,
        ambient,
        diffuse: [kd[0], kd[1], kd[2], alpha],
        specular,
        shininess,
    };
    let map = m.diffuse_texture.as_deref().map(map_statement);
    let mut uv_transform = None;
    let texture = map.and_then(|map| {
        let untextured = |why: String| {
            format!(
                "{}: map_Kd \"{}\": {why}; material \"{}\" is drawn untextured",
                obj.display(),
                m.diffuse_texture.as_deref().unwrap_or_default().trim(),
                m.name
            )
        };
        let map = match map {
            Ok(map) => map,
            Err(why) => {
                scene.warnings.push(untextured(why));
                return None;
            }
        };
        if !map.ignored.is_empty() {
            scene.warnings.push(format!(
                "{}: map_Kd of material \"{}\": {} not supported, left out",
                obj.display(),
                m.name,
                map.ignored.join(", ")
            ));
        }
        uv_transform =
            (map.scale != Vec2::ONE || map.offset != Vec2::ZERO).then_some([map.scale, map.offset]);
        let path = obj.parent().unwrap_or(Path::new("")).join(&map.file);
        if let Some(i) = scene.textures.iter().position(|t| t.path == path) {
            return Some(i);
        }
        match Texture::load(&path) {
            Ok(t) => {
                scene.textures.push(t);
                Some(scene.textures.len() - 1)
            }
            Err(e) => {
                scene.warnings.push(untextured(e.to_string()));
                None
            }
        }
    });
    MaterialDesc {
        name: m.name.clone(),
        front: values,
        back: values,
        texture,
        uv_transform: uv_transform.filter(|_| texture.is_some()),
    }
}

/// A `map_Kd` statement's file name and options.
#[derive(Debug, PartialEq)]
struct MapStatement {
    file: String,
    /// `-s u v`: the texture coordinates' scale (1 where not given).
    scale: Vec2,
    /// `-o u v`: their offset (0 where not given).
    offset: Vec2,
    /// The options read but not applied (`-clamp on`, `-bm 0.5`, ...).
    ignored: Vec<String>,
}

/// Reads the arguments of a texture map statement (MTL: options, then the file name,
/// which may hold spaces): `-s` and `-o` take one to three numbers (of which u and v are
/// used: the texture is 2D), the other options of the MTL format their fixed number of
/// arguments. An unknown option is taken as the start of the file name.
fn map_statement(arguments: &str) -> std::result::Result<MapStatement, String> {
    let mut words = arguments.split_whitespace().peekable();
    let mut map = MapStatement {
        file: String::new(),
        scale: Vec2::ONE,
        offset: Vec2::ZERO,
        ignored: Vec::new(),
    };
    while let Some(&option) = words.peek() {
        let fixed = match option {
            "-blendu" | "-blendv" | "-cc" | "-clamp" | "-bm" | "-boost" | "-texres"
            | "-imfchan" => 1,
            "-mm" => 2,
            "-s" | "-o" | "-t" => 0,
            _ => break,
        };
        words.next();
        let mut args: Vec<&str> = Vec::new();
        if fixed == 0 {
            // One to three numbers.
            while args.len() < 3 {
                match words.peek().map(|w| w.parse::<f32>()) {
                    Some(Ok(_)) => args.extend(words.next()),
                    _ => break,
                }
            }
        } else {
            args.extend(words.by_ref().take(fixed));
        }
        if args.is_empty() || (fixed > 0 && args.len() < fixed) {
            return Err(format!("the option {option} lacks its arguments"));
        }
        let number = |k: usize, default: f32| {
            args.get(k).map_or(Ok(default), |w| {
                let x: f32 = w
                    .parse()
                    .map_err(|_| format!("{option}: `{w}` is not a number"))?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(format!("{option}: `{w}` is not a finite number"))
                }
            })
        };
        match option {
            // The MTL format's defaults for a v not given: scale 1, offset 0.
            "-s" => map.scale = Vec2::new(number(0, 1.0)?, number(1, 1.0)?),
            "-o" => map.offset = Vec2::new(number(0, 0.0)?, number(1, 0.0)?),
            _ => map.ignored.push(format!("{option} {}", args.join(" "))),
        }
    }
    map.file = words.collect::<Vec<_>>().join(" ");
    if map.file.is_empty() {
        return Err("no file name after the options".into());
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_statements_read_their_options_then_the_file_name() {
        let map =
            map_statement("-blendu off -s 2 3 1 -mm 0 1 -o 0.5 -clamp on my tex.png").unwrap();
        assert_eq!(map.file, "my tex.png");
        assert_eq!(
            (map.scale, map.offset),
            (Vec2::new(2.0, 3.0), Vec2::new(0.5, 0.0))
        );
        assert_eq!(map.ignored, ["-blendu off", "-mm 0 1", "-clamp on"]);
        // Without options: the whole text; `-s u` alone leaves v at 1.
        let plain = map_statement("  tex.png ").unwrap();
        assert_eq!(
            (plain.file.as_str(), plain.scale, plain.ignored.len()),
            ("tex.png", Vec2::ONE, 0)
        );
        assert_eq!(
            map_statement("-s 4 t.png").unwrap().scale,
            Vec2::new(4.0, 1.0)
        );
        // An unknown option starts the file name.
        assert_eq!(map_statement("-x t.png").unwrap().file, "-x t.png");
        for bad in ["-s t.png", "-s 2", "-clamp", "-o inf 1 t.png"] {
            assert!(map_statement(bad).is_err(), "{bad}");
        }
    }

    /// Streams `text` through the line check; the first error, or the counts.
    fn check_text(text: &str) -> std::result::Result<Counts, String> {
        let mut stream = ObjStream::new(text.as_bytes(), u64::MAX);
        let mut all = Vec::new();
        match std::io::Read::read_to_end(&mut stream, &mut all) {
            Ok(_) => Ok(stream.counts),
            Err(_) => Err(stream.error.unwrap()),
        }
    }

    #[test]
    fn vertex_and_face_lines_are_checked_word_by_word() {
        let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        let ok = check_text(&format!("{v}f 1 2 3\nf 1/1 2/1 3/1\nf -3//1 -2//1 -1//1\n"));
        let counts = ok.unwrap();
        assert_eq!((counts.positions, counts.faces, counts.corners), (3, 3, 9));
        let colored = check_text("v 0 0 0 1 0.5 0\nv 1 0 0 1 1 1\n").unwrap();
        assert_eq!(colored.colored, 2);
        assert!(check_text("v 0 0 0 2\n").is_ok()); // w
        for (text, message) in [
            ("v 0 0 0 0\n", "line 1: a vertex has w = 0"),
            (
                "v 0 0 0 1 2\n",
                "line 1: a vertex `v` takes x y z, then nothing, w, or a colour r g b",
            ),
            (
                "v 0 0 0 1 2 3 4\n",
                "line 1: a vertex `v` takes x y z, then nothing, w, or a colour r g b",
            ),
            (
                "v 0 0 0 1 x 3\n",
                "line 1: a vertex colour needs three numbers r g b; `x` is not a number",
            ),
            (
                &format!("{v}f 1 2 3/1/1/1\n"),
                "line 4: `3/1/1/1` is not a face vertex (v, v/vt, v//vn or v/vt/vn)",
            ),
            (
                &format!("{v}f /1 2 3\n"),
                "line 4: `/1`: a face vertex needs a position index",
            ),
            (
                &format!("{v}f 1 2/x 3\n"),
                "line 4: `2/x`: `x` is not a texture coordinate index",
            ),
            (
                &format!("{v}f 1 2 -4\n"),
                "line 4: `-4`: the relative vertex index -4 reaches before the first one \
                 (3 defined so far)",
            ),
        ] {
            assert_eq!(check_text(text).unwrap_err(), message, "{text}");
        }
    }
}
