//! A validated light: its colours, and the data of its type only.

use glam::DVec3;

use crate::real::{Real, Vector};
use crate::shade::{self, Emitter};

/// One `[[light]]`, validated; world space, degrees, linear RGB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightDesc {
    /// The type, with where the light is and how it is shaped.
    pub kind: LightType,
    /// Disabled lights are kept (for `info`) but never evaluated.
    pub enabled: bool,
    /// `a_cl`.
    pub ambient: [f64; 3],
    /// `d_cl`.
    pub diffuse: [f64; 3],
    /// `s_cl`.
    pub specular: [f64; 3],
}

/// A light's type with that type's data; world space, degrees.
///
/// A scene file's spot with cutoff 180 (the default) is a [`LightType::Point`]: OpenGL's
/// spot factor is 1 for it, so it lights exactly as the point light at its place does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightType {
    /// Parallel light from infinitely far away.
    Directional {
        /// The way the light travels; unit length.
        direction: [f64; 3],
    },
    /// Light from a point, in all directions.
    Point {
        /// The position.
        position: [f64; 3],
        /// `[kc, kl, kq]`, each >= 0, not all 0.
        attenuation: [f64; 3],
    },
    /// Light from a point, within a cone.
    Spot {
        /// The position: the cone's apex.
        position: [f64; 3],
        /// `[kc, kl, kq]`, each >= 0, not all 0.
        attenuation: [f64; 3],
        /// The cone axis `S`, the way the light points; unit length.
        direction: [f64; 3],
        /// The cone's half-angle `c` in degrees, 0..=90.
        cutoff: f64,
        /// The spot exponent `x`, >= 0.
        exponent: f64,
    },
}

impl LightType {
    /// The type's name in a scene file: `"directional"`, `"point"` or `"spot"`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            LightType::Directional { .. } => "directional",
            LightType::Point { .. } => "point",
            LightType::Spot { .. } => "spot",
        }
    }
}

impl LightDesc {
    /// The light as the shading kernel takes it, in precision `R`.
    #[must_use]
    pub fn to_light<R: Real>(&self) -> shade::Light<R> {
        let v = R::V3::of;
        let (emitter, attenuation) = match self.kind {
            LightType::Directional { direction } => (
                Emitter::Directional {
                    to_light: -v(direction),
                },
                [1.0, 0.0, 0.0],
            ),
            LightType::Point {
                position,
                attenuation,
            } => (
                Emitter::Point {
                    position: v(position),
                },
                attenuation,
            ),
            LightType::Spot {
                position,
                attenuation,
                direction,
                cutoff,
                exponent,
            } => (
                Emitter::Spot {
                    position: v(position),
                    axis: v(direction),
                    cos_cutoff: R::of(cos_degrees(cutoff)),
                    exponent: R::of(exponent),
                },
                attenuation,
            ),
        };
        shade::Light {
            emitter,
            ambient: v(self.ambient),
            diffuse: v(self.diffuse),
            specular: v(self.specular),
            attenuation: attenuation.map(R::of),
        }
    }

    /// The light with its position relative to `origin` (world units): `position -
    /// origin`. A directional light is unchanged.
    #[must_use]
    pub fn relative_to(&self, origin: DVec3) -> LightDesc {
        let mut kind = self.kind;
        if let LightType::Point { position, .. } | LightType::Spot { position, .. } = &mut kind {
            *position = (DVec3::from(*position) - origin).to_array();
        }
        LightDesc { kind, ..*self }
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
