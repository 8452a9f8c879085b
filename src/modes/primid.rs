//! The primitive-id colour.

use glam::Vec3;

/// A stable, well-spread colour for primitive `id` (a hash, not a palette), each channel
/// in `[0.15, 1]`.
#[must_use]
pub fn primid_color(id: u32) -> Vec3 {
    let mut h = id.wrapping_mul(0x9e37_79b9) ^ 0x85eb_ca6b;
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    let channel = |shift: u32| 0.15 + 0.85 * (((h >> shift) & 0xff) as f32 / 255.0);
    Vec3::new(channel(0), channel(8), channel(16))
}
