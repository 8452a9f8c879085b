//! glTF / GLB, PLY and STL meshes against files written by other tools (issue 19): the
//! fixtures in `tests/formats/` are written by trimesh's exporters and by hand (Python's
//! json and struct), with the values checked here computed in float64 by NumPy
//! (`tests/formats/make_fixtures.py`, `tests/formats/expected.json`).

use std::path::{Path, PathBuf};
use std::process::Command;

use raylit::scene::LightType;
use raylit::{MeshFormat, Scene};
use serde_json::Value;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/formats")
}

fn expected(file: &str) -> Value {
    let text = std::fs::read_to_string(fixtures().join("expected.json")).unwrap();
    let all: Value = serde_json::from_str(&text).unwrap();
    all[file].clone()
}

/// A scene around `mesh` (a file in `tests/formats`) with `extra` keys in its `[[mesh]]`,
/// and `tail` after it.
fn scene(mesh: &str, extra: &str, tail: &str) -> Scene {
    let text = format!(
        r#"[image]
width = 48
height = 36
samples = 2
[camera]
position = [0.3, 2.1, 3.3]
look_at = [0, 0, 0]
[shading]
model = "blinn"
[[light]]
type = "point"
position = [1, 3, 2]
specular = [1, 1, 1]
[[material]]
name = "shiny"
diffuse = [0.7, 0.5, 0.3]
specular = [0.5, 0.5, 0.5]
shininess = 20
[[mesh]]
file = "{mesh}"
{extra}
{tail}"#
    );
    Scene::from_str(&text, &fixtures().join("scene.toml"), &Vec::new())
        .unwrap_or_else(|e| panic!("{mesh}: {e}"))
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        _ => panic!("not numbers: {v}"),
    }
}

fn close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= tol * (1.0 + w.abs()),
            "{what}: {got:?}\n  expected {want:?}"
        );
    }
}

/// Every face's corners, in order.
fn corners(scene: &Scene) -> Vec<f64> {
    let t = &scene.triangles;
    (t.faces.iter())
        .flat_map(|f| t.corners(f))
        .flat_map(|p| p.to_array())
        .collect()
}

#[test]
fn the_same_mesh_renders_identically_in_every_format() {
    for normals in ["auto", "flat"] {
        let key = format!("material = \"shiny\"\nnormals = \"{normals}\"");
        let reference = raylit::render(&scene("grid.obj", &key, "")).color;
        // STL has facet normals only; trimesh's ASCII PLY rounds normals to 8 decimals
        // (not the f32 values the others hold): both compared by their positions.
        let mut files = vec!["grid.glb", "grid.gltf", "grid.ply"];
        if normals == "flat" {
            files.extend(["grid-ascii.ply", "grid.stl", "grid-ascii.stl"]);
        }
        for file in files {
            let s = scene(file, &key, "");
            assert_eq!(s.triangles.faces.len(), 32, "{file}");
            assert!(
                raylit::render(&s).color == reference,
                "{file} (normals {normals}) renders differently from grid.obj"
            );
        }
    }
    // STL with `auto` is flat-shaded: as the OBJ with `flat`.
    let flat = raylit::render(&scene(
        "grid.obj",
        "material = \"shiny\"\nnormals = \"flat\"",
        "",
    ));
    let stl = raylit::render(&scene("grid.stl", "material = \"shiny\"", ""));
    assert!(stl.color == flat.color);
}

#[test]
fn node_transforms_and_lights_match_numpy() {
    let s = scene("nodes.glb", "", "");
    let want = expected("nodes.glb");
    close(&corners(&s), &numbers(&want["corners"]), 1e-12, "corners");
    // The scene's own light, then the file's two.
    assert_eq!(s.lights.len(), 3);
    let lights = &want["lights"];
    for (k, l) in s.lights[1..].iter().enumerate() {
        let w = &lights[k];
        assert_eq!(l.kind.name(), w["type"].as_str().unwrap());
        close(&l.diffuse, &numbers(&w["diffuse"]), 1e-12, "diffuse");
        close(&l.specular, &numbers(&w["diffuse"]), 1e-12, "specular");
        assert_eq!(l.ambient, [0.0; 3]);
        match l.kind {
            LightType::Point {
                position,
                attenuation,
            } => {
                close(&position, &numbers(&w["position"]), 1e-12, "position");
                assert_eq!(attenuation, [0.0, 0.0, 1.0]);
                assert_eq!(w["cutoff"].as_f64(), Some(180.0));
            }
            LightType::Spot {
                position,
                attenuation,
                direction,
                cutoff,
                exponent,
            } => {
                close(&position, &numbers(&w["position"]), 1e-12, "position");
                assert_eq!(attenuation, [0.0, 0.0, 1.0]);
                assert_eq!(exponent, 0.0);
                close(&[cutoff], &[w["cutoff"].as_f64().unwrap()], 1e-12, "cutoff");
                close(&direction, &numbers(&w["direction"]), 1e-12, "direction");
            }
            LightType::Directional { .. } => panic!("light {k}: the file has no directional light"),
        }
    }
    let info = &s.meshes[0];
    assert_eq!((info.format, info.lights), (MeshFormat::Gltf, 2));
    let dark = scene("nodes.glb", "lights = false", "");
    assert_eq!(dark.lights.len(), 1);
}

#[test]
fn strips_fans_small_indices_colours_sparse_and_materials_match() {
    let s = scene("primitives.glb", "", "");
    let want = expected("primitives.glb");
    close(&corners(&s), &numbers(&want["triangles"]), 0.0, "triangles");
    let t = &s.triangles;
    for (face, colors) in t.faces.iter().zip(want["colors"].as_array().unwrap()) {
        if colors.is_null() {
            assert!(!face.colored);
            continue;
        }
        assert!(face.colored);
        let got: Vec<f64> = (face.p.iter())
            .flat_map(|&i| t.colors[i as usize].to_array().map(f64::from))
            .collect();
        close(&got, &numbers(colors), 1e-6, "vertex colours");
    }
    // The faces of each glTF material, in order: strip (4), fan (3), list (2).
    let by_face = [0, 0, 0, 0, 1, 1, 1, 2, 2];
    for (face, &m) in t.faces.iter().zip(&by_face) {
        let desc = &s.materials[face.material as usize];
        let w = &want["materials"][m];
        assert_eq!(desc.name, w["name"].as_str().unwrap());
        let v = desc.front;
        close(&v.ambient, &numbers(&w["ambient"]), 1e-12, "ambient");
        close(&v.diffuse, &numbers(&w["diffuse"]), 1e-12, "diffuse");
        close(&v.specular, &numbers(&w["specular"]), 1e-12, "specular");
        close(&v.emission, &numbers(&w["emission"]), 1e-12, "emission");
        close(
            &[v.shininess],
            &[w["shininess"].as_f64().unwrap()],
            1e-12,
            "n",
        );
    }
    // No material: OpenGL's default, as an OBJ without MTL.
    let last = &s.materials[t.faces[9].material as usize];
    assert_eq!(last.name, "(default)");
    assert!(s.warnings.iter().any(|w| w.contains("Points")));
}

#[test]
fn embedded_textures_are_decoded_and_their_transform_applied() {
    let s = scene("textured.glb", "", "");
    let want = expected("textured.glb");
    let t = &s.triangles;
    let uvs: Vec<f64> = (t.faces.iter())
        .flat_map(|f| f.uv.map(|i| t.uvs[i as usize]))
        .flat_map(|c| c.to_array().map(f64::from))
        .collect();
    close(&uvs, &numbers(&want["uvs"]), 0.0, "uvs");
    let m = &s.materials[t.faces[0].material as usize];
    let [scale, offset] = m.uv_transform.expect("a texture transform");
    let got = [scale.x, scale.y, offset.x, offset.y].map(f64::from);
    close(&got, &numbers(&want["uv_transform"]), 1e-7, "uv transform");
    let texture = &s.textures[m.texture.expect("a texture")];
    for texel in want["texels"].as_array().unwrap() {
        let at = numbers(&texel[0]);
        let c = texture.sample(glam::Vec2::new(at[0] as f32, at[1] as f32));
        let got = [c.x, c.y, c.z].map(f64::from);
        close(&got, &numbers(&texel[1]), 1e-6, "texel");
    }
}

#[test]
fn big_endian_and_ascii_ply_quads_with_float_colours_and_uvs() {
    let texture = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/models/spot_texture.png");
    let tail = format!(
        "[[material]]\nname = \"tex\"\ntexture = \"{}\"\n",
        texture.display()
    );
    let want = expected("quads-be.ply");
    for file in ["quads-be.ply", "quads-ascii.ply"] {
        let s = scene(file, "material = \"tex\"", &tail);
        close(&corners(&s), &numbers(&want["triangles"]), 0.0, file);
        let t = &s.triangles;
        let colors: Vec<f64> = (t.faces.iter())
            .flat_map(|f| f.p.map(|i| t.colors[i as usize]))
            .flat_map(|c| c.to_array().map(f64::from))
            .collect();
        close(&colors, &numbers(&want["colors"]), 1e-6, "colours");
        let uvs: Vec<f64> = (t.faces.iter())
            .flat_map(|f| f.uv.map(|i| t.uvs[i as usize]))
            .flat_map(|c| c.to_array().map(f64::from))
            .collect();
        close(&uvs, &numbers(&want["uvs"]), 0.0, "uvs");
    }
}

#[test]
fn trimesh_ply_colours_are_srgb_decoded() {
    let s = scene("grid-colors.ply", "", "");
    let t = &s.triangles;
    let got: Vec<f64> = (t.colors.iter())
        .flat_map(|c| c.to_array().map(f64::from))
        .collect();
    close(
        &got,
        &numbers(&expected("grid-colors.ply")["colors"]),
        1e-6,
        "colours",
    );
    assert!(t.faces.iter().all(|f| f.colored));
}

/// `raylit render` of a scene naming `mesh` must fail with status 1, one line naming the
/// file and `problem`, and leave `out.png` as it was.
fn refused(mesh: &Path, problem: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!(
            "[image]\nwidth = 8\nheight = 6\n[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n\
             [[mesh]]\nfile = \"{}\"\n",
            mesh.display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out.png");
    std::fs::write(&out, b"previous").unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_raylit"))
        .args([
            "render".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{}: {err}", mesh.display());
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let name = mesh.file_name().unwrap().to_str().unwrap();
    assert!(
        err.contains(name) && err.contains(problem),
        "{name}: wanted {problem:?} in {err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
}

#[test]
fn bad_files_are_refused_with_the_file_and_the_problem() {
    let bad = fixtures().join("bad");
    for (file, problem) in [
        ("truncated.glb", "truncated"),
        ("short-buffer.glb", "runs past the end of buffer 0"),
        ("index-past-end.glb", "index 3 is past its 3 vertices"),
        (
            "draco.glb",
            "requires the extension KHR_draco_mesh_compression",
        ),
        (
            "meshopt.glb",
            "requires the extension EXT_meshopt_compression",
        ),
        ("header-ends-early.ply", "missing 'end_header'"),
        ("unknown-type.ply", "`property quad z`"),
        ("facet-count.stl", "its header says 999 facets"),
        (
            "ply-named.obj",
            "the file's content is PLY but its name says OBJ",
        ),
    ] {
        refused(&bad.join(file), problem);
    }
    // Content none of the formats have, under a name none of them use.
    let dir = tempfile::tempdir().unwrap();
    let odd = dir.path().join("mesh.dat");
    std::fs::write(&odd, b"hello\n").unwrap();
    refused(&odd, "not a mesh file raylit reads");
    // A GLB header whose length is below the header's own 12 bytes (found by the `mesh`
    // fuzz target: gltf 1.4 subtracts with overflow on it).
    let short = dir.path().join("short-header.glb");
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(8u32.to_le_bytes());
    glb.extend(b"JSON");
    std::fs::write(&short, glb).unwrap();
    refused(
        &short,
        "the GLB header says 8 bytes, less than the header's own 12",
    );
    // What gltf 1.4 indexes or unwraps before checking (both found by the fuzz target).
    for (name, json, problem) in [
        (
            "position-past-accessors.gltf",
            r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
                "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#,
            "meshes[0].primitives[0]: POSITION names accessor 0, but the file has 0",
        ),
        (
            "image-without-source.gltf",
            r#"{"asset":{"version":"2.0"},"images":[{}]}"#,
            "images[0] has neither uri nor bufferView",
        ),
        (
            "image-view-without-mime.gltf",
            r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],
                "bufferViews":[{"buffer":0,"byteLength":4}],"images":[{"bufferView":0}]}"#,
            "images[0] has a bufferView but no mimeType",
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, json).unwrap();
        refused(&path, problem);
    }
    // A texture's image whose bufferView runs past its buffer (gltf 1.4 slices it
    // unchecked: found by the fuzz target) is a warning, and the mesh is drawn untextured.
    let path = dir.path().join("image-view-past-buffer.gltf");
    std::fs::write(
        &path,
        r#"{"asset":{"version":"2.0"},
                "buffers":[{"byteLength":60,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAIA/"}],
                "bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":24},
                               {"buffer":0,"byteOffset":40,"byteLength":30}],
                "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                             {"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}],
                "images":[{"bufferView":2,"mimeType":"image/png"}],"textures":[{"source":0}],
                "materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}}],
                "meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"material":0}]}],
                "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#,
    )
    .unwrap();
    let scene = dir.path().join("image-view-past-buffer.toml");
    std::fs::write(
        &scene,
        "[image]\nwidth = 8\nheight = 6\n[camera]\nposition = [0.3, 0.3, 3]\n\
         look_at = [0.3, 0.3, 0]\n[[mesh]]\nfile = \"image-view-past-buffer.gltf\"\n",
    )
    .unwrap();
    let out = dir.path().join("out.png");
    let run = Command::new(env!("CARGO_BIN_EXE_raylit"))
        .args([
            "render".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("image 0: bufferView 2 (bytes 40..70) runs past the end of buffer 0 (60 bytes); it is drawn untextured"),
        "{err}"
    );
}

#[test]
fn info_names_each_meshs_format_objects_materials_and_lights() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.toml");
    let f = fixtures();
    std::fs::write(
        &scene,
        format!(
            "[image]\nwidth = 8\nheight = 6\n[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n\
             [[mesh]]\nfile = \"{}\"\n[[mesh]]\nfile = \"{}\"\n[[mesh]]\nfile = \"{}\"\n",
            f.join("primitives.glb").display(),
            f.join("nodes.glb").display(),
            f.join("quads-be.ply").display()
        ),
    )
    .unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_raylit"))
        .args(["info".as_ref(), scene.as_os_str()])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{out}");
    for needle in [
        "mesh[0]     glTF",
        "\"rough dielectric\"",
        "\"half metal\"",
        "mesh[1]     glTF",
        "2 lights",
        "\"grandchild\"",
        "mesh[2]     PLY",
        "binary big endian",
    ] {
        assert!(out.contains(needle), "no {needle:?} in\n{out}");
    }
}
