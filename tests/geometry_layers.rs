//! `Renderer::render_geometry`: the layers of geometry alone, written without a film, are
//! those of a render's film (depth, normal) and hits (distance, point, ids), bit for bit;
//! and it refuses the renders it does not make.

use std::path::Path;

use raylit::ids::GeometryIds;
use raylit::render::GeometryLayers;
use raylit::{Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A bundled scene at 45 x 37 pixels (partial blocks on both axes) in `mode`, lit two-sided
/// with `two_sided`.
fn scene_with(name: &str, mode: &str, samples: u32, two_sided: bool) -> Scene {
    let overrides: Vec<(String, String)> = [
        ("image.width", "45".to_string()),
        ("image.height", "37".to_string()),
        ("image.samples", samples.to_string()),
        ("shading.mode", format!("\"{mode}\"")),
        ("shading.two_sided", two_sided.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    Scene::load_with(Path::new(ROOT).join("scenes").join(name), &overrides).expect("loads")
}

/// [`scene_with`], lit one-sided.
fn scene(name: &str, mode: &str, samples: u32) -> Scene {
    scene_with(name, mode, samples, false)
}

/// The six layers of a geometry render of `r`, those of `keep` alone asked for (the others
/// left as made: 7 or `[7; 3]`).
type Layers = (
    Vec<f32>,
    Vec<f32>,
    Vec<[f32; 3]>,
    Vec<[f32; 3]>,
    Vec<i32>,
    Vec<i32>,
);

fn layers_of(r: &Renderer, ids: &GeometryIds, n: usize, keep: [bool; 6]) -> Layers {
    let (mut depth, mut distance, mut gid, mut pid) =
        (vec![7.0; n], vec![7.0; n], vec![7; n], vec![7; n]);
    let (mut normal, mut position) = (vec![[7.0; 3]; n], vec![[7.0; 3]; n]);
    let layers = GeometryLayers {
        depth: keep[0].then_some(&mut depth[..]),
        distance: keep[1].then_some(&mut distance[..]),
        normal: keep[2].then_some(&mut normal[..]),
        position: keep[3].then_some(&mut position[..]),
        geometry_id: keep[4].then_some(&mut gid[..]),
        primitive_id: keep[5].then_some(&mut pid[..]),
    };
    assert!(r.render_geometry(ids, layers));
    (depth, distance, normal, position, gid, pid)
}

fn bits(v: impl IntoIterator<Item = f32>) -> Vec<u32> {
    v.into_iter().map(f32::to_bits).collect()
}

#[test]
fn geometry_layers_are_the_films_and_its_hits() {
    for (name, mode, two_sided) in [
        ("bunny.toml", "lit", false),
        ("bunny.toml", "unlit", true),
        ("cornell.toml", "depth", false),
        ("lights-point.toml", "normals", false),
        ("lights-point.toml", "depth", true),
        ("ply-colours.toml", "unlit", false),
        ("cow.toml", "lit", true),
    ] {
        let scene = scene_with(name, mode, 1, two_sided);
        let ids = GeometryIds::of_scene(&scene);
        let r = Renderer::new(&scene, None, Precision::F32).with_hits(true);
        let film = r.render(&|_| {});
        let n = film.depth.len();
        assert!(r.renders_geometry());
        let all = layers_of(&r, &ids, n, [true; 6]);
        // Any layers alone are those of all six.
        for keep in [
            [true, false, false, false, false, false],
            [false, true, false, false, false, false],
            [false, false, true, false, false, false],
            [false, false, false, true, true, false],
            [false, false, false, false, false, true],
            [true, false, true, false, true, true],
        ] {
            let some = layers_of(&r, &ids, n, keep);
            let flat = |v: &[[f32; 3]]| bits(v.iter().flatten().copied());
            let same = [
                bits(some.0.iter().copied()) == bits(all.0.iter().copied()),
                bits(some.1.iter().copied()) == bits(all.1.iter().copied()),
                flat(&some.2) == flat(&all.2),
                flat(&some.3) == flat(&all.3),
                some.4 == all.4,
                some.5 == all.5,
            ];
            assert_eq!(same, keep, "{name} {mode}: layers {keep:?} alone");
        }
        let (depth, distance, normal, position, gid, pid) = all;
        assert_eq!(
            bits(depth),
            bits(film.depth.iter().copied()),
            "{name} depth"
        );
        let flat = |v: &[[f32; 3]]| bits(v.iter().flatten().copied());
        let normals: Vec<[f32; 3]> = film.normal.iter().map(|v| v.to_array()).collect();
        assert_eq!(flat(&normal), flat(&normals), "{name} normal");
        let eye = r.accel().origin();
        let hit = film.hits.iter().filter(|h| h.prim_id != u32::MAX).count();
        assert!(hit > 0 && hit < n, "{name}: {hit} of {n} pixels hit");
        for (i, h) in film.hits.iter().enumerate() {
            let (g, k) = match h.prim_id {
                u32::MAX => (-1, -1),
                p => {
                    let (g, k) = ids.of(p);
                    (g as i32, k as i32)
                }
            };
            assert_eq!((gid[i], pid[i]), (g, k), "{name} ids of pixel {i}");
            let want = match h.prim_id {
                u32::MAX => f32::INFINITY,
                _ => h.point.length() as f32,
            };
            assert_eq!(distance[i].to_bits(), want.to_bits(), "{name} distance {i}");
            let p = (eye + h.point).as_vec3().to_array();
            assert_eq!(bits(position[i]), bits(p), "{name} position {i}");
        }
    }
}

#[test]
fn only_one_sample_in_f32_outside_components_mode_is_rendered() {
    let mut out = vec![7.0f32; 45 * 37];
    for (mode, samples, precision) in [
        ("lit", 2, Precision::F32),
        ("lit", 1, Precision::F64),
        ("components", 1, Precision::F32),
    ] {
        let scene = scene("bunny.toml", mode, samples);
        let r = Renderer::new(&scene, None, precision);
        assert!(!r.renders_geometry());
        let layers = GeometryLayers {
            depth: Some(&mut out),
            ..GeometryLayers::default()
        };
        assert!(!r.render_geometry(&GeometryIds::of_scene(&scene), layers));
        assert!(out.iter().all(|&d| d == 7.0), "{mode}: nothing written");
    }
}
