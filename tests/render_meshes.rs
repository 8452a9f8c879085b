//! Rendered EXR layers of OBJ meshes (two-sided quads, normals, vertex colours,
//! transforms, textures) against the f64 reference of `common`.

mod common;

use common::*;
use glam::DVec3;

/// Closed-form check of raylit's normal layer at every compared hit.
fn assert_normals(exr: &Exr, compared: &[Compared], want: impl Fn(&Compared) -> DVec3) {
    for c in compared.iter().filter(|c| c.hit) {
        let (got, want) = (exr.normal(c.i, c.j), want(c));
        assert!(
            (got - want).abs().max_element() <= RENDER_TOL,
            "pixel ({}, {}): normal {got}, expected {want}",
            c.i,
            c.j
        );
    }
}

fn shiny(name: &str) -> Material {
    Material {
        ambient: v3(0.2, 0.15, 0.1),
        diffuse: v3(0.8, 0.7, 0.2),
        specular: v3(0.5, 0.5, 0.5),
        shininess: 40.0,
        ..Material::new(name)
    }
}

fn lamp() -> Light {
    Light {
        ambient: v3(0.1, 0.1, 0.1),
        diffuse: v3(0.9, 0.9, 0.8),
        ..Light::point(v3(2.0, 3.0, 3.0))
    }
}

/// A quad in z = 0 whose front faces +z, seen from -z with a light on the camera's side.
fn quad_seen_from_behind() -> Scene {
    let camera = Camera::perspective(v3(0.3, 0.2, -4.0), v3(0.0, 0.0, 0.0), 40.0);
    let mut scene = Scene::new(64, 48, camera);
    scene.background = [0.0, 0.0, 0.1, 0.0];
    let mut card = shiny("card");
    card.back = Some(MaterialPatch {
        diffuse: Some(v3(0.1, 0.2, 0.9)),
        emission: Some(v3(0.05, 0.0, 0.02)),
        ..MaterialPatch::default()
    });
    scene.materials = vec![card];
    let corners = [
        v3(-1.5, -1.2, 0.0),
        v3(1.5, -1.2, 0.0),
        v3(1.5, 1.2, 0.0),
        v3(-1.5, 1.2, 0.0),
    ];
    scene.meshes = vec![Mesh::quad(corners, "card")];
    scene.lights = vec![Light {
        ambient: v3(0.1, 0.1, 0.1),
        ..Light::point(v3(0.5, 1.0, -2.5))
    }];
    scene
}

#[test]
fn quad_seen_from_behind_two_sided_uses_back_material_and_reversed_normal() {
    let mut scene = quad_seen_from_behind();
    scene.shading.two_sided = true;
    let (exr, compared) = render_checked(&scene, &ALL_CHANNELS);
    assert_coverage(&compared, 1500, 800);
    assert_normals(&exr, &compared, |_| v3(0.0, 0.0, -1.0));
    assert!(peak(&compared, "diffuse.B") > 0.3 && peak(&compared, "specular.R") > 0.2);
    assert!(peak(&compared, "emission.R") == 0.05);
}

#[test]
fn quad_seen_from_behind_one_sided_uses_front_material_and_normal() {
    let scene = quad_seen_from_behind();
    let (exr, compared) = render_checked(&scene, &ALL_CHANNELS);
    assert_coverage(&compared, 1500, 800);
    assert_normals(&exr, &compared, |_| v3(0.0, 0.0, 1.0));
    // The light is behind the front side: ambient only.
    assert_eq!(
        peak(&compared, "diffuse.R") + peak(&compared, "specular.R"),
        0.0
    );
    assert!(peak(&compared, "ambient.R") > 0.05);
}

const OCTAHEDRON_CENTRE: DVec3 = DVec3::new(0.2, -0.1, 0.0);

/// The unit octahedron, shifted, with normals that point nowhere in particular in the
/// file (unless `file_normals` is false).
fn octahedron(normals: Normals, file_normals: bool) -> Scene {
    let camera = Camera::perspective(v3(2.0, 1.5, 3.0), v3(0.0, 0.0, 0.0), 35.0);
    let mut scene = Scene::new(64, 64, camera);
    scene.materials = vec![shiny("gem")];
    let mut mesh = Mesh::octahedron("gem");
    mesh.normal_mode = normals;
    mesh.translate = OCTAHEDRON_CENTRE;
    if file_normals {
        mesh.normals = vec![v3(0.3, 1.0, 0.2); mesh.positions.len()];
    }
    scene.meshes = vec![mesh];
    scene.lights = vec![lamp(), Light::directional(v3(1.0, -0.5, -1.0))];
    scene
}

#[test]
fn flat_normals_are_the_face_normals() {
    let scene = octahedron(Normals::Flat, true);
    let (exr, compared) = render_checked(&scene, &ALL_CHANNELS);
    assert_coverage(&compared, 800, 2000);
    let third = 1.0 / 3f64.sqrt();
    assert_normals(&exr, &compared, |c| {
        (c.expected.point - OCTAHEDRON_CENTRE).signum() * third
    });
}

/// The smooth normals of the octahedron are its vertex positions, so the interpolated
/// normal at P is the direction from the centre to P.
fn check_smooth_octahedron(scene: &Scene) {
    let (exr, compared) = render_checked(scene, &ALL_CHANNELS);
    assert_coverage(&compared, 1000, 2000);
    assert_normals(&exr, &compared, |c| {
        (c.expected.point - OCTAHEDRON_CENTRE).normalize()
    });
    assert!(peak(&compared, "specular.R") > 0.2);
}

#[test]
fn smooth_normals_ignore_the_files_normals() {
    check_smooth_octahedron(&octahedron(Normals::Smooth, true));
}

#[test]
fn auto_normals_without_file_normals_are_smooth() {
    check_smooth_octahedron(&octahedron(Normals::Auto, false));
}

#[test]
fn auto_normals_use_the_files_normals() {
    let camera = Camera::perspective(v3(0.5, 0.4, 4.0), v3(0.0, 0.0, 0.0), 40.0);
    let mut scene = Scene::new(64, 48, camera);
    scene.materials = vec![shiny("pillow")];
    let corners = [
        v3(-1.5, -1.0, 0.0),
        v3(1.5, -1.0, 0.0),
        v3(1.5, 1.0, 0.0),
        v3(-1.5, 1.0, 0.0),
    ];
    let mut mesh = Mesh::quad(corners, "pillow");
    mesh.normals = corners
        .iter()
        .map(|c| v3(0.5 * c.x, 0.7 * c.y, 1.0))
        .collect();
    scene.meshes = vec![mesh];
    scene.lights = vec![lamp()];
    let (exr, compared) = render_checked(&scene, &ALL_CHANNELS);
    assert_coverage(&compared, 1200, 1000);
    // Far from flat: the normal layer tilts with the interpolated file normals.
    let tilt = compared
        .iter()
        .filter(|c| c.hit)
        .map(|c| exr.normal(c.i, c.j).x.abs())
        .fold(0.0, f64::max);
    assert!(tilt > 0.3);
}

#[test]
fn vertex_colours_replace_ambient_and_diffuse() {
    let camera = Camera::perspective(v3(0.0, -0.5, 4.0), v3(0.0, 0.0, 0.0), 40.0);
    let mut scene = Scene::new(64, 48, camera);
    scene.materials = vec![shiny("painted")];
    let corners = [
        v3(-1.5, -1.0, 0.0),
        v3(1.5, -1.0, 0.2),
        v3(1.5, 1.0, 0.0),
        v3(-1.5, 1.0, -0.3),
    ];
    let mut mesh = Mesh::quad(corners, "painted");
    mesh.colors = vec![
        v3(1.0, 0.0, 0.0),
        v3(0.0, 1.0, 0.0),
        v3(0.0, 0.0, 1.0),
        v3(1.0, 1.0, 0.2),
    ];
    scene.meshes = vec![mesh];
    scene.lights = vec![lamp()];
    let compared = check_render(&scene);
    assert_coverage(&compared, 1200, 1000);
    assert!(peak(&compared, "diffuse.G") > 0.4 && peak(&compared, "ambient.B") > 0.15);
    let mut uncoloured = scene.clone();
    uncoloured.meshes[0].colors.clear();
    assert!(max_colour_difference(&scene, &uncoloured) > 0.2);
}

#[test]
fn non_uniform_scale_and_rotation_transform_normals_by_the_inverse_transpose() {
    // A quad around the origin in the plane with normal n0, whose file normals are n0.
    let n0 = v3(1.0, 2.0, 3.0).normalize();
    let t1 = n0.cross(v3(0.0, 0.0, 1.0)).normalize();
    let t2 = n0.cross(t1);
    let corners = [-t1 - t2, t1 - t2, t1 + t2, -t1 + t2];
    let mut mesh = Mesh::quad(corners, "tile");
    mesh.normals = vec![n0; 4];
    mesh.scale = v3(2.0, 1.0, 0.5);
    mesh.rotate = v3(30.0, 45.0, 60.0);
    mesh.translate = v3(0.2, -0.3, 0.1);
    // Closed form: R·S⁻¹·n0, with R = Rz(60)·Ry(45)·Rx(30) written out.
    let (sx, cx) = 30f64.to_radians().sin_cos();
    let (sy, cy) = 45f64.to_radians().sin_cos();
    let (sz, cz) = 60f64.to_radians().sin_cos();
    let rx = |v: DVec3| v3(v.x, cx * v.y - sx * v.z, sx * v.y + cx * v.z);
    let ry = |v: DVec3| v3(cy * v.x + sy * v.z, v.y, -sy * v.x + cy * v.z);
    let rz = |v: DVec3| v3(cz * v.x - sz * v.y, sz * v.x + cz * v.y, v.z);
    let rotate = |v: DVec3| rz(ry(rx(v)));
    let normal = rotate(n0 / mesh.scale).normalize();
    assert!((rotate(n0 * mesh.scale).normalize() - normal).length() > 0.3);
    assert!(
        (mesh.transform_point(t1) - (mesh.translate + rotate(t1 * mesh.scale))).length() < 1e-12
    );

    let eye = mesh.translate + 5.0 * normal;
    let mut camera = Camera::perspective(eye, mesh.translate, 45.0);
    camera.up = v3(0.0, 0.0, 1.0);
    let mut scene = Scene::new(64, 64, camera);
    scene.materials = vec![shiny("tile")];
    scene.meshes = vec![mesh];
    scene.lights = vec![lamp(), Light::directional(-normal - v3(0.0, 0.3, 0.0))];
    let (exr, compared) = render_checked(&scene, &ALL_CHANNELS);
    assert_coverage(&compared, 1200, 2000);
    assert_normals(&exr, &compared, |_| normal);
}

/// A 4×4 texture with varied colours and alphas.
fn checker_texture() -> image::RgbaImage {
    image::RgbaImage::from_fn(4, 4, |x, y| {
        image::Rgba([
            (20 + 70 * x) as u8,
            (10 + 80 * y) as u8,
            (230 - 50 * x - 10 * y) as u8,
            (255 - 40 * ((x + 2 * y) % 4)) as u8,
        ])
    })
}

/// A textured quad filling an orthographic view; its UVs run from -0.5 to 1.5, so the
/// texture repeats; the material comes from the MTL file.
fn textured_quad() -> Scene {
    let camera = Camera::orthographic(v3(0.0, 0.0, 3.0), v3(0.0, 0.0, 0.0), 1.6);
    let mut scene = Scene::new(48, 48, camera);
    let corners = [
        v3(-1.0, -1.0, 0.0),
        v3(1.0, -1.0, 0.0),
        v3(1.0, 1.0, 0.0),
        v3(-1.0, 1.0, 0.0),
    ];
    let mut mesh = Mesh::quad(corners, "unused");
    mesh.material = None;
    mesh.uvs = corners.iter().map(|c| [c.x + 0.5, c.y + 0.5]).collect();
    mesh.mtl = Some(Mtl {
        material: Material {
            ambient: grey(0.3),
            diffuse: v3(0.9, 0.8, 0.7),
            alpha: 0.8,
            specular: grey(0.5),
            emission: v3(0.05, 0.02, 0.0),
            shininess: 30.0,
            ..Material::new("painted_tile")
        },
        texture: Some(checker_texture()),
        uv_transform: None,
    });
    scene.meshes = vec![mesh];
    scene.lights = vec![Light::point(v3(0.3, 0.4, 1.5))];
    scene
}

fn check_textured_quad(scene: &Scene) {
    let compared = check_render(scene);
    assert_coverage(&compared, scene.width * scene.height, 0);
    assert!(peak(&compared, "specular.G") > 0.2);
    let mut untextured = scene.clone();
    untextured.meshes[0].mtl.as_mut().unwrap().texture = None;
    assert!(max_colour_difference(scene, &untextured) > 0.2);
}

#[test]
fn texture_modulates_every_component_bilinearly_with_repeat() {
    check_textured_quad(&textured_quad());
}

/// `map_Kd -s 2 0.75 1 -o 0.25 -0.5 0 file`: the texture read at `uv * (2, 0.75) + (0.25,
/// -0.5)`, against the reference reading it there; and not as without the options.
#[test]
fn texture_options_scale_and_offset_the_texture_coordinates() {
    let mut scene = textured_quad();
    scene.meshes[0].mtl.as_mut().unwrap().uv_transform = Some([[2.0, 0.75], [0.25, -0.5]]);
    check_textured_quad(&scene);
    assert!(max_colour_difference(&scene, &textured_quad()) > 0.05);
}

#[test]
fn separate_specular_leaves_the_specular_component_untextured() {
    let mut scene = textured_quad();
    scene.shading.separate_specular = true;
    check_textured_quad(&scene);
    assert!(max_colour_difference(&scene, &textured_quad()) > 0.05);
}

#[test]
fn texture_sampling_reference_matches_hand_values() {
    // Guards the reference itself: at a texel centre the sample is that texel, and
    // halfway between two texels it is their mean, in linear space.
    let tex = checker_texture();
    let texel = |x: u32, y: u32, k: usize| {
        let c = tex.get_pixel(x, y).0[k] as f64 / 255.0;
        if k == 3 {
            c
        } else {
            srgb_to_linear(c)
        }
    };
    // Texel (1, 0) is in the top row: v = 1 - 0.5 / 4.
    let s = sample_texture(&tex, 1.5 / 4.0, 1.0 - 0.5 / 4.0);
    for (k, got) in s.iter().enumerate() {
        assert!((got - texel(1, 0, k)).abs() < 1e-12);
    }
    // Halfway between texel (3, 2) and texel (0, 2) across the wrap.
    let s = sample_texture(&tex, 1.0, 1.0 - 2.5 / 4.0);
    for (k, got) in s.iter().enumerate() {
        assert!((got - (texel(3, 2, k) + texel(0, 2, k)) / 2.0).abs() < 1e-12);
    }
}
