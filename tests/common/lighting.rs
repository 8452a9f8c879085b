//! The lighting sum of `docs/lighting.md` and texture sampling, in f64.

use super::scene::{Light, LightKind, Material, Model, Shading};
use glam::DVec3;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Components {
    pub emission: DVec3,
    pub ambient: DVec3,
    pub diffuse: DVec3,
    pub specular: DVec3,
}

impl Components {
    pub fn sum(&self) -> DVec3 {
        self.emission + self.ambient + self.diffuse + self.specular
    }
}

/// The unit vector to the light and its distance (None for a directional light).
fn to_light(light: &Light, point: DVec3) -> (DVec3, Option<f64>) {
    match light.kind {
        LightKind::Directional => (-light.direction.normalize(), None),
        _ => {
            let d = light.position - point;
            let dist = d.length();
            (d / dist, Some(dist))
        }
    }
}

/// `spot_i` for a unit vector `l` from the point to the light.
fn spot_factor(light: &Light, l: DVec3) -> f64 {
    if light.kind != LightKind::Spot || light.cutoff == 180.0 {
        return 1.0;
    }
    let t = (-l).dot(light.direction.normalize());
    if t >= light.cutoff.to_radians().cos() {
        t.powf(light.exponent)
    } else {
        0.0
    }
}

/// The lighting sum at `point` with unit normal `n` and unit viewer vector `v`.
pub fn lighting(
    point: DVec3,
    n: DVec3,
    v: DVec3,
    m: &Material,
    lights: &[Light],
    shading: &Shading,
) -> Components {
    let mut c = Components {
        emission: m.emission,
        ambient: m.ambient * shading.ambient,
        ..Components::default()
    };
    for light in lights.iter().filter(|l| l.enabled) {
        let (l, dist) = to_light(light, point);
        let [kc, kl, kq] = light.attenuation;
        let att = match dist {
            None => 1.0,
            Some(0.0) => {
                let no_cone = light.kind == LightKind::Point || light.cutoff == 180.0;
                if no_cone && kc > 0.0 {
                    c.ambient += m.ambient * light.ambient / kc;
                }
                continue;
            }
            Some(d) => 1.0 / (kc + kl * d + kq * d * d),
        };
        let k = att * spot_factor(light, l);
        let n_dot_l = n.dot(l);
        c.ambient += k * m.ambient * light.ambient;
        c.diffuse += k * n_dot_l.max(0.0) * m.diffuse * light.diffuse;
        if n_dot_l > 0.0 {
            let base = match shading.model {
                Model::Phong => v.dot(2.0 * n_dot_l * n - l),
                Model::Blinn => n.dot((l + v).normalize()),
            };
            c.specular += k * base.max(0.0).powf(m.shininess) * m.specular * light.specular;
        }
    }
    c
}

/// True near a discontinuity of the lighting: the edge of a spot cone, or where a light
/// grazes the surface (the specular term switches off at N.L = 0).
pub fn near_light_discontinuity(point: DVec3, n: DVec3, lights: &[Light], eps: f64) -> bool {
    lights.iter().filter(|l| l.enabled).any(|light| {
        let (l, dist) = to_light(light, point);
        if dist.is_some_and(|d| d < 1e-6) {
            return true;
        }
        let on_edge = light.kind == LightKind::Spot
            && light.cutoff != 180.0
            && ((-l).dot(light.direction.normalize()) - light.cutoff.to_radians().cos()).abs()
                < eps;
        on_edge || n.dot(l).abs() < eps
    })
}

// ---------------------------------------------------------------------------------------
// Textures
// ---------------------------------------------------------------------------------------

/// The exact sRGB EOTF.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The exact sRGB OETF.
pub fn linear_to_srgb(x: f64) -> f64 {
    if x < 0.0031308 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Bilinear lookup: texel centres at ((i + 0.5)/w, (j + 0.5)/h) with v = 0 at the bottom
/// row, repeat wrap; colour decoded from sRGB, alpha linear.
pub fn sample_texture(image: &image::RgbaImage, u: f64, v: f64) -> [f64; 4] {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let texel = |i: i64, j: i64| {
        let p = image
            .get_pixel(i.rem_euclid(w) as u32, j.rem_euclid(h) as u32)
            .0;
        let c = |k: usize| p[k] as f64 / 255.0;
        [
            srgb_to_linear(c(0)),
            srgb_to_linear(c(1)),
            srgb_to_linear(c(2)),
            c(3),
        ]
    };
    let x = u * w as f64 - 0.5;
    let y = (1.0 - v) * h as f64 - 0.5;
    let (i, j) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = (x - x.floor(), y - y.floor());
    let (t00, t10, t01, t11) = (
        texel(i, j),
        texel(i + 1, j),
        texel(i, j + 1),
        texel(i + 1, j + 1),
    );
    std::array::from_fn(|k| {
        let top = t00[k] * (1.0 - fx) + t10[k] * fx;
        let bottom = t01[k] * (1.0 - fx) + t11[k] * fx;
        top * (1.0 - fy) + bottom * fy
    })
}
