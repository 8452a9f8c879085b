//! `raylit shade`: per-point lighting queries against the f64 lighting sum of `common`
//! and against closed forms.

mod common;

use common::*;
use glam::DVec3;
use serde_json::{json, Value};
use std::io::Write as _;
use std::process::Stdio;

struct Query {
    position: DVec3,
    normal: DVec3,
    material: String,
    back: bool,
}

impl Query {
    fn new(position: DVec3, normal: DVec3, material: &str) -> Query {
        Query {
            position,
            normal,
            material: material.to_string(),
            back: false,
        }
    }

    fn line(&self) -> String {
        let (p, n) = (self.position, self.normal);
        json!({
            "position": [p.x, p.y, p.z],
            "normal": [n.x, n.y, n.z],
            "material": self.material,
            "back": self.back,
        })
        .to_string()
    }
}

/// What `raylit shade` must print for a query: the lighting sum with the viewer of the
/// scene camera, and the depth-cued colour when the scene has `[depth_cue]`.
struct Shaded {
    components: Components,
    color: [f64; 4],
    depth_cued: Option<[f64; 4]>,
}

fn expected(scene: &Scene, q: &Query) -> Shaded {
    let front = scene.material(&q.material);
    let reversed = scene.shading.two_sided && q.back;
    let (m, n) = if reversed {
        (front.back_material(), -q.normal.normalize())
    } else {
        (front.clone(), q.normal.normalize())
    };
    let v = scene.camera.viewer(q.position, scene.shading.local_viewer);
    let components = lighting(q.position, n, v, &m, &scene.lights, &scene.shading);
    let sum = components.sum();
    let depth_cued = scene.depth_cue.as_ref().map(|cue| {
        let c = cue.apply(&scene.camera, q.position, sum);
        [c.x, c.y, c.z, m.alpha]
    });
    Shaded {
        components,
        color: [sum.x, sum.y, sum.z, m.alpha],
        depth_cued,
    }
}

/// Runs `raylit shade` on the lines (from a file) and parses one JSON object per line.
fn shade(scene: &Scene, lines: &[String]) -> Vec<Value> {
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    let input = dir.path().join("points.jsonl");
    std::fs::write(&input, lines.join("\n") + "\n").unwrap();
    let out = run(raylit().arg("shade").arg(&path).arg("--input").arg(&input));
    assert_success(&out);
    parse_lines(&out.stdout, lines.len())
}

fn parse_lines(stdout: &[u8], count: usize) -> Vec<Value> {
    let text = String::from_utf8(stdout.to_vec()).unwrap();
    let values: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON {l:?}: {e}")))
        .collect();
    assert_eq!(
        values.len(),
        count,
        "one output line per input line:\n{text}"
    );
    values
}

fn numbers(got: &Value, key: &str, len: usize) -> Vec<f64> {
    let array = got[key]
        .as_array()
        .unwrap_or_else(|| panic!("no array {key:?} in {got}"));
    assert_eq!(array.len(), len, "{key} in {got}");
    array.iter().map(|x| x.as_f64().unwrap()).collect()
}

fn rgb(c: DVec3) -> [f64; 3] {
    c.to_array()
}

fn assert_field(got: &Value, key: &str, want: &[f64], line: &str) {
    for (k, (g, w)) in numbers(got, key, want.len()).iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-5 * w.abs().max(1.0),
            "{key}[{k}]: expected {w}, got {g}\n  input  {line}\n  output {got}"
        );
    }
}

/// Compares every field of one output line.
fn assert_shaded(got: &Value, want: &Shaded, line: &str) {
    let c = &want.components;
    assert_field(got, "color", &want.color, line);
    assert_field(got, "emission", &rgb(c.emission), line);
    assert_field(got, "ambient", &rgb(c.ambient), line);
    assert_field(got, "diffuse", &rgb(c.diffuse), line);
    assert_field(got, "specular", &rgb(c.specular), line);
    match &want.depth_cued {
        Some(d) => assert_field(got, "depth_cued", d, line),
        None => assert!(
            got.get("depth_cued").is_none(),
            "unexpected depth_cued: {got}"
        ),
    }
}

/// Queries raylit at all the points and compares every field with `expected`.
fn check_queries(scene: &Scene, queries: &[Query]) -> Vec<Shaded> {
    let lines: Vec<String> = queries.iter().map(Query::line).collect();
    let got = shade(scene, &lines);
    let want: Vec<Shaded> = queries.iter().map(|q| expected(scene, q)).collect();
    for ((g, w), line) in got.iter().zip(&want).zip(&lines) {
        assert_shaded(g, w, line);
    }
    want
}

const MATERIALS: [&str; 5] = ["red plastic", "brass", "dull", "glow", "two-tone"];

/// A scene with every kind of light (and a disabled one) and varied materials.
fn lit_scene() -> Scene {
    let camera = Camera::perspective(v3(1.0, 2.0, 6.0), v3(0.0, 0.5, 0.0), 45.0);
    let mut scene = Scene::new(16, 16, camera);
    scene.shading.ambient = v3(0.15, 0.1, 0.2);
    scene.lights = vec![
        Light {
            ambient: v3(0.05, 0.05, 0.1),
            diffuse: v3(0.6, 0.5, 0.4),
            specular: grey(0.7),
            ..Light::directional(v3(-1.0, -2.0, -0.5))
        },
        Light {
            ambient: v3(0.1, 0.05, 0.0),
            diffuse: v3(0.9, 0.9, 0.8),
            specular: v3(1.0, 0.9, 0.8),
            attenuation: [0.5, 0.2, 0.05],
            ..Light::point(v3(2.0, 3.0, 2.0))
        },
        Light {
            ambient: v3(0.1, 0.1, 0.1),
            diffuse: v3(0.3, 0.8, 0.3),
            attenuation: [1.0, 0.1, 0.0],
            ..Light::spot(v3(-1.0, 4.0, 1.0), v3(0.3, -1.0, -0.2), 35.0, 5.0)
        },
        Light {
            diffuse: v3(0.4, 0.2, 0.6),
            specular: v3(0.3, 0.3, 0.6),
            ..Light::spot(v3(0.0, -3.0, 3.0), v3(0.0, 1.0, 0.0), 180.0, 7.0)
        },
        Light {
            enabled: false,
            ambient: grey(1.0),
            diffuse: grey(5.0),
            ..Light::point(v3(0.0, 0.0, 1.0))
        },
    ];
    scene.materials = vec![
        Material {
            ambient: v3(0.15, 0.05, 0.05),
            diffuse: v3(0.7, 0.2, 0.1),
            specular: grey(0.6),
            shininess: 24.0,
            ..Material::new("red plastic")
        },
        Material {
            ambient: v3(0.33, 0.22, 0.03),
            diffuse: v3(0.78, 0.57, 0.11),
            specular: v3(0.99, 0.94, 0.81),
            shininess: 27.9,
            ..Material::new("brass")
        },
        Material {
            specular: v3(0.5, 0.4, 0.3),
            ..Material::new("dull")
        },
        Material {
            emission: v3(0.4, 0.3, 0.1),
            alpha: 0.5,
            specular: grey(0.2),
            shininess: 5.0,
            ..Material::new("glow")
        },
        Material {
            diffuse: v3(0.2, 0.7, 0.2),
            specular: grey(0.4),
            shininess: 12.0,
            back: Some(MaterialPatch {
                ambient: Some(v3(0.3, 0.0, 0.3)),
                diffuse: Some(v3(0.6, 0.1, 0.6)),
                alpha: Some(0.25),
                shininess: Some(3.0),
                ..MaterialPatch::default()
            }),
            ..Material::new("two-tone")
        },
    ];
    scene.sphere(v3(0.0, 0.0, 0.0), 1.0, "brass");
    scene
}

/// Pseudo-random points and normals (not unit length), away from the discontinuities of
/// the lighting, where the f32 rounding of the input could flip a term.
fn random_queries(scene: &Scene, seed: u64, count: usize) -> Vec<Query> {
    let mut rng = Lcg(seed);
    let mut queries = Vec::new();
    while queries.len() < count {
        let position = rng.vec(-3.0, 3.0);
        let normal = rng.vec(-1.0, 1.0);
        if normal.length() < 0.2
            || near_light_discontinuity(position, normal.normalize(), &scene.lights, 1e-3)
        {
            continue;
        }
        let material = MATERIALS[(rng.unit() * MATERIALS.len() as f64) as usize];
        let mut q = Query::new(position, normal, material);
        q.back = rng.unit() < 0.5;
        queries.push(q);
    }
    queries
}

fn count_where(shaded: &[Shaded], f: impl Fn(&Shaded) -> bool) -> usize {
    shaded.iter().filter(|s| f(s)).count()
}

#[test]
fn phong_local_viewer_at_many_points() {
    let scene = lit_scene();
    let shaded = check_queries(&scene, &random_queries(&scene, 1, 200));
    assert!(count_where(&shaded, |s| s.components.specular.x > 0.05) > 10);
    assert!(count_where(&shaded, |s| s.components.diffuse.y > 0.05) > 50);
}

#[test]
fn blinn_infinite_viewer_at_many_points() {
    let mut scene = lit_scene();
    scene.shading.model = Model::Blinn;
    scene.shading.local_viewer = false;
    let shaded = check_queries(&scene, &random_queries(&scene, 2, 200));
    assert!(count_where(&shaded, |s| s.components.specular.x > 0.05) > 10);
}

#[test]
fn one_sided_scene_ignores_the_back_flag() {
    let scene = lit_scene();
    let queries = random_queries(&scene, 3, 60);
    assert!(queries.iter().filter(|q| q.back).count() > 20);
    check_queries(&scene, &queries);
}

#[test]
fn two_sided_back_points_use_the_back_material_and_reversed_normal() {
    let mut scene = lit_scene();
    scene.shading.two_sided = true;
    let queries: Vec<Query> = random_queries(&scene, 4, 120)
        .into_iter()
        .map(|q| Query {
            material: "two-tone".to_string(),
            ..q
        })
        .collect();
    let shaded = check_queries(&scene, &queries);
    assert!(count_where(&shaded, |s| s.color[3] == 0.25) > 30);
    assert!(count_where(&shaded, |s| s.color[3] == 1.0) > 30);
}

#[test]
fn back_defaults_to_false() {
    let mut scene = lit_scene();
    scene.shading.two_sided = true;
    let queries = random_queries(&scene, 8, 20);
    let lines: Vec<String> = queries
        .iter()
        .map(|q| {
            let (p, n) = (q.position, q.normal);
            json!({"position": [p.x, p.y, p.z], "normal": [n.x, n.y, n.z], "material": "two-tone"})
                .to_string()
        })
        .collect();
    for ((got, q), line) in shade(&scene, &lines).iter().zip(queries).zip(&lines) {
        let front = Query {
            material: "two-tone".to_string(),
            back: false,
            ..q
        };
        assert_shaded(got, &expected(&scene, &front), line);
    }
}

/// A spot straight down from (0, 2, 0) with a 30° cone and exponent 2, lighting points
/// on the floor y = 0 with a pure diffuse white light.
fn floor_under_a_spot() -> Scene {
    let camera = Camera::perspective(v3(0.0, 5.0, 5.0), v3(0.0, 0.0, 0.0), 45.0);
    let mut scene = Scene::new(16, 16, camera);
    scene.shading.ambient = grey(0.0);
    scene.lights = vec![Light {
        specular: grey(0.0),
        ..Light::spot(v3(0.0, 2.0, 0.0), v3(0.0, -1.0, 0.0), 30.0, 2.0)
    }];
    scene.materials = vec![Material {
        ambient: grey(0.0),
        diffuse: v3(0.5, 0.6, 0.7),
        ..Material::new("floor")
    }];
    scene
}

#[test]
fn spot_cone_edge_just_inside_is_lit_and_just_outside_is_not() {
    let scene = floor_under_a_spot();
    let mut queries = Vec::new();
    let mut want_diffuse = Vec::new();
    for k in 0..8 {
        let azimuth = k as f64 * 45f64.to_radians() + 0.1;
        for (theta, lit) in [(29.95f64, true), (30.05, false)] {
            let rho = 2.0 * theta.to_radians().tan();
            let p = v3(rho * azimuth.cos(), 0.0, rho * azimuth.sin());
            queries.push(Query::new(p, v3(0.0, 1.0, 0.0), "floor"));
            // spot = cos^2, N.L = cos: cos^3 times the diffuse colour.
            let f = if lit {
                theta.to_radians().cos().powi(3)
            } else {
                0.0
            };
            want_diffuse.push(v3(0.5, 0.6, 0.7) * f);
        }
    }
    let lines: Vec<String> = queries.iter().map(Query::line).collect();
    for ((got, want), line) in shade(&scene, &lines).iter().zip(&want_diffuse).zip(&lines) {
        assert_field(got, "diffuse", &rgb(*want), line);
        assert_field(got, "color", &[want.x, want.y, want.z, 1.0], line);
    }
}

#[test]
fn spot_cone_of_90_degrees_does_not_light_behind_its_apex() {
    let mut scene = floor_under_a_spot();
    scene.lights = vec![Light {
        ambient: grey(0.3),
        specular: grey(0.0),
        ..Light::spot(v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0), 90.0, 0.0)
    }];
    scene.materials[0].ambient = grey(0.5);
    let ahead = v3(2.0, 1.0, 0.5);
    let behind = v3(-2.0, 0.5, 1.0);
    let queries = [
        Query::new(ahead, -ahead, "floor"),
        Query::new(behind, -behind, "floor"),
    ];
    let lines: Vec<String> = queries.iter().map(Query::line).collect();
    let got = shade(&scene, &lines);
    // Ahead: spot = t^0 = 1, N.L = 1, no attenuation.
    assert_field(&got[0], "ambient", &[0.15; 3], &lines[0]);
    assert_field(&got[0], "diffuse", &[0.5, 0.6, 0.7], &lines[0]);
    // Behind: the spot adds nothing, not even its ambient term.
    assert_field(&got[1], "ambient", &[0.0; 3], &lines[1]);
    assert_field(&got[1], "diffuse", &[0.0; 3], &lines[1]);
}

#[test]
fn shininess_zero_gives_a_full_highlight_wherever_lit() {
    for model in [Model::Phong, Model::Blinn] {
        let mut scene = floor_under_a_spot();
        scene.shading.model = model;
        let light = v3(0.0, 5.0, 0.0);
        scene.lights = vec![Light::point(light)];
        scene.materials[0].specular = v3(0.5, 0.4, 0.3);
        let mut rng = Lcg(7);
        let (mut lit, mut unlit, mut mirror_misses_viewer) = (0, 0, 0);
        let mut queries = Vec::new();
        while queries.len() < 40 {
            let (p, n) = (rng.vec(-3.0, 3.0), rng.vec(-1.0, 1.0).normalize());
            let l = (light - p).normalize();
            if n.dot(l).abs() > 0.05 {
                queries.push((p, n, n.dot(l) > 0.0));
            }
        }
        let lines: Vec<String> = queries
            .iter()
            .map(|(p, n, _)| Query::new(*p, *n, "floor").line())
            .collect();
        let got = shade(&scene, &lines);
        for ((got, (p, n, is_lit)), line) in got.iter().zip(&queries).zip(&lines) {
            // Closed form: 0^0 = 1, so the whole s_cm * s_cl (att = 1) wherever N.L > 0.
            let want = if *is_lit { [0.5, 0.4, 0.3] } else { [0.0; 3] };
            assert_field(got, "specular", &want, line);
            let (v, l) = (scene.camera.viewer(*p, true), (light - *p).normalize());
            let r = 2.0 * n.dot(l) * *n - l;
            (lit, unlit) = if *is_lit {
                (lit + 1, unlit)
            } else {
                (lit, unlit + 1)
            };
            mirror_misses_viewer += usize::from(*is_lit && v.dot(r) <= 0.0);
        }
        assert!(lit > 10 && unlit > 10 && mirror_misses_viewer > 3);
    }
}

#[test]
fn light_at_the_shaded_point_contributes_only_its_ambient_term() {
    let q = v3(1.0, 0.5, -1.0);
    let light_ambient = v3(0.2, 0.3, 0.4);
    let with = |light: Light| Light {
        ambient: light_ambient,
        ..light
    };
    // Each light sits at the shaded point; the factor multiplies a_cm * a_cl.
    let cases = [
        (
            with(Light {
                attenuation: [0.5, 1.0, 0.0],
                ..Light::point(q)
            }),
            2.0,
        ),
        (
            with(Light {
                attenuation: [2.0, 0.0, 1.0],
                ..Light::spot(q, v3(0.0, -1.0, 0.0), 180.0, 3.0)
            }),
            0.5,
        ),
        (with(Light::spot(q, v3(0.0, -1.0, 0.0), 45.0, 0.0)), 0.0),
        (
            with(Light {
                attenuation: [0.0, 1.0, 0.0],
                ..Light::point(q)
            }),
            0.0,
        ),
    ];
    for (light, factor) in cases {
        let mut scene = floor_under_a_spot();
        scene.shading.ambient = grey(0.1);
        scene.materials[0].ambient = v3(0.5, 0.6, 0.8);
        scene.lights = vec![light];
        let line = Query::new(q, v3(0.0, 1.0, 0.0), "floor").line();
        let got = &shade(&scene, std::slice::from_ref(&line))[0];
        let ambient = v3(0.5, 0.6, 0.8) * (grey(0.1) + factor * light_ambient);
        assert_field(got, "ambient", &rgb(ambient), &line);
        assert_field(got, "diffuse", &[0.0; 3], &line);
        assert_field(got, "specular", &[0.0; 3], &line);
    }
}

/// Lights at the shaded point among ordinary ones, so that they share SIMD groups with
/// them (a group of four point lights, a group of mixed kinds, a lone light): each light's
/// own hard case, and the other lights' full terms, as the independent f64 model has them.
#[test]
fn a_light_at_the_point_spoils_no_other_light_of_its_group() {
    let q = v3(0.4, 0.9, 0.5);
    let mut scene = lit_scene();
    scene.lights.extend([
        Light {
            ambient: v3(0.2, 0.3, 0.4),
            attenuation: [0.5, 1.0, 0.0],
            ..Light::point(q)
        },
        Light {
            ambient: v3(0.3, 0.1, 0.2),
            attenuation: [0.0, 1.0, 0.0],
            ..Light::point(q)
        },
        Light {
            ambient: v3(0.1, 0.1, 0.1),
            diffuse: v3(0.5, 0.4, 0.2),
            specular: grey(0.5),
            attenuation: [1.0, 0.0, 0.3],
            ..Light::point(v3(-2.0, 2.0, 3.0))
        },
        Light {
            diffuse: v3(0.2, 0.5, 0.4),
            ..Light::point(v3(3.0, 1.0, 1.0))
        },
        Light {
            ambient: v3(0.4, 0.4, 0.1),
            ..Light::spot(q, v3(0.0, -1.0, 0.0), 40.0, 2.0)
        },
    ]);
    let queries: Vec<Query> = [
        v3(0.0, 1.0, 0.0),
        v3(0.3, 1.0, 0.6),
        v3(-0.5, 0.8, 0.2),
        v3(0.1, 0.2, 1.0),
    ]
    .iter()
    .flat_map(|&n| MATERIALS.map(|m| Query::new(q, n, m)))
    .collect();
    let shaded = check_queries(&scene, &queries);
    assert!(count_where(&shaded, |s| s.components.diffuse.y > 0.05) > 5);
    assert!(count_where(&shaded, |s| s.components.specular.x > 0.01) > 3);
}

#[test]
fn depth_cued_colour_for_each_fog_mode_and_distance() {
    let modes = [
        (
            FogMode::Linear {
                start: 2.0,
                end: 9.0,
            },
            false,
        ),
        (FogMode::Exp { density: 0.3 }, true),
        (FogMode::Exp2 { density: 0.2 }, false),
    ];
    for (mode, radial) in modes {
        let mut scene = lit_scene();
        scene.depth_cue = Some(DepthCue {
            mode,
            color: v3(0.5, 0.6, 0.7),
            radial,
        });
        // Points from behind the eye to beyond the fog's end, off the view axis.
        let eye = scene.camera.position;
        let f = scene.camera.forward();
        let normal = v3(0.2, 1.0, 0.5);
        let queries: Vec<Query> = (0..30)
            .map(|k| {
                let p = eye + (k as f64 * 0.5 - 1.25) * f + v3(0.4, -0.3, 0.2) * (k % 3) as f64;
                Query::new(p, normal, MATERIALS[k % MATERIALS.len()])
            })
            .filter(|q| {
                !near_light_discontinuity(q.position, normal.normalize(), &scene.lights, 1e-3)
            })
            .collect();
        assert!(queries.len() > 20);
        let shaded = check_queries(&scene, &queries);
        let faded = |s: &Shaded| {
            let d = s.depth_cued.unwrap();
            (0..3).any(|k| (d[k] - s.color[k]).abs() > 0.05)
        };
        assert!(count_where(&shaded, faded) > 10);
    }
}

#[test]
fn bad_lines_get_error_objects_and_the_others_are_answered() {
    let scene = lit_scene();
    let good = random_queries(&scene, 5, 4);
    let eye = scene.camera.position;
    let lines = vec![
        good[0].line(),
        Query::new(v3(0.0, 1.0, 0.0), v3(0.0, 0.0, 0.0), "brass").line(),
        good[1].line(),
        Query::new(v3(0.0, 1.0, 0.0), v3(0.0, 1.0, 0.0), "no such material").line(),
        good[2].line(),
        Query::new(eye, v3(0.0, 1.0, 0.0), "brass").line(),
        "this is not JSON".to_string(),
        good[3].line(),
    ];
    let got = shade(&scene, &lines);
    for k in [1, 3, 5, 6] {
        assert!(got[k]["error"].is_string(), "line {k}: {}", got[k]);
        assert!(got[k].get("color").is_none(), "line {k}: {}", got[k]);
    }
    for (k, q) in [(0, &good[0]), (2, &good[1]), (4, &good[2]), (7, &good[3])] {
        assert_shaded(&got[k], &expected(&scene, q), &lines[k]);
    }
}

#[test]
fn reads_standard_input_with_dash_or_without_input() {
    let scene = lit_scene();
    let queries = random_queries(&scene, 6, 10);
    let lines: Vec<String> = queries.iter().map(Query::line).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = scene.write(dir.path());
    for args in [&["--input", "-"][..], &[]] {
        let mut child = raylit()
            .arg("shade")
            .arg(&path)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        stdin
            .write_all((lines.join("\n") + "\n").as_bytes())
            .unwrap();
        drop(stdin);
        let out = child.wait_with_output().unwrap();
        assert_success(&out);
        for ((got, q), line) in parse_lines(&out.stdout, lines.len())
            .iter()
            .zip(&queries)
            .zip(&lines)
        {
            assert_shaded(got, &expected(&scene, q), line);
        }
    }
}
