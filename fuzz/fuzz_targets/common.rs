//! What the fuzz targets share: a one-thread rayon pool (fuzzing stays on one core) and a
//! tiny render of every scene that loads, whose colours must not be NaN.

use std::sync::Once;

/// Renders `scene` at no more than 8x6 pixels and 2 samples, on one thread, and panics
/// (a finding) if any colour is NaN.
pub fn render_checked(scene: &mut raylit::Scene) {
    static POOL: Once = Once::new();
    POOL.call_once(|| {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build_global();
    });
    scene.image.width = scene.image.width.min(8);
    scene.image.height = scene.image.height.min(6);
    scene.image.samples = scene.image.samples.min(2);
    let film = raylit::render(scene);
    for (i, c) in film.color.iter().enumerate() {
        assert!(
            c.iter().all(|x| !x.is_nan()),
            "pixel {i} has a NaN colour {c:?}"
        );
    }
}

/// Points the camera at the mesh's finite vertices, from +z.
pub fn frame(scene: &mut raylit::Scene) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in scene.triangles.positions.iter().filter(|p| p.is_finite()) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    if c.iter().all(|x| x.is_finite()) && extent.is_finite() {
        scene.camera.look_at = c;
        scene.camera.position = [c[0], c[1], c[2] + 2.0 * extent + 1.0];
    }
}
