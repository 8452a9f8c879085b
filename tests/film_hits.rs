//! `Renderer::with_hits`: each pixel's nearest hit, found from the rays the frame traces,
//! is that of its samples traced again one by one; asking for it changes no other layer.

use std::path::Path;

use raylit::camera::{Camera, SamplePattern};
use raylit::film::PixelHit;
use raylit::{Film, Precision, Renderer, Scene};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn scene(name: &str, mode: &str, samples: u32) -> Scene {
    let overrides: Vec<(String, String)> = [
        ("image.width", "48".to_string()),
        ("image.height", "36".to_string()),
        ("image.samples", samples.to_string()),
        ("shading.mode", format!("\"{mode}\"")),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    Scene::load_with(Path::new(ROOT).join("scenes").join(name), &overrides).expect("loads")
}

/// The hits, bit for bit.
fn bits(hits: &[PixelHit]) -> Vec<(u32, [u64; 3])> {
    hits.iter()
        .map(|h| (h.prim_id, h.point.to_array().map(f64::to_bits)))
        .collect()
}

/// Every layer but the hits, bit for bit.
fn same_layers(a: &Film, b: &Film) -> bool {
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let flat3 = |v: &[glam::Vec3]| bits(&v.iter().flat_map(|c| c.to_array()).collect::<Vec<_>>());
    bits(&a.color.concat()) == bits(&b.color.concat())
        && bits(&a.depth) == bits(&b.depth)
        && flat3(&a.normal) == flat3(&b.normal)
        && (0..4).all(|k| flat3(&a.components[k]) == flat3(&b.components[k]))
}

#[test]
fn each_pixels_hit_is_the_nearest_of_its_samples_traced_alone() {
    for (name, mode) in [
        ("bunny.toml", "lit"),
        ("cornell.toml", "depth"),
        ("components.toml", "normals"),
    ] {
        for samples in [1, 3] {
            let scene = scene(name, mode, samples);
            for precision in Precision::ALL {
                let r = Renderer::new(&scene, None, precision).with_hits(true);
                let film = r.render(&|_| {});
                let camera = Camera::new(&scene.camera, 48, 36);
                let pattern = SamplePattern::new(samples);
                let mut hit = 0;
                for y in 0..36 {
                    for x in 0..48 {
                        let got = film.hits[film.index(x, y)];
                        // Each sample's ray alone: its primitive and its point's z-depth.
                        let alone: Vec<(u32, glam::DVec3, f64)> = (0..samples)
                            .filter_map(|k| r.surface_at(x, y, pattern.offset(x, y, k)))
                            .map(|sp| {
                                let p = sp.p - camera.eye;
                                (sp.prim_id, p, p.dot(camera.forward))
                            })
                            .collect();
                        let case = format!("{name} {mode} {samples} spp {precision:?} ({x}, {y})");
                        let Some(least) = alone.iter().map(|a| a.2).reduce(f64::min) else {
                            assert!(got.prim_id == PixelHit::MISS.prim_id, "{case}");
                            assert!(got.point.is_nan(), "{case}");
                            continue;
                        };
                        hit += 1;
                        let z = got.point.dot(camera.forward);
                        let tol = 1e-5 * least;
                        assert!((z - least).abs() <= tol, "{case}: z {z} for {least}");
                        // The sample it reports is one at the least depth, the same
                        // primitive and point as that ray alone gives.
                        assert!(
                            alone.iter().any(|&(prim, p, d)| (d - least).abs() <= tol
                                && prim == got.prim_id
                                && (p - got.point).length() <= tol),
                            "{case}: {got:?} is none of {alone:?}"
                        );
                    }
                }
                assert!(hit > 48 * 36 / 10, "{name}: {hit} pixels hit");
            }
        }
    }
}

#[test]
fn hits_change_no_other_layer_and_a_reused_film_holds_fresh_ones() {
    for samples in [1, 2] {
        let scene = scene("bunny.toml", "lit", samples);
        let plain = Renderer::new(&scene, None, Precision::F32).render(&|_| {});
        assert!(plain.hits.is_empty(), "no hits unless asked for");
        let r = Renderer::new(&scene, None, Precision::F32).with_hits(true);
        let with = r.render(&|_| {});
        assert_eq!(with.hits.len(), 48 * 36);
        assert!(same_layers(&plain, &with), "{samples} spp");
        // A film of another scene's hits, reused: exactly a fresh render's.
        let other = crate::scene("components.toml", "lit", samples);
        let mut film = Renderer::new(&other, None, Precision::F32)
            .with_hits(true)
            .render(&|_| {});
        assert_ne!(bits(&film.hits), bits(&with.hits));
        r.render_into(&mut film, &|_| {});
        assert_eq!(bits(&film.hits), bits(&with.hits));
        assert!(same_layers(&film, &with));
    }
}
