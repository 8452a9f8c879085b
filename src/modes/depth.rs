//! Depth shading: a quantity per hit (depth or elevation) mapped through a colormap over a
//! range.

use std::sync::OnceLock;

use glam::{Vec3, Vec4};
use serde::Deserialize;
use wide::{f32x4, f64x4, CmpGt, CmpLt};

use crate::simd::{finite, narrow, widen};
use crate::texture::srgb_to_linear;

/// What depth shading maps to intensity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DepthQuantity {
    /// Distance along the view axis: near bright, far dark.
    Depth,
    /// `P . axis`: low dark, high bright.
    Elevation,
}

/// Colour maps from `u` in `[0, 1]` to linear RGB; low values dark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Colormap {
    /// `[u, u, u]`.
    Gray,
    /// Water blue, lowland green, rock brown, snow white.
    Terrain,
    /// Matplotlib's viridis: perceptually uniform, colour-blind safe.
    Viridis,
}

impl Colormap {
    /// The colour at `u` (clamped to `[0, 1]`), linear RGB.
    #[must_use]
    pub fn color(self, u: f32) -> Vec3 {
        self.color_in(self.stops(), u.clamp(0.0, 1.0))
    }

    /// [`Colormap::color`] of a `u` in `[0, 1]`, with the map's [`Colormap::stops`] at hand.
    #[inline]
    fn color_in(self, stops: &StopTable, u: f32) -> Vec3 {
        match self {
            Colormap::Gray => Vec3::splat(u),
            _ => stops.piecewise(u),
        }
    }

    /// The map's stops in linear light (none for gray), decoded once per map.
    fn stops(self) -> &'static StopTable {
        static GRAY_STOPS: OnceLock<StopTable> = OnceLock::new();
        static TERRAIN_STOPS: OnceLock<StopTable> = OnceLock::new();
        static VIRIDIS_STOPS: OnceLock<StopTable> = OnceLock::new();
        match self {
            Colormap::Gray => linear_stops(&[], &GRAY_STOPS),
            Colormap::Terrain => linear_stops(&TERRAIN, &TERRAIN_STOPS),
            Colormap::Viridis => linear_stops(&VIRIDIS, &VIRIDIS_STOPS),
        }
    }
}

/// Stops `(u, sRGB)`: interpolated in linear light.
type Stops = [(f32, [u8; 3])];

const TERRAIN: [(f32, [u8; 3]); 8] = [
    (0.0, [16, 48, 112]),
    (0.08, [58, 118, 184]),
    (0.1, [194, 178, 128]),
    (0.2, [86, 148, 64]),
    (0.45, [40, 100, 40]),
    (0.65, [120, 96, 70]),
    (0.85, [150, 140, 130]),
    (1.0, [250, 250, 252]),
];

/// Viridis sampled at 9 points (matplotlib's `_viridis_data`).
const VIRIDIS: [(f32, [u8; 3]); 9] = [
    (0.0, [68, 1, 84]),
    (0.125, [71, 44, 122]),
    (0.25, [59, 81, 139]),
    (0.375, [44, 113, 142]),
    (0.5, [33, 144, 141]),
    (0.625, [39, 173, 129]),
    (0.75, [92, 200, 99]),
    (0.875, [170, 220, 50]),
    (1.0, [253, 231, 37]),
];

/// A stop in linear light: at `u` the map is `color`, and up to the next stop it changes
/// by `slope` per unit of `u` (zero after the last).
#[derive(Clone, Copy, Debug)]
struct Stop {
    u: f32,
    color: Vec3,
    slope: Vec3,
}

/// The most stops a map has.
const MAX_STOPS: usize = 12;

/// A map's stops, with their `u` four to a vector (padded with `+inf`) to count those
/// below a `u` in three comparisons.
#[derive(Debug)]
struct StopTable {
    stops: Vec<Stop>,
    at: [Vec4; MAX_STOPS / 4],
}

impl StopTable {
    /// The piecewise linear map through the stops (increasing `u`) at `u` in `[0, 1]`.
    #[inline]
    fn piecewise(&self, u: f32) -> Vec3 {
        // The first stop at or beyond `u`, by counting those before it: no branch per stop.
        // The stops increase, so those below `u` are the mask's low bits, all set.
        let below = (self.at.iter().enumerate()).fold(0, |m, (v, at)| {
            m | at.cmplt(Vec4::splat(u)).bitmask() << (4 * v)
        });
        let k = (!below).trailing_zeros() as usize;
        let Some(a) = k.checked_sub(1).map(|j| self.stops[j]) else {
            return self.stops[0].color;
        };
        a.color + a.slope * (u - a.u)
    }
}

/// The stops decoded to linear light, once per map.
fn linear_stops(stops: &'static Stops, cache: &'static OnceLock<StopTable>) -> &'static StopTable {
    cache.get_or_init(|| {
        let color = |c: [u8; 3]| Vec3::from(c.map(|x| srgb_to_linear(x as f32 / 255.0)));
        let stops: Vec<Stop> = stops
            .iter()
            .enumerate()
            .map(|(k, &(u, c))| Stop {
                u,
                color: color(c),
                slope: stops
                    .get(k + 1)
                    .map_or(Vec3::ZERO, |&(v, d)| (color(d) - color(c)) / (v - u)),
            })
            .collect();
        assert!(
            stops.len() <= MAX_STOPS,
            "a colormap has at most {MAX_STOPS} stops"
        );
        assert!(stops.windows(2).all(|s| s[0].u < s[1].u), "stops increase");
        let u = |k: usize| stops.get(k).map_or(f32::INFINITY, |s| s.u);
        let at = std::array::from_fn(|v| Vec4::from_array(std::array::from_fn(|l| u(4 * v + l))));
        StopTable { stops, at }
    })
}

/// `[depth_shading]`, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthShading {
    /// Depth or elevation.
    pub quantity: DepthQuantity,
    /// Unit elevation axis (world space).
    pub axis: [f64; 3],
    /// `[lo, hi]`, or `None`: fitted to the visible hits.
    pub range: Option<[f64; 2]>,
    /// The colour map.
    pub colormap: Colormap,
}

impl DepthShading {
    /// `u` in `[0, 1]` for quantity `q` over `[lo, hi]`: near/high is 1.
    #[must_use]
    pub fn u(&self, q: f64, range: [f64; 2]) -> f64 {
        self.ramp(range).u(q)
    }

    /// Depth shading over `range`, prepared to colour many quantities.
    #[must_use]
    pub fn ramp(&self, [lo, hi]: [f64; 2]) -> Ramp {
        Ramp {
            quantity: self.quantity,
            lo,
            hi,
            scale: 1.0 / (hi - lo),
            colormap: self.colormap,
            stops: self.colormap.stops(),
        }
    }
}

/// [`DepthShading`] over one range `[lo, hi]`, with what is constant per frame (`1 / (hi -
/// lo)`, the map's stops) computed once.
#[derive(Clone, Copy, Debug)]
pub struct Ramp {
    quantity: DepthQuantity,
    lo: f64,
    hi: f64,
    scale: f64,
    colormap: Colormap,
    stops: &'static StopTable,
}

impl Ramp {
    /// `u` in `[0, 1]` for quantity `q`: near/high is 1; 1 when the range is empty.
    #[inline]
    #[must_use]
    pub fn u(&self, q: f64) -> f64 {
        let u = match self.quantity {
            DepthQuantity::Depth => (self.hi - q) * self.scale,
            DepthQuantity::Elevation => (q - self.lo) * self.scale,
        };
        if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// `[r, g, b, 1]` of [`Ramp::color`] of each of four quantities, or `nan` for a NaN
    /// one: the same values, [`Ramp::u`] four lanes at a time.
    #[inline(always)]
    #[must_use]
    pub fn colors4(&self, q: [f32; 4], nan: [f32; 4]) -> [[f32; 4]; 4] {
        let q64 = widen(f32x4::from(q));
        let u = match self.quantity {
            DepthQuantity::Depth => (f64x4::splat(self.hi) - q64) * f64x4::splat(self.scale),
            DepthQuantity::Elevation => (q64 - f64x4::splat(self.lo)) * f64x4::splat(self.scale),
        };
        // `f64::clamp(0, 1)` of a finite `u`, else 1.
        let (zero, one) = (f64x4::ZERO, f64x4::ONE);
        let clamped = u.cmp_lt(zero).blend(zero, u);
        let clamped = clamped.cmp_gt(one).blend(one, clamped);
        let u = narrow(finite(u).blend(clamped, one)).to_array();
        if self.colormap == Colormap::Gray && f32x4::from(q).is_nan().none() {
            // No lane a miss: each `[u, u, u, 1]` as it is.
            return u.map(|u| [u, u, u, 1.0]);
        }
        let color = |l: usize, rgb: Vec3| match q[l].is_nan() {
            true => nan,
            false => rgb.extend(1.0).to_array(),
        };
        match self.colormap {
            Colormap::Gray => [0, 1, 2, 3].map(|l| color(l, Vec3::splat(u[l]))),
            _ => [0, 1, 2, 3].map(|l| color(l, self.stops.piecewise(u[l]))),
        }
    }

    /// The colour (linear RGB) of quantity `q`: [`Colormap::color`] of [`Ramp::u`].
    #[inline]
    #[must_use]
    pub fn color(&self, q: f32) -> Vec3 {
        self.colormap
            .color_in(self.stops, self.u(f64::from(q)) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The maps against their definition evaluated in f64: sRGB stops decoded to linear
    /// light, linear in `u` between neighbouring stops; on a dense sweep of `u`, at every
    /// stop and at the floats on either side of it, within 1e-6.
    #[test]
    fn colormaps_interpolate_their_stops_in_linear_light() {
        let decode = |x: u8| {
            let v = f64::from(x) / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        };
        for (map, stops) in [
            (Colormap::Terrain, &TERRAIN[..]),
            (Colormap::Viridis, &VIRIDIS[..]),
        ] {
            let reference = |u: f32| -> [f64; 3] {
                let u = f64::from(u.clamp(0.0, 1.0));
                let k = stops.iter().position(|s| f64::from(s.0) >= u).unwrap();
                if k == 0 {
                    return stops[0].1.map(decode);
                }
                let ((u0, a), (u1, b)) = (stops[k - 1], stops[k]);
                let t = (u - f64::from(u0)) / (f64::from(u1) - f64::from(u0));
                std::array::from_fn(|c| decode(a[c]) + (decode(b[c]) - decode(a[c])) * t)
            };
            let sweep = (0..=4000).map(|i| i as f32 / 4000.0);
            let near_stops = stops.iter().flat_map(|s| {
                let bits = s.0.to_bits();
                [
                    s.0,
                    f32::from_bits(bits + 1),
                    f32::from_bits(bits.max(1) - 1),
                ]
            });
            for u in sweep.chain(near_stops).chain([-0.5, 1.5]) {
                let (got, want) = (map.color(u), reference(u));
                for c in 0..3 {
                    let e = (f64::from(got[c]) - want[c]).abs();
                    assert!(e <= 1e-6, "{map:?} at u = {u}: {got} against {want:?}");
                }
            }
        }
    }

    /// A ramp colours a quantity as the map colours its `u`: depth near bright, elevation
    /// high bright, clamped outside the range, 1 for an empty range.
    #[test]
    fn a_ramp_is_the_map_of_u() {
        for quantity in [DepthQuantity::Depth, DepthQuantity::Elevation] {
            let shading = DepthShading {
                quantity,
                axis: [0.0, 1.0, 0.0],
                range: None,
                colormap: Colormap::Viridis,
            };
            let ramp = shading.ramp([2.0, 6.0]);
            for q in [1.0f32, 2.0, 2.5, 4.0, 5.9, 6.0, 7.0] {
                let u = match quantity {
                    DepthQuantity::Depth => (6.0 - f64::from(q)) / 4.0,
                    DepthQuantity::Elevation => (f64::from(q) - 2.0) / 4.0,
                };
                let u = u.clamp(0.0, 1.0);
                assert_eq!(ramp.u(f64::from(q)), u);
                assert_eq!(ramp.color(q), Colormap::Viridis.color(u as f32));
            }
            let empty = shading.ramp([3.0, 3.0]);
            assert_eq!(empty.u(3.0), 1.0);
            assert_eq!(empty.u(5.0), 1.0);
        }
    }
}
