//! The scene file's `[camera]` given by `K`, `pose` and `convention`: its rays are those of
//! the pinhole equations computed here in f64, equal to those of the look-at camera it
//! describes, in both conventions; it renders that camera's image; bad keys are errors
//! naming the file and the key.

use std::path::Path;

use glam::DVec3;
use raylit::camera::Camera;
use raylit::{Precision, Renderer, Scene};

const W: u32 = 64;
const H: u32 = 48;
const FOV: f64 = 40.0;

fn eye() -> DVec3 {
    DVec3::new(1.0, 1.5, 4.0)
}

fn target() -> DVec3 {
    DVec3::new(0.0, 0.4, 0.0)
}

/// The look-at camera's basis (python.md / interface.md): forward, right, up.
fn basis() -> (DVec3, DVec3, DVec3) {
    let f = (target() - eye()).normalize();
    let r = f.cross(DVec3::Y).normalize();
    (f, r, r.cross(f))
}

/// `K` of the look-at camera: square pixels, the principal point at the image centre.
fn k() -> [[f64; 3]; 3] {
    let fy = (H as f64 / 2.0) / (FOV.to_radians() / 2.0).tan();
    [
        [fy, 0.0, W as f64 / 2.0],
        [0.0, fy, H as f64 / 2.0],
        [0.0, 0.0, 1.0],
    ]
}

/// The rows of a camera-to-world pose with columns `x y z` and translation `eye`.
fn pose([x, y, z]: [DVec3; 3]) -> String {
    let e = eye();
    let rows: Vec<String> = (0..3)
        .map(|i| format!("[{:?}, {:?}, {:?}, {:?}]", x[i], y[i], z[i], e[i]))
        .collect();
    format!("[{}, [0, 0, 0, 1]]", rows.join(", "))
}

const BODY: &str = "[shading]\nmode = \"lit\"\n[[light]]\ntype = \"point\"\nposition = [3, 5, 4]\n\
    [[mesh]]\nfile = \"models/suzanne.obj\"\n[[sphere]]\ncenter = [-1.2, 0, -1]\nradius = 0.8\n";

fn scene(camera: &str) -> Scene {
    let text = format!("[image]\nwidth = {W}\nheight = {H}\n[camera]\n{camera}\n{BODY}");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/camera-test.toml");
    Scene::from_str(&text, &path, &[]).unwrap()
}

fn look_at_scene() -> Scene {
    let (e, t) = (eye(), target());
    scene(&format!(
        "position = [{:?}, {:?}, {:?}]\nlook_at = [{:?}, {:?}, {:?}]\nfov = {FOV:?}",
        e.x, e.y, e.z, t.x, t.y, t.z
    ))
}

fn pinhole_scenes() -> [Scene; 2] {
    let (f, r, u) = basis();
    let k = format!("K = {:?}", k());
    [
        scene(&format!("{k}\npose = {}", pose([r, -u, f]))),
        scene(&format!(
            "{k}\npose = {}\nconvention = \"opengl\"",
            pose([r, u, -f])
        )),
    ]
}

/// `normalize(K^-1 [x, y, 1])` turned to world space, in f64.
fn expected_direction(x: f64, y: f64) -> DVec3 {
    let (f, r, u) = basis();
    let k = k();
    let cx = (x - k[0][2]) / k[0][0];
    let cy = (y - k[1][2]) / k[1][1];
    (f + r * cx - u * cy).normalize()
}

#[test]
fn pinhole_camera_rays_are_the_look_at_cameras() {
    let look = look_at_scene();
    let pinholes = pinhole_scenes();
    let all = [
        ("look-at", &look),
        ("opencv", &pinholes[0]),
        ("opengl", &pinholes[1]),
    ];
    for (what, scene) in all {
        let cam = Camera::new(&scene.camera, W, H);
        assert!((cam.eye - eye()).length() < 1e-12, "{what}");
        for (x, y) in [
            (0.0, 0.0),
            (0.5, 0.5),
            (31.5, 23.5),
            (63.25, 47.75),
            (10.0, 40.0),
        ] {
            let (o, d) = cam.ray_f64(x, y);
            assert_eq!(o, DVec3::ZERO, "{what}");
            let want = expected_direction(x, y);
            assert!(
                (d - want).length() < 1e-12,
                "{what} ({x}, {y}): {d} vs {want}"
            );
        }
    }
    // What the pinhole's [camera] says of itself.
    let desc = pinholes[0].camera;
    assert!((desc.fov - FOV).abs() < 1e-9, "{}", desc.fov);
    let forward = DVec3::from(desc.look_at) - DVec3::from(desc.position);
    assert!((forward - basis().0).length() < 1e-12);
}

/// Rays equal within a few roundings give the same image but at a handful of pixels on
/// an edge; the depths agree wherever both hit.
#[test]
fn pinhole_scene_renders_the_look_at_image() {
    let look = look_at_scene();
    let want = Renderer::new(&look, None, Precision::F32).render(&|_| {});
    let hits = want.depth.iter().filter(|d| d.is_finite()).count();
    assert!(
        hits > 200,
        "the view sees the mesh and sphere: {hits} pixels"
    );
    for s in &pinhole_scenes() {
        let got = Renderer::new(s, None, Precision::F32).render(&|_| {});
        let differ = (got.color.iter().zip(&want.color))
            .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| (x - y).abs() > 1e-3))
            .count();
        assert!(differ <= 5, "{differ} pixels differ");
        for (a, b) in got.depth.iter().zip(&want.depth) {
            if a.is_finite() && b.is_finite() {
                assert!((a - b).abs() <= 1e-3 * b, "{a} vs {b}");
            }
        }
    }
}

#[test]
fn bad_pinhole_keys_name_the_file_and_key() {
    let (f, r, u) = basis();
    let k = format!("K = {:?}", k());
    let p = format!("pose = {}", pose([r, -u, f]));
    let cases = [
        (format!("{k}\n{p}\nfov = 30"), "camera.fov"),
        (format!("{k}\n{p}\nposition = [0, 0, 1]"), "camera.position"),
        (
            format!("{k}\n{p}\nconvention = \"dx\""),
            "camera.convention",
        ),
        (k.clone(), "camera.pose"),
        (p.clone(), "camera.K"),
        (
            format!("K = [[10, 1, 5], [0, 10, 5], [0, 0, 1]]\n{p}"),
            "camera.K",
        ),
        (
            format!("{k}\npose = {}", pose([r * 2.0, -u, f])),
            "camera.pose",
        ),
        ("look_at = [0, 0, 0]".to_string(), "camera.position"),
    ];
    for (camera, key) in cases {
        let text = format!("[camera]\n{camera}\n{BODY}");
        let err = Scene::from_str(&text, Path::new("bad-camera.toml"), &[])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("bad-camera.toml: ") && err.contains(key),
            "{camera}: {err}"
        );
    }
}
