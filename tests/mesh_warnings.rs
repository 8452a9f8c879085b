//! What loading meshes leaves out or warns of: of coincident primitives only the first
//! (faces with the same three corners, in any order, from any mesh; equal spheres) is kept
//! and drawn, with a warning; textured faces without texture coordinates warn.

use raylit::{Precision, Renderer, Scene};

/// A scene of two meshes of the same OBJ, red then blue: a triangle, the same triangle
/// again (corners rotated), reversed, and a second triangle beside it; and three spheres,
/// the second equal to the first but blue, the third elsewhere.
fn scene(dir: &std::path::Path) -> Scene {
    std::fs::write(
        dir.join("tris.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 -1 0\nv 3 1 0\n\
         f 1 2 3\nf 2 3 1\nf 3 2 1\nf 2 4 5\n",
    )
    .unwrap();
    let text = r#"
[image]
width = 64
height = 32
[camera]
position = [1, 0, 6]
look_at = [1, 0, 0]
[shading]
mode = "unlit"
[[material]]
name = "red"
diffuse = [1, 0, 0]
[[material]]
name = "blue"
diffuse = [0, 0, 1]
[[mesh]]
file = "tris.obj"
material = "red"
[[mesh]]
file = "tris.obj"
material = "blue"
[[sphere]]
center = [0, 0, -5]
radius = 1
material = "red"
[[sphere]]
center = [0, 0, -5]
radius = 1
material = "blue"
[[sphere]]
center = [3, 0, -5]
radius = 1
material = "blue"
"#;
    Scene::from_str(text, &dir.join("scene.toml"), &Vec::new()).unwrap()
}

#[test]
fn coincident_faces_and_spheres_keep_only_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene(dir.path());
    let red = scene
        .materials
        .iter()
        .position(|m| m.name == "red")
        .unwrap() as u32;
    // Of the first mesh's four faces the second and third repeat the first; all of the
    // second mesh's repeat the first mesh's.
    let faces = &scene.triangles.faces;
    assert_eq!(faces.len(), 2, "{faces:?}");
    assert!(faces.iter().all(|f| f.material == red));
    assert_eq!(faces[0].p, [0, 1, 2]);
    assert_eq!(scene.spheres.len(), 2);
    assert_eq!(scene.spheres[0].material, red);
    assert_eq!(scene.spheres[1].center.x, 3.0);
    let warned = |what: &str| scene.warnings.iter().any(|w| w.contains(what));
    assert!(
        warned("6 faces have the same three corners"),
        "{:?}",
        scene.warnings
    );
    assert!(warned("1 spheres have the same centre and radius"));
}

#[test]
fn the_first_of_coincident_faces_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene(dir.path());
    let film = Renderer::new(&scene, None, Precision::F32).render(&|_| {});
    // The pixel seeing the first triangle's centroid (0, -1/3, 0) from the eye (1, 0, 6):
    // red, the first mesh's.
    let camera = raylit::camera::Camera::new(&scene.camera, 64, 32);
    let centroid = glam::DVec3::new(0.0, -1.0 / 3.0, 0.0) - glam::DVec3::new(1.0, 0.0, 6.0);
    let (at, _) = camera.project_segment(centroid, centroid).unwrap();
    let i = at.y as usize * 64 + at.x as usize;
    assert_eq!(film.color[i], [1.0, 0.0, 0.0, 1.0]);
}

/// A textured material on faces without texture coordinates: drawn untextured, with a
/// warning.
#[test]
fn textured_faces_without_texture_coordinates_warn() {
    let dir = tempfile::tempdir().unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([9, 99, 199, 255]))
        .save(dir.path().join("t.png"))
        .unwrap();
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl tex\nKd 1 1 1\nmap_Kd t.png\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("q.obj"),
        "mtllib m.mtl\nusemtl tex\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let text = "[image]\nwidth = 4\nheight = 4\n[camera]\nposition = [0, 0, 3]\n\
                look_at = [0, 0, 0]\n[[mesh]]\nfile = \"q.obj\"\n";
    let scene = Scene::from_str(text, &dir.path().join("s.toml"), &Vec::new()).unwrap();
    assert!(
        (scene.warnings.iter())
            .any(|w| w.contains("1 faces of a textured material have no texture coordinates")),
        "{:?}",
        scene.warnings
    );
}
