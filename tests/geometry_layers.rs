//! `Renderer::render_geometry`: the layers of geometry alone, written without a film, are
//! those of a render's film (depth, normal) and hits (distance, point, ids), bit for bit;
//! and it refuses the renders it does not make.

use std::path::Path;

use raylit::ids::GeometryIds;
use raylit::render::GeometryLayers;
use raylit::{Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A bundled scene at 45 x 37 pixels (partial blocks on both axes) in `mode`.
fn scene(name: &str, mode: &str, samples: u32) -> Scene {
    let overrides: Vec<(String, String)> = [
        ("image.width", "45".to_string()),
        ("image.height", "37".to_string()),
        ("image.samples", samples.to_string()),
        ("shading.mode", format!("\"{mode}\"")),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    Scene::load_with(Path::new(ROOT).join("scenes").join(name), &overrides).expect("loads")
}

fn bits(v: impl IntoIterator<Item = f32>) -> Vec<u32> {
    v.into_iter().map(f32::to_bits).collect()
}

#[test]
fn geometry_layers_are_the_films_and_its_hits() {
    for (name, mode) in [
        ("bunny.toml", "lit"),
        ("cornell.toml", "depth"),
        ("lights-point.toml", "normals"),
        ("ply-colours.toml", "unlit"),
    ] {
        let scene = scene(name, mode, 1);
        let ids = GeometryIds::of_scene(&scene);
        let r = Renderer::new(&scene, None, Precision::F32).with_hits(true);
        let film = r.render(&|_| {});
        let n = film.depth.len();
        let (mut depth, mut distance, mut gid, mut pid) =
            (vec![0.0; n], vec![0.0; n], vec![0; n], vec![0; n]);
        let (mut normal, mut position) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        let layers = GeometryLayers {
            depth: Some(&mut depth),
            distance: Some(&mut distance),
            normal: Some(&mut normal),
            position: Some(&mut position),
            geometry_id: Some(&mut gid),
            primitive_id: Some(&mut pid),
        };
        assert!(r.renders_geometry());
        assert!(r.render_geometry(&ids, layers), "{name}");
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
