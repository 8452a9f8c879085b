//! `render --views` and `views orbit`: every view byte for byte the single render with its
//! camera (look-at through `--set camera.…`, K + pose in both conventions through a fresh
//! renderer), templates, errors before anything renders, and orbit cameras' geometry.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::{DMat3, DVec3};
use raylit::views::{self, Template};
use raylit::{output, Precision, Renderer, Scene};

fn raylit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raylit"))
        .args(args)
        .output()
        .expect("raylit runs")
}

fn scene_path(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

/// Look-at views of the bunny from three sides (one with a tilted up and another fov):
/// each view's PNG and EXR equal those of `raylit render --set camera.…`.
#[test]
fn look_at_views_equal_single_renders() {
    let dir = tempfile::tempdir().unwrap();
    let cams = [
        ([0.3, 0.2, 0.25], [-0.017, 0.1, 0.0], [0.0, 1.0, 0.0], 45.0),
        (
            [-0.25, 0.05, -0.2],
            [0.0, 0.12, 0.01],
            [0.2, 1.0, 0.0],
            30.0,
        ),
        (
            [0.01, 0.4, 0.05],
            [-0.017, 0.1, 0.0],
            [0.0, 0.0, -1.0],
            60.0,
        ),
    ];
    let lines: Vec<String> = (cams.iter().enumerate())
        .map(|(i, (p, l, u, f))| {
            serde_json::json!({"name": format!("v{i}"), "position": p, "look_at": l, "up": u, "fov": f})
                .to_string()
        })
        .collect();
    let list = dir.path().join("views.jsonl");
    std::fs::write(&list, lines.join("\n") + "\n").unwrap();
    let png = dir.path().join("{index:03}.png");
    let exr = dir.path().join("{name}.exr");
    let scene = scene_path("bunny.toml");
    let size = ["--width", "96", "--height", "72", "--samples", "2"];
    let mut args = vec!["render", &scene, "--views", list.to_str().unwrap()];
    args.extend(size);
    args.extend(["-o", png.to_str().unwrap(), "-o", exr.to_str().unwrap()]);
    let out = raylit(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8_lossy(&out.stderr);
    assert!(summary.contains("rendered 3 views of 96x72"), "{summary}");
    for (i, (p, l, u, f)) in cams.iter().enumerate() {
        let single = dir.path().join("single");
        std::fs::create_dir_all(&single).unwrap();
        let (a, b) = (single.join("s.png"), single.join("s.exr"));
        let sets = [
            format!("camera.position={p:?}"),
            format!("camera.look_at={l:?}"),
            format!("camera.up={u:?}"),
            format!("camera.fov={f:?}"),
        ];
        let mut args = vec!["render", &scene, "-q"];
        args.extend(size);
        for s in &sets {
            args.extend(["--set", s]);
        }
        args.extend(["-o", a.to_str().unwrap(), "-o", b.to_str().unwrap()]);
        let out = raylit(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let view_png = std::fs::read(dir.path().join(format!("{i:03}.png"))).unwrap();
        let view_exr = std::fs::read(dir.path().join(format!("v{i}.exr"))).unwrap();
        assert!(
            view_png == std::fs::read(&a).unwrap(),
            "view {i}: PNG differs"
        );
        assert!(
            view_exr == std::fs::read(&b).unwrap(),
            "view {i}: EXR differs"
        );
    }
}

/// The rows of a camera-to-world pose from its columns (camera x, y, z) and eye.
fn pose(cols: [DVec3; 3], eye: DVec3) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (j, c) in cols.iter().chain([&eye]).enumerate() {
        for i in 0..3 {
            m[i][j] = c[i];
        }
    }
    m[3][3] = 1.0;
    m
}

/// K + pose views (OpenCV and the same cameras in OpenGL's convention) of the Cornell box
/// through one renderer: each view's files equal those of a renderer built for that camera
/// alone, and the two conventions give the same bytes.
#[test]
fn intrinsics_views_equal_single_renders_in_both_conventions() {
    let scene = Scene::load_with(
        scene_path("cornell.toml"),
        &[
            ("image.width".into(), "80".into()),
            ("image.height".into(), "60".into()),
        ],
    )
    .unwrap();
    let k = [[70.0, 0.0, 41.5], [0.0, 66.0, 28.25], [0.0, 0.0, 1.0]];
    let cam = scene.camera;
    let (eye, at) = (DVec3::from(cam.position), DVec3::from(cam.look_at));
    let mut lines = Vec::new();
    for (n, turn) in [0.0f64, 0.15, -0.3].iter().enumerate() {
        // Camera x right, y down, z forward, turned about world y; the eye moved sideways.
        let fwd = DMat3::from_rotation_y(*turn) * (at - eye).normalize();
        let right = fwd.cross(DVec3::Y).normalize();
        let down = fwd.cross(right);
        let e = eye + right * (0.3 * n as f64);
        lines.push(serde_json::json!({"K": k, "pose": pose([right, down, fwd], e)}));
        let gl = pose([right, -down, -fwd], e);
        lines.push(serde_json::json!({"K": k, "pose": gl, "convention": "opengl"}));
    }
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    let list = Path::new("cams.jsonl");
    let parsed = views::parse_views(&text, list, &scene).unwrap();
    assert_eq!(parsed.len(), 6);
    assert_eq!(parsed[3].name, "3");
    let dir = tempfile::tempdir().unwrap();
    let templates = [
        Template::parse(dir.path().join("{index}.exr").to_str().unwrap()).unwrap(),
        Template::parse(dir.path().join("{index:02}.png").to_str().unwrap()).unwrap(),
    ];
    let paths = views::output_paths(&templates, &parsed).unwrap();
    let tone = (scene.output.tonemap, scene.output.exposure);
    let mut renderer = Renderer::with_camera(&scene, parsed[0].camera, None, Precision::F32);
    views::render_views(&mut renderer, &parsed, &paths, tone, None, &|_| {}).unwrap();
    for (i, view) in parsed.iter().enumerate() {
        let alone = Renderer::with_camera(&scene, view.camera, None, Precision::F32);
        let film = alone.render(&|_| {});
        let want = [dir.path().join("want.exr"), dir.path().join("want.png")];
        output::write_all(&film, &want, tone.0, tone.1).unwrap();
        for (got, want) in paths[i].iter().zip(&want) {
            let got = std::fs::read(got).unwrap();
            assert!(got == std::fs::read(want).unwrap(), "view {i}: {want:?}");
        }
        if i % 2 == 1 {
            let cv = std::fs::read(&paths[i - 1][0]).unwrap();
            assert!(
                cv == std::fs::read(&paths[i][0]).unwrap(),
                "views {i} and {}",
                i - 1
            );
        }
    }
    // The turned views see something else.
    assert!(std::fs::read(&paths[0][0]).unwrap() != std::fs::read(&paths[2][0]).unwrap());
}

#[test]
fn templates_expand_and_collisions_are_errors() {
    let t = Template::parse("out/{name}-{index:04}-{index}.png").unwrap();
    assert_eq!(t.path(7, "cat"), PathBuf::from("out/cat-0007-7.png"));
    for bad in [
        "a{index:4}.png",
        "a{idx}.png",
        "a{index.png",
        "a}.png",
        "a{index}.jpg",
    ] {
        assert!(Template::parse(bad).is_err(), "{bad}");
    }
    let scene = Scene::load(scene_path("cornell.toml")).unwrap();
    let text = "{\"position\": [0, 0, 5], \"look_at\": [0, 0, 0], \"name\": \"a\"}\n\n\
                {\"position\": [1, 0, 5], \"look_at\": [0, 0, 0], \"name\": \"a\"}\n";
    let two = views::parse_views(text, Path::new("v.jsonl"), &scene).unwrap();
    assert_eq!(two.len(), 2, "a blank line is no view");
    let err = views::output_paths(&[Template::parse("./{name}.png").unwrap()], &two)
        .unwrap_err()
        .to_string();
    assert!(err.contains("views 0 and 1"), "{err}");
    let twice = [
        Template::parse("x{index}.png").unwrap(),
        Template::parse("./x{index}.png").unwrap(),
    ];
    assert!(views::output_paths(&twice, &two).is_err());
    assert!(views::output_paths(&[Template::parse("{index}{name}.png").unwrap()], &two).is_ok());
}

/// Bad lines and colliding templates: a non-zero exit naming the file and line (from 1),
/// and nothing written.
#[test]
fn bad_views_fail_before_rendering() {
    let good = r#"{"position": [0, 1, 6], "look_at": [0, 1, 0]}"#;
    let k = "[[50, 0, 32], [0, 50, 24], [0, 0, 1]]";
    let cases = [
        ("{\"position\": [0, 1, 6], \"look_at\": ", "line 2"),
        (r#"{"position": [0, 1, 6]}"#, "look_at"),
        (
            r#"{"position": [0, 1, 6], "look_at": [0, NaN, 0]}"#,
            "line 2",
        ),
        (
            r#"{"position": [0, 1, 6], "look_at": [0, 1, 6]}"#,
            "must differ",
        ),
        (
            r#"{"position": [0, 1, 6], "look_at": [0, 1, 0], "fov": 200}"#,
            "camera.fov",
        ),
        (
            r#"{"position": [0, 1, 6], "look_at": [0, 1, 0], "zoom": 2}"#,
            "zoom",
        ),
        (
            &format!(r#"{{"K": {k}, "pose": [[2,0,0,0],[0,1,0,0],[0,0,1,5],[0,0,0,1]]}}"#),
            "rotation",
        ),
        (
            &format!(r#"{{"K": {k}, "pose": [[1,0,0,0],[0,1,0,0],[0,0,-1,5],[0,0,0,1]]}}"#),
            "determinant",
        ),
        (&format!(r#"{{"K": {k}}}"#), "pose"),
        (
            &format!(
                r#"{{"K": {k}, "pose": [[1,0,0,0],[0,1,0,0],[0,0,1,5],[0,0,0,1]], "fov": 3}}"#
            ),
            "fov",
        ),
        (
            &format!(
                r#"{{"K": {k}, "pose": [[1,0,0,0],[0,1,0,0],[0,0,1,5],[0,0,0,1]], "convention": "dx"}}"#
            ),
            "convention",
        ),
        (r#"[1, 2]"#, "line 2"),
        (
            r#"{"position": [0, 1, 6], "look_at": [0, 1, 0], "image": {"width": 3, "height": 2}}"#,
            "image",
        ),
    ];
    let scene = scene_path("cornell.toml");
    for (line, says) in cases {
        let dir = tempfile::tempdir().unwrap();
        let list = dir.path().join("views.jsonl");
        std::fs::write(&list, format!("{good}\n{line}\n{good}\n")).unwrap();
        let out_dir = dir.path().join("out");
        std::fs::create_dir(&out_dir).unwrap();
        let t = out_dir.join("{index}.png");
        let out = raylit(&[
            "render",
            &scene,
            "--views",
            list.to_str().unwrap(),
            "-o",
            t.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{line}");
        assert!(
            err.contains(&format!("{}: line 2", list.display())),
            "{line}: {err}"
        );
        assert!(err.contains(says), "{line}: {err}");
        assert!(files(&out_dir).is_empty(), "{line}: {:?}", files(&out_dir));
    }
    // A template without {index} or {name} for three views.
    let dir = tempfile::tempdir().unwrap();
    let list = dir.path().join("views.jsonl");
    std::fs::write(&list, format!("{good}\n{good}\n{good}\n")).unwrap();
    let t = dir.path().join("same.png");
    let out = raylit(&[
        "render",
        &scene,
        "--views",
        list.to_str().unwrap(),
        "-o",
        t.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("views 0 and 1") && err.contains("same.png"),
        "{err}"
    );
    assert_eq!(files(dir.path()), vec![list]);
}

/// Orbit views: each looks at the centre from the given distance and elevation, up +y,
/// azimuths 360/N apart; the default centre and radius put the bounding sphere in view.
#[test]
fn orbit_views_look_at_the_centre() {
    let scene = scene_path("bunny.toml");
    let out = raylit(&[
        "views",
        "orbit",
        &scene,
        "--count",
        "7",
        "--elevation",
        "-25",
        "--radius",
        "2.5",
        "--center",
        "1,-2,0.5",
        "--fov",
        "35",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let c = DVec3::new(1.0, -2.0, 0.5);
    let mut azimuths = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let get = |key: &str| -> DVec3 {
            let a: [f64; 3] = serde_json::from_value(v[key].clone()).unwrap();
            DVec3::from(a)
        };
        let d = get("position") - c;
        assert_eq!(get("look_at"), c);
        assert_eq!(get("up"), DVec3::Y);
        assert_eq!(v["fov"], 35.0);
        assert_eq!(v["name"], format!("{k:04}"));
        assert!((d.length() - 2.5).abs() < 1e-12, "{k}: {}", d.length());
        assert!((d.y / d.length()).asin().to_degrees() + 25.0 < 1e-9);
        azimuths.push(d.x.atan2(d.z).to_degrees().rem_euclid(360.0));
    }
    assert_eq!(azimuths.len(), 7);
    for (k, a) in azimuths.iter().enumerate() {
        assert!((a - 360.0 * k as f64 / 7.0).abs() < 1e-9, "{k}: {a}");
    }
    // Defaults: the bunny's bounding box centre, every vertex inside the field of view.
    let out = raylit(&["views", "orbit", &scene, "--count", "4"]);
    assert!(out.status.success());
    let loaded = Scene::load(&scene).unwrap();
    let p = &loaded.triangles.positions;
    let lo = p.iter().fold(DVec3::INFINITY, |a, b| a.min(*b));
    let hi = p.iter().fold(DVec3::NEG_INFINITY, |a, b| a.max(*b));
    let fov = loaded.camera.fov.to_radians();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let at: [f64; 3] = serde_json::from_value(v["look_at"].clone()).unwrap();
        let eye: [f64; 3] = serde_json::from_value(v["position"].clone()).unwrap();
        let (at, eye) = (DVec3::from(at), DVec3::from(eye));
        assert!((at - (lo + hi) / 2.0).length() < 1e-12);
        let axis = (at - eye).normalize();
        for q in p {
            let angle = axis.angle_between(*q - eye);
            assert!(angle <= fov / 2.0 + 1e-12, "{q} outside the view");
        }
    }
    let bad = raylit(&[
        "views",
        "orbit",
        &scene,
        "--count",
        "3",
        "--elevation",
        "90",
    ]);
    assert!(!bad.status.success());
}
