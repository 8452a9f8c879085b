//! glTF 2.0 meshes (`.gltf` with its buffers, `.glb`), read by the gltf crate: the
//! default scene's node tree, its triangle primitives, metallic-roughness materials mapped
//! to the Phong terms, embedded and external base colour textures, and
//! `KHR_lights_punctual` lights.

use std::collections::HashMap;
use std::path::Path;

use glam::{DAffine3, DMat4, DQuat, DVec3, Vec2, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use gltf::Document;

use super::mesh::{reserve, scene_bytes, MeshArrays, MeshLoad};
use super::meshfile::{Placement, Summary};
use super::validate::{MAX_COLOUR, MAX_COORD};
use super::{
    default_material, LightDesc, LightType, MaterialDesc, MaterialValues, MemoryBudget, Normals,
    Scene,
};
use crate::texture::{srgb_to_linear, Texture};

/// The extensions raylit reads; a file that requires another is refused.
const SUPPORTED: [&str; 3] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_texture_transform",
];

/// Largest shininess the metallic-roughness mapping gives (roughness near 0).
const MAX_SHININESS: f64 = 10_000.0;

/// What gltf 1.4 assumes of a file rather than checks, checked here first: its validation
/// indexes `accessors` with a primitive's `POSITION` before checking the index, and
/// `Image::source` unwraps `uri` (or `mimeType` beside `bufferView`). Both panics were found
/// by the `mesh` fuzz target.
fn check_before_validation(json: &gltf::json::Root) -> Result<(), String> {
    let accessors = json.accessors.len();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &primitive.attributes {
                if index.value() >= accessors {
                    let name = match semantic {
                        gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        gltf::json::validation::Checked::Invalid => "an attribute".into(),
                    };
                    return Err(format!(
                        "meshes[{m}].primitives[{p}]: {name} names accessor {}, but the file \
                         has {accessors}",
                        index.value()
                    ));
                }
            }
        }
    }
    for (i, image) in json.images.iter().enumerate() {
        match (&image.buffer_view, &image.uri, &image.mime_type) {
            (Some(_), _, None) => {
                return Err(format!("images[{i}] has a bufferView but no mimeType"));
            }
            (None, None, _) => return Err(format!("images[{i}] has neither uri nor bufferView")),
            _ => {}
        }
    }
    Ok(())
}

/// Appends the default scene of the glTF file at `path` to `scene`.
pub(super) fn load(
    scene: &mut Scene,
    path: &Path,
    placement: Placement,
    budget: &MemoryBudget,
) -> Result<Summary, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    // The gltf crate says only "could not completely read the object" of a short GLB.
    if let Some(declared) = bytes
        .starts_with(b"glTF")
        .then(|| bytes.get(8..12))
        .flatten()
    {
        let declared = u32::from_le_bytes([declared[0], declared[1], declared[2], declared[3]]);
        // Below the 12-byte header, gltf 1.4's `Glb::from_slice` subtracts with overflow
        // (a panic where overflow checks are on, found by fuzzing).
        if declared < 12 {
            return Err(format!(
                "the GLB header says {declared} bytes, less than the header's own 12"
            ));
        }
        if (bytes.len() as u64) < declared as u64 {
            return Err(format!(
                "the GLB header says {declared} bytes but the file has {}: it is truncated",
                bytes.len()
            ));
        }
    }
    let gltf = gltf::Gltf::from_slice_without_validation(&bytes)
        .map_err(|e| format!("not a valid glTF file: {e}"))?;
    for ext in gltf.extensions_required() {
        if !SUPPORTED.contains(&ext) {
            return Err(format!(
                "the file requires the extension {ext} (extensionsRequired), which raylit \
                 does not read"
            ));
        }
    }
    let unread: Vec<String> = (gltf.extensions_used())
        .filter(|e| !SUPPORTED.contains(e))
        .map(str::to_string)
        .collect();
    let gltf::Gltf { document, blob } = gltf;
    let json = document.into_json();
    check_before_validation(&json)?;
    let document = Document::from_json(json).map_err(|e| format!("not a valid glTF file: {e}"))?;
    drop(bytes);
    let folder = path.parent().unwrap_or(Path::new(""));
    for buffer in document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            let len =
                external(folder, uri).map_err(|e| format!("buffer {}: {e}", buffer.index()))?;
            reserve(budget, len)?;
        }
    }
    let buffers = gltf::import_buffers(&document, Some(folder), blob).map_err(|e| match e {
        gltf::Error::BufferLength {
            buffer,
            expected,
            actual,
        } => format!("buffer {buffer} holds {actual} bytes, fewer than its byteLength {expected}"),
        e => format!("cannot read its buffers: {e}"),
    })?;
    let mut warnings = Vec::new();
    if !unread.is_empty() {
        warnings.push(format!(
            "the extensions {} are not read; they are left out",
            unread.join(", ")
        ));
    }
    let instances = instances(&document)?;
    let mut vertices = 0u64;
    let mut triangles = 0u64;
    for (node, _) in &instances {
        for p in node.mesh().into_iter().flat_map(|m| m.primitives()) {
            let count = p.get(&gltf::Semantic::Positions).map_or(0, |a| a.count());
            let corners = p.indices().map_or(count, |a| a.count()) as u64;
            vertices += count as u64;
            triangles += corners;
        }
    }
    // gltf's decoded arrays (up to 48 bytes a vertex, 4 an index), then raylit's copy.
    reserve(
        budget,
        48 * vertices + 4 * triangles + scene_bytes(vertices, triangles),
    )?;
    let mut reader = Materials {
        document: &document,
        buffers: &buffers,
        folder,
        path,
        by_index: HashMap::new(),
        first: scene.materials.len(),
    };
    let mut load = MeshLoad::start(scene);
    let mut objects = Vec::new();
    let mut geometry_faces = Vec::new();
    for (node, world) in &instances {
        let Some(mesh) = node.mesh() else { continue };
        let first_face = scene.triangles.faces.len();
        let transform = placement.transform * DAffine3::from_mat4(*world);
        let name = |p: usize| {
            format!(
                "node {} mesh {}{} primitive {p}",
                node.index(),
                mesh.index(),
                mesh.name().map(|n| format!(" \"{n}\"")).unwrap_or_default()
            )
        };
        let primitives = mesh.primitives().len();
        objects.push(format!(
            "node {}{}: mesh {}{} ({primitives} primitive{})",
            node.index(),
            node.name().map(|n| format!(" \"{n}\"")).unwrap_or_default(),
            mesh.index(),
            mesh.name().map(|n| format!(" \"{n}\"")).unwrap_or_default(),
            if primitives == 1 { "" } else { "s" }
        ));
        for primitive in mesh.primitives() {
            let what = name(primitive.index());
            let part = read_primitive(&primitive, &buffers).map_err(|e| format!("{what}: {e}"))?;
            let Some(part) = part else {
                warnings.push(format!(
                    "{what}: {:?} primitives are not surfaces; it is left out",
                    primitive.mode()
                ));
                continue;
            };
            let material = match (placement.material, primitive.material().index()) {
                (Some(m), _) => m,
                (None, Some(i)) => reader.material(scene, i, &mut warnings)?,
                (None, None) => default_material(&mut scene.materials),
            };
            let base = primitive.material().pbr_metallic_roughness();
            let factor = if placement.material.is_none() && primitive.material().index().is_some() {
                let [r, g, b, _] = base.base_color_factor();
                let m = (base.metallic_factor() as f64).clamp(0.0, 1.0);
                [r, g, b].map(|c| (c as f64 * (1.0 - m)) as f32)
            } else {
                // The colours replace the scene's (or the default) material's a_cm and d_cm.
                [1.0; 3]
            };
            let colors: Vec<f32> = (part.colors.chunks_exact(3))
                .flat_map(|c| [0, 1, 2].map(|k| c[k] * factor[k]))
                .collect();
            let normals = match placement.normals {
                Normals::Auto if part.normals.is_empty() => Normals::Flat,
                n => n,
            };
            let arrays = MeshArrays {
                normals: &part.normals,
                uvs: &part.uvs,
                colors: &colors,
                ..MeshArrays::new(&part.positions, &part.indices)
            };
            load.add(scene, &arrays, transform, normals, material)
                .map_err(|e| format!("{what}: {e}"))?;
        }
        geometry_faces.push(scene.triangles.faces.len() - first_face);
    }
    load.finish(scene, path);
    let materials = scene.materials[reader.first..]
        .iter()
        .map(|m| m.name.clone())
        .collect();
    let mut lights = 0;
    if placement.lights {
        for (node, world) in &instances {
            if let Some(light) = node.light() {
                let world = DMat4::from(placement.transform) * *world;
                scene.lights.push(
                    punctual(&light, &world, &mut warnings).map_err(|e| {
                        format!("node {} light {}: {e}", node.index(), light.index())
                    })?,
                );
                lights += 1;
            }
        }
    }
    for w in warnings {
        scene.warnings.push(format!("{}: {w}", path.display()));
    }
    Ok(Summary {
        objects,
        geometry_faces,
        materials,
        lights,
    })
}

/// Checks a buffer's or image's URI before the gltf crate reads it (whole, whatever it
/// is: a FIFO, a device): a file beside `folder` (or a `file:` URI) must be a regular
/// file; returns its length (0 for a `data:` URI, which is in the file already read).
fn external(folder: &Path, uri: &str) -> Result<u64, String> {
    if uri.starts_with("data:") {
        return Ok(0);
    }
    let decoded = urlencoding::decode(uri).map_err(|e| format!("\"{uri}\": {e}"))?;
    let file = match decoded.strip_prefix("file://") {
        Some(absolute) => std::path::PathBuf::from(absolute),
        None if decoded.contains("://") => return Ok(0),
        None => folder.join(&*decoded),
    };
    std::fs::metadata(&file)
        .ok()
        .filter(|m| m.is_file())
        .map(|m| m.len())
        .ok_or_else(|| {
            format!(
                "\"{uri}\" (resolved: {}) is not a readable regular file",
                file.display()
            )
        })
}

/// The nodes of the default scene (else the first), each with its transform to the file's
/// root (parents' transforms applied after the node's, in f64).
fn instances(document: &Document) -> Result<Vec<(gltf::Node<'_>, DMat4)>, String> {
    let Some(root) = document
        .default_scene()
        .or_else(|| document.scenes().next())
    else {
        return Ok(Vec::new());
    };
    let mut seen = vec![false; document.nodes().len()];
    let mut out = Vec::new();
    let mut stack: Vec<(gltf::Node, DMat4)> = root.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(format!(
                "node {} is reached twice in scene {} (a node has one parent and is not its \
                 own ancestor)",
                node.index(),
                root.index()
            ));
        }
        let world = parent * local(&node.transform());
        let mut children: Vec<_> = node.children().map(|c| (c, world)).collect();
        children.reverse();
        stack.extend(children);
        out.push((node, world));
    }
    Ok(out)
}

/// A node's own transform, in f64: its `matrix`, or `T * R * S`.
fn local(t: &gltf::scene::Transform) -> DMat4 {
    match t {
        gltf::scene::Transform::Matrix { matrix } => {
            DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => DMat4::from_scale_rotation_translation(
            DVec3::from(scale.map(f64::from)),
            DQuat::from_array(rotation.map(f64::from)).normalize(),
            DVec3::from(translation.map(f64::from)),
        ),
    }
}

/// One primitive's arrays, as the mesh path takes them.
struct Part {
    positions: Vec<f32>,
    indices: Vec<u32>,
    normals: Vec<f32>,
    /// OBJ convention (v = 0 at the bottom): glTF's v flipped.
    uvs: Vec<f32>,
    /// Linear RGB (`COLOR_0`).
    colors: Vec<f32>,
}

/// Reads a primitive's triangles (strips and fans made triangles); `None` for points and
/// lines.
fn read_primitive(
    p: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
) -> Result<Option<Part>, String> {
    use DataType::{F32, U16, U32, U8};
    use Dimensions::{Scalar, Vec2 as V2, Vec3 as V3, Vec4 as V4};
    let mode = p.mode();
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return Ok(None);
    }
    let Some(position) = p.get(&gltf::Semantic::Positions) else {
        return Err("it has no POSITION".into());
    };
    check(&position, "POSITION", &[(F32, V3)], buffers)?;
    let attribute = |semantic: gltf::Semantic, name: &str, allowed: &[(DataType, Dimensions)]| {
        p.get(&semantic)
            .map(|a| check(&a, name, allowed, buffers))
            .transpose()
    };
    attribute(gltf::Semantic::Normals, "NORMAL", &[(F32, V3)])?;
    attribute(
        gltf::Semantic::TexCoords(0),
        "TEXCOORD_0",
        &[(F32, V2), (U8, V2), (U16, V2)],
    )?;
    let colors = [
        (F32, V3),
        (U8, V3),
        (U16, V3),
        (F32, V4),
        (U8, V4),
        (U16, V4),
    ];
    attribute(gltf::Semantic::Colors(0), "COLOR_0", &colors)?;
    if let Some(indices) = p.indices() {
        check(
            &indices,
            "indices",
            &[(U8, Scalar), (U16, Scalar), (U32, Scalar)],
            buffers,
        )?;
    }
    let reader = p.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let missing = |what: &str| format!("its {what} accessor has no data");
    let positions: Vec<f32> = (reader.read_positions())
        .ok_or_else(|| missing("POSITION"))?
        .flatten()
        .collect();
    let count = positions.len() / 3;
    let corners: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None if p.indices().is_some() => return Err(missing("indices")),
        None => (0..count as u32).collect(),
    };
    if let Some(&bad) = corners.iter().find(|&&i| i as usize >= count) {
        return Err(format!(
            "index {bad} is past its {count} vertices (POSITION count)"
        ));
    }
    let n = corners.len();
    let indices: Vec<u32> = match mode {
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .flat_map(|i| {
                let odd = i % 2;
                [corners[i], corners[i + 1 + odd], corners[i + 2 - odd]]
            })
            .collect(),
        Mode::TriangleFan => (0..n.saturating_sub(2))
            .flat_map(|i| [corners[i + 1], corners[i + 2], corners[0]])
            .collect(),
        _ => corners[..n - n % 3].to_vec(),
    };
    let normals = match reader.read_normals() {
        Some(n) => n.flatten().collect(),
        None => Vec::new(),
    };
    let uvs = match reader.read_tex_coords(0) {
        Some(t) => t.into_f32().flat_map(|[u, v]| [u, 1.0 - v]).collect(),
        None => Vec::new(),
    };
    let colors = match reader.read_colors(0) {
        Some(c) => c.into_rgb_f32().flatten().collect(),
        None => Vec::new(),
    };
    for (what, len, per) in [
        ("NORMAL", normals.len(), 3),
        ("TEXCOORD_0", uvs.len(), 2),
        ("COLOR_0", colors.len(), 3),
    ] {
        if len != 0 && len != per * count {
            return Err(format!(
                "its {what} has {} elements, its POSITION {count}",
                len / per
            ));
        }
    }
    Ok(Some(Part {
        positions,
        indices,
        normals,
        uvs,
        colors,
    }))
}

/// Checks what the gltf crate's reader takes for granted (it panics or misreads
/// otherwise): the accessor's type is one of `allowed`, and its elements (and its sparse
/// indices and values) lie inside their buffer views, and those inside their buffers.
fn check(
    a: &gltf::Accessor,
    name: &str,
    allowed: &[(DataType, Dimensions)],
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    let at = format!("{name} (accessor {})", a.index());
    if !allowed.contains(&(a.data_type(), a.dimensions())) {
        return Err(format!(
            "{at} is {:?} {:?}; raylit reads {}",
            a.dimensions(),
            a.data_type(),
            allowed
                .iter()
                .map(|(t, d)| format!("{d:?} {t:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if a.count() == 0 {
        return Err(format!("{at} has count 0"));
    }
    let size = a.size();
    if let Some(view) = a.view() {
        within(&view, a.offset(), a.count(), size, buffers).map_err(|e| format!("{at}: {e}"))?;
    }
    if let Some(sparse) = a.sparse() {
        let n = sparse.count();
        if n == 0 || n > a.count() {
            return Err(format!("{at}: sparse count {n}, not in 1..={}", a.count()));
        }
        let indices = sparse.indices();
        within(
            &indices.view(),
            indices.offset(),
            n,
            indices.index_type().size(),
            buffers,
        )
        .map_err(|e| format!("{at} sparse indices: {e}"))?;
        let values = sparse.values();
        within(&values.view(), values.offset(), n, size, buffers)
            .map_err(|e| format!("{at} sparse values: {e}"))?;
    } else if a.view().is_none() {
        return Err(format!("{at} has neither a bufferView nor sparse values"));
    }
    Ok(())
}

/// Checks that `view` lies inside its buffer's data.
fn view_within_buffer(
    view: &gltf::buffer::View,
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    let data = buffers.get(view.buffer().index()).map_or(0, |d| d.len());
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > data) {
        return Err(format!(
            "bufferView {} (bytes {}..{}) runs past the end of buffer {} ({data} bytes)",
            view.index(),
            view.offset(),
            view.offset() as u128 + view.length() as u128,
            view.buffer().index()
        ));
    }
    Ok(())
}

/// Checks that `count` elements of `size` bytes from `offset` in `view` (at its stride)
/// lie inside the view, and the view inside its buffer's data.
fn within(
    view: &gltf::buffer::View,
    offset: usize,
    count: usize,
    size: usize,
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    view_within_buffer(view, buffers)?;
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "bufferView {} has byteStride {stride}, less than an element's {size} bytes",
            view.index()
        ));
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(size));
    if end.is_none_or(|end| end > view.length()) {
        return Err(format!(
            "{count} elements from byte {offset} need more than bufferView {}'s {} bytes",
            view.index(),
            view.length()
        ));
    }
    Ok(())
}

/// The file's materials as scene materials, made on first use.
struct Materials<'a> {
    document: &'a Document,
    buffers: &'a [gltf::buffer::Data],
    folder: &'a Path,
    path: &'a Path,
    /// glTF material index to scene material index.
    by_index: HashMap<usize, u32>,
    /// The first scene material this file added.
    first: usize,
}

impl Materials<'_> {
    fn material(
        &mut self,
        scene: &mut Scene,
        index: usize,
        warnings: &mut Vec<String>,
    ) -> Result<u32, String> {
        if let Some(&m) = self.by_index.get(&index) {
            return Ok(m);
        }
        let m = self
            .document
            .materials()
            .nth(index)
            .ok_or_else(|| format!("no material {index}"))?;
        let name = match m.name() {
            Some(n) => format!("material {index} \"{n}\""),
            None => format!("material {index}"),
        };
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, a] = pbr.base_color_factor().map(f64::from);
        let values = phong(
            [r, g, b],
            pbr.metallic_factor() as f64,
            pbr.roughness_factor() as f64,
        );
        let strength = m.emissive_strength().unwrap_or(1.0) as f64;
        let emission = m
            .emissive_factor()
            .map(|e| (e as f64 * strength).min(MAX_COLOUR));
        let alpha = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => 1.0,
            _ => a.clamp(0.0, 1.0),
        };
        let front = MaterialValues {
            emission,
            diffuse: [
                values.diffuse[0],
                values.diffuse[1],
                values.diffuse[2],
                alpha,
            ],
            ..values
        };
        let mut left_out = Vec::new();
        if pbr.metallic_roughness_texture().is_some() {
            left_out.push("metallicRoughnessTexture");
        }
        if m.emissive_texture().is_some() {
            left_out.push("emissiveTexture");
        }
        if m.normal_texture().is_some() {
            left_out.push("normalTexture");
        }
        if m.occlusion_texture().is_some() {
            left_out.push("occlusionTexture");
        }
        if !left_out.is_empty() {
            warnings.push(format!(
                "{name}: {} not read (raylit textures the diffuse colour only); left out",
                left_out.join(", ")
            ));
        }
        let mut texture = None;
        let mut uv_transform = None;
        if let Some(info) = pbr.base_color_texture() {
            let mut transform_note = None;
            if info.tex_coord() != 0 {
                transform_note = Some("it reads TEXCOORD_1 or later; TEXCOORD_0 is used");
            }
            if let Some(t) = info.texture_transform() {
                if t.rotation() != 0.0 {
                    transform_note = Some("its KHR_texture_transform rotation is left out");
                }
                let [su, sv] = t.scale();
                let [ou, ov] = t.offset();
                // glTF's v runs down the image, raylit's up: v' = 1 - (o + s (1 - v)).
                uv_transform = Some([Vec2::new(su, sv), Vec2::new(ou, 1.0 - ov - sv)]);
            }
            if let Some(note) = transform_note {
                warnings.push(format!("{name}: baseColorTexture: {note}"));
            }
            match self.texture(&info.texture()) {
                Ok(t) => {
                    scene.textures.push(t);
                    texture = Some(scene.textures.len() - 1);
                }
                Err(e) => warnings.push(format!(
                    "{name}: baseColorTexture (texture {}): {e}; it is drawn untextured",
                    info.texture().index()
                )),
            }
        }
        scene.materials.push(MaterialDesc {
            name: m
                .name()
                .map_or_else(|| format!("material {index}"), str::to_string),
            front,
            back: front,
            texture,
            uv_transform: uv_transform.filter(|_| texture.is_some()),
        });
        let i = (scene.materials.len() - 1) as u32;
        self.by_index.insert(index, i);
        Ok(i)
    }

    /// Decodes a texture's image (embedded or beside the file), sRGB to linear.
    fn texture(&self, t: &gltf::Texture) -> Result<Texture, String> {
        let image = t.source();
        match image.source() {
            gltf::image::Source::Uri { uri, .. } => {
                external(self.folder, uri).map_err(|e| format!("image {}: {e}", image.index()))?;
            }
            // gltf 1.4's `Data::from_source` slices the buffer unchecked (a panic found by
            // the `mesh` fuzz target).
            gltf::image::Source::View { view, .. } => view_within_buffer(&view, self.buffers)
                .map_err(|e| format!("image {}: {e}", image.index()))?,
        }
        let data = gltf::image::Data::from_source(image.source(), Some(self.folder), self.buffers)
            .map_err(|e| format!("cannot read image {}: {e}", image.index()))?;
        let (w, h) = (data.width as usize, data.height as usize);
        use gltf::image::Format;
        let (channels, wide) = match data.format {
            Format::R8 => (1, 1),
            Format::R8G8 => (2, 1),
            Format::R8G8B8 => (3, 1),
            Format::R8G8B8A8 => (4, 1),
            Format::R16 => (1, 2),
            Format::R16G16 => (2, 2),
            Format::R16G16B16 => (3, 2),
            Format::R16G16B16A16 => (4, 2),
            f => {
                return Err(format!(
                    "image {} is {f:?}, not 8- or 16-bit",
                    image.index()
                ))
            }
        };
        let value = |k: usize| -> f32 {
            if wide == 1 {
                data.pixels[k] as f32 / 255.0
            } else {
                u16::from_le_bytes([data.pixels[2 * k], data.pixels[2 * k + 1]]) as f32 / 65535.0
            }
        };
        let texels = (0..w * h)
            .map(|i| {
                let c = |k: usize| value(i * channels + k.min(channels - 1));
                match channels {
                    1 | 2 => {
                        let l = srgb_to_linear(c(0));
                        Vec4::new(l, l, l, if channels == 2 { c(1) } else { 1.0 })
                    }
                    _ => Vec4::new(
                        srgb_to_linear(c(0)),
                        srgb_to_linear(c(1)),
                        srgb_to_linear(c(2)),
                        if channels == 4 { c(3) } else { 1.0 },
                    ),
                }
            })
            .collect();
        let label = self.path.join(format!("image {}", image.index()));
        Ok(Texture::from_texels(label, w, h, texels))
    }
}

/// glTF's metallic-roughness as Phong terms (formats.md): `d = base (1 - metallic)`,
/// `a = d`, `s = mix(0.04, base, metallic)`, `n = 2 / max(r^4, 1e-4) - 2` capped at
/// 10 000; no emission, alpha 1.
pub(crate) fn phong(base: [f64; 3], metallic: f64, roughness: f64) -> MaterialValues {
    let m = metallic.clamp(0.0, 1.0);
    let r = roughness.clamp(0.0, 1.0);
    let d = base.map(|c| c.max(0.0) * (1.0 - m));
    let s = base.map(|c| 0.04 * (1.0 - m) + c.max(0.0) * m);
    let n = (2.0 / (r.powi(4)).max(1e-4) - 2.0).min(MAX_SHININESS);
    MaterialValues {
        emission: [0.0; 3],
        ambient: d,
        diffuse: [d[0], d[1], d[2], 1.0],
        specular: s,
        shininess: n,
    }
}

/// A `KHR_lights_punctual` light at the node whose transform (to world space) is
/// `world`: colour x intensity for diffuse and specular, no ambient, inverse-square
/// falloff; a spot's cone is its outer angle, with exponent 0.
fn punctual(
    light: &gltf::khr_lights_punctual::Light,
    world: &DMat4,
    warnings: &mut Vec<String>,
) -> Result<LightDesc, String> {
    use gltf::khr_lights_punctual::Kind;
    let at = format!("light {}", light.index());
    let intensity = light.intensity() as f64;
    let color = light.color().map(|c| c as f64 * intensity);
    if color.iter().any(|c| !c.is_finite() || c.abs() > MAX_COLOUR) {
        return Err(format!(
            "colour x intensity {color:?} is outside -{MAX_COLOUR}..={MAX_COLOUR}"
        ));
    }
    if light.range().is_some() {
        warnings.push(format!(
            "{at}: its range is left out (the light reaches everywhere)"
        ));
    }
    let position = world.transform_point3(DVec3::ZERO);
    let direction = world.transform_vector3(DVec3::NEG_Z).normalize_or_zero();
    if !position.is_finite() || position.abs().max_element() > MAX_COORD {
        return Err(format!("its position {position} is out of range"));
    }
    let collapsed = || Err("its node's transform collapses its direction (-z) to zero".into());
    // KHR_lights_punctual's falloff is inverse square: attenuation [0, 0, 1].
    let attenuation = [0.0, 0.0, 1.0];
    let kind = match light.kind() {
        Kind::Directional if direction == DVec3::ZERO => return collapsed(),
        Kind::Directional => LightType::Directional {
            direction: direction.to_array(),
        },
        Kind::Point => LightType::Point {
            position: position.to_array(),
            attenuation,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            if inner_cone_angle > 0.0 {
                warnings.push(format!(
                    "{at}: the smooth falloff from innerConeAngle to outerConeAngle is left \
                     out (a hard cone at outerConeAngle)"
                ));
            }
            let outer = (outer_cone_angle as f64).to_degrees();
            if !(0.0..=90.0).contains(&outer) {
                return Err(format!(
                    "outerConeAngle {outer_cone_angle} is not in 0..=pi/2"
                ));
            }
            if direction == DVec3::ZERO {
                return collapsed();
            }
            LightType::Spot {
                position: position.to_array(),
                attenuation,
                direction: direction.to_array(),
                cutoff: outer,
                exponent: 0.0,
            }
        }
    };
    Ok(LightDesc {
        kind,
        enabled: true,
        ambient: [0.0; 3],
        diffuse: color,
        specular: color,
    })
}
