//! Broken and odd input through the command line.
//!
//! Every case writes a small scene (and OBJ, MTL or texture files) into a fresh folder
//! that already holds an `out.png` with known bytes, and runs `raylit render SCENE -o
//! out.png`. A broken input must end in exit status 1 with one line of error that names
//! the file and the problem, no panic, no hang, and `out.png` byte-for-byte unchanged.
//! Merely odd input (degenerate faces, NaN vertices, an empty mesh, a missing MTL) must
//! render, with a warning, to an image whose every value is finite.
//!
//! The `fuzz_*` tests replay what the fuzz targets found (`tests/bad_input/fuzz-*`, in
//! the targets' input formats; see docs/fuzzing.md).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// What `out.png` holds before every run: a failed run must leave it exactly so.
const PREVIOUS: &[u8] = b"\x89PNG\r\n\x1a\n the previous render, to be left alone";

/// How long a run may take before it counts as a hang.
const HANG: Duration = Duration::from_secs(60);

/// The scene the broken scenes are made from: every table, both light kinds that take
/// the keys tested, a material, a sphere and a mesh. It renders.
const BASE: &str = r#"# the base scene of tests/bad_input.rs
[image]
width = 8
height = 6
samples = 1
background = [0, 0, 0, 1]

[output]
exposure = 0

[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
up = [0, 1, 0]
fov = 40

[shading]
mode = "lit"
model = "phong"

[[light]]
type = "point"
position = [2, 2, 2]
attenuation = [1, 0.1, 0]

[[light]]
type = "spot"
position = [0, 3, 3]
direction = [0, -1, -1]
cutoff = 30
exponent = 2

[[material]]
name = "red"
diffuse = [0.8, 0.1, 0.1]
specular = [1, 1, 1]
shininess = 10

[[mesh]]
file = "tri.obj"
material = "red"

[[sphere]]
center = [0, 0, 0]
radius = 1
material = "red"
"#;

const TRIANGLE: &[u8] = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

/// A scene around one mesh, `m.obj`, with the file's own materials.
const MESH_SCENE: &str = r#"[image]
width = 8
height = 6

[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]

[[light]]
type = "point"
position = [2, 2, 2]

[[mesh]]
file = "m.obj"
"#;

/// A small JSON scene: a sphere lit by a point light.
const JSON_SCENE: &str = r#"{
  "image": {"width": 8, "height": 6},
  "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0]},
  "light": [{"type": "point", "position": [2, 2, 2]}],
  "sphere": [{"center": [0, 0, 0], "radius": 1}]
}
"#;

/// An OBJ with its material from `m.mtl` ([`RED_MTL`]).
const RED_OBJ: &[u8] = b"mtllib m.mtl\nusemtl red\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";

const RED_MTL: &[u8] = b"newmtl red\nKd 1 0 0\n";

/// `bytes` after a UTF-8 byte-order mark.
fn bom(bytes: &[u8]) -> Vec<u8> {
    [b"\xef\xbb\xbf", bytes].concat()
}

/// `bytes` with CRLF line endings.
fn crlf(bytes: &[u8]) -> Vec<u8> {
    String::from_utf8(bytes.to_vec())
        .unwrap()
        .replace('\n', "\r\n")
        .into_bytes()
}

/// The folder of a run and what came out of it.
struct Run {
    dir: tempfile::TempDir,
    scene: PathBuf,
    out: Output,
}

impl Run {
    fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.out.stderr).into_owned()
    }

    /// The run failed cleanly: status 1, one line of error naming the scene file and
    /// each of `needles`, no panic, and the earlier output untouched.
    fn rejected(&self, needles: &[&str]) {
        let error = self.failed(needles);
        let name = self.scene.file_name().unwrap().to_str().unwrap();
        assert!(
            error.contains(name),
            "the error does not name {name}:\n{error}"
        );
    }

    /// [`Run::rejected`] without the scene file named (for errors that are not about
    /// it); returns the error line.
    fn failed(&self, needles: &[&str]) -> String {
        let err = self.stderr();
        assert_eq!(
            self.out.status.code(),
            Some(1),
            "expected exit status 1:\n{err}"
        );
        assert!(!err.contains("panicked"), "raylit panicked:\n{err}");
        assert!(!err.contains("backtrace"), "a backtrace:\n{err}");
        let errors: Vec<&str> = err
            .lines()
            .filter(|l| !l.starts_with("warning: "))
            .collect();
        assert_eq!(errors.len(), 1, "the error is not one line:\n{err}");
        let error = errors[0];
        assert!(error.starts_with("error: "), "not an error line:\n{err}");
        for needle in needles {
            assert!(
                error.contains(needle),
                "the error does not say {needle:?}:\n{err}"
            );
        }
        let previous = std::fs::read(self.dir.path().join("out.png")).unwrap();
        assert!(previous == PREVIOUS, "out.png was changed:\n{err}");
        self.no_temporary_files();
        error.to_string()
    }

    /// The run succeeded, warned with each of `warnings`, and wrote a PNG of the scene's
    /// size and an EXR whose colour, normal and component layers are all finite.
    fn accepted(&self, warnings: &[&str]) {
        let err = self.stderr();
        assert!(self.out.status.success(), "raylit failed:\n{err}");
        assert!(!err.contains("panicked"), "raylit panicked:\n{err}");
        for w in warnings {
            assert!(
                err.lines()
                    .any(|l| l.starts_with("warning: ") && l.contains(w)),
                "no warning saying {w:?}:\n{err}"
            );
        }
        let png = image::open(self.dir.path().join("out.png"))
            .unwrap_or_else(|e| panic!("out.png is not a PNG ({e}):\n{err}"));
        assert_eq!((png.width(), png.height()), (8, 6));
        let exr = exr::prelude::read_all_flat_layers_from_file(self.dir.path().join("out.exr"))
            .expect("out.exr");
        for channel in &exr.layer_data[0].channel_data.list {
            let name = channel.name.to_string();
            if name == "Z" {
                continue; // +inf where nothing is hit, by definition.
            }
            let exr::prelude::FlatSamples::F32(values) = &channel.sample_data else {
                panic!("channel {name} is not f32");
            };
            assert!(
                values.iter().all(|v| v.is_finite()),
                "channel {name} has a value that is not finite: {values:?}"
            );
        }
        self.no_temporary_files();
    }

    /// The bytes of the `out.png` the run wrote.
    fn png(&self) -> Vec<u8> {
        std::fs::read(self.dir.path().join("out.png")).unwrap()
    }

    fn no_temporary_files(&self) {
        for entry in std::fs::read_dir(self.dir.path()).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            assert!(
                !name.contains(".raylit-"),
                "a temporary file was left: {name}"
            );
        }
    }
}

/// Runs `raylit render` on `scene` (written as `scene_name`) beside `files`, with an
/// existing `out.png` (and, with `exr`, also to `out.exr`); extra environment in `env`.
fn run_with(
    scene_name: &str,
    scene: &[u8],
    files: &[(&str, &[u8])],
    env: &[(&str, &str)],
    exr: bool,
) -> Run {
    run_args(scene_name, scene, files, env, exr, &[])
}

/// [`run_with`], with more arguments for `raylit render`.
fn run_args(
    scene_name: &str,
    scene: &[u8],
    files: &[(&str, &[u8])],
    env: &[(&str, &str)],
    exr: bool,
    args: &[String],
) -> Run {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        let path = dir.path().join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, bytes).unwrap();
    }
    let scene_path = dir.path().join(scene_name);
    std::fs::write(&scene_path, scene).unwrap();
    run_on(dir, scene_path, env, exr, args)
}

/// Runs `raylit render scene` in `dir` (where it writes an existing `out.png` first), as
/// [`run_args`] does.
fn run_on(
    dir: tempfile::TempDir,
    scene_path: PathBuf,
    env: &[(&str, &str)],
    exr: bool,
    args: &[String],
) -> Run {
    std::fs::write(dir.path().join("out.png"), PREVIOUS).unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_raylit"));
    cmd.arg("render")
        .arg(&scene_path)
        .arg("-o")
        .arg(dir.path().join("out.png"))
        .arg("--quiet")
        .env_remove("RUST_BACKTRACE")
        .env_remove("RAYLIT_MEMORY_LIMIT")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if exr {
        cmd.arg("-o").arg(dir.path().join("out.exr"));
    }
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = finish(cmd.spawn().expect("could not start raylit"));
    Run {
        dir,
        scene: scene_path,
        out,
    }
}

/// Waits for `child`, killing it (a failure: a hang) after [`HANG`].
fn finish(mut child: std::process::Child) -> Output {
    let started = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if started.elapsed() > HANG {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "raylit hung for {HANG:?}:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The base scene with `from` replaced by `to` (which must be there).
fn replaced(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in the base scene");
    BASE.replacen(from, to, 1)
}

/// Renders a TOML scene beside `tri.obj`.
fn scene(text: &str) -> Run {
    run_with(
        "bad.toml",
        text.as_bytes(),
        &[("tri.obj", TRIANGLE)],
        &[],
        false,
    )
}

/// Renders [`MESH_SCENE`] with `m.obj` and `files`, to out.png and out.exr.
fn mesh(obj: &[u8], files: &[(&str, &[u8])]) -> Run {
    let mut all = vec![("m.obj", obj)];
    all.extend_from_slice(files);
    run_with("scene.toml", MESH_SCENE.as_bytes(), &all, &[], true)
}

/// The line (1-based) of the first line of `text` holding `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

// ---- the base scenes render ------------------------------------------------------------

#[test]
fn base_scene_renders() {
    run_with(
        "bad.toml",
        BASE.as_bytes(),
        &[("tri.obj", TRIANGLE)],
        &[],
        true,
    )
    .accepted(&[]);
}

#[test]
fn base_mesh_scene_renders() {
    mesh(TRIANGLE, &[]).accepted(&[]);
}

// ---- syntax ------------------------------------------------------------------------------

#[test]
fn toml_syntax_error_names_line_and_column() {
    let text = replaced("radius = 1", "radius = = 1");
    let line = line_of(&text, "= =");
    scene(&text).rejected(&[&format!("line {line}, column 10")]);
}

#[test]
fn toml_unclosed_table_header() {
    let text = replaced("[shading]", "[shading");
    let line = line_of(&text, "[shading");
    scene(&text).rejected(&[&format!("line {line}")]);
}

#[test]
fn toml_duplicate_key() {
    let text = replaced("width = 8", "width = 8\nwidth = 9");
    scene(&text).rejected(&["duplicate key", "width"]);
}

#[test]
fn scene_that_is_not_utf8() {
    let mut bytes = BASE.as_bytes().to_vec();
    let at = BASE.find("radius").unwrap();
    bytes[at] = 0xff;
    let line = line_of(BASE, "radius");
    run_with("bad.toml", &bytes, &[("tri.obj", TRIANGLE)], &[], false)
        .rejected(&["not UTF-8", &format!("line {line}, column 1")]);
}

/// Old Mac line endings: TOML has no bare `\r` (toml says nothing about it by itself).
#[test]
fn toml_with_bare_carriage_returns() {
    let column = BASE.find('\n').unwrap() + 1;
    scene(&BASE.replace('\n', "\r")).rejected(&[
        &format!("line 1, column {column}"),
        "a bare carriage return: lines must end with \\n or \\r\\n",
    ]);
}

/// A control character is refused even in a comment (toml says nothing about it by itself).
#[test]
fn toml_control_character_in_a_comment() {
    for (c, code) in [('\u{7f}', "U+007F"), ('\0', "U+0000")] {
        let text = replaced("# the base", &format!("# the base{c}"));
        scene(&text).rejected(&[
            "line 1, column 11",
            &format!("a control character ({code}) is not allowed in TOML"),
        ]);
        // In a comment after a value too (toml said "expected newline" there).
        let text = replaced("width = 8", &format!("width = 8 # x{c}y"));
        let line = line_of(&text, "width = 8");
        scene(&text).rejected(&[
            &format!("line {line}, column 14"),
            &format!("a control character ({code}) is not allowed in TOML"),
        ]);
    }
}

/// A UTF-8 byte-order mark (as some Windows editors write) is skipped, and CRLF line
/// endings are read as LF: the scene renders as without them.
#[test]
fn scenes_with_a_byte_order_mark_or_crlf_render_the_same() {
    for (name, text) in [("s.toml", BASE), ("s.json", JSON_SCENE)] {
        let render = |bytes: &[u8]| {
            let run = run_with(name, bytes, &[("tri.obj", TRIANGLE)], &[], true);
            run.accepted(&[]);
            run.png()
        };
        let plain = render(text.as_bytes());
        assert!(render(&bom(text.as_bytes())) == plain, "{name} with a BOM");
        assert!(render(&crlf(text.as_bytes())) == plain, "{name} with CRLF");
    }
}

#[test]
fn json_syntax_error_names_line_and_column() {
    let json = "{\n  \"camera\": {\"position\": [0, 0, 4], \"look_at\": [0, 0, 0],}\n}\n";
    run_with("bad.json", json.as_bytes(), &[], &[], false).rejected(&["line 2, column"]);
}

#[test]
fn json_unknown_key_suggests_the_key_meant() {
    let json = r#"{
  "image": {"widht": 8},
  "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0]}
}"#;
    run_with("bad.json", json.as_bytes(), &[], &[], false).rejected(&[
        "image.widht",
        "did you mean `width`?",
        "line 2",
    ]);
}

#[test]
fn json_out_of_range_value() {
    let json = r#"{
  "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0]},
  "sphere": [{"center": [0, 0, 0], "radius": -2}]
}"#;
    run_with("bad.json", json.as_bytes(), &[], &[], false).rejected(&["sphere[0].radius"]);
}

#[test]
fn json_array_with_an_extra_number() {
    let json = JSON_SCENE.replace("\"center\": [0, 0, 0]", "\"center\": [0, 0, 0, 1]");
    run_with("bad.json", json.as_bytes(), &[], &[], false)
        .rejected(&["line 5, column", "expected an array of 3 numbers"]);
}

/// A key of a fixed set of names given a number lists the names (toml said "wanted string
/// or table", serde_json "expected value").
#[test]
fn a_name_given_a_number_lists_the_names() {
    scene(&replaced("type = \"spot\"", "type = 3"))
        .rejected(&["light[1].type", "expected one of directional, point, spot"]);
    set("shading.mode=5").rejected(&["--set shading.mode", "expected one of lit, unlit, depth"]);
    let json = JSON_SCENE.replace("\"type\": \"point\"", "\"type\": 3");
    run_with("bad.json", json.as_bytes(), &[], &[], false)
        .rejected(&["light[0].type", "expected one of directional, point, spot"]);
}

/// A JSON type error names the key (with the light's index) beside its line and column.
#[test]
fn json_type_error_names_the_key() {
    let json = JSON_SCENE.replace(
        "\"light\": [{\"type\": \"point\", \"position\": [2, 2, 2]}]",
        "\"light\": [{\"type\": \"point\", \"position\": [2, 2, 2]},\n  {\"type\": \"point\", \"position\": [1, 1, 1], \"exponent\": \"x\"}]",
    );
    assert_ne!(json, JSON_SCENE);
    run_with("bad.json", json.as_bytes(), &[], &[], false).rejected(&[
        "line 5, column",
        "light[1].exponent",
        "invalid type",
    ]);
}

// ---- unknown keys ------------------------------------------------------------------------

#[test]
fn unknown_key_names_its_table_and_the_key_meant() {
    let text = replaced("width = 8", "widht = 8");
    let line = line_of(&text, "widht");
    scene(&text).rejected(&[
        "image.widht",
        "in [image]",
        "did you mean `width`?",
        &format!("line {line}"),
    ]);
}

#[test]
fn unknown_key_in_the_second_light_names_light_1() {
    scene(&replaced("cutoff = 30", "cutof = 30"))
        .rejected(&["light[1].cutof", "did you mean `cutoff`?"]);
}

#[test]
fn unknown_table_suggests_the_table_meant() {
    scene(&replaced("[shading]", "[shadnig]")).rejected(&["shadnig", "did you mean `shading`?"]);
}

#[test]
fn unknown_key_in_a_material_back() {
    let text = replaced(
        "shininess = 10",
        "shininess = 10\nback = { difuse = [0, 1, 0] }",
    );
    scene(&text).rejected(&["material[0].back.difuse", "did you mean `diffuse`?"]);
}

#[test]
fn unknown_key_far_from_any_lists_the_keys() {
    scene(&replaced("width = 8", "zzzzzz = 8")).rejected(&[
        "image.zzzzzz",
        "[image] takes width, height, samples, background",
    ]);
}

// ---- wrong types -------------------------------------------------------------------------

#[test]
fn string_where_a_number_belongs() {
    let text = replaced("width = 8", "width = \"8\"");
    let line = line_of(&text, "width");
    scene(&text).rejected(&["invalid type", &format!("line {line}")]);
}

#[test]
fn colour_of_two_numbers() {
    scene(&replaced(
        "diffuse = [0.8, 0.1, 0.1]",
        "diffuse = [0.8, 0.1]",
    ))
    .rejected(&["material[0].diffuse", "[r, g, b]"]);
}

#[test]
fn position_that_is_not_an_array() {
    let text = replaced("center = [0, 0, 0]", "center = 3");
    let line = line_of(&text, "center = 3");
    scene(&text).rejected(&["invalid type", &format!("line {line}")]);
}

/// Found by a robustness sweep: TOML let serde drop what follows the third number.
#[test]
fn fixed_length_arrays_refuse_more_elements() {
    let in_mesh = |key: &str| format!("file = \"tri.obj\"\n{key}");
    let cases: [(&str, String, &str, usize); 12] = [
        (
            "position = [0, 0, 4]",
            "position = [0, 0, 4, 1]".into(),
            "camera.position",
            3,
        ),
        (
            "look_at = [0, 0, 0]",
            "look_at = [0, 0, 0, \"x\"]".into(),
            "camera.look_at",
            3,
        ),
        ("up = [0, 1, 0]", "up = [0, 1, 0, 0]".into(), "camera.up", 3),
        (
            "position = [2, 2, 2]",
            "position = [2, 2, 2, \"junk\", [1], {a=1}]".into(),
            "light[0].position",
            3,
        ),
        (
            "attenuation = [1, 0.1, 0]",
            "attenuation = [1, 0.1, 0, \"x\"]".into(),
            "light[0].attenuation",
            3,
        ),
        (
            "direction = [0, -1, -1]",
            "direction = [0, -1, -1, 0]".into(),
            "light[1].direction",
            3,
        ),
        (
            "center = [0, 0, 0]",
            "center = [0, 0, 0, nan]".into(),
            "sphere[0].center",
            3,
        ),
        (
            "file = \"tri.obj\"",
            in_mesh("translate = [0, 0, 0, 1]"),
            "mesh[0].translate",
            3,
        ),
        (
            "file = \"tri.obj\"",
            in_mesh("rotate = [0, 0, 0, 1]"),
            "mesh[0].rotate",
            3,
        ),
        (
            "file = \"tri.obj\"",
            in_mesh("scale = [1, 1, 1, 1]"),
            "mesh[0].scale",
            3,
        ),
        (
            "[[sphere]]",
            "[depth_shading]\naxis = [0, 1, 0, 0]\n\n[[sphere]]".into(),
            "depth_shading.axis",
            3,
        ),
        (
            "[[sphere]]",
            "[depth_shading]\nrange = [1, 2, 3]\n\n[[sphere]]".into(),
            "depth_shading.range",
            2,
        ),
    ];
    for (from, to, key, n) in cases {
        let text = replaced(from, &to);
        let value = to.lines().find(|l| l.contains(" = [")).unwrap();
        let line = line_of(&text, value);
        scene(&text).rejected(&[
            &format!("line {line}, column"),
            key,
            &format!("expected an array of {n} numbers"),
        ]);
    }
}

#[test]
fn missing_camera() {
    let text = replaced("position = [0, 0, 4]", "").replacen("look_at = [0, 0, 0]", "", 1);
    scene(&text).rejected(&[
        "camera.position",
        "missing: a camera needs position and look_at",
    ]);
}

// ---- out-of-range values -----------------------------------------------------------------

#[test]
fn negative_radius() {
    scene(&replaced("radius = 1", "radius = -1"))
        .rejected(&["sphere[0].radius", "expected a radius > 0, got -1"]);
}

#[test]
fn zero_radius() {
    scene(&replaced("radius = 1", "radius = 0"))
        .rejected(&["sphere[0].radius", "expected a radius > 0, got 0"]);
}

#[test]
fn negative_shininess() {
    scene(&replaced("shininess = 10", "shininess = -1")).rejected(&["material[0].shininess"]);
}

#[test]
fn negative_spot_exponent() {
    scene(&replaced("exponent = 2", "exponent = -2")).rejected(&["light[1].exponent"]);
}

#[test]
fn negative_attenuation() {
    scene(&replaced(
        "attenuation = [1, 0.1, 0]",
        "attenuation = [1, -0.1, 0]",
    ))
    .rejected(&["light[0].attenuation"]);
}

#[test]
fn attenuation_of_all_zeros() {
    scene(&replaced(
        "attenuation = [1, 0.1, 0]",
        "attenuation = [0, 0, 0]",
    ))
    .rejected(&["light[0].attenuation"]);
}

#[test]
fn spot_cutoff_120() {
    scene(&replaced("cutoff = 30", "cutoff = 120")).rejected(&["light[1].cutoff", "0..=90"]);
}

#[test]
fn spot_cutoff_negative() {
    scene(&replaced("cutoff = 30", "cutoff = -5")).rejected(&["light[1].cutoff"]);
}

#[test]
fn zero_width() {
    scene(&replaced("width = 8", "width = 0")).rejected(&["image.width", "1..=32768"]);
}

#[test]
fn absurd_height() {
    scene(&replaced("height = 6", "height = 100000")).rejected(&["image.height", "1..=32768"]);
}

#[test]
fn negative_width() {
    scene(&replaced("width = 8", "width = -8")).rejected(&["image.width"]);
}

#[test]
fn zero_samples() {
    scene(&replaced("samples = 1", "samples = 0")).rejected(&["image.samples", "1..=4096"]);
}

#[test]
fn background_alpha_above_one() {
    scene(&replaced(
        "background = [0, 0, 0, 1]",
        "background = [0, 0, 0, 2]",
    ))
    .rejected(&["image.background", "alpha"]);
}

#[test]
fn fov_of_180() {
    scene(&replaced("fov = 40", "fov = 180")).rejected(&["camera.fov"]);
}

#[test]
fn absurd_exposure() {
    scene(&replaced("exposure = 0", "exposure = 1000")).rejected(&["output.exposure"]);
}

#[test]
fn mesh_scale_of_zero() {
    scene(&replaced(
        "material = \"red\"\n\n[[sphere]]",
        "scale = 0\n\n[[sphere]]",
    ))
    .rejected(&["mesh[0].scale"]);
}

// ---- memory ------------------------------------------------------------------------------

#[test]
fn huge_image_is_refused_before_allocating() {
    let text = replaced(
        "width = 8\nheight = 6\nsamples = 1",
        "width = 32768\nheight = 32768\nsamples = 4096",
    );
    let started = Instant::now();
    let run = scene(&text);
    run.rejected(&["image.width, image.height", "32768x32768", "memory"]);
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "refused too slowly"
    );
}

#[test]
fn image_over_the_memory_limit_is_refused() {
    let text = replaced("width = 8\nheight = 6", "width = 1024\nheight = 1024");
    run_with(
        "bad.toml",
        text.as_bytes(),
        &[("tri.obj", TRIANGLE)],
        &[("RAYLIT_MEMORY_LIMIT", "64M")],
        false,
    )
    .rejected(&["image.width, image.height", "1024x1024", "64.0 MiB"]);
}

#[test]
fn unreadable_memory_limit() {
    for value in ["abc", "-1", "1.5G"] {
        let run = run_with(
            "bad.toml",
            BASE.as_bytes(),
            &[("tri.obj", TRIANGLE)],
            &[("RAYLIT_MEMORY_LIMIT", value)],
            false,
        );
        run.failed(&[
            "RAYLIT_MEMORY_LIMIT",
            "e.g. 512M or 2G",
            &format!("got \"{value}\""),
        ]);
    }
}

#[test]
fn depth_mode_counts_every_sample() {
    // 2048x2048 fits in 4 GiB with one sample, not with 4096 of them in depth mode.
    let text = replaced(
        "width = 8\nheight = 6\nsamples = 1",
        "width = 2048\nheight = 2048\nsamples = 4096",
    )
    .replacen("mode = \"lit\"", "mode = \"depth\"", 1);
    run_with(
        "bad.toml",
        text.as_bytes(),
        &[("tri.obj", TRIANGLE)],
        &[("RAYLIT_MEMORY_LIMIT", "4G")],
        false,
    )
    .rejected(&["image.width, image.height", "4096 samples per pixel"]);
}

#[test]
fn obj_over_the_memory_limit_is_refused() {
    let mut obj = String::new();
    for i in 0..4000 {
        obj.push_str(&format!("v {i} 0 0\nv {i} 1 0\nv {i} 0 1\n"));
        obj.push_str(&format!("f {} {} {}\n", 3 * i + 1, 3 * i + 2, 3 * i + 3));
    }
    run_with(
        "scene.toml",
        MESH_SCENE.as_bytes(),
        &[("m.obj", obj.as_bytes())],
        &[("RAYLIT_MEMORY_LIMIT", "1M")],
        false,
    )
    .rejected(&["mesh[0].file", "m.obj", "memory"]);
}

#[test]
fn obj_file_larger_than_memory_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let file = std::fs::File::create(dir.path().join("m.obj")).unwrap();
    // Sparse: a terabyte of nothing, which must not be read.
    file.set_len(1 << 40).unwrap();
    drop(file);
    let run = run_huge(dir);
    run.rejected(&["mesh[0].file", "m.obj", "1.0 TiB"]);
}

/// [`obj_file_larger_than_memory_is_refused_before_reading`]: the scene beside the
/// sparse file.
fn run_huge(dir: tempfile::TempDir) -> Run {
    let scene_path = dir.path().join("scene.toml");
    std::fs::write(&scene_path, MESH_SCENE).unwrap();
    let started = Instant::now();
    let run = run_on(dir, scene_path, &[], false, &[]);
    assert!(
        started.elapsed() < Duration::from_secs(10),
        "the file was read"
    );
    run
}

// ---- NaN and infinity --------------------------------------------------------------------

#[test]
fn nan_radius() {
    scene(&replaced("radius = 1", "radius = nan")).rejected(&["sphere[0].radius", "finite"]);
}

#[test]
fn infinite_light_position() {
    scene(&replaced("position = [2, 2, 2]", "position = [2, inf, 2]"))
        .rejected(&["light[0].position", "finite"]);
}

#[test]
fn nan_in_a_colour() {
    scene(&replaced(
        "diffuse = [0.8, 0.1, 0.1]",
        "diffuse = [0.8, nan, 0.1]",
    ))
    .rejected(&["material[0].diffuse", "finite"]);
}

#[test]
fn negative_infinity_in_the_camera() {
    scene(&replaced("position = [0, 0, 4]", "position = [0, 0, -inf]"))
        .rejected(&["camera.position", "finite"]);
}

#[test]
fn camera_beyond_the_coordinate_range() {
    scene(&replaced(
        "position = [0, 0, 4]",
        "position = [1e308, -1e308, 1e308]",
    ))
    .rejected(&["camera.position", "±1e18"]);
}

/// Found by `random_scene_values_never_panic`: a sphere centre beyond f32's range gave
/// the BVH builder a NaN bounding box (obvhs asserts in debug builds).
#[test]
fn sphere_centre_beyond_f32() {
    scene(&replaced("center = [0, 0, 0]", "center = [3.5e38, 0, 0]"))
        .rejected(&["sphere[0].center", "±1e18"]);
}

#[test]
fn huge_radius() {
    scene(&replaced("radius = 1", "radius = 1e300")).rejected(&["sphere[0].radius", "±1e18"]);
}

/// Found by `random_scene_values_never_panic`: `ambient = [3.9e39, 0, 0]` is finite in
/// f64 but infinite in the renderer's f32, and made NaN pixels.
#[test]
fn colour_beyond_a_million() {
    scene(&replaced(
        "[shading]",
        "[shading]\nambient = [3.9e39, 0, 0]",
    ))
    .rejected(&["shading.ambient", "0..=1e6"]);
}

#[test]
fn light_colour_beyond_a_million() {
    scene(&replaced(
        "cutoff = 30",
        "cutoff = 30\ndiffuse = [2e6, 1, 1]",
    ))
    .rejected(&["light[1].diffuse", "0..=1e6"]);
}

/// Valid by `docs/lighting.md` (kc > 0): the light is absurdly bright, and the image saturates
/// instead of turning to inf or NaN.
#[test]
fn attenuation_that_all_but_vanishes_renders_finite() {
    let text = replaced(
        "attenuation = [1, 0.1, 0]",
        "attenuation = [1e-30, 0, 1e-30]",
    );
    run_with(
        "bad.toml",
        text.as_bytes(),
        &[("tri.obj", TRIANGLE)],
        &[],
        true,
    )
    .accepted(&[]);
}

#[test]
fn linear_fog_beyond_the_coordinate_range() {
    let text = format!("{BASE}\n[depth_cue]\nmode = \"linear\"\nstart = -1e300\nend = 1e300\n");
    scene(&text).rejected(&["depth_cue.start", "±1e18"]);
}

#[test]
fn mesh_scaled_beyond_f32_is_left_out_with_a_warning() {
    let text = MESH_SCENE.replace("file = \"m.obj\"", "file = \"m.obj\"\nscale = 1e300");
    run_with(
        "scene.toml",
        text.as_bytes(),
        &[("m.obj", TRIANGLE)],
        &[],
        true,
    )
    .accepted(&["3 vertices are not finite"]);
}

#[test]
fn output_file_must_end_in_its_format() {
    for (line, key, ending) in [
        ("png = \"x.exr\"", "output.png", ".png, got \"x.exr\""),
        ("png = \".\"", "output.png", ".png, got \".\""),
        ("exr = \"out.png\"", "output.exr", ".exr, got \"out.png\""),
    ] {
        let text = replaced("exposure = 0", &format!("exposure = 0\n{line}"));
        scene(&text).rejected(&[key, &format!("expected a file name ending in {ending}")]);
    }
}

#[test]
fn nan_exposure() {
    scene(&replaced("exposure = 0", "exposure = nan")).rejected(&["output.exposure", "finite"]);
}

// ---- materials ---------------------------------------------------------------------------

#[test]
fn duplicate_material_name() {
    let text = replaced(
        "[[mesh]]",
        "[[material]]\nname = \"red\"\ndiffuse = [1, 0, 0]\n\n[[mesh]]",
    );
    scene(&text).rejected(&["material[1].name", "\"red\"", "material[0]"]);
}

#[test]
fn dangling_material_name_suggests_the_name_meant() {
    let text = replaced(
        "radius = 1\nmaterial = \"red\"",
        "radius = 1\nmaterial = \"rde\"",
    );
    scene(&text).rejected(&["sphere[0].material", "\"rde\"", "did you mean \"red\"?"]);
}

#[test]
fn mesh_with_a_dangling_material() {
    scene(&replaced(
        "file = \"tri.obj\"\nmaterial = \"red\"",
        "file = \"tri.obj\"\nmaterial = \"blue\"",
    ))
    .rejected(&["mesh[0].material", "\"blue\""]);
}

// ---- lights, modes, camera ---------------------------------------------------------------

#[test]
fn unknown_light_type() {
    scene(&replaced("type = \"spot\"", "type = \"spotlight\"")).rejected(&[
        "light[1].type",
        "`spotlight`",
        "directional, point, spot",
    ]);
}

#[test]
fn unknown_shading_mode() {
    scene(&replaced("mode = \"lit\"", "mode = \"lti\""))
        .rejected(&["shading.mode", "did you mean `lit`?"]);
}

#[test]
fn unknown_specular_model() {
    scene(&replaced("model = \"phong\"", "model = \"blin\""))
        .rejected(&["shading.model", "did you mean `blinn`?"]);
}

#[test]
fn unknown_tonemap() {
    scene(&replaced(
        "exposure = 0",
        "exposure = 0\ntonemap = \"filmic\"",
    ))
    .rejected(&["output.tonemap", "clamp, reinhard, aces"]);
}

#[test]
fn directional_light_with_a_position() {
    scene(&replaced(
        "type = \"point\"",
        "type = \"directional\"\ndirection = [0, 0, -1]",
    ))
    .rejected(&["light[0].position", "directional"]);
}

#[test]
fn point_light_without_a_position() {
    scene(&replaced("position = [2, 2, 2]\n", "")).rejected(&["light[0].position"]);
}

#[test]
fn camera_up_parallel_to_the_view_direction() {
    scene(&replaced("up = [0, 1, 0]", "up = [0, 0, -3]")).rejected(&["camera.up", "parallel"]);
}

#[test]
fn camera_looking_at_itself() {
    scene(&replaced("look_at = [0, 0, 0]", "look_at = [0, 0, 4]")).rejected(&["camera.look_at"]);
}

// ---- --set -------------------------------------------------------------------------------

/// [`BASE`] rendered with `--set` and `value`.
fn set(value: &str) -> Run {
    set_on(BASE, value)
}

/// The scene `text` (with [`TRIANGLE`] beside it) rendered with `--set` and `value`.
fn set_on(text: &str, value: &str) -> Run {
    let args = ["--set".to_string(), value.to_string()];
    run_args(
        "bad.toml",
        text.as_bytes(),
        &[("tri.obj", TRIANGLE)],
        &[],
        false,
        &args,
    )
}

/// More after a `--set` value is an error, not dropped.
#[test]
fn set_value_with_more_after_it() {
    for value in ["image.width=8\nbogus=1", "image.width=8\n[image]\nwidth=3"] {
        set(value).rejected(&["--set image.width", "the value must be one TOML value"]);
    }
}

/// An error in a key `--set` gave names the override with its index (`--set light.1.bogus`).
#[test]
fn set_names_the_index_of_a_table() {
    set("light.1.bogus=1").rejected(&["--set light.1.bogus", "unknown key in [[light]]"]);
    set("light.1.direction=[0, 0, -1, 0]")
        .rejected(&["--set light.1.direction", "expected an array of 3 numbers"]);
}

/// A value an override set that validation refuses names the override beside the key;
/// one at a key no override touched does not.
#[test]
fn set_values_refused_by_validation_name_the_override() {
    set("sphere.0.radius=-1").rejected(&[
        "sphere[0].radius (--set sphere.0.radius)",
        "expected a radius > 0",
    ]);
    set("light.1.cutoff=120").rejected(&["light[1].cutoff (--set light.1.cutoff)"]);
    set_on(&replaced("radius = 1", "radius = -1"), "image.height=5")
        .rejected(&["sphere[0].radius: expected a radius > 0"]);
}

/// With `--set`, an error of the file itself is still shown where it is in the file.
#[test]
fn set_leaves_the_place_of_an_error_in_the_file() {
    let text = replaced("width = 8", "widht = 8");
    let line = line_of(&text, "widht");
    set_on(&text, "image.height=5").rejected(&["image.widht", &format!("line {line}")]);
}

// ---- meshes: missing files ---------------------------------------------------------------

/// The operating system's reason is given once (in the message, not also as its source).
#[test]
fn missing_scene_file_says_why_once() {
    for (folder, why) in [(false, "No such file"), (true, "Is a directory")] {
        let dir = tempfile::tempdir().unwrap();
        let scene = dir.path().join("nope.toml");
        if folder {
            std::fs::create_dir(&scene).unwrap();
        }
        let run = run_on(dir, scene, &[], false, &[]);
        run.rejected(&[why]);
        assert_eq!(run.stderr().matches(why).count(), 1, "{}", run.stderr());
    }
}

#[test]
fn missing_obj_names_the_path_as_written_and_as_resolved() {
    let run = scene(&replaced(
        "file = \"tri.obj\"",
        "file = \"models/nope.obj\"",
    ));
    let resolved = run.dir.path().join("models").join("nope.obj");
    run.rejected(&[
        "mesh[0].file",
        "\"models/nope.obj\"",
        &format!("(resolved: {})", resolved.display()),
        "No such file",
    ]);
}

#[test]
fn obj_that_is_a_folder() {
    let run = run_with(
        "scene.toml",
        MESH_SCENE.replace("m.obj", "models").as_bytes(),
        &[("models/x.obj", TRIANGLE)],
        &[],
        false,
    );
    run.rejected(&["mesh[0].file", "not a regular file"]);
}

#[test]
fn missing_mtl_warns_and_falls_back() {
    let obj = b"mtllib nope.mtl\nusemtl shiny\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[]).accepted(&["\"nope.mtl\"", "default material"]);
}

#[test]
fn usemtl_of_an_undefined_material_warns() {
    let obj = b"mtllib m.mtl\nusemtl blue\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[("m.mtl", RED_MTL)]).accepted(&[
        "m.obj: line 2: `usemtl blue`",
        "the default material is used",
    ]);
}

/// A byte-order mark at the start of an OBJ or MTL file is skipped (the first line and the
/// materials are read), as are CRs before LFs: the same image as without them.
#[test]
fn obj_and_mtl_with_a_byte_order_mark_or_crlf_render_the_same() {
    let render = |obj: &[u8], mtl: &[u8]| {
        let run = mesh(obj, &[("m.mtl", mtl)]);
        run.accepted(&[]);
        assert!(!run.stderr().contains("warning"), "{}", run.stderr());
        run.png()
    };
    let plain = render(TRIANGLE, b"");
    assert!(render(&bom(TRIANGLE), b"") == plain, "an OBJ with a BOM");
    assert!(render(&crlf(TRIANGLE), b"") == plain, "an OBJ with CRLF");
    let red = render(RED_OBJ, RED_MTL);
    assert!(red != plain, "the MTL's material was not used");
    assert!(render(RED_OBJ, &bom(RED_MTL)) == red, "an MTL with a BOM");
    assert!(
        render(&crlf(RED_OBJ), &crlf(RED_MTL)) == red,
        "OBJ and MTL with CRLF"
    );
}

#[test]
fn mtl_that_is_not_a_regular_file_is_not_read() {
    // Reading /dev/zero as text would never end.
    let obj = b"mtllib /dev/zero\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[]).accepted(&["/dev/zero", "not a regular file"]);
}

#[test]
fn missing_texture_in_an_mtl_warns_and_falls_back() {
    let obj = b"mtllib m.mtl\nusemtl t\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
    let mtl: &[u8] = b"newmtl t\nKd 1 1 1\nmap_Kd nope.png\n";
    mesh(obj, &[("m.mtl", mtl)]).accepted(&["map_Kd \"nope.png\"", "untextured"]);
}

#[test]
fn missing_texture_named_by_the_scene_is_an_error() {
    let text = replaced("shininess = 10", "shininess = 10\ntexture = \"nope.png\"");
    scene(&text).rejected(&["material[0].texture", "\"nope.png\"", "resolved"]);
}

#[test]
fn texture_that_is_not_an_image() {
    let text = replaced("shininess = 10", "shininess = 10\ntexture = \"t.png\"");
    run_with(
        "bad.toml",
        text.as_bytes(),
        &[("tri.obj", TRIANGLE), ("t.png", b"not a png at all")],
        &[],
        false,
    )
    .rejected(&["material[0].texture", "\"t.png\"", "cannot read texture"]);
}

#[test]
fn broken_mtl_warns_with_its_line() {
    let obj = b"mtllib m.mtl\nusemtl a\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    let mtl: &[u8] = b"newmtl a\nKd 1 0 0\nKs 1 x\n";
    mesh(obj, &[("m.mtl", mtl)]).accepted(&["\"m.mtl\"", "line 3", "`Ks`"]);
}

// ---- meshes: broken OBJ files ------------------------------------------------------------

#[test]
fn face_index_out_of_range() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 9\n";
    mesh(obj, &[]).rejected(&["mesh[0].file", "\"m.obj\"", "line 4", "vertex 9", "only 3"]);
}

#[test]
fn face_normal_index_out_of_range() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n";
    mesh(obj, &[]).rejected(&["line 5", "normal 2", "only 1"]);
}

#[test]
fn relative_face_index_before_the_first_vertex() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf -1 -2 -4\n";
    mesh(obj, &[]).rejected(&["line 4", "-4"]);
}

/// tobj resolves this relative index to nearly `usize::MAX` and multiplies it by 2: a
/// panic ("attempt to multiply with overflow") in builds with overflow checks, as debug
/// builds and the fuzz build have. It is refused before tobj sees it.
#[test]
fn relative_index_that_overflowed_tobj() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvt 0 0\nf 1/-9223372036854775807 2/1 3/1\n";
    mesh(obj, &[]).rejected(&["line 5", "texture coordinate index", "before the first"]);
}

#[test]
fn face_index_zero() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 0 1 2\n";
    mesh(obj, &[]).rejected(&["line 4", "index 0"]);
}

#[test]
fn face_index_beyond_any_integer() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 99999999999999999999999\n";
    mesh(obj, &[]).rejected(&["line 4", "not a vertex index"]);
}

#[test]
fn face_vertex_with_four_parts() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1/1/1/1 2 3\n";
    mesh(obj, &[]).rejected(&["line 4", "`1/1/1/1`"]);
}

#[test]
fn vertex_with_two_coordinates() {
    let obj = b"v -1 -1 0\nv 1 -1\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[]).rejected(&["line 2", "three numbers"]);
}

#[test]
fn vertex_with_a_word_for_a_coordinate() {
    let obj = b"v -1 -1 0\nv 1 -1 zero\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[]).rejected(&["line 2", "`zero`"]);
}

#[test]
fn vertex_with_w_of_zero() {
    let obj = b"v -1 -1 0 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[]).rejected(&["line 1", "w = 0"]);
}

#[test]
fn some_vertices_coloured_and_some_not() {
    let obj = b"v -1 -1 0 1 0 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    mesh(obj, &[]).rejected(&["line 2", "colour"]);
}

#[test]
fn obj_of_garbage_bytes() {
    let garbage: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    mesh(&garbage, &[]).rejected(&["mesh[0].file", "not UTF-8"]);
}

#[test]
fn obj_that_is_a_png() {
    let png = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/images/cornell.png"))
        .unwrap();
    mesh(&png, &[]).rejected(&["mesh[0].file", "line 1", "not UTF-8"]);
}

#[test]
fn obj_with_one_endless_line() {
    let endless = vec![b'x'; 3 << 20];
    mesh(&endless, &[]).rejected(&["line 1", "longer than"]);
}

#[test]
fn usemtl_without_a_name() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nusemtl\nf 1 2 3\n";
    mesh(obj, &[]).rejected(&["line 4", "usemtl"]);
}

// ---- meshes: odd but fine ----------------------------------------------------------------

#[test]
fn nan_vertices_are_left_out_with_a_warning() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv nan 0 0\nf 1 2 3\nf 1 2 4\n";
    mesh(obj, &[]).accepted(&["not finite"]);
}

#[test]
fn infinite_vertices_are_left_out_with_a_warning() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv inf -inf 0\nf 1 2 3\nf 1 2 4\n";
    mesh(obj, &[]).accepted(&["not finite"]);
}

#[test]
fn degenerate_faces_are_left_out_with_a_warning() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 -1 0\nf 1 2 3\nf 1 1 1\nf 1 2 4\n";
    mesh(obj, &[]).accepted(&["2 faces have no area"]);
}

#[test]
fn empty_mesh_renders_the_background() {
    mesh(b"", &[]).accepted(&["no faces"]);
}

#[test]
fn mesh_of_vertices_only() {
    mesh(b"# points only\nv 0 0 0\nv 1 1 1\np 1 2\n", &[]).accepted(&["no faces"]);
}

#[test]
fn polylines_are_left_out_with_a_warning() {
    let obj = b"v -1 -1 0\nv 1 -1 0\nv 0 1 0\nl 1 2 3\nf 1 2 3\n";
    mesh(obj, &[]).accepted(&["line 4", "polyline"]);
}

#[test]
fn nan_texture_coordinates_and_colours_are_replaced() {
    let obj = b"mtllib m.mtl\nusemtl t\nv -1 -1 0 nan 0 0\nv 1 -1 0 1 inf 0\nv 0 1 0 0 0 1\n\
                vt nan 0\nvt 1e30 0\nvt 0 1\nf 1/1 2/2 3/3\n";
    let mtl: &[u8] = b"newmtl t\nKd 1 1 1\nmap_Kd t.png\n";
    let png =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/models/spot_texture.png"))
            .unwrap();
    mesh(obj, &[("m.mtl", mtl), ("t.png", &png)]).accepted(&[
        "texture coordinates are not finite",
        "vertex colours are not finite",
    ]);
}

#[test]
fn mtl_values_that_are_not_finite_fall_back() {
    let obj = b"mtllib m.mtl\nusemtl a\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    let mtl: &[u8] = b"newmtl a\nKd inf 0 0\nKs nan nan nan\nNs inf\nd nan\n";
    mesh(obj, &[("m.mtl", mtl)]).accepted(&["Kd, Ks, d, Ns not finite"]);
}

#[test]
fn huge_but_finite_coordinates() {
    let obj = b"v -1e37 -1e37 0\nv 1e37 -1e37 0\nv 0 1e37 0\nf 1 2 3\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 4 5 6\n";
    mesh(obj, &[]).accepted(&[]);
}

// ---- what the fuzzers found --------------------------------------------------------------

/// `Kd` with one number (which MTL allows: r = g = b), a panic inside tobj
/// (`parse_float3` unwraps a three-element conversion; found by the `obj` fuzz target), is
/// spelled out as three numbers before tobj reads it.
#[test]
fn fuzz_mtl_colour_of_one_number_panicked_in_tobj() {
    let obj = b"mtllib m.mtl\nusemtl grey\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n";
    let mtl: &[u8] = b"newmtl grey\nKa 0.1\nKd 0.8 \nKs 1\n";
    let run = mesh(obj, &[("m.mtl", mtl)]);
    run.accepted(&[]);
    assert!(!run.stderr().contains("warning"), "{}", run.stderr());
}

/// Every input the fuzz targets ever crashed on, kept in the targets' formats under
/// `tests/bad_input/fuzz-obj` (OBJ, then `%%MTL%%` and the MTL) and
/// `tests/bad_input/fuzz-scene` (scene text): each ends in a clean error or a
/// render, never a panic or a hang.
#[test]
fn fuzz_findings_replay_cleanly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_input");
    let mut replayed = 0;
    for (kind, target) in [("fuzz-obj", true), ("fuzz-scene", false)] {
        let Ok(entries) = std::fs::read_dir(root.join(kind)) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).collect();
        paths.sort();
        for path in paths {
            let data = std::fs::read(&path).unwrap();
            let run = if target {
                replay_obj(&data)
            } else {
                replay_scene(&data)
            };
            let err = run.stderr();
            let code = run.out.status.code();
            assert!(
                code == Some(0) || code == Some(1),
                "{}: exit {code:?}:\n{err}",
                path.display()
            );
            assert!(
                !err.contains("panicked"),
                "{}: panicked:\n{err}",
                path.display()
            );
            if code == Some(1) {
                let previous = std::fs::read(run.dir.path().join("out.png")).unwrap();
                assert!(previous == PREVIOUS, "{}: out.png changed", path.display());
            }
            replayed += 1;
        }
    }
    assert!(replayed > 0, "no fuzz findings under {}", root.display());
}

/// The `obj` fuzz target's input: the OBJ file, then after a line `%%MTL%%` the MTL file.
fn replay_obj(data: &[u8]) -> Run {
    const MARKER: &[u8] = b"\n%%MTL%%\n";
    let (obj, mtl) = match data.windows(MARKER.len()).position(|w| w == MARKER) {
        Some(i) => (&data[..i + 1], Some(&data[i + MARKER.len()..])),
        None => (data, None),
    };
    let scene = MESH_SCENE.replace("m.obj", "fuzz.obj");
    let mut files = vec![("fuzz.obj", obj)];
    if let Some(mtl) = mtl {
        files.push(("fuzz.mtl", mtl));
    }
    run_with("scene.toml", scene.as_bytes(), &files, &[], false)
}

/// The `scene` fuzz target's input: scene text, JSON if it starts with `{`; `#set K=V`
/// lines become `--set` overrides.
fn replay_scene(data: &[u8]) -> Run {
    let text = String::from_utf8_lossy(data);
    let mut args = Vec::new();
    let mut body = String::new();
    for line in text.lines() {
        match line.strip_prefix("#set ").filter(|kv| kv.contains('=')) {
            Some(kv) => args.extend(["--set".to_string(), kv.to_string()]),
            None => {
                body.push_str(line);
                body.push('\n');
            }
        }
    }
    let name = if body.trim_start().starts_with('{') {
        "bad.json"
    } else {
        "bad.toml"
    };
    run_args(name, body.as_bytes(), &[], &[], false, &args)
}

// ---- random values -----------------------------------------------------------------------

mod random_values {
    //! Scenes whose numbers are drawn from ordinary ranges, each now and then replaced by
    //! a hostile value (NaN, an infinity, huge, tiny, negative, zero), with optional keys
    //! left out at random: loading never panics, and a scene that loads renders (tiny)
    //! with no NaN in it.

    use proptest::prelude::*;
    use std::path::Path;

    /// A number from `lo..hi`, or (one time in `1 / (1 + odds)`) a hostile one.
    fn number(lo: f64, hi: f64) -> impl Strategy<Value = String> {
        prop_oneof![
            24 => (lo..hi).prop_map(|x| format!("{x:?}")),
            1 => prop_oneof![
                Just("nan"), Just("-nan"), Just("inf"), Just("-inf"), Just("0.0"), Just("-0.0"),
                Just("1e308"), Just("-1e308"), Just("1e-320"), Just("3.5e38"), Just("1e30"),
                Just("-1e30"), Just("90.0"), Just("180.0"), Just("-1.0"), Just("1e-30"),
            ]
            .prop_map(str::to_string),
            1 => any::<f64>().prop_map(|x| if x.is_finite() { format!("{x:e}") } else { "0.0".into() }),
        ]
    }

    fn int(lo: i64, hi: i64) -> impl Strategy<Value = String> {
        prop_oneof![
            24 => (lo..hi).prop_map(|x| x.to_string()),
            1 => prop_oneof![Just(0i64), Just(-1), Just(32768), Just(32769), Just(4097), Just(i64::MAX)]
                .prop_map(|x| x.to_string()),
        ]
    }

    fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = String> {
        (number(lo, hi), number(lo, hi), number(lo, hi))
            .prop_map(|(a, b, c)| format!("[{a}, {b}, {c}]"))
    }

    fn colour() -> impl Strategy<Value = String> {
        prop_oneof![
            vec3(0.0, 1.0),
            (vec3(0.0, 1.0), number(0.0, 1.0))
                .prop_map(|(rgb, a)| format!("{}, {a}]", rgb.trim_end_matches(']'))),
        ]
    }

    /// `key = value` with probability 2/3, else nothing.
    fn maybe(
        key: &'static str,
        value: impl Strategy<Value = String>,
    ) -> impl Strategy<Value = String> {
        proptest::option::weighted(0.67, value)
            .prop_map(move |v| v.map_or(String::new(), |v| format!("{key} = {v}\n")))
    }

    fn one_of(names: &'static [&'static str]) -> impl Strategy<Value = String> {
        proptest::sample::select(names).prop_map(|s| format!("\"{s}\""))
    }

    fn light() -> impl Strategy<Value = String> {
        let colours = (
            maybe("ambient", colour()),
            maybe("diffuse", colour()),
            maybe("specular", colour()),
        )
            .prop_map(|(a, d, s)| format!("{a}{d}{s}"));
        let directional =
            vec3(-1.0, 1.0).prop_map(|d| format!("type = \"directional\"\ndirection = {d}\n"));
        let point = (vec3(-4.0, 4.0), maybe("attenuation", vec3(0.0, 1.0)))
            .prop_map(|(p, a)| format!("type = \"point\"\nposition = {p}\n{a}"));
        let spot = (
            vec3(-4.0, 4.0),
            maybe("direction", vec3(-1.0, 1.0)),
            maybe("attenuation", vec3(0.0, 1.0)),
            maybe("cutoff", number(0.0, 90.0)),
            maybe("exponent", number(0.0, 64.0)),
        )
            .prop_map(|(p, d, a, c, e)| format!("type = \"spot\"\nposition = {p}\n{d}{a}{c}{e}"));
        (prop_oneof![directional, point, spot], colours)
            .prop_map(|(l, c)| format!("[[light]]\n{l}{c}"))
    }

    fn scene() -> impl Strategy<Value = String> {
        let image = (
            maybe("width", int(1, 12)),
            maybe("height", int(1, 12)),
            maybe("samples", int(1, 4)),
            maybe("background", colour()),
        )
            .prop_map(|(a, b, c, d)| format!("[image]\n{a}{b}{c}{d}"));
        let output = (
            maybe("exposure", number(-4.0, 4.0)),
            maybe("tonemap", one_of(&["clamp", "reinhard", "aces"])),
        )
            .prop_map(|(a, b)| format!("[output]\n{a}{b}"));
        let lens = prop_oneof![
            maybe("fov", number(1.0, 179.0)),
            maybe("height", number(0.1, 8.0)).prop_map(|h| format!("type = \"orthographic\"\n{h}")),
        ];
        let camera = (
            vec3(-8.0, 8.0),
            vec3(-1.0, 1.0),
            maybe("up", vec3(-1.0, 1.0)),
            lens,
        )
            .prop_map(|(p, l, u, lens)| {
                format!("[camera]\nposition = {p}\nlook_at = {l}\n{u}{lens}")
            });
        let shading = (
            maybe(
                "mode",
                one_of(&[
                    "lit",
                    "unlit",
                    "depth",
                    "normals",
                    "components",
                    "wireframe",
                    "primid",
                ]),
            ),
            maybe("model", one_of(&["phong", "blinn"])),
            maybe("ambient", colour()),
            maybe("two_sided", one_of(&["x"]).prop_map(|_| "true".to_string())),
            maybe(
                "local_viewer",
                one_of(&["x"]).prop_map(|_| "false".to_string()),
            ),
        )
            .prop_map(|(a, b, c, d, e)| format!("[shading]\n{a}{b}{c}{d}{e}"));
        let material = (
            maybe("diffuse", colour()),
            maybe("specular", colour()),
            maybe("emission", colour()),
            maybe("shininess", number(0.0, 128.0)),
        )
            .prop_map(|(d, s, e, n)| format!("[[material]]\nname = \"m\"\n{d}{s}{e}{n}"));
        let sphere = (
            vec3(-2.0, 2.0),
            number(0.1, 2.0),
            maybe("material", Just("\"m\"".to_string())),
        )
            .prop_map(|(c, r, m)| format!("[[sphere]]\ncenter = {c}\nradius = {r}\n{m}"));
        let fog = prop_oneof![
            (number(0.0, 4.0), number(4.0, 20.0))
                .prop_map(|(s, e)| format!("mode = \"linear\"\nstart = {s}\nend = {e}\n")),
            (one_of(&["exp", "exp2"]), number(0.0, 2.0))
                .prop_map(|(m, d)| format!("mode = {m}\ndensity = {d}\n")),
        ];
        let fog = (fog, maybe("color", colour())).prop_map(|(f, c)| format!("[depth_cue]\n{f}{c}"));
        let depth = (
            maybe("axis", vec3(-1.0, 1.0)),
            maybe(
                "range",
                (number(-4.0, 0.0), number(0.5, 8.0)).prop_map(|(a, b)| format!("[{a}, {b}]")),
            ),
        )
            .prop_map(|(a, r)| format!("[depth_shading]\n{a}{r}"));
        (
            image,
            output,
            camera,
            shading,
            proptest::collection::vec(light(), 0..3),
            material,
            proptest::collection::vec(sphere, 0..3),
            proptest::option::of(fog),
            depth,
        )
            .prop_map(|(i, o, c, s, l, m, sp, f, d)| {
                format!(
                    "{i}\n{o}\n{c}\n{s}\n{}\n{m}\n{}\n{}\n{d}\n",
                    l.join("\n"),
                    sp.join("\n"),
                    f.unwrap_or_default()
                )
            })
    }

    #[test]
    fn random_scene_values_never_panic() {
        // The nested strategies need more stack than a test thread has (in debug builds).
        // Validation refuses what this finds otherwise: colours beyond f32's range (an
        // ambient of 3.9e39 gives NaN pixels) and sphere centres beyond it (a NaN box).
        let check = || {
            // Deterministic by default (the same 512 scenes on every run, so CI is never
            // flaky); RAYLIT_PROPTEST_RANDOM=1 draws new ones, RAYLIT_PROPTEST_CASES=N more.
            use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
            let cases = std::env::var("RAYLIT_PROPTEST_CASES")
                .ok()
                .and_then(|n| n.parse().ok())
                .unwrap_or(512);
            let config = ProptestConfig {
                cases,
                failure_persistence: None,
                ..ProptestConfig::default()
            };
            let mut runner = if std::env::var_os("RAYLIT_PROPTEST_RANDOM").is_some() {
                TestRunner::new(config)
            } else {
                TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
            };
            let result = runner.run(&scene(), |text| {
                let path = Path::new("/nonexistent/random.toml");
                let loaded = raylit::Scene::from_str(&text, path, &[]);
                if let Ok(mut scene) = loaded {
                    scene.image.width = scene.image.width.min(8);
                    scene.image.height = scene.image.height.min(6);
                    scene.image.samples = scene.image.samples.min(2);
                    let film = raylit::render(&scene);
                    for c in &film.color {
                        prop_assert!(
                            c.iter().all(|x| !x.is_nan()),
                            "NaN colour {:?} from\n{}",
                            c,
                            text
                        );
                    }
                }
                Ok(())
            });
            if let Err(e) = result {
                panic!("{e}");
            }
        };
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(check)
            .unwrap()
            .join()
            .unwrap();
    }
}
