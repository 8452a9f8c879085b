//! The local illumination sum of `lighting.md`, for one surface point.
//!
//! This is the only place the lighting equations are written. It is generic over the float
//! type ([`Real`]): the renderer uses it in `f32`, the reference in `f64`, and the shading
//! query in either. Everything is in world space; colours are linear RGB.

use crate::real::{Real, Vector};

/// Which specular term: the classic Phong `(V.R)^n` or OpenGL's Blinn `(N.H)^n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecularModel {
    /// `(V (.) R)^n`, `R = 2 (N.L) N - L`.
    Phong,
    /// `(N (.) H)^n`, `H = normalize(L + V)`: what OpenGL computes.
    Blinn,
}

/// Where the viewer is, for `V`.
#[derive(Clone, Copy, Debug)]
pub enum Viewer<R: Real> {
    /// A local viewer at this world position: `V = normalize(E - P)`.
    Local(R::V3),
    /// A viewer at infinity: `V` is this unit vector (towards the viewer) everywhere.
    Infinite(R::V3),
}

/// The light model: `glLightModel` plus the specular model.
#[derive(Clone, Copy, Debug)]
pub struct LightModel<R: Real> {
    /// Global ambient `a_cs` (RGB).
    pub ambient: R::V3,
    /// The viewer, for `V`.
    pub viewer: Viewer<R>,
    /// Phong or Blinn.
    pub specular_model: SpecularModel,
}

/// A material as the lighting sees it (after vertex colours replaced ambient and diffuse).
#[derive(Clone, Copy, Debug)]
pub struct Material<R: Real> {
    /// `e_cm`, RGB.
    pub emission: R::V3,
    /// `a_cm`, RGB.
    pub ambient: R::V3,
    /// `d_cm`, RGB.
    pub diffuse: R::V3,
    /// The diffuse alpha: the pixel's alpha.
    pub alpha: R,
    /// `s_cm`, RGB.
    pub specular: R::V3,
    /// `n`, >= 0 (no cap at 128).
    pub shininess: R,
}

/// Where a light is and how it is shaped.
#[derive(Clone, Copy, Debug)]
pub enum Emitter<R: Real> {
    /// A light at infinity; `to_light` is the unit `L`, minus the direction it travels.
    Directional {
        /// Unit vector towards the light.
        to_light: R::V3,
    },
    /// A directional light seen by a viewer at infinity: `L`, and Blinn's `H = L + V` and
    /// `|H|`, the same at every point, computed once ([`prepare`]).
    DirectionalHalf {
        /// Unit vector towards the light.
        to_light: R::V3,
        /// `L + V`, not normalised.
        half: R::V3,
        /// `|L + V|`.
        half_length: R,
    },
    /// A point light (also a spot light with cutoff 180, which is the same thing).
    Point {
        /// World position.
        position: R::V3,
    },
    /// A spot light with a cone: cutoff in 0..=90 degrees.
    Spot {
        /// World position (the cone's apex).
        position: R::V3,
        /// Unit cone axis `S`, the way the light points.
        axis: R::V3,
        /// `cos(cutoff)`; points with `(-L).S >= cos_cutoff` are lit.
        cos_cutoff: R,
        /// `x`, >= 0.
        exponent: R,
    },
}

/// One enabled light.
#[derive(Clone, Copy, Debug)]
pub struct Light<R: Real> {
    /// Position, direction and cone.
    pub emitter: Emitter<R>,
    /// `a_cl`, RGB.
    pub ambient: R::V3,
    /// `d_cl`, RGB.
    pub diffuse: R::V3,
    /// `s_cl`, RGB.
    pub specular: R::V3,
    /// `[kc, kl, kq]`; ignored for directional lights. `kc + kl d + kq d^2 > 0` for `d > 0`.
    pub attenuation: [R; 3],
}

/// The four terms of the sum, each linear RGB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Components<R: Real> {
    /// `e_cm`.
    pub emission: R::V3,
    /// `a_cm a_cs + sum att spot a_cm a_cl`.
    pub ambient: R::V3,
    /// `sum att spot (N (.) L) d_cm d_cl`.
    pub diffuse: R::V3,
    /// `sum att spot f spec s_cm s_cl`.
    pub specular: R::V3,
}

impl<R: Real> Components<R> {
    /// All zero.
    pub const ZERO: Self = Components {
        emission: R::V3::ZERO,
        ambient: R::V3::ZERO,
        diffuse: R::V3::ZERO,
        specular: R::V3::ZERO,
    };

    /// The colour: emission + ambient + diffuse + specular.
    #[inline]
    #[must_use]
    pub fn total(&self) -> R::V3 {
        self.emission + self.ambient + self.diffuse + self.specular
    }

    /// Multiplies by a texture colour (`GL_MODULATE`): every component, or all but the
    /// specular one when `separate_specular` (specular is added after texturing).
    #[inline]
    #[must_use]
    pub fn modulate(self, texel: R::V3, separate_specular: bool) -> Self {
        Components {
            emission: self.emission * texel,
            ambient: self.ambient * texel,
            diffuse: self.diffuse * texel,
            specular: if separate_specular {
                self.specular
            } else {
                self.specular * texel
            },
        }
    }
}

/// `lights` as [`shade`] evaluates them fastest under `model`, with the same results bit
/// for bit: with a viewer at infinity and Blinn's model, a directional light's half vector
/// is computed here once instead of at every point.
#[must_use]
pub fn prepare<R: Real>(lights: &[Light<R>], model: &LightModel<R>) -> Vec<Light<R>> {
    lights
        .iter()
        .map(
            |light| match (light.emitter, model.viewer, model.specular_model) {
                (Emitter::Directional { to_light }, Viewer::Infinite(v), SpecularModel::Blinn) => {
                    let half = to_light + v;
                    Light {
                        emitter: Emitter::DirectionalHalf {
                            to_light,
                            half,
                            half_length: half.length(),
                        },
                        ..*light
                    }
                }
                _ => *light,
            },
        )
        .collect()
}

/// Shades point `p` with unit normal `n` (world space) under `lights`.
///
/// Preconditions: `n` is unit length; with a local viewer, `p` is not the eye. The hard
/// cases of `lighting.md` are answered here: `0^0 = 1`, dot products are clamped to at
/// most 1 before a power, a light at `p` gives only its ambient term (point lights with
/// `kc > 0`) or nothing, and the result is finite for finite input.
#[inline]
#[must_use]
pub fn shade<R: Real>(
    p: R::V3,
    n: R::V3,
    material: &Material<R>,
    lights: &[Light<R>],
    model: &LightModel<R>,
) -> Components<R> {
    let zero = R::zero();
    let one = R::one();
    let v = match model.viewer {
        Viewer::Local(eye) => {
            let d = eye - p;
            d * (one / d.length())
        }
        Viewer::Infinite(v) => v,
    };
    let mut c: Components<R> = Components {
        emission: material.emission,
        ambient: material.ambient * model.ambient,
        diffuse: R::V3::ZERO,
        specular: R::V3::ZERO,
    };
    // A material without specular never needs V, R or H.
    let specular = material.specular.to_array() != [zero; 3];
    for light in lights {
        let (l, scale) = match light.emitter {
            Emitter::Directional { to_light } | Emitter::DirectionalHalf { to_light, .. } => {
                (to_light, one)
            }
            Emitter::Point { position } | Emitter::Spot { position, .. } => {
                let to = position - p;
                let (d, l) = distance_and_direction::<R>(to);
                let [kc, kl, kq] = light.attenuation;
                if d <= zero || !is_finite::<R>(l) {
                    // The light is at the point: L is undefined, only ambient remains.
                    if matches!(light.emitter, Emitter::Point { .. }) && kc > zero {
                        let att = (one / kc).min(R::max_value());
                        c.ambient = c.ambient + material.ambient * light.ambient * att;
                    }
                    continue;
                }
                // kl = kq = 0 (e.g. OpenGL's [1, 0, 0]): no distance terms; same value.
                let att = if kl == zero && kq == zero {
                    one / kc
                } else {
                    one / (kc + kl * d + kq * d * d)
                }
                // A denominator that underflows would give inf, and 0 * inf = NaN.
                .min(R::max_value());
                let spot = match light.emitter {
                    Emitter::Spot {
                        axis,
                        cos_cutoff,
                        exponent,
                        ..
                    } => {
                        let t = -l.dot(axis);
                        if t < cos_cutoff {
                            continue;
                        }
                        power(t.min(one), exponent)
                    }
                    _ => one,
                };
                (l, att * spot)
            }
        };
        c.ambient = c.ambient + material.ambient * light.ambient * scale;
        let n_dot_l = n.dot(l);
        if n_dot_l > zero {
            c.diffuse = c.diffuse + material.diffuse * light.diffuse * (n_dot_l * scale);
            if !specular {
                continue;
            }
            let base = match model.specular_model {
                SpecularModel::Phong => {
                    let r = n * (n_dot_l + n_dot_l) - l;
                    v.dot(r)
                }
                SpecularModel::Blinn => {
                    let (h, len) = match light.emitter {
                        Emitter::DirectionalHalf {
                            half, half_length, ..
                        } => (half, half_length),
                        _ => {
                            let h = l + v;
                            (h, h.length())
                        }
                    };
                    if len > zero {
                        n.dot(h) / len
                    } else {
                        zero
                    }
                }
            };
            let spec = power(base.max(zero).min(one), material.shininess);
            c.specular = c.specular + material.specular * light.specular * (spec * scale);
        }
    }
    // Absurd attenuations (a denominator of 1e-40) can exceed the float range: saturate.
    Components {
        emission: c.emission,
        ambient: saturate::<R>(c.ambient),
        diffuse: saturate::<R>(c.diffuse),
        specular: saturate::<R>(c.specular),
    }
}

/// `x^n` for `x` in `[0, 1]` and `n >= 0`: by repeated multiplication when `n` is a whole
/// number up to 128 (OpenGL's range of shininess and spot exponents; several times faster
/// than `powf`), else `powf`. Repeated squaring errs by up to about `n` roundings relative
/// (7.6e-6 at 128), as much as the rounding of `x` itself is amplified by the power, and
/// within lighting.md's tolerance `1e-5 max(1, n / 32)`. `0^0 = 1` either way.
#[inline(always)]
fn power<R: Real>(x: R, n: R) -> R {
    if n <= R::of(128.0) && n == n.floor() {
        x.powi(n.to_i32().unwrap_or(0))
    } else {
        x.powf(n)
    }
}

/// Each component limited to the largest finite value.
#[inline(always)]
fn saturate<R: Real>(v: R::V3) -> R::V3 {
    let [x, y, z] = v.to_array();
    let m = R::max_value();
    R::V3::new(x.min(m), y.min(m), z.min(m))
}

/// `|v|` and `v / |v|`, also where squaring the components would overflow or underflow
/// (the common case costs one comparison more than the plain formula).
#[inline(always)]
fn distance_and_direction<R: Real>(v: R::V3) -> (R, R::V3) {
    let d = v.length();
    if d.is_normal() && d < R::max_value() {
        return (d, v * (R::one() / d));
    }
    let [x, y, z] = v.to_array();
    let scale = x.abs().max(y.abs()).max(z.abs());
    if scale == R::zero() || !scale.is_finite() {
        return (scale, R::V3::ZERO);
    }
    let unit = v * (R::one() / scale);
    let len = unit.length();
    (scale * len, unit * (R::one() / len))
}

#[inline(always)]
fn is_finite<R: Real>(v: R::V3) -> bool {
    let [x, y, z] = v.to_array();
    x.is_finite() && y.is_finite() && z.is_finite()
}

#[cfg(test)]
mod tests {
    use super::power;

    #[test]
    fn whole_powers_err_by_at_most_n_roundings() {
        let mut worst = 0.0f64;
        for n in 0..=128 {
            for k in 0..=2000 {
                let x = k as f32 / 2000.0;
                let exact = f64::from(x).powi(n);
                let got = f64::from(power(x, n as f32));
                let err = (got - exact).abs();
                // About n roundings relative, absolute where f32 underflows.
                let bound = f64::from(n.max(1)) * f64::from(f32::EPSILON) * exact + 1e-37;
                assert!(err <= bound, "{x}^{n}: {got} vs {exact}");
                if exact > 1e-30 {
                    worst = worst.max(err / exact);
                }
            }
        }
        assert!(
            worst > 0.0,
            "no rounding at all: the test would not see a wrong power"
        );
        assert!(worst < 1e-5, "worst relative error {worst}");
        assert_eq!(power(0.0f32, 0.0), 1.0);
        assert_eq!(power(0.0f32, 1.0), 0.0);
        // Not whole, or beyond 128: `powf` itself.
        for (x, n) in [
            (0.5f32, 2.5f32),
            (0.9, 0.3),
            (0.999, 10_000.0),
            (0.7, 129.0),
        ] {
            assert_eq!(power(x, n), x.powf(n));
        }
    }
}
