//! The light-independent modes and views against float64 evaluations of their
//! definitions (`docs/lighting.md`, the README's modes): depth cueing, depth and elevation shading,
//! unlit, normals, the components mosaic, wireframe and primid, and the render overrides
//! `--mode`, `--set`, `--crop` and `--pixel`.
//!
//! Rays follow the README's "Camera and sampling" (one sample, through the pixel centre);
//! hits come from the f64 ray–sphere and ray–triangle tests of `common`. A pixel is
//! compared only when it and its 4-neighbours meet the same object (or all miss) and it is
//! not at a lighting discontinuity, so silhouettes are left out; the tolerance is 2e-4 per
//! channel.

mod common;

use common::*;
use glam::DVec3;
use std::path::Path;

// ---------------------------------------------------------------------------------------
// Scenes and helpers
// ---------------------------------------------------------------------------------------

const BACKGROUND: [f64; 4] = [0.05, 0.1, 0.2, 1.0];

/// Two spheres, a smooth octahedron (rotated, scaled, translated) and a floor quad, under
/// a point and a directional light; the floor ends inside the view, so the top rows and
/// the corners miss.
fn base_scene(width: usize, height: usize) -> Scene {
    let camera = Camera::perspective(v3(0.3, 1.6, 4.5), v3(0.0, 0.4, 0.0), 40.0);
    let mut s = Scene::new(width, height, camera);
    s.background = BACKGROUND;
    let mut key = Light::point(v3(2.0, 4.0, 3.0));
    key.ambient = grey(0.1);
    s.lights.push(key);
    let mut fill = Light::directional(v3(-0.5, -1.0, -0.3));
    fill.diffuse = v3(0.2, 0.25, 0.3);
    fill.specular = grey(0.2);
    s.lights.push(fill);

    let mut red = Material::new("red");
    red.ambient = v3(0.3, 0.05, 0.05);
    red.diffuse = v3(0.8, 0.1, 0.1);
    red.specular = grey(0.6);
    red.emission = v3(0.04, 0.0, 0.01);
    red.shininess = 30.0;
    let mut blue = Material::new("blue");
    blue.diffuse = v3(0.1, 0.2, 0.9);
    blue.alpha = 0.7;
    blue.specular = grey(0.3);
    blue.shininess = 12.0;
    let mut green = Material::new("green");
    green.diffuse = v3(0.15, 0.7, 0.2);
    green.specular = grey(0.4);
    green.shininess = 50.0;
    let mut floor = Material::new("floor");
    floor.diffuse = v3(0.6, 0.6, 0.55);
    s.materials = vec![red, blue, green, floor];

    s.sphere(v3(0.0, 0.8, 0.0), 0.8, "red");
    s.sphere(v3(-1.3, 0.5, -1.5), 0.5, "blue");
    let mut octahedron = Mesh::octahedron("green");
    octahedron.scale = DVec3::splat(0.45);
    octahedron.rotate = v3(0.0, 25.0, 10.0);
    octahedron.translate = v3(1.4, 0.5, 0.5);
    s.meshes.push(octahedron);
    s.meshes.push(Mesh::quad(
        [
            v3(-3.0, 0.0, 4.0),
            v3(3.0, 0.0, 4.0),
            v3(3.0, 0.0, -4.0),
            v3(-3.0, 0.0, -4.0),
        ],
        "floor",
    ));
    s
}

/// The material of object `object` of the reference (spheres first, then meshes).
fn material_of(scene: &Scene, object: usize) -> &Material {
    let n = scene.spheres.len();
    if object < n {
        scene.material(&scene.spheres[object].material)
    } else {
        let name = scene.meshes[object - n].material.as_deref();
        scene.material(name.expect("test meshes name their material"))
    }
}

/// Renders `scene` (written to a fresh temporary folder) with `args` to an EXR.
fn render(scene: &Scene, args: &[&str]) -> Exr {
    let dir = tempfile::tempdir().unwrap();
    render_in(dir.path(), scene, args)
}

fn rgba(v: DVec3, a: f64) -> [f64; 4] {
    [v.x, v.y, v.z, a]
}

fn pixel_rgba(exr: &Exr, i: usize, j: usize) -> [f64; 4] {
    ["R", "G", "B", "A"].map(|c| exr.at(c, i, j) as f64)
}

/// What a pixel is expected to show, computed from its f64 hit (`None`: a miss).
/// Its arguments: the pixel and its f64 hit.
type Expect<'a> = dyn Fn(usize, usize, Option<&SurfaceHit>) -> Option<[f64; 4]> + 'a;

/// Compares the RGBA of every safe pixel with `expect` (which may return `None` to skip a
/// pixel; alpha is compared unless it is NaN). Returns the hits and misses compared.
fn check_pixels(scene: &Scene, exr: &Exr, expect: &Expect) -> (usize, usize) {
    assert_eq!((exr.width, exr.height), (scene.width, scene.height));
    let reference = Reference::new(scene);
    let (mut hits, mut misses) = (0, 0);
    let mut bad = Vec::new();
    for j in 0..scene.height {
        for i in 0..scene.width {
            if !reference.pixel(i, j).1 {
                continue;
            }
            let (o, d) =
                scene
                    .camera
                    .ray(scene.width, scene.height, i as f64 + 0.5, j as f64 + 0.5);
            let hit = reference.trace(o, d);
            let Some(want) = expect(i, j, hit.as_ref()) else {
                continue;
            };
            if hit.is_some() {
                hits += 1;
            } else {
                misses += 1;
            }
            let got = pixel_rgba(exr, i, j);
            for k in 0..4 {
                if want[k].is_nan() {
                    continue;
                }
                if (got[k] - want[k]).abs() > RENDER_TOL {
                    bad.push(format!(
                        "pixel ({i}, {j}) {}: expected {}, got {}",
                        ["R", "G", "B", "A"][k],
                        want[k],
                        got[k]
                    ));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} values differ (first 20):\n{}",
        bad.len(),
        bad[..bad.len().min(20)].join("\n")
    );
    (hits, misses)
}

/// The geometry layers (Z, N) are in every mode's EXR and agree with the reference.
fn check_geometry_layers(scene: &Scene, exr: &Exr) {
    compare(&Reference::new(scene), exr, &["Z", "N.X", "N.Y", "N.Z"]);
}

fn assert_enough(counted: (usize, usize), hits: usize, misses: usize) {
    assert!(
        counted.0 >= hits && counted.1 >= misses,
        "compared {} hits and {} misses, wanted at least {hits} and {misses}",
        counted.0,
        counted.1
    );
}

fn background_or(want: Option<[f64; 4]>) -> Option<[f64; 4]> {
    Some(want.unwrap_or(BACKGROUND))
}

// ---------------------------------------------------------------------------------------
// Depth cueing
// ---------------------------------------------------------------------------------------

fn fog_mode(name: &str) -> FogMode {
    match name {
        "linear" => FogMode::Linear {
            start: 3.5,
            end: 8.0,
        },
        "exp" => FogMode::Exp { density: 0.15 },
        "exp2" => FogMode::Exp2 { density: 0.13 },
        _ => unreachable!(),
    }
}

/// The fog factor g of the definition at `point` (clamped to [0, 1]).
fn fog_factor(scene: &Scene, cue: &DepthCue, point: DVec3) -> f64 {
    // g from what DepthCue::apply does to white over black.
    let black = DepthCue {
        color: DVec3::ZERO,
        ..cue.clone()
    };
    black.apply(&scene.camera, point, DVec3::ONE).x
}

/// `mode` ("lit" or "unlit") with depth cue `fog` and `radial` distance: every safe pixel
/// is `g rgb + (1 - g) color`, alpha unchanged; misses show the background, unfogged.
fn check_depth_cue(fog: &str, radial: bool, mode: &str, orthographic: bool) {
    let mut scene = base_scene(80, 60);
    if orthographic {
        scene.camera = Camera::orthographic(v3(0.3, 1.6, 4.5), v3(0.0, 0.4, 0.0), 3.6);
    }
    let cue = DepthCue {
        mode: fog_mode(fog),
        color: v3(0.6, 0.55, 0.7),
        radial,
    };
    scene.depth_cue = Some(cue.clone());

    // The test can tell the distances apart, and g is neither 0 nor 1 nearly everywhere.
    let other = DepthCue {
        radial: !radial,
        ..cue.clone()
    };
    let reference = Reference::new(&scene);
    let (mut spread, mut inside, mut hits) = (0.0f64, 0, 0);
    for j in 0..scene.height {
        for i in 0..scene.width {
            let (o, d) =
                scene
                    .camera
                    .ray(scene.width, scene.height, i as f64 + 0.5, j as f64 + 0.5);
            if let Some(h) = reference.trace(o, d) {
                let g = fog_factor(&scene, &cue, h.point);
                spread = spread.max((g - fog_factor(&scene, &other, h.point)).abs());
                inside += usize::from(g > 0.02 && g < 0.98);
                hits += 1;
            }
        }
    }
    assert!(spread > 0.02, "planar and radial differ by only {spread}");
    assert!(inside * 2 > hits, "g is 0 or 1 at most hits");

    let exr = render(&scene, &["--mode", mode]);
    let counted = check_pixels(&scene, &exr, &|i, j, hit| {
        background_or(hit.map(|h| {
            let m = material_of(&scene, h.object);
            if mode == "lit" {
                reference.pixel(i, j).0.rgba
            } else {
                rgba(cue.apply(&scene.camera, h.point, m.diffuse), m.alpha)
            }
        }))
    });
    assert_enough(counted, 1500, 100);
    check_geometry_layers(&scene, &exr);
}

#[test]
fn depth_cue_linear_planar_lit() {
    check_depth_cue("linear", false, "lit", false);
}

#[test]
fn depth_cue_linear_radial_lit() {
    check_depth_cue("linear", true, "lit", false);
}

#[test]
fn depth_cue_exp_planar_lit() {
    check_depth_cue("exp", false, "lit", false);
}

#[test]
fn depth_cue_exp_radial_lit() {
    check_depth_cue("exp", true, "lit", false);
}

#[test]
fn depth_cue_exp2_planar_lit() {
    check_depth_cue("exp2", false, "lit", false);
}

#[test]
fn depth_cue_exp2_radial_lit() {
    check_depth_cue("exp2", true, "lit", false);
}

#[test]
fn depth_cue_linear_planar_unlit() {
    check_depth_cue("linear", false, "unlit", false);
}

#[test]
fn depth_cue_linear_radial_unlit() {
    check_depth_cue("linear", true, "unlit", false);
}

#[test]
fn depth_cue_exp_planar_unlit() {
    check_depth_cue("exp", false, "unlit", false);
}

#[test]
fn depth_cue_exp_radial_unlit() {
    check_depth_cue("exp", true, "unlit", false);
}

#[test]
fn depth_cue_exp2_planar_unlit() {
    check_depth_cue("exp2", false, "unlit", false);
}

#[test]
fn depth_cue_exp2_radial_unlit() {
    check_depth_cue("exp2", true, "unlit", false);
}

#[test]
fn depth_cue_orthographic_radial_is_the_distance_to_the_eye() {
    check_depth_cue("exp", true, "lit", true);
    check_depth_cue("linear", false, "unlit", true);
}

/// Without `color`, surfaces fade to the background's RGB.
#[test]
fn depth_cue_colour_defaults_to_the_background() {
    let mut scene = base_scene(80, 60);
    scene.background = [0.3, 0.4, 0.6, 1.0];
    scene.extra_toml = "[depth_cue]\nmode = \"exp\"\ndensity = 0.2\ndistance = \"radial\"\n".into();
    let cue = DepthCue {
        mode: FogMode::Exp { density: 0.2 },
        color: v3(0.3, 0.4, 0.6),
        radial: true,
    };
    let exr = render(&scene, &["--mode", "unlit"]);
    let counted = check_pixels(&scene, &exr, &|_, _, hit| {
        Some(hit.map_or(scene.background, |h| {
            let m = material_of(&scene, h.object);
            rgba(cue.apply(&scene.camera, h.point, m.diffuse), m.alpha)
        }))
    });
    assert_enough(counted, 1500, 100);
}

// ---------------------------------------------------------------------------------------
// Depth shading
// ---------------------------------------------------------------------------------------

const AXIS: [f64; 3] = [0.2, 1.0, 0.1];

fn axis() -> DVec3 {
    DVec3::from(AXIS).normalize()
}

/// q of the definition: planar depth, or elevation along the (normalised) axis.
fn quantity(scene: &Scene, elevation: bool, point: DVec3) -> f64 {
    if elevation {
        point.dot(axis())
    } else {
        scene.camera.planar_depth(point)
    }
}

fn depth_u(elevation: bool, q: f64, [lo, hi]: [f64; 2]) -> f64 {
    let u = if elevation {
        (q - lo) / (hi - lo)
    } else {
        (hi - q) / (hi - lo)
    };
    u.clamp(0.0, 1.0)
}

fn depth_shading_toml(elevation: bool, range: Option<[f64; 2]>, colormap: &str) -> String {
    let mut s = format!(
        "[depth_shading]\nquantity = \"{}\"\naxis = [{:?}, {:?}, {:?}]\n",
        if elevation { "elevation" } else { "depth" },
        AXIS[0],
        AXIS[1],
        AXIS[2]
    );
    s.push_str(&format!("colormap = \"{colormap}\"\n"));
    if let Some([lo, hi]) = range {
        s.push_str(&format!("range = [{lo:?}, {hi:?}]\n"));
    }
    s
}

/// The span of q over every pixel-centre hit: the fitted range.
fn fitted_range(scene: &Scene, elevation: bool) -> [f64; 2] {
    let reference = Reference::new(scene);
    let mut range = [f64::INFINITY, f64::NEG_INFINITY];
    for j in 0..scene.height {
        for i in 0..scene.width {
            let (o, d) =
                scene
                    .camera
                    .ray(scene.width, scene.height, i as f64 + 0.5, j as f64 + 0.5);
            if let Some(h) = reference.trace(o, d) {
                let q = quantity(scene, elevation, h.point);
                range = [range[0].min(q), range[1].max(q)];
            }
        }
    }
    range
}

/// Gray depth shading: safe hits are `[u, u, u]` (alpha not pinned), misses the background;
/// returns the image.
fn check_depth_shading(elevation: bool, range: Option<[f64; 2]>) -> (Scene, Exr) {
    let mut scene = base_scene(80, 60);
    scene.extra_toml = depth_shading_toml(elevation, range, "gray");
    let span = range.unwrap_or_else(|| fitted_range(&scene, elevation));
    let exr = render(&scene, &["--mode", "depth"]);
    let counted = check_pixels(&scene, &exr, &|_, _, hit| {
        Some(hit.map_or(BACKGROUND, |h| {
            let u = depth_u(elevation, quantity(&scene, elevation, h.point), span);
            [u, u, u, f64::NAN]
        }))
    });
    assert_enough(counted, 1500, 100);
    check_geometry_layers(&scene, &exr);
    (scene, exr)
}

/// Whether pixel (i, j) shows a surface in the f64 model.
fn hits_at(scene: &Scene, reference: &Reference, i: usize, j: usize) -> Option<SurfaceHit> {
    let (o, d) = scene
        .camera
        .ray(scene.width, scene.height, i as f64 + 0.5, j as f64 + 0.5);
    reference.trace(o, d)
}

/// The smallest and largest R over the pixels that hit (every pixel, silhouettes too).
fn hit_extremes(scene: &Scene, exr: &Exr) -> (f64, f64) {
    let mut ext = (f64::INFINITY, f64::NEG_INFINITY);
    for j in 0..scene.height {
        for i in 0..scene.width {
            // A pixel counts as a hit when the renderer saw one (finite Z).
            if exr.at("Z", i, j).is_finite() {
                let r = exr.at("R", i, j) as f64;
                ext = (ext.0.min(r), ext.1.max(r));
            }
        }
    }
    ext
}

#[test]
fn depth_shading_with_a_fixed_range() {
    // The range clamps at both ends: the sphere's front is nearer than 3.5, the far floor
    // farther than 8.
    let (scene, exr) = check_depth_shading(false, Some([3.5, 8.0]));
    let (lo, hi) = hit_extremes(&scene, &exr);
    assert_eq!((lo, hi), (0.0, 1.0), "the fixed range clamps at both ends");
}

#[test]
fn elevation_shading_with_a_fixed_range() {
    check_depth_shading(true, Some([0.1, 1.2]));
}

#[test]
fn depth_shading_fitted_range_spans_the_visible_hits() {
    let (scene, exr) = check_depth_shading(false, None);
    // The nearest visible hit gets u = 1 and the farthest u = 0, exactly.
    assert_eq!(hit_extremes(&scene, &exr), (0.0, 1.0));
    // The pixel of the nearest f64 hit (the sphere's front, not a silhouette) is white.
    let [lo, _] = fitted_range(&scene, false);
    let reference = Reference::new(&scene);
    let nearest = (0..scene.height)
        .flat_map(|j| (0..scene.width).map(move |i| (i, j)))
        .filter_map(|(i, j)| hits_at(&scene, &reference, i, j).map(|h| (i, j, h.point)))
        .min_by(|a, b| {
            let qa = scene.camera.planar_depth(a.2);
            qa.total_cmp(&scene.camera.planar_depth(b.2))
        })
        .unwrap();
    assert!((scene.camera.planar_depth(nearest.2) - lo).abs() < 1e-12);
    let r = exr.at("R", nearest.0, nearest.1) as f64;
    assert!((r - 1.0).abs() <= RENDER_TOL, "nearest hit has u = {r}");
}

#[test]
fn elevation_shading_fitted_range_spans_the_visible_hits() {
    let (scene, exr) = check_depth_shading(true, None);
    assert_eq!(hit_extremes(&scene, &exr), (0.0, 1.0));
}

/// Viridis is matplotlib's: its end points are (68, 1, 84) and (253, 231, 37) in sRGB, and
/// the fitted range reaches both.
#[test]
fn viridis_end_points_are_matplotlibs() {
    let mut scene = base_scene(80, 60);
    scene.extra_toml = depth_shading_toml(true, None, "viridis");
    let exr = render(&scene, &["--mode", "depth"]);
    let lin = |c: [f64; 3]| c.map(|x| srgb_to_linear(x / 255.0));
    let (low, high) = (lin([68.0, 1.0, 84.0]), lin([253.0, 231.0, 37.0]));
    let (mut saw_low, mut saw_high) = (false, false);
    for j in 0..scene.height {
        for i in 0..scene.width {
            if !exr.at("Z", i, j).is_finite() {
                continue;
            }
            let p = pixel_rgba(&exr, i, j);
            let near = |c: [f64; 3]| (0..3).all(|k| (p[k] - c[k]).abs() <= RENDER_TOL);
            saw_low |= near(low);
            saw_high |= near(high);
        }
    }
    assert!(
        saw_low && saw_high,
        "low end seen: {saw_low}, high end: {saw_high}"
    );
}

/// Depth shading evaluates no light: turning lights off or changing them changes nothing.
#[test]
fn depth_shading_ignores_the_lights() {
    let mut scene = base_scene(48, 36);
    scene.extra_toml = depth_shading_toml(false, None, "terrain");
    let a = render(&scene, &["--mode", "depth"]);
    let b = render(
        &scene,
        &[
            "--mode",
            "depth",
            "--set",
            "light.0.enabled=false",
            "--set",
            "light.1.diffuse=[5, 0, 0]",
        ],
    );
    for c in ["R", "G", "B", "A", "Z"] {
        assert_eq!(a.channel(c), b.channel(c), "channel {c}");
    }
}

// ---------------------------------------------------------------------------------------
// Unlit and normals
// ---------------------------------------------------------------------------------------

#[test]
fn unlit_is_the_diffuse_colour_and_alpha() {
    let scene = base_scene(80, 60);
    let exr = render(&scene, &["--mode", "unlit"]);
    let counted = check_pixels(&scene, &exr, &|_, _, hit| {
        Some(hit.map_or(BACKGROUND, |h| {
            let m = material_of(&scene, h.object);
            rgba(m.diffuse, m.alpha)
        }))
    });
    assert_enough(counted, 1500, 100);
    check_geometry_layers(&scene, &exr);
}

#[test]
fn normals_map_the_shading_normal_to_colour() {
    let scene = base_scene(80, 60);
    let exr = render(&scene, &["--mode", "normals"]);
    let counted = check_pixels(&scene, &exr, &|_, _, hit| {
        Some(hit.map_or(BACKGROUND, |h| rgba(h.normal * 0.5 + 0.5, f64::NAN)))
    });
    assert_enough(counted, 1500, 100);
    check_geometry_layers(&scene, &exr);
}

// ---------------------------------------------------------------------------------------
// Components
// ---------------------------------------------------------------------------------------

/// Each quadrant is the whole view at half size: top-left the ambient component of the
/// half-size render, top-right diffuse, bottom-left specular, bottom-right the total.
#[test]
fn components_quadrants_are_half_size_renders_of_each_component() {
    let (w, h) = (96, 72);
    let full = base_scene(w, h);
    let half = base_scene(w / 2, h / 2);
    let mosaic = render(&full, &["--mode", "components"]);
    let lit = render(&half, &[]);
    let layers = [
        (0, 0, "ambient"),
        (w / 2, 0, "diffuse"),
        (0, h / 2, "specular"),
    ];
    let mut bad = Vec::new();
    for (ox, oy, layer) in layers {
        for j in 0..h / 2 {
            for i in 0..w / 2 {
                for c in ["R", "G", "B"] {
                    let got = mosaic.at(c, ox + i, oy + j);
                    let want = if lit.at("Z", i, j).is_finite() {
                        lit.at(&format!("{layer}.{c}"), i, j)
                    } else {
                        lit.at(c, i, j) // a miss: the background
                    };
                    if (got - want).abs() > 1e-6 {
                        bad.push(format!("{layer} ({i}, {j}) {c}: {want} vs mosaic {got}"));
                    }
                }
            }
        }
    }
    for j in 0..h / 2 {
        for i in 0..w / 2 {
            for c in ["R", "G", "B", "A"] {
                let (got, want) = (mosaic.at(c, w / 2 + i, h / 2 + j), lit.at(c, i, j));
                if (got - want).abs() > 1e-6 {
                    bad.push(format!("total ({i}, {j}) {c}: {want} vs mosaic {got}"));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} values differ from the half-size lit render (first 20):\n{}",
        bad.len(),
        bad[..bad.len().min(20)].join("\n")
    );

    // And against the f64 lighting sum of the half-size view.
    let reference = Reference::new(&half);
    let mut compared = 0;
    for j in 0..h / 2 {
        for i in 0..w / 2 {
            let (e, safe) = reference.pixel(i, j);
            if !safe || !e.z.is_finite() {
                continue;
            }
            compared += 1;
            let c = &e.components;
            let total = c.sum();
            let quads = [
                (0, 0, c.ambient),
                (w / 2, 0, c.diffuse),
                (0, h / 2, c.specular),
                (w / 2, h / 2, total),
            ];
            for (ox, oy, want) in quads {
                for (k, ch) in ["R", "G", "B"].into_iter().enumerate() {
                    let got = mosaic.at(ch, ox + i, oy + j) as f64;
                    if (got - want[k]).abs() > RENDER_TOL {
                        let w = want[k];
                        bad.push(format!(
                            "quadrant ({ox}, {oy}), pixel ({i}, {j}) {ch}: expected {w}, got {got}"
                        ));
                    }
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} values differ from the f64 components (first 20):\n{}",
        bad.len(),
        bad[..bad.len().min(20)].join("\n")
    );
    assert!(compared > 400, "only {compared} pixels compared");
    // The scene has emission: the total is not the sum of the three shown components.
    assert!(half.materials[0].emission.x > 0.0);
}

// ---------------------------------------------------------------------------------------
// Wireframe
// ---------------------------------------------------------------------------------------

/// Image position (pixels) of world point `p`, by the README's camera.
fn project(scene: &Scene, p: DVec3) -> [f64; 2] {
    let (f, r, u) = scene.camera.basis();
    let (w, h) = (scene.width as f64, scene.height as f64);
    let d = p - scene.camera.position;
    let (x, y) = match scene.camera.projection {
        Projection::Perspective { fov } => {
            let t = (fov.to_radians() / 2.0).tan();
            let z = d.dot(f);
            (d.dot(r) / (z * t * w / h), d.dot(u) / (z * t))
        }
        Projection::Orthographic { height } => {
            let hh = height / 2.0;
            (d.dot(r) / (hh * w / h), d.dot(u) / hh)
        }
    };
    [(x + 1.0) * 0.5 * w, (1.0 - y) * 0.5 * h]
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let s = ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0);
    (ap[0] - s * ab[0]).hypot(ap[1] - s * ab[1])
}

const WIRE_BACKGROUND: [f64; 4] = [0.1, 0.2, 0.3, 1.0];

fn wire_scene(width: usize, height: usize, camera: Camera, mesh: Mesh) -> Scene {
    let mut s = Scene::new(width, height, camera);
    s.background = WIRE_BACKGROUND;
    s.lights.push(Light::point(v3(1.0, 2.0, 5.0)));
    s.materials.push(Material::new("plain"));
    s.meshes.push(mesh);
    s
}

/// The projected edges of each face of the scene's single mesh.
fn face_edges(scene: &Scene) -> Vec<[([f64; 2], [f64; 2]); 3]> {
    let m = &scene.meshes[0];
    let at = |k: usize| project(scene, m.transform_point(m.positions[k]));
    m.faces
        .iter()
        .map(|f| [0, 1, 2].map(|k| (at(f[k]), at(f[(k + 1) % 3]))))
        .collect()
}

/// The projected edges of the scene's single mesh, each once.
fn projected_edges(scene: &Scene) -> Vec<([f64; 2], [f64; 2])> {
    let mut edges: Vec<([f64; 2], [f64; 2])> = Vec::new();
    for (a, b) in face_edges(scene).into_iter().flatten() {
        if !edges.contains(&(a, b)) && !edges.contains(&(b, a)) {
            edges.push((a, b));
        }
    }
    edges
}

/// Distance from `c` to the nearest of `edges`.
fn edge_distance(c: [f64; 2], edges: &[([f64; 2], [f64; 2])]) -> f64 {
    edges
        .iter()
        .map(|&(a, b)| segment_distance(c, a, b))
        .fold(f64::INFINITY, f64::min)
}

/// The README's wireframe colour of a sample whose edge coverage is `c`: the background
/// blended towards white.
fn wire_colour(c: f64) -> [f64; 4] {
    WIRE_BACKGROUND.map(|b| b + c.clamp(0.0, 1.0) * (1.0 - b))
}

/// How much of the edge colour a pixel shows: `(R - background) / (1 - background)`.
fn measured_coverage(exr: &Exr, i: usize, j: usize) -> f64 {
    (exr.at("R", i, j) as f64 - WIRE_BACKGROUND[0]) / (1.0 - WIRE_BACKGROUND[0])
}

/// Every pixel whose centre hits a triangle shows coverage `1 - d` (clamped to [0, 1]) for
/// the distance `d` in pixels from its centre to that triangle's nearest projected edge;
/// misses show the background. Returns the image and the number of pixels checked with
/// coverage above one half (the inner half of a one-pixel line along the edges).
fn check_wireframe(scene: &Scene) -> (Exr, usize) {
    let exr = render(scene, &["--mode", "wireframe"]);
    let faces = face_edges(scene);
    let edges = projected_edges(scene);
    let reference = Reference::new(scene);
    let (mut core, mut plain) = (0, 0);
    let mut bad = Vec::new();
    for j in 0..scene.height {
        for i in 0..scene.width {
            let c = [i as f64 + 0.5, j as f64 + 0.5];
            // Centres within 0.02 px of an edge may hit the other side in f32.
            if edge_distance(c, &edges) < 0.02 {
                continue;
            }
            let hit = hits_at(scene, &reference, i, j);
            let (want, d) = match &hit {
                Some(h) => {
                    let d = edge_distance(c, &faces[h.face]);
                    (wire_colour(1.0 - d), d)
                }
                None => (WIRE_BACKGROUND, f64::INFINITY),
            };
            if d < 0.5 {
                core += 1;
            } else if d > 1.0 {
                plain += 1;
            }
            let got = pixel_rgba(&exr, i, j);
            if (0..4).any(|k| (got[k] - want[k]).abs() > RENDER_TOL) {
                bad.push(format!(
                    "pixel ({i}, {j}), {d:.3} px from its triangle's edges: expected {want:?}, \
                     got {got:?}"
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "{} pixels wrong (first 20):\n{}",
        bad.len(),
        bad[..bad.len().min(20)].join("\n")
    );
    assert!(plain > 100, "only {plain} background pixels checked");
    (exr, core)
}

fn one_triangle() -> Mesh {
    Mesh::new(
        vec![v3(-1.2, -0.8, 0.0), v3(1.3, -0.6, -0.5), v3(0.1, 1.0, 0.3)],
        vec![[0, 1, 2]],
        "plain",
    )
}

fn perimeter(scene: &Scene) -> f64 {
    projected_edges(scene)
        .iter()
        .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
        .sum()
}

#[test]
fn wireframe_edges_of_a_triangle_land_on_its_projected_edges() {
    let camera = Camera::perspective(v3(0.2, 0.1, 4.0), v3(0.0, 0.0, 0.0), 40.0);
    let scene = wire_scene(96, 72, camera, one_triangle());
    let (_, core) = check_wireframe(&scene);
    let p = perimeter(&scene);
    assert!(
        core as f64 > 0.35 * p,
        "{core} pixels within 0.5 px inside {p:.0} px of edges"
    );
}

#[test]
fn wireframe_orthographic_triangle() {
    let camera = Camera::orthographic(v3(0.3, 0.2, 5.0), v3(0.1, 0.0, 0.0), 3.0);
    let scene = wire_scene(90, 70, camera, one_triangle());
    let (_, core) = check_wireframe(&scene);
    assert!(core as f64 > 0.35 * perimeter(&scene));
}

/// Two triangles sharing an edge: the shared edge is drawn from both sides, and the lines
/// are one pixel wide at any resolution: the coverage summed over the image is the length
/// of the shared edge plus half that of the outline (only its inner half is on the mesh).
#[test]
fn wireframe_shared_edge_is_one_pixel_wide_at_any_resolution() {
    for (w, h) in [(80, 60), (320, 240)] {
        let scene = two_triangles(w, h);
        let (exr, _) = check_wireframe(&scene);
        let m = &scene.meshes[0];
        let (a, b) = (
            project(&scene, m.positions[0]),
            project(&scene, m.positions[2]),
        );
        let diagonal = (b[0] - a[0]).hypot(b[1] - a[1]);
        let reference = Reference::new(&scene);
        let (mut sides, mut total) = ([0usize; 2], 0.0);
        for j in 0..h {
            for i in 0..w {
                let c = measured_coverage(&exr, i, j);
                total += c;
                let centre = [i as f64 + 0.5, j as f64 + 0.5];
                if c > 0.5 && segment_distance(centre, a, b) < 0.5 {
                    if let Some(hit) = hits_at(&scene, &reference, i, j) {
                        sides[hit.face] += 1;
                    }
                }
            }
        }
        assert!(
            sides.iter().all(|&n| n as f64 > 0.3 * diagonal),
            "{w}x{h}: pixels over half covered by the {diagonal:.0} px diagonal, per side: \
             {sides:?}"
        );
        let line = diagonal + 0.5 * (perimeter(&scene) - diagonal);
        assert!(
            (0.9..1.05).contains(&(total / line)),
            "{w}x{h}: coverage {total:.1} px^2 along a one-pixel line of {line:.1} px^2"
        );
    }
}

/// A sphere is drawn as its silhouette: coverage `1.5 - s` (clamped to [0, 1]) where the
/// ray passes `s` pixels inside its outline, a ring one pixel wide.
#[test]
fn wireframe_sphere_is_its_silhouette() {
    let camera = Camera::perspective(v3(0.0, 0.0, 4.0), v3(0.0, 0.0, 0.0), 40.0);
    let mut scene = Scene::new(96, 72, camera);
    scene.background = WIRE_BACKGROUND;
    scene.materials.push(Material::new("plain"));
    scene.sphere(v3(0.1, -0.1, 0.0), 1.0, "plain");
    let exr = render(&scene, &["--mode", "wireframe"]);
    let c = scene.spheres[0].center;
    let pixel = 2.0 * (20.0f64).to_radians().tan() / 72.0 * scene.camera.planar_depth(c);
    let (mut ring, mut inside) = (0, 0);
    let mut bad = Vec::new();
    for j in 0..scene.height {
        for i in 0..scene.width {
            let (o, d) =
                scene
                    .camera
                    .ray(scene.width, scene.height, i as f64 + 0.5, j as f64 + 0.5);
            let rho = (c - o).cross(d).length();
            // How far inside the outline the ray passes, in pixels at the centre's depth.
            let depth_in = (1.0 - rho) / pixel;
            let want = if depth_in < -0.05 {
                WIRE_BACKGROUND
            } else if depth_in > 0.05 {
                if depth_in < 1.5 {
                    ring += 1;
                } else {
                    inside += 1;
                }
                wire_colour(1.5 - depth_in)
            } else {
                continue;
            };
            let got = pixel_rgba(&exr, i, j);
            if (0..4).any(|k| (got[k] - want[k]).abs() > RENDER_TOL) {
                bad.push(format!(
                    "pixel ({i}, {j}), {depth_in:.2} px inside: expected {want:?}, got {got:?}"
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad[..bad.len().min(20)].join("\n"));
    assert!(ring > 100 && inside > 1000, "ring {ring}, inside {inside}");
}

// ---------------------------------------------------------------------------------------
// Primid
// ---------------------------------------------------------------------------------------

fn two_triangles(width: usize, height: usize) -> Scene {
    let quad = Mesh::quad(
        [
            v3(-1.0, -0.9, 0.0),
            v3(1.1, -0.8, -0.3),
            v3(0.6, 1.0, 0.0),
            v3(-1.1, 0.8, 0.2),
        ],
        "plain",
    );
    // The diagonal runs at about 50 degrees: not along a row, column or 45-degree line of
    // pixel centres, so centres fall at every distance from it.
    let camera = Camera::perspective(v3(0.3, 0.4, 4.0), v3(0.0, 0.0, 0.0), 40.0);
    wire_scene(width, height, camera, quad)
}

/// The colour of each face, from the pixels well inside it; asserts a face has one colour.
fn face_colours(scene: &Scene, exr: &Exr) -> Vec<[f32; 3]> {
    let edges = projected_edges(scene);
    let reference = Reference::new(scene);
    let mut colours: Vec<Option<[f32; 3]>> = vec![None; scene.meshes[0].faces.len()];
    let mut counts = vec![0; colours.len()];
    for j in 0..scene.height {
        for i in 0..scene.width {
            let d = edge_distance([i as f64 + 0.5, j as f64 + 0.5], &edges);
            let got = [exr.at("R", i, j), exr.at("G", i, j), exr.at("B", i, j)];
            match hits_at(scene, &reference, i, j) {
                Some(h) if d > 1.5 => {
                    let slot = &mut colours[h.face];
                    let want = *slot.get_or_insert(got);
                    assert_eq!(got, want, "pixel ({i}, {j}) of face {}", h.face);
                    counts[h.face] += 1;
                }
                None if d > 1.5 => {
                    let want = WIRE_BACKGROUND.map(|x| x as f32);
                    assert_eq!(got, [want[0], want[1], want[2]], "miss at ({i}, {j})");
                }
                _ => {}
            }
        }
    }
    assert!(
        counts.iter().all(|&n| n > 50),
        "pixels per face: {counts:?}"
    );
    colours.into_iter().map(Option::unwrap).collect()
}

#[test]
fn primid_gives_each_triangle_a_stable_colour() {
    let scene = two_triangles(64, 48);
    let one = render(&scene, &["--mode", "primid", "--threads", "1"]);
    let two = render(&scene, &["--mode", "primid", "--threads", "2"]);
    let again = render(&scene, &["--mode", "primid"]);
    for c in ["R", "G", "B", "A"] {
        assert_eq!(
            one.channel(c),
            two.channel(c),
            "channel {c}: 1 vs 2 threads"
        );
        assert_eq!(one.channel(c), again.channel(c), "channel {c}: second run");
    }
    let colours = face_colours(&scene, &one);
    let diff: f32 = (0..3).map(|k| (colours[0][k] - colours[1][k]).abs()).sum();
    assert!(diff > 0.05, "the two triangles look alike: {colours:?}");
    // The colour belongs to the triangle, not to the image: same at another size.
    let small = two_triangles(40, 30);
    let other = render(&small, &["--mode", "primid"]);
    assert_eq!(face_colours(&small, &other), colours);
    check_geometry_layers(&scene, &one);
}

// ---------------------------------------------------------------------------------------
// --set
// ---------------------------------------------------------------------------------------

fn spot_scene(cutoff: f64) -> Scene {
    let mut scene = base_scene(64, 48);
    scene.lights[0] = Light::spot(v3(0.5, 3.5, 1.0), v3(-0.1, -1.0, -0.2), cutoff, 4.0);
    scene
}

fn assert_same_exr(a: &Exr, b: &Exr, what: &str) {
    assert_eq!((a.width, a.height), (b.width, b.height), "{what}: size");
    for name in ALL_CHANNELS {
        let (x, y) = (a.channel(name), b.channel(name));
        let same = x
            .iter()
            .zip(y)
            .all(|(p, q)| p == q || (p.is_nan() && q.is_nan()));
        assert!(same, "{what}: channel {name} differs");
    }
}

#[test]
fn set_changes_the_image_exactly_like_editing_the_file() {
    let wide = spot_scene(40.0);
    let edited = render(&spot_scene(20.0), &[]);
    let set = render(&wide, &["--set", "light.0.cutoff=20"]);
    assert_same_exr(&edited, &set, "--set light.0.cutoff=20");
    let unchanged = render(&wide, &[]);
    assert!(
        unchanged.channel("R") != set.channel("R"),
        "the cutoff makes no difference"
    );

    // A string value, and a key in a table the file has.
    let mut exp = base_scene(64, 48);
    exp.depth_cue = Some(DepthCue {
        mode: FogMode::Exp { density: 0.13 },
        color: grey(0.5),
        radial: false,
    });
    let mut exp2 = exp.clone();
    exp2.depth_cue.as_mut().unwrap().mode = FogMode::Exp2 { density: 0.13 };
    let file = render(&exp2, &[]);
    let set = render(&exp, &["--set", "depth_cue.mode=exp2"]);
    assert_same_exr(&file, &set, "--set depth_cue.mode=exp2");
    let quoted = render(&exp, &["--set", "depth_cue.mode=\"exp2\""]);
    assert_same_exr(&file, &quoted, "--set depth_cue.mode=\"exp2\"");
}

/// A bad `--set` fails like a bad file: non-zero, naming the key, no output, no panic.
#[test]
fn set_is_validated_like_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = spot_scene(40.0).write(dir.path());
    let out = dir.path().join("out.exr");
    let cases: [(&str, &[&str]); 4] = [
        ("light.0.cutof=20", &["cutof"]),
        ("light.0.cutoff=120", &["cutoff"]),
        ("light.7.cutoff=20", &["7"]),
        ("light.0.cutoff=\"wide\"", &["cutoff"]),
    ];
    for (kv, words) in cases {
        let result = run(raylit()
            .arg("render")
            .arg(&path)
            .args(["--quiet", "-o"])
            .arg(&out)
            .args(["--set", kv]));
        let err = stderr_of(&result);
        assert!(!result.status.success(), "--set {kv} was accepted");
        assert!(!err.contains("panicked"), "--set {kv}: {err}");
        for w in words {
            assert!(
                err.contains(w),
                "--set {kv}: the message does not name {w:?}: {err}"
            );
        }
        assert!(!out.exists(), "--set {kv} wrote an output file");
    }
}

// ---------------------------------------------------------------------------------------
// --crop and --pixel
// ---------------------------------------------------------------------------------------

/// `--crop x0,y0,x1,y1` is an image of that window, equal to it in the full render.
fn check_crop(scene: &Scene, args: &[&str]) {
    let full = render(scene, args);
    let [x0, y0, x1, y1] = [13, 7, 50, 41];
    let crop = format!("{x0},{y0},{x1},{y1}");
    let mut cropped_args = args.to_vec();
    cropped_args.extend(["--crop", &crop]);
    let part = render(scene, &cropped_args);
    assert_eq!((part.width, part.height), (x1 - x0, y1 - y0));
    for name in ALL_CHANNELS {
        for j in y0..y1 {
            for i in x0..x1 {
                let (a, b) = (full.at(name, i, j), part.at(name, i - x0, j - y0));
                assert!(
                    a == b || (a.is_nan() && b.is_nan()),
                    "{args:?}: {name} at ({i}, {j}): full {a}, crop {b}"
                );
            }
        }
    }
}

#[test]
fn crop_equals_the_window_of_the_full_render() {
    let scene = base_scene(80, 60);
    check_crop(&scene, &[]);
    check_crop(&scene, &["--samples", "4"]);
    check_crop(&scene, &["--mode", "components"]);
    check_crop(&scene, &["--mode", "wireframe"]);
    check_crop(&scene, &["--mode", "normals"]);
    let mut fixed = scene.clone();
    fixed.extra_toml = depth_shading_toml(false, Some([3.5, 8.0]), "viridis");
    check_crop(&fixed, &["--mode", "depth"]);
}

/// With the range fitted to the visible hits, the crop must still show the full image's
/// colours: the range is the whole view's, not the window's.
#[test]
fn crop_of_a_fitted_depth_range_equals_the_window_of_the_full_render() {
    let mut scene = base_scene(80, 60);
    scene.extra_toml = depth_shading_toml(false, None, "gray");
    check_crop(&scene, &["--mode", "depth"]);
}

/// The `[...]` list of numbers on the line of `--pixel`'s output that starts with `label`.
fn probe_numbers(stdout: &str, label: &str) -> Vec<f32> {
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with(label))
        .unwrap_or_else(|| panic!("no {label:?} line in:\n{stdout}"));
    let rest = &line[line.find(label).unwrap() + label.len()..];
    let inner = match (rest.find('['), rest.find(']')) {
        (Some(a), Some(b)) => &rest[a + 1..b],
        _ => rest.trim(),
    };
    inner
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .unwrap_or_else(|e| panic!("{label}: {x:?}: {e}"))
        })
        .collect()
}

fn probe(scene_path: &Path, out: &Path, i: usize, j: usize) -> String {
    let result = run(raylit()
        .arg("render")
        .arg(scene_path)
        .args(["--quiet", "--pixel", &format!("{i},{j}"), "-o"])
        .arg(out));
    assert_success(&result);
    String::from_utf8(result.stdout).unwrap()
}

/// `--pixel x,y` prints the hit, its normal and its components: the numbers of the full
/// render's EXR at that pixel, and of the f64 lighting sum.
#[test]
fn pixel_prints_the_hits_normal_and_components() {
    let scene = base_scene(80, 60);
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let full_path = dir.path().join("full.exr");
    assert_success(&run(raylit()
        .arg("render")
        .arg(&path)
        .args(["--quiet", "-o"])
        .arg(&full_path)));
    let full = Exr::read(&full_path);
    let reference = Reference::new(&scene);

    // One safe pixel on each object, and a miss.
    let mut picks: Vec<(usize, usize)> = Vec::new();
    let mut seen = vec![false; scene.spheres.len() + scene.meshes.len()];
    let mut miss = None;
    for j in (2..scene.height - 2).step_by(3) {
        for i in (2..scene.width - 2).step_by(3) {
            if !reference.pixel(i, j).1 {
                continue;
            }
            match hits_at(&scene, &reference, i, j) {
                Some(h) if !seen[h.object] => {
                    seen[h.object] = true;
                    picks.push((i, j));
                }
                None if miss.is_none() => miss = Some((i, j)),
                _ => {}
            }
        }
    }
    assert!(
        seen.iter().all(|&s| s),
        "no safe pixel on some object: {seen:?}"
    );

    let one = dir.path().join("one.exr");
    for &(i, j) in &picks {
        let stdout = probe(&path, &one, i, j);
        let at = |name: &str| full.at(name, i, j);
        let normal = probe_numbers(&stdout, "normal");
        for (k, axis) in ["N.X", "N.Y", "N.Z"].into_iter().enumerate() {
            assert!(
                (normal[k] - at(axis)).abs() <= 1e-6,
                "({i}, {j}) {axis}: printed {}, EXR {}",
                normal[k],
                at(axis)
            );
        }
        for layer in ["emission", "ambient", "diffuse", "specular"] {
            let printed = probe_numbers(&stdout, layer);
            for (k, c) in ["R", "G", "B"].into_iter().enumerate() {
                let name = format!("{layer}.{c}");
                assert_eq!(printed[k], at(&name), "({i}, {j}) {name}\n{stdout}");
            }
        }
        assert_eq!(
            probe_numbers(&stdout, "depth"),
            [at("Z")],
            "({i}, {j}) depth"
        );
        // The film stores straight alpha as (rgb a) / a: equal within rounding.
        let colour = probe_numbers(&stdout, "colour");
        for (k, c) in ["R", "G", "B", "A"].into_iter().enumerate() {
            assert!(
                (colour[k] - at(c)).abs() <= 1e-6,
                "({i}, {j}) colour {c}: printed {}, EXR {}",
                colour[k],
                at(c)
            );
        }

        // The numbers are the definition's.
        let (e, _) = reference.pixel(i, j);
        let c = &e.components;
        let want = [
            ("normal", e.normal),
            ("emission", c.emission),
            ("ambient", c.ambient),
            ("diffuse", c.diffuse),
            ("specular", c.specular),
        ];
        for (label, v) in want {
            let got = probe_numbers(&stdout, label);
            for k in 0..3 {
                assert!(
                    (got[k] as f64 - v[k]).abs() <= RENDER_TOL,
                    "({i}, {j}) {label}[{k}]: expected {}, printed {}",
                    v[k],
                    got[k]
                );
            }
        }
        // The hit point is printed in world space.
        let hit = hits_at(&scene, &reference, i, j).unwrap();
        let printed = probe_numbers(&stdout, &format!("pixel ({i}, {j}): hit primitive"));
        let p = &printed[printed.len() - 3..];
        for k in 0..3 {
            assert!(
                (p[k] as f64 - hit.point[k]).abs() < 1e-4,
                "({i}, {j}) hit point {p:?}, expected {:?}",
                hit.point
            );
        }
        // The one-pixel render holds the same pixel.
        let single = Exr::read(&one);
        assert_eq!((single.width, single.height), (1, 1));
        for name in ALL_CHANNELS {
            assert_eq!(
                single.at(name, 0, 0),
                at(name),
                "({i}, {j}) one-pixel {name}"
            );
        }
    }

    let (i, j) = miss.expect("a safe miss");
    let stdout = probe(&path, &one, i, j);
    assert!(
        stdout.contains("no hit"),
        "a miss at ({i}, {j}) printed:\n{stdout}"
    );
}
