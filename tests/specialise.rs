//! The renderer drops work a scene does not need (dark lights, distance attenuation with
//! kl = kq = 0, the specular term of materials without specular, film layers without EXR
//! output). Each specialised path must give the image the general path gives.

use std::path::Path;

use raylit::{Precision, Renderer, Scene};

/// The shading tests' material: grey ambient, warm diffuse, white specular of `shininess`.
fn material(shininess: f32) -> raylit::shade::Material<f32> {
    use glam::Vec3;
    raylit::shade::Material {
        emission: Vec3::ZERO,
        ambient: Vec3::splat(0.2),
        diffuse: Vec3::new(0.6, 0.4, 0.3),
        alpha: 1.0,
        specular: Vec3::splat(0.7),
        shininess,
    }
}

const BASE: &str = r#"
[image]
width = 64
height = 48
[camera]
position = [0, 0.5, 4]
look_at = [0, 0, 0]
[shading]
model = "blinn"
[[light]]
type = "point"
position = [2, 3, 2]
attenuation = ATT
[[light]]
type = "spot"
position = [-2, 2, 2]
direction = [1, -1, -1]
cutoff = 40
exponent = 3
[[light]]
type = "directional"
direction = [0, -1, -1]
diffuse = [0.3, 0.3, 0.3]
specular = [0.2, 0.2, 0.2]
EXTRA
[[material]]
name = "m"
diffuse = [0.6, 0.3, 0.2]
specular = [SPEC, SPEC, SPEC]
shininess = 20
[[sphere]]
center = [0, 0, 0]
radius = 1
material = "m"
"#;

fn render(att: &str, spec: &str, extra: &str, layers: bool) -> raylit::Film {
    let text = BASE
        .replace("ATT", att)
        .replace("SPEC", spec)
        .replace("EXTRA", extra);
    let scene = Scene::from_str(&text, Path::new("specialise.toml"), &[]).unwrap();
    Renderer::new(&scene, None, Precision::F32)
        .with_layers(layers)
        .render(&|_| {})
}

fn max_diff(a: &raylit::Film, b: &raylit::Film) -> f32 {
    a.color
        .iter()
        .zip(&b.color)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f32::max)
}

#[test]
fn unattenuated_lights_match_the_general_attenuation_formula() {
    let special = render("[2, 0, 0]", "0.5", "", true);
    let general = render("[2, 1e-9, 0]", "0.5", "", true);
    assert!(max_diff(&special, &general) <= 1e-6);
    assert!(special.color.iter().any(|c| c[0] > 0.05));
}

#[test]
fn materials_without_specular_match_a_vanishing_specular() {
    let special = render("[1, 0.1, 0]", "0", "", true);
    let general = render("[1, 0.1, 0]", "1e-9", "", true);
    assert!(max_diff(&special, &general) <= 1e-6);
}

#[test]
fn dark_and_disabled_lights_change_nothing() {
    let plain = render("[1, 0.1, 0]", "0.5", "", true);
    let dark = "[[light]]\ntype = \"point\"\nposition = [0, 0, 2]\ndiffuse = [0, 0, 0]\nspecular = [0, 0, 0]\n[[light]]\ntype = \"point\"\nposition = [0, 0, 2]\nenabled = false";
    let with_dark = render("[1, 0.1, 0]", "0.5", dark, true);
    assert_eq!(max_diff(&plain, &with_dark), 0.0);
}

#[test]
fn a_film_without_layers_has_the_same_colour_and_depth() {
    let layered = render("[1, 0.1, 0]", "0.5", "", true);
    let lean = render("[1, 0.1, 0]", "0.5", "", false);
    assert_eq!(max_diff(&layered, &lean), 0.0);
    assert_eq!(layered.depth, lean.depth);
    assert!(lean.normal.is_empty() && !layered.normal.is_empty());
}

#[test]
fn depth_shading_without_layers_has_the_same_colour_and_depth() {
    let text = BASE
        .replace("ATT", "[1, 0.1, 0]")
        .replace("SPEC", "0.5")
        .replace("EXTRA", "");
    for quantity in ["depth", "elevation"] {
        let set = [
            ("shading.mode", "\"depth\""),
            ("image.samples", "5"),
            ("depth_shading.quantity", &format!("\"{quantity}\"")),
        ]
        .map(|(k, v)| (k.to_string(), v.to_string()));
        let scene = Scene::from_str(&text, Path::new("specialise.toml"), &set).unwrap();
        let film = |layers| {
            Renderer::new(&scene, None, Precision::F32)
                .with_layers(layers)
                .render(&|_| {})
        };
        let (layered, lean) = (film(true), film(false));
        assert_eq!(max_diff(&layered, &lean), 0.0, "{quantity}");
        assert_eq!(layered.depth, lean.depth);
        // Edge pixels mix hits and misses, and the colours span the map.
        assert!(lean.color.iter().any(|c| c[3] > 0.1 && c[3] < 0.9));
        assert!(lean.depth.iter().any(|d| d.is_finite()));
    }
}

#[test]
fn a_crop_without_layers_is_the_window_of_the_full_film() {
    let text = BASE
        .replace("ATT", "[1, 0.1, 0]")
        .replace("SPEC", "0.5")
        .replace("EXTRA", "");
    // One sample per pixel, and several: the crop's blocks of pixels start at its own
    // corner, not the image's, yet every pixel adds the same samples in the same order.
    for (samples, mode) in [("1", "lit"), ("4", "lit"), ("5", "lit"), ("4", "unlit")] {
        let overrides = [
            ("image.samples".to_string(), samples.to_string()),
            ("shading.mode".to_string(), format!("\"{mode}\"")),
        ];
        let scene = Scene::from_str(&text, Path::new("specialise.toml"), &overrides).unwrap();
        let renderer = Renderer::new(&scene, None, Precision::F32).with_layers(false);
        let full = renderer.render(&|_| {});
        let [x0, y0, x1, y1] = [5u32, 19, 50, 47];
        let crop = renderer.render_region([x0, y0, x1, y1], &|_| {});
        let mut compared = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = (y * 64 + x) as usize;
                let j = ((y - y0) * (x1 - x0) + (x - x0)) as usize;
                let case = format!("{samples} samples, {mode}, pixel ({x}, {y})");
                assert_eq!(full.color[i], crop.color[j], "{case}");
                assert_eq!(full.depth[i], crop.depth[j], "{case}");
                compared += (full.depth[i].is_finite()) as u32;
            }
        }
        assert!(compared > 200, "{samples} samples, {mode}");
    }
}

/// With a viewer at infinity and Blinn's model, `Lights::new` computes a directional
/// light's `H = L + V` once; it then shades bit for bit as `Lights::general` does.
#[test]
fn a_precomputed_half_vector_shades_exactly_like_the_general_path() {
    use glam::Vec3;
    use raylit::shade::{Emitter, Light, LightModel, Lights, SpecularModel, Viewer};
    let light = |to: Vec3, c: f32| Light {
        emitter: Emitter::Directional {
            to_light: to.normalize(),
        },
        ambient: Vec3::splat(0.05),
        diffuse: Vec3::splat(c),
        specular: Vec3::new(c, 0.8 * c, 0.6 * c),
        attenuation: [1.0, 0.0, 0.0],
    };
    let lights = [
        light(Vec3::new(0.3, 0.8, 0.5), 0.7),
        light(Vec3::new(-0.6, 0.2, 0.9), 0.4),
        light(Vec3::new(0.0, -1.0, 0.1), 0.9),
    ];
    let model = |viewer, specular_model| LightModel {
        ambient: Vec3::splat(0.1),
        viewer,
        specular_model,
    };
    let infinite = model(
        Viewer::Infinite(Vec3::new(0.1, 0.2, 1.0).normalize()),
        SpecularModel::Blinn,
    );
    let (general, special) = (
        Lights::general(&lights, &infinite),
        Lights::new(&lights, &infinite),
    );
    assert_eq!(general.precomputed_halves(), 0);
    assert_eq!(special.precomputed_halves(), 3);
    let mut compared = 0;
    for i in 0..2000 {
        let a = i as f32 * 0.7;
        let n = Vec3::new(a.sin(), (1.3 * a).cos(), (0.7 * a).sin() + 0.2).normalize();
        let p = Vec3::new(a.cos(), 0.5 * a.sin(), -3.0);
        let m = material([0.0, 1.0, 16.0, 128.0, 10_000.0][i % 5]);
        let general = general.shade(p, n, &m, &infinite);
        let special = special.shade(p, n, &m, &infinite);
        assert_eq!(general, special, "point {i}");
        compared += usize::from(general.specular != Vec3::ZERO);
    }
    assert!(compared > 500, "only {compared} points with a highlight");
    // A local viewer or Phong's model leaves the lights as they are.
    for other in [
        model(Viewer::Local(Vec3::ZERO), SpecularModel::Blinn),
        model(Viewer::Infinite(Vec3::Z), SpecularModel::Phong),
    ] {
        assert_eq!(Lights::new(&lights, &other).precomputed_halves(), 0);
    }
}

/// Texture coordinates are interpolated only for textured materials: the textured cow
/// keeps them, the same mesh under an untextured material has none (and renders as if
/// its OBJ had no `vt` lines).
#[test]
fn only_textured_materials_keep_texture_coordinates() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cow.toml");
    let textured = Scene::load_with(&path, &[]).unwrap();
    let faces = &textured.triangles.faces;
    assert!(!faces.is_empty() && faces.iter().all(|f| f.uv[0] != raylit::geometry::NONE));
    // The same scene without its `texture` key.
    let text: String = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("texture"))
        .map(|l| format!("{l}\n"))
        .collect();
    let plain = Scene::from_str(&text, &path, &[]).unwrap();
    assert!(plain.materials.iter().all(|m| m.texture.is_none()));
    assert!(plain
        .triangles
        .faces
        .iter()
        .all(|f| f.uv == [raylit::geometry::NONE; 3]));
}

/// A light without an ambient or a specular colour skips that term (its factors are finite
/// and non-negative, so the term would add exactly zero): `Lights::new` shades bit for bit
/// as `Lights::general`, which evaluates every term, one point at a time, four and eight
/// at a time. Against an independent value: a light's diffuse alone where the others are
/// dark.
#[test]
fn lights_without_ambient_or_specular_colour_shade_exactly_like_the_general_path() {
    use glam::Vec3;
    use raylit::shade::{Emitter, Light, LightModel, Lights, SpecularModel, Viewer};
    let light = |emitter, ambient: f32, specular: f32| Light {
        emitter,
        ambient: Vec3::splat(ambient),
        diffuse: Vec3::new(0.6, 0.5, 0.4),
        specular: Vec3::splat(specular),
        attenuation: [1.0, 0.1, 0.05],
    };
    let point = Emitter::Point {
        position: Vec3::new(1.0, 2.0, 1.5),
    };
    let spot = Emitter::Spot {
        position: Vec3::new(-1.0, 1.0, 2.0),
        axis: Vec3::new(0.3, -0.3, -1.0).normalize(),
        cos_cutoff: 40f32.to_radians().cos(),
        exponent: 4.0,
    };
    let directional = Emitter::Directional {
        to_light: Vec3::new(0.2, 0.5, 1.0).normalize(),
    };
    let lights = [
        light(point, 0.0, 0.0),
        light(spot, 0.0, 0.7),
        light(directional, 0.1, 0.0),
        light(point, 0.0, 0.3),
        light(directional, 0.0, 0.0),
    ];
    for specular_model in [SpecularModel::Blinn, SpecularModel::Phong] {
        let model = LightModel {
            ambient: Vec3::splat(0.1),
            viewer: Viewer::Local(Vec3::ZERO),
            specular_model,
        };
        let (general, special) = (
            Lights::general(&lights, &model),
            Lights::new(&lights, &model),
        );
        let at = |i: usize| {
            let a = i as f32 * 0.37;
            let n = Vec3::new(a.sin(), (1.3 * a).cos(), (0.7 * a).sin() + 0.4).normalize();
            (Vec3::new(a.cos(), 0.5 * a.sin(), -2.0), n)
        };
        let mut lit = 0;
        for i in (0..2000).step_by(8) {
            let m = material([1.0, 16.0, 50.0, 128.0][(i / 8) % 4]);
            let (p, n): (Vec<Vec3>, Vec<Vec3>) = (i..i + 8).map(at).unzip();
            for k in 0..8 {
                let g = general.shade(p[k], n[k], &m, &model);
                assert_eq!(g, special.shade(p[k], n[k], &m, &model), "point {}", i + k);
                lit += usize::from(g.specular != Vec3::ZERO);
            }
            let four = |l: &Lights<f32>, o: usize| {
                let p: [Vec3; 4] = std::array::from_fn(|k| p[o + k]);
                let n: [Vec3; 4] = std::array::from_fn(|k| n[o + k]);
                l.shade_four(p, n, [&m; 4], &model)
            };
            assert_eq!(four(&general, 0), four(&special, 0), "points {i}..");
            assert_eq!(four(&general, 4), four(&special, 4), "points {}..", i + 4);
            let eight = |l: &Lights<f32>| {
                let p: [Vec3; 8] = std::array::from_fn(|k| p[k]);
                let n: [Vec3; 8] = std::array::from_fn(|k| n[k]);
                l.shade_eight_total(p, n, [&m; 8], &model)
            };
            let (g, s) = (eight(&general), eight(&special));
            for c in 0..3 {
                assert_eq!(
                    g[c].to_array(),
                    s[c].to_array(),
                    "points {i}.., channel {c}"
                );
            }
        }
        assert!(lit > 100, "only {lit} points with a highlight");
    }
    // The directional light alone, with no ambient or specular colour: its diffuse term is
    // max(N.L, 0) d_cl d_cm, computed here in f64.
    let only = [light(directional, 0.0, 0.0)];
    let model = LightModel {
        ambient: Vec3::ZERO,
        viewer: Viewer::Local(Vec3::ZERO),
        specular_model: SpecularModel::Blinn,
    };
    let n = Vec3::new(0.1, 0.3, 1.0).normalize();
    let c = Lights::new(&only, &model).shade(Vec3::new(0.0, 0.0, -2.0), n, &material(16.0), &model);
    let l = Vec3::new(0.2, 0.5, 1.0).normalize().as_dvec3();
    let factor = n.as_dvec3().dot(l).max(0.0);
    let want = [0.6 * 0.6, 0.5 * 0.4, 0.4 * 0.3].map(|x| x * factor);
    for (k, w) in want.iter().enumerate() {
        assert!(
            (f64::from(c.diffuse[k]) - w).abs() < 1e-6,
            "{} vs {w}",
            c.diffuse[k]
        );
    }
    assert_eq!((c.ambient, c.specular), (Vec3::ZERO, Vec3::ZERO));
}
