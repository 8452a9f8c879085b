//! Wireframe coverage: how much of the edge colour a sample takes, from its distance in
//! pixels to the nearest edge of the primitive it hits.

use glam::DVec2;

/// A sample at image position `at` (pixels) on a triangle whose projected edges are `edges`
/// (pixels): `1 - d` for the distance `d` to the nearest edge, clamped to `[0, 1]`.
#[must_use]
pub fn triangle_coverage(at: DVec2, edges: impl IntoIterator<Item = (DVec2, DVec2)>) -> f64 {
    // The least squared distance, then its root: the root of each is monotonic (correctly
    // rounded), so the same value, with one root instead of three.
    let d2 = (edges.into_iter())
        .map(|(a, b)| segment_distance_squared(at, a, b))
        .fold(f64::INFINITY, f64::min);
    (1.0 - d2.sqrt()).clamp(0.0, 1.0)
}

/// A sample on a sphere whose ray passes `inside` world units inside its silhouette (the
/// radius minus the ray's distance from the centre), `pixel_size` world units per pixel at
/// the centre's depth: `1.5 - inside / pixel_size`, clamped to `[0, 1]`.
#[must_use]
pub fn sphere_coverage(inside: f64, pixel_size: f64) -> f64 {
    (1.5 - inside / pixel_size).clamp(0.0, 1.0)
}

/// Squared distance from `p` to the segment `a b` (2-D).
fn segment_distance_squared(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let s = if ab == DVec2::ZERO {
        0.0
    } else {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    };
    (p - (a + ab * s)).length_squared()
}
