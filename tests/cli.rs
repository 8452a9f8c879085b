//! The command line: outputs and their names, PNG encoding, flags, the summary line,
//! `info`, and the handling of bad scenes.

mod common;

use common::*;
use glam::DVec3;
use std::path::Path;

/// An emission-only quad filling an orthographic view: every pixel is `emission`.
fn glowing_card(emission: DVec3, alpha: f64) -> Scene {
    let camera = Camera::orthographic(v3(0.0, 0.0, 2.0), v3(0.0, 0.0, 0.0), 1.0);
    let mut scene = Scene::new(24, 16, camera);
    scene.shading.ambient = grey(0.0);
    scene.materials = vec![Material {
        ambient: grey(0.0),
        diffuse: grey(0.0),
        alpha,
        emission,
        ..Material::new("card")
    }];
    let corners = [
        v3(-1.0, -1.0, 0.0),
        v3(1.0, -1.0, 0.0),
        v3(1.0, 1.0, 0.0),
        v3(-1.0, 1.0, 0.0),
    ];
    scene.meshes = vec![Mesh::quad(corners, "card")];
    scene
}

/// A lit sphere, a flat-shaded octahedron and background: silhouettes and highlights.
fn lit_objects() -> Scene {
    let camera = Camera::perspective(v3(0.0, 0.5, 5.0), v3(0.2, 0.0, 0.0), 28.0);
    let mut scene = Scene::new(32, 24, camera);
    scene.background = [0.05, 0.1, 0.2, 0.3];
    scene.materials = vec![Material {
        diffuse: v3(0.9, 0.5, 0.2),
        specular: grey(0.8),
        shininess: 16.0,
        ..Material::new("orange")
    }];
    scene.sphere(v3(-0.8, 0.0, 0.0), 0.8, "orange");
    let mut mesh = Mesh::octahedron("orange");
    mesh.translate = v3(1.0, 0.2, -0.5);
    mesh.normal_mode = Normals::Flat;
    scene.meshes = vec![mesh];
    scene.lights = vec![
        Light::point(v3(2.0, 3.0, 4.0)),
        Light {
            diffuse: v3(0.3, 0.3, 0.6),
            ..Light::directional(v3(1.0, 0.0, -1.0))
        },
    ];
    scene
}

fn read_png(path: &Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
        .to_rgba8()
}

fn clamp(x: f64) -> f64 {
    x.min(1.0)
}

fn reinhard(x: f64) -> f64 {
    x / (1.0 + x)
}

fn aces(x: f64) -> f64 {
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// 8-bit code of a linear value: exposure, tone map, sRGB OETF, round. The value must not
/// sit near a rounding boundary, so that f32 and f64 agree on the code.
fn png_code(x: f64, exposure: f64, tone_map: fn(f64) -> f64) -> u8 {
    let v = 255.0 * linear_to_srgb(tone_map(x * exposure.exp2()));
    assert!(
        (v.fract() - 0.5).abs() > 0.05,
        "test value {x} rounds ambiguously"
    );
    v.round() as u8
}

/// Renders the card through the scene's `[output]` section, from another working
/// directory, and checks every PNG pixel and the linear EXR.
fn check_tone_map(name: &str, tone_map: fn(f64) -> f64) {
    let emission = v3(0.001, 0.18, 1.2);
    let mut scene = glowing_card(emission, 0.6);
    scene.extra_toml = format!(
        "[output]\npng = \"out/tm.png\"\nexr = \"out/tm.exr\"\ntonemap = \"{name}\"\nexposure = 0.5\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("out")).unwrap();
    let path = scene.write(dir.path());
    let out = run(raylit()
        .current_dir(elsewhere.path())
        .args(["render", "--quiet"])
        .arg(&path));
    assert_success(&out);
    let want: Vec<u8> = emission
        .to_array()
        .iter()
        .map(|&x| png_code(x, 0.5, tone_map))
        .chain([153]) // alpha 0.6, linear
        .collect();
    let png = read_png(&dir.path().join("out/tm.png"));
    assert_eq!(png.dimensions(), (24, 16));
    for (i, j, p) in png.enumerate_pixels() {
        assert_eq!(p.0.to_vec(), want, "{name}: pixel ({i}, {j})");
    }
    // The EXR stays linear: no exposure, no tone map.
    let exr = Exr::read(&dir.path().join("out/tm.exr"));
    for (name, want) in [
        ("R", emission.x),
        ("G", emission.y),
        ("B", emission.z),
        ("A", 0.6),
    ] {
        for got in exr.channel(name) {
            assert!(
                (*got as f64 - want).abs() <= RENDER_TOL,
                "EXR {name}: {got}"
            );
        }
    }
}

#[test]
fn png_clamp_tone_map_with_exposure() {
    check_tone_map("clamp", clamp);
}

#[test]
fn png_reinhard_tone_map_with_exposure() {
    check_tone_map("reinhard", reinhard);
}

#[test]
fn png_aces_tone_map_with_exposure() {
    check_tone_map("aces", aces);
}

#[test]
fn both_outputs_are_written_and_the_png_encodes_the_exr() {
    let scene = lit_objects();
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let (exr_path, png_path) = (dir.path().join("a.exr"), dir.path().join("b.png"));
    let out = run(raylit()
        .arg("render")
        .arg(&path)
        .arg("-o")
        .arg(&exr_path)
        .arg("-o")
        .arg(&png_path)
        .arg("--quiet"));
    assert_success(&out);
    let exr = Exr::read(&exr_path);
    compare(&Reference::new(&scene), &exr, &ALL_CHANNELS);
    let png = read_png(&png_path);
    assert_eq!(png.dimensions(), (32, 24));
    // Default encoding: clamp, no exposure; alpha linear.
    for (i, j, p) in png.enumerate_pixels() {
        let (i, j) = (i as usize, j as usize);
        for (k, name) in ["R", "G", "B", "A"].iter().enumerate() {
            let x = exr.at(name, i, j) as f64;
            let v = if k == 3 {
                x
            } else {
                linear_to_srgb(x.min(1.0))
            };
            let want = 255.0 * v;
            assert!(
                (p.0[k] as f64 - want).abs() <= 0.5 + 1e-3,
                "pixel ({i}, {j}) {name}: EXR {x} gives {want}, PNG has {}",
                p.0[k]
            );
        }
    }
}

#[test]
fn default_output_is_the_scene_path_with_png_extension() {
    let scene = glowing_card(v3(0.25, 0.45, 0.7), 1.0);
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write_as(dir.path(), "lamp.v2.toml");
    assert_success(&run(raylit().arg("render").arg(&path).arg("--quiet")));
    let png = read_png(&dir.path().join("lamp.v2.png"));
    assert_eq!(png.dimensions(), (24, 16));
    let want = [0.25, 0.45, 0.7].map(|x| png_code(x, 0.0, clamp));
    assert_eq!(&png.get_pixel(5, 7).0[..3], &want);
}

#[test]
fn size_flags_override_the_scene() {
    let scene = lit_objects();
    let dir = tempfile::tempdir().unwrap();
    let exr = render_in(dir.path(), &scene, &["--width", "40", "--height", "30"]);
    let mut resized = scene.clone();
    (resized.width, resized.height) = (40, 30);
    let compared = compare(&Reference::new(&resized), &exr, &ALL_CHANNELS);
    assert_coverage(&compared, 250, 450);
}

#[test]
fn several_samples_average_to_the_flat_colour() {
    let scene = glowing_card(v3(0.3, 0.5, 0.7), 0.4);
    let dir = tempfile::tempdir().unwrap();
    let exr = render_in(dir.path(), &scene, &["--samples", "9"]);
    for (name, want) in [
        ("R", 0.3),
        ("G", 0.5),
        ("B", 0.7),
        ("A", 0.4),
        ("emission.G", 0.5),
    ] {
        for got in exr.channel(name) {
            assert!((*got as f64 - want).abs() <= RENDER_TOL, "{name}: {got}");
        }
    }
}

/// `--threads` beyond 1024 is refused before any thread starts (100000 would take over
/// 20 s to start).
#[test]
fn too_many_threads_are_refused() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/lit.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = raylit()
        .arg("render")
        .arg(&scene)
        .args(["--threads", "100000", "-o"])
        .arg(dir.path().join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("100000 worker threads: expected 1 to 1024"),
        "{err}"
    );
    assert!(!dir.path().join("x.png").exists());
}

/// An output that is one of the scene's inputs (its texture, under another spelling too)
/// is refused before rendering, the texture left as it was; `--pixel` without `-o` prints
/// its pixel and writes no image.
#[test]
fn outputs_never_replace_inputs_and_a_pixel_alone_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 10, 10, 255]))
        .save(dir.path().join("t.png"))
        .unwrap();
    let texture = std::fs::read(dir.path().join("t.png")).unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "[image]\nwidth = 8\nheight = 8\n[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\n\
         [[material]]\nname = \"m\"\ntexture = \"t.png\"\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n",
    )
    .unwrap();
    for output in ["t.png", "./t.png"] {
        let out = raylit()
            .current_dir(dir.path())
            .args(["render", "s.toml", "-o", output])
            .output()
            .unwrap();
        assert!(!out.status.success(), "{output}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("which the scene reads"), "{err}");
        assert_eq!(std::fs::read(dir.path().join("t.png")).unwrap(), texture);
    }
    let out = raylit()
        .current_dir(dir.path())
        .args(["render", "s.toml", "--pixel", "4,4"])
        .output()
        .unwrap();
    assert_success(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("colour"));
    assert!(!dir.path().join("s.png").exists());
}

#[test]
fn thread_count_and_reruns_do_not_change_the_image() {
    let scene = lit_objects();
    let render = |threads: &str| {
        let dir = tempfile::tempdir().unwrap();
        render_in(
            dir.path(),
            &scene,
            &["--samples", "4", "--threads", threads],
        )
    };
    let (one, two, again) = (render("1"), render("2"), render("2"));
    for name in ALL_CHANNELS {
        let bits = |exr: &Exr| {
            exr.channel(name)
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        assert!(
            bits(&one) == bits(&two) && bits(&two) == bits(&again),
            "{name} differs"
        );
    }
    // Several samples do blend at the silhouettes.
    let alpha = one.channel("A");
    assert!(
        alpha.iter().any(|&a| a > 0.35 && a < 0.95),
        "no blended edge pixel"
    );
}

#[test]
fn json_scene_renders_like_the_same_toml_scene() {
    let scene = lit_objects();
    let dir = tempfile::tempdir().unwrap();
    let toml_path = scene.write(dir.path());
    let value: toml::Value = toml::from_str(&scene.to_toml()).unwrap();
    let json_path = dir.path().join("scene.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&value).unwrap()).unwrap();
    let render = |path: &Path, out: &str| {
        let out_path = dir.path().join(out);
        let args = ["-o", out_path.to_str().unwrap(), "--quiet"];
        assert_success(&run(raylit().arg("render").arg(path).args(args)));
        Exr::read(&out_path)
    };
    let (from_toml, from_json) = (render(&toml_path, "t.exr"), render(&json_path, "j.exr"));
    compare(&Reference::new(&scene), &from_json, &ALL_CHANNELS);
    for name in ALL_CHANNELS {
        assert!(
            from_toml.channel(name) == from_json.channel(name),
            "{name} differs"
        );
    }
}

/// Renders in `mode` and checks R, G, B at every pixel away from silhouettes.
fn check_mode(scene: &Scene, mode: &str, rgb: impl Fn(&Expected) -> DVec3) {
    let dir = tempfile::tempdir().unwrap();
    let exr = render_in(dir.path(), scene, &["--mode", mode]);
    let reference = Reference::new(scene);
    let mut compared = 0;
    for j in 0..scene.height {
        for i in 0..scene.width {
            let (expected, safe) = reference.pixel(i, j);
            if !safe || expected.z.is_infinite() {
                continue;
            }
            let want = rgb(&expected);
            let got = v3(
                exr.at("R", i, j) as f64,
                exr.at("G", i, j) as f64,
                exr.at("B", i, j) as f64,
            );
            assert!(
                (got - want).abs().max_element() <= RENDER_TOL,
                "{mode}: pixel ({i}, {j}) is {got}, expected {want}"
            );
            compared += 1;
        }
    }
    assert!(compared > 150, "only {compared} pixels compared");
}

#[test]
fn unlit_mode_shows_the_diffuse_colour() {
    check_mode(&lit_objects(), "unlit", |_| v3(0.9, 0.5, 0.2));
}

#[test]
fn normals_mode_maps_the_shading_normal_to_colour() {
    check_mode(&lit_objects(), "normals", |e| e.normal * 0.5 + 0.5);
}

#[test]
fn summary_line_reports_size_samples_triangles_and_lights() {
    let mut scene = lit_objects();
    scene.spheres.clear();
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let exr_path = dir.path().join("out.exr");
    let out = run(raylit()
        .arg("render")
        .arg(&path)
        .arg("-o")
        .arg(&exr_path)
        .args(["--width", "30", "--height", "20", "--samples", "2"]));
    assert_success(&out);
    let err = stderr_of(&out);
    let line = err
        .lines()
        .find(|l| l.starts_with("rendered "))
        .unwrap_or_else(|| panic!("no summary line in:\n{err}"));
    let fields: Vec<&str> = line.split(", ").collect();
    assert_eq!(fields.len(), 8, "{line}");
    assert_eq!(
        fields[..4],
        ["rendered 30x20", "2 spp", "8 triangles", "2 lights"],
        "{line}"
    );
    let number = |field: &str, prefix: &str, suffix: &str| -> f64 {
        field
            .strip_prefix(prefix)
            .and_then(|s| s.strip_suffix(suffix))
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("bad field {field:?} in {line}"))
    };
    // Eight triangles, 600 rays: the automatic preset builds `very_fast`.
    let bvh = number(fields[4], "bvh very_fast ", " s");
    let render = number(fields[5], "render ", " s");
    let mrays = number(fields[6], "", " Mrays/s");
    let write = number(fields[7], "write ", " s");
    assert!(
        bvh >= 0.0 && render >= 0.0 && mrays > 0.0 && write >= 0.0,
        "{line}"
    );
}

#[test]
fn quiet_render_prints_nothing_on_stderr() {
    let scene = glowing_card(grey(0.5), 1.0);
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let png = dir.path().join("q.png");
    let out = run(raylit()
        .arg("render")
        .arg(&path)
        .arg("--quiet")
        .arg("-o")
        .arg(&png));
    assert_success(&out);
    assert_eq!(stderr_of(&out).trim(), "");
    assert_eq!(read_png(&png).dimensions(), (24, 16));
}

#[test]
fn info_reports_triangles_and_lights() {
    let mut scene = lit_objects();
    scene.lights.push(Light::point(v3(0.0, 5.0, 0.0)));
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let out = run(raylit().arg("info").arg(&path));
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout).to_lowercase();
    let line_with = |word: &str, number: &str| {
        text.lines().any(|l| {
            l.contains(word)
                && l.split(|c: char| !c.is_ascii_alphanumeric())
                    .any(|t| t == number)
        })
    };
    assert!(
        line_with("triangles", "8"),
        "no triangle count 8 in:\n{text}"
    );
    assert!(line_with("lights", "3"), "no light count 3 in:\n{text}");
    // The preset the BVH was built with, and why.
    let bvh = text
        .lines()
        .find(|l| l.starts_with("bvh"))
        .expect("a bvh line");
    let named = ["very_fast", "very_slow"]
        .iter()
        .any(|p| bvh.contains(&format!(" {p} (automatic: ")));
    assert!(named, "no automatic preset in: {bvh}");
}

/// Each light with the type it is evaluated as: a spot with cutoff 180 is a point light.
#[test]
fn info_lists_each_light_type() {
    let mut scene = lit_objects();
    let spot = |cutoff| Light::spot(v3(0.0, 3.0, 1.0), v3(0.0, -1.0, 0.0), cutoff, 2.0);
    scene.lights = vec![
        Light::directional(v3(0.0, -1.0, -1.0)),
        Light::point(v3(0.0, 5.0, 0.0)),
        spot(30.0),
        spot(180.0),
        Light {
            enabled: false,
            ..spot(40.0)
        },
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let out = run(raylit().arg("info").arg(&path));
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let listed: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("light["))
        .collect();
    assert_eq!(
        listed,
        [
            "light[0] directional",
            "light[1] point",
            "light[2] spot",
            "light[3] point",
            "light[4] spot (disabled)",
        ],
        "in:\n{text}"
    );
}

// ----- bad scenes ---------------------------------------------------------------------

/// A valid scene (integers where floats go, as users write them) that the bad scenes
/// below change in one place.
const BASE_SCENE: &str = r#"[image]
width = 8
height = 6
samples = 1
background = [0, 0, 0, 0]

[camera]
type = "perspective"
position = [0, 0, 5]
look_at = [0, 0, 0]
up = [0, 1, 0]
fov = 40

[shading]
model = "phong"

[[light]]
type = "spot"
position = [0, 0, 4]
direction = [0, 0, -1]
attenuation = [1, 0.5, 0]
cutoff = 30
exponent = 2

[[material]]
name = "m"
diffuse = [0.8, 0.2, 0.2]
shininess = 10

[[mesh]]
file = "tri.obj"
material = "m"

[[sphere]]
center = [0, 0, 0]
radius = 1
material = "m"
"#;

const PREVIOUS_OUTPUT: &[u8] = b"the previous render, to be left alone";

/// Writes the scene as `bad.toml` next to a triangle OBJ and an existing `out.exr`, and
/// renders it to `out.exr`.
fn render_text(scene: &str) -> (tempfile::TempDir, std::process::Output) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("out.exr"), PREVIOUS_OUTPUT).unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, scene).unwrap();
    let out = run(raylit()
        .arg("render")
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("out.exr"))
        .arg("--quiet"));
    (dir, out)
}

fn replaced(from: &str, to: &str) -> String {
    assert!(
        BASE_SCENE.contains(from),
        "{from:?} is not in the base scene"
    );
    BASE_SCENE.replacen(from, to, 1)
}

/// The render fails with a message naming the file and `key`, without a panic, and the
/// existing output is untouched.
fn assert_rejected(scene: &str, key: &str) {
    let (dir, out) = render_text(scene);
    let err = stderr_of(&out);
    assert!(!out.status.success(), "a bad scene rendered:\n{scene}");
    assert!(
        err.contains("bad.toml"),
        "message does not name the file:\n{err}"
    );
    assert!(err.contains(key), "message does not name {key:?}:\n{err}");
    assert!(!err.contains("panicked"), "raylit panicked:\n{err}");
    let previous = std::fs::read(dir.path().join("out.exr")).unwrap();
    assert_eq!(previous, PREVIOUS_OUTPUT, "the existing output was changed");
}

#[test]
fn base_scene_of_the_bad_scene_tests_renders() {
    let (dir, out) = render_text(BASE_SCENE);
    assert_success(&out);
    assert_eq!(Exr::read(&dir.path().join("out.exr")).width, 8);
}

#[test]
fn bad_scene_malformed_toml_names_the_line() {
    let scene = replaced("radius = 1", "radius = = 1");
    let line = scene.lines().position(|l| l.contains("= =")).unwrap() + 1;
    assert_rejected(&scene, &line.to_string());
}

#[test]
fn bad_scene_unknown_key() {
    assert_rejected(&replaced("width = 8", "width = 8\nwidht = 3"), "widht");
}

#[test]
fn bad_scene_spot_cutoff_120() {
    assert_rejected(&replaced("cutoff = 30", "cutoff = 120"), "cutoff");
}

#[test]
fn bad_scene_negative_spot_exponent() {
    assert_rejected(&replaced("exponent = 2", "exponent = -1"), "exponent");
}

#[test]
fn bad_scene_negative_shininess() {
    assert_rejected(&replaced("shininess = 10", "shininess = -1"), "shininess");
}

#[test]
fn bad_scene_dangling_material_name() {
    let scene = replaced(
        "radius = 1\nmaterial = \"m\"",
        "radius = 1\nmaterial = \"nosuch\"",
    );
    assert_rejected(&scene, "nosuch");
}

#[test]
fn bad_scene_missing_obj_file() {
    assert_rejected(&replaced("tri.obj", "missing.obj"), "missing.obj");
}

#[test]
fn bad_scene_nan_value() {
    assert_rejected(&replaced("radius = 1", "radius = nan"), "radius");
}

#[test]
fn bad_scene_attenuation_that_vanishes() {
    let scene = replaced("attenuation = [1, 0.5, 0]", "attenuation = [0, 0, 0]");
    assert_rejected(&scene, "attenuation");
}

#[test]
fn bad_scene_linear_depth_cue_with_start_equal_to_end() {
    let scene = format!("{BASE_SCENE}\n[depth_cue]\nmode = \"linear\"\nstart = 2\nend = 2\n");
    assert_rejected(&scene, "start");
}

#[test]
fn missing_scene_file_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.toml");
    let out = run(raylit()
        .arg("render")
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("out.exr"))
        .arg("--quiet"));
    let err = stderr_of(&out);
    assert!(!out.status.success());
    assert!(
        err.contains("absent.toml") && !err.contains("panicked"),
        "{err}"
    );
}

/// Ctrl-C (SIGINT) during a long render stops it within a moment, exits non-zero and
/// leaves the existing output byte-for-byte as it was, with no temporary file behind.
#[cfg(unix)]
#[test]
fn interrupt_stops_promptly_and_keeps_the_old_output() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("long.toml");
    std::fs::write(
        &scene,
        "[image]\nwidth = 4000\nheight = 4000\nsamples = 64\n[camera]\nposition = [0, 0, 3]\n\
         look_at = [0, 0, 0]\n[[light]]\ntype = \"point\"\nposition = [1, 1, 3]\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
    )
    .unwrap();
    let out = dir.path().join("out.png");
    std::fs::write(&out, b"previous").unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_raylit"))
        .args([
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let sent = std::time::Instant::now();
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert!(
        sent.elapsed() < std::time::Duration::from_secs(5),
        "took {:?}",
        sent.elapsed()
    );
    assert!(!status.success());
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n != "long.toml" && n != "out.png")
        .collect();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
}

/// `raylit bench --quick` on a bundled scene: the CSV has the design's eleven columns and
/// one row per variant; the f64 row is the reference, the f32 rows (packets, one ray at a
/// time, one thread) all make the same image within 1e-4 of it, more samples per pixel
/// come closer to the 256-sample reference (without layers to the same colours), and the
/// JSON and the plot are written.
#[test]
fn bench_quick_writes_the_table_json_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/lights-spot.toml");
    let out = raylit()
        .args(["bench", "--quick", "--out"])
        .arg(dir.path())
        .arg(&scene)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("bench.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("scene,variant,precision,samples,threads,time_s,mrays_s,mshades_s,max_abs,rmse,psnr")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let max_abs = |variant: &str| -> f64 {
        let row = rows.iter().find(|r| r[1] == variant).expect(variant);
        assert!(row[5].parse::<f64>().unwrap() > 0.0, "{variant}: time");
        row[8].parse().unwrap()
    };
    assert_eq!(max_abs("f64"), 0.0);
    let f32 = max_abs("f32");
    assert!(f32 > 0.0 && f32 < 1e-4, "f32 against f64: {f32}");
    assert_eq!(max_abs("f32-single-ray"), f32);
    assert_eq!(max_abs("f32-1thread"), f32);
    // The PNG path (eight hits per SIMD pass in lit scenes) gives the same colours.
    assert_eq!(max_abs("f32-png"), f32);
    let spp = [4, 16, 64].map(|n| max_abs(&format!("spp{n}")));
    assert!(spp[0] > spp[1] && spp[1] > spp[2], "{spp:?}");
    // Several samples as for PNG output: the same colours as with layers.
    for (n, with_layers) in [4, 16, 64].into_iter().zip(spp) {
        assert_eq!(max_abs(&format!("spp{n}-png")), with_layers, "spp{n}");
    }
    for preset in [
        "fastest",
        "very_fast",
        "fast",
        "medium",
        "slow",
        "very_slow",
    ] {
        assert_eq!(max_abs(&format!("bvh-{preset}")), f32, "{preset}");
    }
    assert_eq!(rows.len(), 17);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap())
            .unwrap();
    assert!(json.to_string().contains("f32-single-ray"));
    let png = std::fs::read(dir.path().join("bench.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// `raylit bench --quick` with no scene, run from an empty directory (as after `cargo
/// install`): the built-in suite needs no file, every suite scene has its 17 rows, and the
/// f32 rows of each are within 1e-4 of its f64 reference.
#[test]
fn bench_without_scenes_runs_the_built_in_suite_from_any_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = raylit()
        .current_dir(dir.path())
        .args(["bench", "--quick", "--out", "out"])
        .output()
        .unwrap();
    assert_success(&out);
    let csv = std::fs::read_to_string(dir.path().join("out/bench.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let suite = [
        "components",
        "lights-spot",
        "sphere-mesh",
        "sphere80k",
        "torus",
        "heightfield",
    ];
    for scene in suite {
        let of_scene: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == scene).collect();
        assert_eq!(of_scene.len(), 17, "{scene}: {csv}");
        let max_abs = |variant: &str| -> f64 {
            let row = of_scene.iter().find(|r| r[1] == variant).expect(variant);
            row[8].parse().unwrap()
        };
        assert_eq!(max_abs("f64"), 0.0, "{scene}");
        let f32 = max_abs("f32");
        assert!(f32 > 0.0 && f32 < 1e-4, "{scene}: f32 against f64: {f32}");
    }
    assert_eq!(rows.len(), 17 * suite.len());
    // The printed table has the same rows.
    let table = String::from_utf8(out.stdout).unwrap();
    for scene in suite {
        let printed = table.lines().filter(|l| l.starts_with(scene)).count();
        assert_eq!(printed, 17, "{scene} in the printed table");
    }
}

/// A named scene that does not exist is an error naming it, before any scene is run, and
/// no table is printed.
#[test]
fn bench_of_a_missing_scene_fails_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/components.toml");
    let out = raylit()
        .current_dir(dir.path())
        .args(["bench", "--quick"])
        .arg(&scene)
        .arg("no-such-scene.toml")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = stderr_of(&out);
    assert!(stderr.contains("no-such-scene.toml"), "{stderr}");
    assert!(
        !stderr.contains("bench: components"),
        "ran before failing: {stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}
