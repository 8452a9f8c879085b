//! A validated light.

use super::LightType;
use crate::real::{Real, Vector};
use crate::shade::{self, Emitter};

/// One `[[light]]`, validated; world space, degrees, linear RGB.
#[derive(Clone, Copy, Debug)]
pub struct LightDesc {
    /// Directional, point or spot.
    pub kind: LightType,
    /// Disabled lights are kept (for `info`) but never evaluated.
    pub enabled: bool,
    /// Point and spot: the position.
    pub position: [f64; 3],
    /// Directional: the way the light travels; spot: the cone axis. Unit length.
    pub direction: [f64; 3],
    /// `a_cl`.
    pub ambient: [f64; 3],
    /// `d_cl`.
    pub diffuse: [f64; 3],
    /// `s_cl`.
    pub specular: [f64; 3],
    /// `[kc, kl, kq]`; `[1, 0, 0]` for directional lights.
    pub attenuation: [f64; 3],
    /// Spot half-angle in degrees, 0..=90, or 180 (no cone; also for point lights).
    pub cutoff: f64,
    /// Spot exponent, >= 0.
    pub exponent: f64,
}

impl LightDesc {
    /// The light as the shading kernel takes it, in precision `R`.
    #[must_use]
    pub fn to_light<R: Real>(&self) -> shade::Light<R> {
        let v = R::V3::of;
        let emitter = match self.kind {
            LightType::Directional => Emitter::Directional {
                to_light: -v(self.direction),
            },
            LightType::Point => Emitter::Point {
                position: v(self.position),
            },
            LightType::Spot if self.cutoff == 180.0 => Emitter::Point {
                position: v(self.position),
            },
            LightType::Spot => Emitter::Spot {
                position: v(self.position),
                axis: v(self.direction),
                cos_cutoff: R::of(cos_degrees(self.cutoff)),
                exponent: R::of(self.exponent),
            },
        };
        shade::Light {
            emitter,
            ambient: v(self.ambient),
            diffuse: v(self.diffuse),
            specular: v(self.specular),
            attenuation: self.attenuation.map(R::of),
        }
    }
}

/// `cos` of an angle in degrees, exact at 90 (so a 90° cone's edge is the plane `t = 0`).
fn cos_degrees(deg: f64) -> f64 {
    if deg == 90.0 {
        0.0
    } else {
        deg.to_radians().cos()
    }
}
