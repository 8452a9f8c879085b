//! Rendered EXR layers of sphere scenes against the f64 reference of `common`.

mod common;

use common::*;

fn red_plastic() -> Material {
    Material {
        ambient: v3(0.15, 0.05, 0.05),
        diffuse: v3(0.7, 0.2, 0.1),
        specular: v3(0.6, 0.6, 0.5),
        shininess: 24.0,
        ..Material::new("red plastic")
    }
}

fn blue_satin() -> Material {
    Material {
        ambient: v3(0.05, 0.05, 0.2),
        diffuse: v3(0.1, 0.3, 0.8),
        alpha: 0.75,
        specular: v3(0.3, 0.3, 0.3),
        shininess: 6.0,
        ..Material::new("blue satin")
    }
}

/// Two spheres in front of a coloured background, seen by a perspective camera.
fn two_spheres() -> Scene {
    let camera = Camera::perspective(v3(0.0, 0.0, 5.0), v3(0.0, 0.0, 0.0), 30.0);
    let mut scene = Scene::new(80, 60, camera);
    scene.background = [0.1, 0.2, 0.3, 0.4];
    scene.materials = vec![red_plastic(), blue_satin()];
    scene.sphere(v3(0.0, 0.0, 0.0), 1.0, "red plastic");
    scene.sphere(v3(1.3, 0.6, -1.5), 0.7, "blue satin");
    scene
}

fn white_point_light() -> Light {
    Light {
        ambient: v3(0.1, 0.1, 0.1),
        diffuse: v3(0.9, 0.8, 0.7),
        specular: v3(1.0, 1.0, 0.9),
        ..Light::point(v3(2.0, 3.0, 4.0))
    }
}

/// A light that must not count: it is switched off.
fn disabled_light() -> Light {
    Light {
        enabled: false,
        ambient: grey(1.0),
        diffuse: v3(0.0, 5.0, 0.0),
        ..Light::point(v3(-2.0, 0.0, 3.0))
    }
}

/// Renders, compares every layer and checks that the comparison covered the image.
fn check_two_spheres(scene: &Scene) -> Vec<Compared> {
    let compared = check_render(scene);
    assert_coverage(&compared, 1200, 2000);
    compared
}

fn with_viewer(scene: &Scene, local_viewer: bool) -> Scene {
    let mut other = scene.clone();
    other.shading.local_viewer = local_viewer;
    other
}

fn with_model(scene: &Scene, model: Model) -> Scene {
    let mut other = scene.clone();
    other.shading.model = model;
    other
}

#[test]
fn point_light_phong_local_viewer() {
    let mut scene = two_spheres();
    scene.lights = vec![white_point_light(), disabled_light()];
    let compared = check_two_spheres(&scene);
    assert!(peak(&compared, "specular.R") > 0.3);
    // The scene tells the viewer and the model from their alternatives.
    assert!(max_colour_difference(&scene, &with_viewer(&scene, false)) > 0.05);
    assert!(max_colour_difference(&scene, &with_model(&scene, Model::Blinn)) > 0.05);
}

#[test]
fn point_light_blinn_infinite_viewer() {
    let mut scene = two_spheres();
    scene.shading.model = Model::Blinn;
    scene.shading.local_viewer = false;
    scene.lights = vec![white_point_light(), disabled_light()];
    let compared = check_two_spheres(&scene);
    assert!(peak(&compared, "specular.G") > 0.3);
    assert!(max_colour_difference(&scene, &with_viewer(&scene, true)) > 0.05);
}

#[test]
fn directional_lights_phong_infinite_viewer() {
    let mut scene = two_spheres();
    scene.shading.local_viewer = false;
    scene.lights = vec![
        Light {
            ambient: v3(0.05, 0.1, 0.05),
            diffuse: v3(0.8, 0.8, 0.8),
            ..Light::directional(v3(-1.0, -1.5, -1.0))
        },
        Light {
            diffuse: v3(0.2, 0.1, 0.4),
            specular: v3(0.5, 0.2, 0.2),
            ..Light::directional(v3(2.0, 0.5, -0.5))
        },
    ];
    let compared = check_two_spheres(&scene);
    assert!(peak(&compared, "specular.R") > 0.3);
    assert!(max_colour_difference(&scene, &with_model(&scene, Model::Blinn)) > 0.05);
}

#[test]
fn directional_light_blinn_local_viewer() {
    let mut scene = two_spheres();
    scene.shading.model = Model::Blinn;
    scene.lights = vec![Light::directional(v3(-0.5, -1.0, -2.0))];
    let compared = check_two_spheres(&scene);
    assert!(peak(&compared, "specular.B") > 0.3);
    assert!(max_colour_difference(&scene, &with_viewer(&scene, false)) > 0.05);
}

#[test]
fn point_light_attenuation_constant_linear_quadratic() {
    let mut scene = two_spheres();
    scene.lights = vec![Light {
        attenuation: [0.4, 0.3, 0.15],
        ambient: v3(0.3, 0.2, 0.1),
        ..Light::point(v3(1.5, 1.0, 2.5))
    }];
    check_two_spheres(&scene);
    let mut unattenuated = scene.clone();
    unattenuated.lights[0].attenuation = [1.0, 0.0, 0.0];
    assert!(max_colour_difference(&scene, &unattenuated) > 0.05);
}

#[test]
fn spot_light_cone_edge_and_exponent() {
    let mut scene = two_spheres();
    scene.shading.ambient = grey(0.0);
    scene.lights = vec![Light {
        ambient: v3(0.2, 0.2, 0.2),
        attenuation: [1.0, 0.1, 0.0],
        ..Light::spot(v3(0.3, 0.5, 3.0), v3(-0.1, -0.15, -1.0), 12.0, 6.0)
    }];
    let compared = check_two_spheres(&scene);
    let on_red = |c: &&Compared| c.hit && c.expected.z < 4.5;
    let lit = compared
        .iter()
        .filter(on_red)
        .filter(|c| c.expected.components.diffuse.x > 0.0);
    let dark = compared
        .iter()
        .filter(on_red)
        .filter(|c| c.expected.rgba[0] == 0.0);
    assert!(lit.count() > 100, "too few pixels inside the cone");
    assert!(dark.count() > 300, "too few pixels outside the cone");
    // Pixels within 0.003 of the edge (in t = -L.S) are compared on both sides of it.
    let spot = &scene.lights[0];
    let edge_offset = |c: &Compared| {
        let t = (c.expected.point - spot.position)
            .normalize()
            .dot(spot.direction.normalize());
        t - spot.cutoff.to_radians().cos()
    };
    let near_edge = |inside: bool| {
        compared
            .iter()
            .filter(|c| c.hit)
            .map(edge_offset)
            .filter(|&o| o.abs() < 0.003 && (o > 0.0) == inside)
            .count()
    };
    assert!(near_edge(true) >= 5 && near_edge(false) >= 5);
    let mut flat_spot = scene.clone();
    flat_spot.lights[0].exponent = 0.0;
    assert!(max_colour_difference(&scene, &flat_spot) > 0.05);
}

/// A spot with cutoff 180 lights as the point light at its place, whatever its axis (here
/// away from the spheres) and exponent: OpenGL's spot factor is 1. Both match the equations
/// in f64, and their images are the same bit for bit.
#[test]
fn spot_with_cutoff_180_renders_as_the_point_light_at_its_place() {
    let point = Light {
        ambient: v3(0.2, 0.1, 0.1),
        diffuse: v3(0.9, 0.8, 0.7),
        specular: v3(1.0, 1.0, 0.9),
        attenuation: [0.5, 0.1, 0.02],
        ..Light::point(v3(1.0, 2.0, 3.0))
    };
    let spot = Light {
        direction: v3(0.0, 0.0, 1.0),
        cutoff: 180.0,
        exponent: 20.0,
        kind: LightKind::Spot,
        ..point.clone()
    };
    let mut with_spot = two_spheres();
    with_spot.lights = vec![spot];
    let mut with_point = two_spheres();
    with_point.lights = vec![point];
    let (spot_exr, compared) = render_checked(&with_spot, &ALL_CHANNELS);
    assert_coverage(&compared, 1200, 2000);
    assert!(peak(&compared, "diffuse.R") > 0.5);
    let (point_exr, _) = render_checked(&with_point, &ALL_CHANNELS);
    for (name, values) in &spot_exr.channels {
        assert!(
            values
                .iter()
                .zip(point_exr.channel(name))
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "channel {name} differs"
        );
    }
}

#[test]
fn emission_and_global_ambient_without_lights() {
    let mut scene = two_spheres();
    scene.shading.ambient = v3(0.3, 0.2, 0.5);
    scene.materials[0].emission = v3(0.1, 0.3, 0.05);
    let compared = check_two_spheres(&scene);
    // Closed form: every visible point of the red sphere is e + a * a_cs.
    for c in compared.iter().filter(|c| c.hit && c.expected.z < 4.5) {
        let rgb = [0.1 + 0.15 * 0.3, 0.3 + 0.05 * 0.2, 0.05 + 0.05 * 0.5];
        for (k, want) in rgb.iter().enumerate() {
            assert!((c.expected.rgba[k] - want).abs() < 1e-12);
        }
    }
}

/// A camera inside a big sphere with a light inside it too.
fn inside_sphere() -> Scene {
    let camera = Camera::perspective(v3(0.0, 0.0, 0.5), v3(0.3, 0.2, -1.0), 70.0);
    let mut scene = Scene::new(64, 48, camera);
    let mut wall = red_plastic();
    wall.back = Some(MaterialPatch {
        diffuse: Some(v3(0.2, 0.6, 0.3)),
        alpha: Some(0.5),
        specular: Some(v3(0.9, 0.9, 0.9)),
        ..MaterialPatch::default()
    });
    scene.materials = vec![wall];
    scene.sphere(v3(0.0, 0.0, 0.0), 3.0, "red plastic");
    scene.lights = vec![Light {
        ambient: v3(0.2, 0.2, 0.2),
        ..Light::point(v3(0.5, 1.0, -0.5))
    }];
    scene
}

#[test]
fn camera_inside_sphere_two_sided_uses_back_material_and_inward_normal() {
    let mut scene = inside_sphere();
    scene.shading.two_sided = true;
    let compared = check_render(&scene);
    assert_coverage(&compared, 3000, 0);
    assert!(peak(&compared, "diffuse.G") > 0.2 && peak(&compared, "A") == 0.5);
}

#[test]
fn camera_inside_sphere_one_sided_uses_front_material_and_outward_normal() {
    let scene = inside_sphere();
    let compared = check_render(&scene);
    assert_coverage(&compared, 3000, 0);
    // The light is inside: the outward normal turns every lit point away from it.
    assert_eq!(peak(&compared, "diffuse.R"), 0.0);
    assert!(peak(&compared, "ambient.R") > 0.05 && peak(&compared, "A") == 1.0);
}

#[test]
fn orthographic_camera_views_along_the_reverse_view_direction() {
    let mut scene = two_spheres();
    scene.camera = Camera::orthographic(v3(0.5, 1.0, 6.0), v3(0.0, 0.0, 0.0), 3.2);
    scene.lights = vec![white_point_light()];
    let compared = check_two_spheres(&scene);
    assert!(peak(&compared, "specular.R") > 0.3);
}

#[test]
fn planar_depth_on_the_view_axis_and_off_it() {
    let camera = Camera::perspective(v3(0.0, 0.0, 5.0), v3(0.0, 0.0, 0.0), 40.0);
    let mut scene = Scene::new(33, 33, camera);
    scene.materials = vec![red_plastic()];
    scene.sphere(v3(0.0, 0.0, 0.0), 1.0, "red plastic");
    scene.sphere(v3(0.0, 1.2, -2.0), 0.8, "red plastic");
    let dir = tempfile::tempdir().unwrap();
    let exr = render_in(dir.path(), &scene, &[]);
    // The centre pixel's ray is the view axis: the sphere's front is 4 away.
    assert!((exr.at("Z", 16, 16) as f64 - 4.0).abs() < 1e-4);
    assert_eq!(exr.at("Z", 0, 32), f32::INFINITY);
    let compared = compare(&Reference::new(&scene), &exr, &["Z"]);
    assert_coverage(&compared, 200, 600);
    // At the far sphere, planar and radial distance differ far beyond the tolerance.
    let far = compared
        .iter()
        .find(|c| c.hit && c.expected.z > 6.0)
        .unwrap();
    let (_, d) = scene
        .camera
        .ray(33, 33, far.i as f64 + 0.5, far.j as f64 + 0.5);
    let radial = far.expected.z / d.dot(scene.camera.forward());
    assert!(radial - far.expected.z > 0.05);
}

#[test]
fn linear_depth_cue_blends_towards_its_colour() {
    let mut scene = two_spheres();
    scene.lights = vec![white_point_light()];
    scene.depth_cue = Some(DepthCue {
        mode: FogMode::Linear {
            start: 3.5,
            end: 7.0,
        },
        color: v3(0.5, 0.6, 0.7),
        radial: false,
    });
    let compared = check_channels(&scene, &IMAGE_CHANNELS);
    assert_coverage(&compared, 1200, 2000);
    let mut clear = scene.clone();
    clear.depth_cue = None;
    assert!(max_colour_difference(&scene, &clear) > 0.1);
}
