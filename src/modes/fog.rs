//! Depth cueing: OpenGL's fog, blending a colour towards the fog colour with distance.

use serde::Deserialize;

use crate::real::{Real, Vector};

/// The fog equation of depth cueing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FogMode {
    /// `g = (end - z) / (end - start)`.
    #[default]
    Linear,
    /// `g = exp(-density z)`.
    Exp,
    /// `g = exp(-(density z)^2)`.
    Exp2,
}

/// Which distance `z` depth cueing uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FogDistance {
    /// Depth along the view axis (OpenGL's eye-space depth).
    #[default]
    Planar,
    /// Distance to the eye.
    Radial,
}

/// `[depth_cue]`, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthCue {
    /// The fog equation.
    pub mode: FogMode,
    /// Linear: where fading starts (world units).
    pub start: f64,
    /// Linear: where only `color` is left; `!= start`.
    pub end: f64,
    /// Exp and exp2: density per world unit, >= 0.
    pub density: f64,
    /// What distant surfaces fade to (linear RGB); `None`: the background.
    pub color: Option<[f64; 3]>,
    /// Planar or radial distance.
    pub distance: FogDistance,
}

impl DepthCue {
    /// The fog factor `g` in `[0, 1]` at distance `z` (1: no fog).
    #[must_use]
    pub fn factor(&self, z: f64) -> f64 {
        let g = match self.mode {
            FogMode::Linear => (self.end - z) / (self.end - self.start),
            FogMode::Exp => (-self.density * z).exp(),
            FogMode::Exp2 => (-(self.density * z).powi(2)).exp(),
        };
        g.clamp(0.0, 1.0)
    }

    /// `rgb` (linear RGB, in precision `F`) depth cued: `g rgb + (1 - g) fog` with the
    /// factor `g` at the hit's planar `depth` or, for radial fog, at `radial()` (its
    /// distance to the eye, computed only then), and `fog` the cue's colour or else
    /// `background`.
    #[inline]
    #[must_use]
    pub fn apply<F: Real>(
        &self,
        rgb: F::V3,
        depth: f64,
        radial: impl FnOnce() -> f64,
        background: [f32; 4],
    ) -> F::V3 {
        let z = match self.distance {
            FogDistance::Planar => depth,
            FogDistance::Radial => radial(),
        };
        let g = F::of(self.factor(z));
        let [r, gr, b, _] = background.map(f64::from);
        let fog = F::V3::of(self.color.unwrap_or([r, gr, b]));
        rgb * g + fog * (F::one() - g)
    }
}
