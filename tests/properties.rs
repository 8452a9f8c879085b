//! Property tests of the shading kernel (`raylit::shade`) and of scene loading.
//!
//! For random valid inputs (materials with colours in [0, 1], shininess 0..10 000, one to
//! eight lights of every type, attenuation with `kc > 0` or `kl`/`kq > 0`, cutoffs
//! 0..=90 (a spot of cutoff 180 is a point light), exponents 0..128, both specular
//! models, both viewers), in f32 and f64:
//!
//! - every component is finite and >= 0, also for extreme but valid inputs;
//! - the light terms are linear in the light colours;
//! - the result is invariant under a rigid motion of point, normal, lights and viewer;
//! - the f32 result is within the tolerance of `docs/lighting.md` of
//!   the f64 one, away from the numerically hard spots (thresholds of the clamps, the step
//!   of `f` at `N.L = 0` and the spot cone's edge);
//! - `raylit shade` answers the same for a normal `n` and `7.3 n`;
//! - `Scene::from_str` never panics on scene texts full of odd numbers (and the scenes it
//!   accepts render to finite pixels).
//!
//! Inputs are drawn in f64 and rounded to f32-representable values first, so that the f32
//! and f64 evaluations see exactly the same numbers; the difference is the arithmetic.

mod common;

use std::cell::{Cell, RefCell};

use common::shade_lines;
use glam::{DQuat, DVec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use raylit::real::{Real, Vector};
use raylit::scene::{LightDesc, LightType};
use raylit::shade::{shade, Components, LightModel, Material, SpecularModel, Viewer};
use raylit::{Precision, Renderer, Scene};

// ---------------------------------------------------------------------------------------
// Cases
// ---------------------------------------------------------------------------------------

/// One shading case, in f64 (every number f32-representable unless noted).
#[derive(Clone, Debug)]
struct Case {
    p: DVec3,
    /// Unit (normalised in f64 from a vector of random length, then rounded).
    n: DVec3,
    emission: [f64; 3],
    ambient: [f64; 3],
    diffuse: [f64; 3],
    specular: [f64; 3],
    shininess: f64,
    lights: Vec<LightDesc>,
    global_ambient: [f64; 3],
    /// `Some(eye)` for a local viewer, else the unit direction `v` of a viewer at infinity.
    eye: Option<DVec3>,
    v: DVec3,
    model: SpecularModel,
}

fn r32(x: f64) -> f64 {
    x as f32 as f64
}

fn r32v(v: DVec3) -> DVec3 {
    DVec3::new(r32(v.x), r32(v.y), r32(v.z))
}

fn r32a(a: [f64; 3]) -> [f64; 3] {
    a.map(r32)
}

fn unit_vector() -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-1.0..1.0f64)
        .prop_map(DVec3::from)
        .prop_filter("non-zero", |v| v.length() > 1e-3)
        .prop_map(DVec3::normalize)
}

fn colour() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(prop_oneof![
        1 => Just(0.0),
        1 => Just(1.0),
        8 => 0.0..=1.0f64,
    ])
}

fn shininess() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        1 => Just(1.0),
        1 => Just(128.0),
        1 => Just(10_000.0),
        3 => 0.0..128.0f64,
        3 => 0.0..10_000.0f64,
    ]
}

fn cutoff() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        1 => Just(90.0),
        4 => 0.0..=90.0f64,
    ]
}

fn exponent() -> impl Strategy<Value = f64> {
    prop_oneof![1 => Just(0.0), 1 => Just(128.0), 4 => 0.0..128.0f64]
}

/// `[kc, kl, kq]`: `kc > 0`, or `kc = 0` with `kl > 0` or `kq > 0`.
fn attenuation() -> impl Strategy<Value = [f64; 3]> {
    let k = || prop_oneof![1 => Just(0.0), 3 => 0.0..1.0f64];
    (prop_oneof![1 => Just(0.0), 3 => 0.05..2.0f64], k(), k()).prop_map(|(kc, kl, kq)| {
        if kc == 0.0 && kl < 0.05 && kq < 0.05 {
            [kc, kl + 0.05, kq]
        } else {
            [kc, kl, kq]
        }
    })
}

/// A light's type (a spot without a cone is a point light).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Directional,
    Point,
    Spot,
}

/// A light, as the scene would hold it: position `p + offset` (set by the case).
#[derive(Clone, Debug)]
struct LightGen {
    kind: Kind,
    /// Unit vector from the shaded point to the light, and the distance (point, spot).
    toward: DVec3,
    distance: f64,
    /// The way a directional light travels, or the spot axis before it is bent towards
    /// the point.
    direction: DVec3,
    /// How much a spot axis points at the shaded point (1: straight at it).
    aim: f64,
    colours: [[f64; 3]; 3],
    attenuation: [f64; 3],
    cutoff: f64,
    exponent: f64,
}

fn light_gen() -> impl Strategy<Value = LightGen> {
    (
        prop_oneof![Just(Kind::Directional), Just(Kind::Point), Just(Kind::Spot)],
        unit_vector(),
        0.5..5.0f64,
        unit_vector(),
        0.0..1.0f64,
        [colour(), colour(), colour()],
        attenuation(),
        cutoff(),
        exponent(),
    )
        .prop_map(
            |(kind, toward, distance, direction, aim, colours, attenuation, cutoff, exponent)| {
                LightGen {
                    kind,
                    toward,
                    distance,
                    direction,
                    aim,
                    colours,
                    attenuation,
                    cutoff,
                    exponent,
                }
            },
        )
}

fn light_desc(p: DVec3, g: &LightGen) -> LightDesc {
    let position = r32v(p + g.toward * g.distance).to_array();
    let attenuation = r32a(g.attenuation);
    let kind = match g.kind {
        Kind::Directional => LightType::Directional {
            direction: r32v(g.direction).to_array(),
        },
        Kind::Point => LightType::Point {
            position,
            attenuation,
        },
        Kind::Spot => LightType::Spot {
            position,
            attenuation,
            // Often pointing near the shaded point, so that spots light it.
            direction: r32v((-g.toward * (3.0 * g.aim) + g.direction).normalize()).to_array(),
            cutoff: g.cutoff,
            exponent: r32(g.exponent),
        },
    };
    LightDesc {
        kind,
        enabled: true,
        ambient: r32a(g.colours[0]),
        diffuse: r32a(g.colours[1]),
        specular: r32a(g.colours[2]),
    }
}

/// The position of a point or spot light, to change.
fn position_mut(l: &mut LightDesc) -> Option<&mut [f64; 3]> {
    match &mut l.kind {
        LightType::Directional { .. } => None,
        LightType::Point { position, .. } | LightType::Spot { position, .. } => Some(position),
    }
}

/// The way a directional light travels, or a spot's axis, to change.
fn direction_mut(l: &mut LightDesc) -> Option<&mut [f64; 3]> {
    match &mut l.kind {
        LightType::Point { .. } => None,
        LightType::Directional { direction } | LightType::Spot { direction, .. } => Some(direction),
    }
}

prop_compose! {
    fn case()(
        p in prop::array::uniform3(-2.0..2.0f64),
        raw_n in unit_vector(),
        n_length in prop_oneof![Just(1.0), 1e-3..1e3f64],
        material in [colour(), colour(), colour(), colour()],
        shininess in shininess(),
        lights in prop::collection::vec(light_gen(), 1..=8),
        global_ambient in colour(),
        local in any::<bool>(),
        eye_dir in unit_vector(),
        eye_distance in 0.5..10.0f64,
        phong in any::<bool>(),
    ) -> Case {
        let p = r32v(DVec3::from(p));
        // A normal of any length, normalised here (the kernel takes unit N).
        let n = r32v((raw_n * n_length).normalize());
        Case {
            p,
            n,
            emission: r32a(material[0]),
            ambient: r32a(material[1]),
            diffuse: r32a(material[2]),
            specular: r32a(material[3]),
            shininess: r32(shininess),
            lights: lights.iter().map(|g| light_desc(p, g)).collect(),
            global_ambient: r32a(global_ambient),
            eye: local.then(|| r32v(p + eye_dir * eye_distance)),
            v: r32v(eye_dir),
            model: if phong { SpecularModel::Phong } else { SpecularModel::Blinn },
        }
    }
}

// ---------------------------------------------------------------------------------------
// Evaluation
// ---------------------------------------------------------------------------------------

type Comps = [[f64; 3]; 4];

fn wide<R: Real>(c: &Components<R>) -> Comps {
    [c.emission, c.ambient, c.diffuse, c.specular].map(|v| v.to_array().map(R::wide))
}

fn eval<R: Real>(c: &Case) -> Comps {
    let v = |a: DVec3| R::V3::of(a.to_array());
    let material = Material::<R> {
        emission: R::V3::of(c.emission),
        ambient: R::V3::of(c.ambient),
        diffuse: R::V3::of(c.diffuse),
        alpha: R::one(),
        specular: R::V3::of(c.specular),
        shininess: R::of(c.shininess),
    };
    let lights: Vec<_> = c.lights.iter().map(LightDesc::to_light::<R>).collect();
    let model = LightModel::<R> {
        ambient: R::V3::of(c.global_ambient),
        viewer: match c.eye {
            Some(eye) => Viewer::Local(v(eye)),
            None => Viewer::Infinite(v(c.v)),
        },
        specular_model: c.model,
    };
    wide(&shade(v(c.p), v(c.n), &material, &lights, &model))
}

const NAMES: [&str; 4] = ["emission", "ambient", "diffuse", "specular"];

/// The tolerance of `docs/lighting.md` for a value `v`, `1e-5 max(1, |v|) max(1, n/32)`;
/// [`effective_n`] folds its spot-exponent factor `max(1, x/32)` into `n` (`t^x` amplifies
/// the rounding of `t` as `(N.H)^n` does that of `N.H`; see docs/accuracy.md).
fn tolerance(v: f64, n: f64) -> f64 {
    1e-5 * v.abs().max(1.0) * (n / 32.0).max(1.0)
}

/// `n` for [`tolerance`], with the spot exponents folded in (`max(1, n/32) max(1, x/32)`
/// is `max(1, n'/32)` for `n' = 32 max(1, n/32) max(1, x/32)`).
fn effective_n(c: &Case) -> f64 {
    let x = c
        .lights
        .iter()
        .filter_map(|l| match l.kind {
            LightType::Spot { exponent, .. } => Some(exponent),
            _ => None,
        })
        .fold(0.0, f64::max);
    32.0 * (c.shininess / 32.0).max(1.0) * (x / 32.0).max(1.0)
}

/// Whether the case lies within `eps` of a threshold where the result jumps or has a kink:
/// `N.L = 0` (diffuse kink, specular step), `N.H` or `V.R` at 0 or 1 (the clamps), a spot's
/// `t = cos(cutoff)`, and `L + V` near 0 (Blinn's `H` undefined).
fn hard(c: &Case, eps: f64) -> bool {
    let near = |x: f64, at: f64| (x - at).abs() < eps;
    let v = match c.eye {
        Some(eye) => (eye - c.p).normalize(),
        None => c.v,
    };
    c.lights.iter().any(|l| {
        let towards = |position: [f64; 3]| (DVec3::from(position) - c.p).normalize();
        let (to_light, t) = match l.kind {
            LightType::Directional { direction } => (-DVec3::from(direction), None),
            LightType::Point { position, .. } => (towards(position), None),
            LightType::Spot {
                position,
                direction,
                cutoff,
                ..
            } => {
                let to_light = towards(position);
                let t = (-to_light).dot(DVec3::from(direction)) - cos_degrees(cutoff);
                (to_light, Some(t))
            }
        };
        let nl = c.n.dot(to_light);
        let h = to_light + v;
        let base = match c.model {
            SpecularModel::Blinn => c.n.dot(h) / h.length(),
            SpecularModel::Phong => v.dot(c.n * (2.0 * nl) - to_light),
        };
        near(nl, 0.0)
            || near(base, 0.0)
            || near(base, 1.0)
            || (c.model == SpecularModel::Blinn && h.length() < 1e-3)
            || t.is_some_and(|t| near(t, 0.0))
    })
}

fn cos_degrees(deg: f64) -> f64 {
    if deg == 90.0 {
        0.0
    } else {
        deg.to_radians().cos()
    }
}

fn all_finite_non_negative(c: &Comps) -> Result<(), String> {
    for (k, v) in c.iter().enumerate() {
        for x in v {
            if !(x.is_finite() && *x >= 0.0) {
                return Err(format!("{} = {v:?}", NAMES[k]));
            }
        }
    }
    Ok(())
}

/// `cases` cases (`PROPTEST_CASES` overrides it, for a longer run), no regression files.
fn config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------------------
// Finite and non-negative
// ---------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn components_are_finite_and_non_negative(c in case()) {
        for (precision, out) in [("f32", eval::<f32>(&c)), ("f64", eval::<f64>(&c))] {
            if let Err(e) = all_finite_non_negative(&out) {
                return Err(TestCaseError::fail(format!("{precision}: {e}")));
            }
        }
    }
}

/// Valid but extreme numbers: lights at or next to the point and very far from it,
/// attenuation factors from tiny to huge (each a valid scene value: finite, >= 0, not all
/// zero), bright lights.
fn extreme_case(all: bool) -> impl Strategy<Value = Case> {
    // `all`: the whole valid range. Otherwise attenuation factors of 0 or >= 1e-20 and
    // lights at 0 or 1e-6 to 1e12 from the point: then `1/kc` and `kc + kl d + kq d^2`
    // (if not 0) are normal f32 numbers, and |P - light| fits f32.
    let mut factors = vec![0.0, 1e-20, 1e-7, 1.0, 1e7, 1e20, 1e38, 1e300];
    let mut distances = vec![0.0, 1e-6, 1e-3, 1e6, 1e12];
    if all {
        factors.extend([1e-300, 1e-45, 1e-40, 1e-30]);
        distances.extend([1e-30, 1e-12, 1e19, 1e20, 1e30]);
    }
    let factor = move || {
        prop_oneof![
            3 => prop::sample::select(factors.clone()),
            1 => 0.0..10.0f64,
        ]
    };
    let distance = prop_oneof![
        3 => prop::sample::select(distances),
        1 => 0.0..2.0f64,
    ];
    (
        case(),
        prop::collection::vec(
            (
                distance,
                [factor(), factor(), factor()],
                prop_oneof![Just(1.0), Just(1e3), Just(1e20)],
            ),
            8,
        ),
    )
        .prop_map(|(mut c, extremes)| {
            for (l, (distance, mut att, brightness)) in c.lights.iter_mut().zip(extremes) {
                if att == [0.0; 3] {
                    att[0] = 1e-30;
                }
                if let LightType::Point {
                    position,
                    attenuation,
                }
                | LightType::Spot {
                    position,
                    attenuation,
                    ..
                } = &mut l.kind
                {
                    let to = DVec3::from(*position) - c.p;
                    let dir = if to.length() > 0.0 {
                        to.normalize()
                    } else {
                        DVec3::Z
                    };
                    // Rounded to f32 like every input: a distance of 1e-30 may become 0.
                    *position = r32v(c.p + dir * distance).to_array();
                    *attenuation = r32a(att);
                }
                for col in [&mut l.ambient, &mut l.diffuse, &mut l.specular] {
                    *col = col.map(|x| r32(x * brightness));
                }
            }
            c
        })
}

fn describe_lights(c: &Case) -> Vec<String> {
    c.lights
        .iter()
        .map(|l| {
            let d = match l.kind {
                LightType::Directional { .. } => f64::INFINITY,
                LightType::Point { position, .. } | LightType::Spot { position, .. } => {
                    (DVec3::from(position) - c.p).length()
                }
            };
            format!(
                "{:?} (d = {d:e}) ambient = {:?} diffuse = {:?} specular = {:?}",
                l.kind, l.ambient, l.diffuse, l.specular
            )
        })
        .collect()
}

/// Extreme but valid inputs: never NaN in either precision, and finite wherever the
/// answer itself (the f64 evaluation of the same inputs) is well inside f32's range.
fn check_extreme(c: &Case) -> Result<(), TestCaseError> {
    let (r32, r64) = (eval::<f32>(c), eval::<f64>(c));
    let fail = |what: String| {
        TestCaseError::fail(format!(
            "{what}\n  point {:?} normal {:?}\n  lights: {:#?}",
            c.p,
            c.n,
            describe_lights(c)
        ))
    };
    for (precision, out) in [("f32", &r32), ("f64", &r64)] {
        for (k, v) in out.iter().enumerate() {
            if v.iter().any(|x| x.is_nan() || *x < 0.0) {
                return Err(fail(format!("{precision}: {} = {v:?}", NAMES[k])));
            }
        }
    }
    let moderate = r64.iter().flatten().all(|x| x.abs() < 1e30);
    if moderate {
        for (precision, out) in [("f32", &r32), ("f64", &r64)] {
            if let Err(e) = all_finite_non_negative(out) {
                return Err(fail(format!(
                    "{precision}: {e} where the f64 answer is {:?}",
                    r64
                )));
            }
        }
    }
    Ok(())
}

/// The whole valid range: lights up to 1e30 away, attenuation factors down to 1e-300.
#[test]
fn extreme_valid_inputs_never_give_nan() {
    let mut runner = TestRunner::new(config(3000));
    if let Err(e) = runner.run(&extreme_case(true), |c| check_extreme(&c)) {
        panic!("{e}");
    }
}

/// Lights at 0 or 1e-6 to 1e12 away, attenuation factors of 0 or from 1e-20 to 1e300, light
/// colours up to 1e20: what raylit handles today.
#[test]
fn extreme_valid_inputs_within_f32_range_never_give_nan() {
    let mut runner = TestRunner::new(config(3000));
    if let Err(e) = runner.run(&extreme_case(false), |c| check_extreme(&c)) {
        panic!("{e}");
    }
}

// ---------------------------------------------------------------------------------------
// Linear in the light colours
// ---------------------------------------------------------------------------------------

fn scaled_lights(c: &Case, k: f64) -> Case {
    let mut s = c.clone();
    for l in &mut s.lights {
        for col in [&mut l.ambient, &mut l.diffuse, &mut l.specular] {
            *col = col.map(|x| x * k);
        }
    }
    s
}

/// `a` is `k b` within `ulps` roundings of the magnitudes involved, per channel.
fn check_scaled(
    a: &[f64; 3],
    b: &[f64; 3],
    k: f64,
    (eps, tiny): (f64, f64),
    what: &str,
) -> Result<(), String> {
    for i in 0..3 {
        // Relative to the magnitudes, and absolute below the normal range of the float
        // (a spot's t^128 can be subnormal).
        let tol = eps * (a[i].abs() + (k * b[i]).abs()) + tiny;
        if (a[i] - k * b[i]).abs() > tol {
            return Err(format!(
                "{what}[{i}]: {} after scaling by {k}, {} times {k} = {} before (tolerance {tol:e})",
                a[i],
                b[i],
                k * b[i]
            ));
        }
    }
    Ok(())
}

fn linear<R: Real>(c: &Case, k: f64) -> Result<(), String> {
    let (one, scaled) = (eval::<R>(c), eval::<R>(&scaled_lights(c, k)));
    // The global ambient term a_cm a_cs does not scale: take it out (in R, as the kernel
    // computes it, so that it cancels exactly).
    let global: [f64; 3] = (R::V3::of(c.ambient) * R::V3::of(c.global_ambient))
        .to_array()
        .map(R::wide);
    let from_lights = |x: &Comps| [0, 1, 2].map(|i| x[1][i] - global[i]);
    // Sums of up to 8 lights of 3 products each, then one subtraction: a few dozen
    // roundings at most, relative to the magnitudes.
    let eps = 64.0 * R::epsilon().wide();
    let tiny = 64.0 * R::min_positive_value().wide();
    let (tot_one, tot_scaled) = (
        [0, 1, 2].map(|i| one[1][i]),
        [0, 1, 2].map(|i| scaled[1][i]),
    );
    // The ambient tolerance is relative to the whole ambient sums (the global term adds
    // rounding to both).
    for i in 0..3 {
        let a = from_lights(&scaled)[i];
        let b = from_lights(&one)[i];
        let tol = eps * (tot_scaled[i].abs() + (k * tot_one[i]).abs()) + tiny;
        if (a - k * b).abs() > tol {
            return Err(format!(
                "ambient from lights[{i}]: {a} after scaling by {k}, {b} times {k} before"
            ));
        }
    }
    check_scaled(&scaled[2], &one[2], k, (eps, tiny), "diffuse")?;
    check_scaled(&scaled[3], &one[3], k, (eps, tiny), "specular")?;
    if scaled[0] != one[0] {
        return Err("emission changed with the light colours".into());
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1500))]

    #[test]
    fn linear_in_light_colours(
        c in case(),
        k in prop_oneof![Just(0.0), Just(0.5), Just(2.0), Just(8.0), 0.0..10.0f64],
    ) {
        // The scaled colours are rounded to f32 by the f32 path: one more rounding,
        // well within the tolerance.
        let k = r32(k);
        linear::<f64>(&c, k).map_err(|e| TestCaseError::fail(format!("f64: {e}")))?;
        linear::<f32>(&c, k).map_err(|e| TestCaseError::fail(format!("f32: {e}")))?;
    }

    #[test]
    fn powers_of_two_scale_exactly(c in case(), e in -4i32..=4) {
        // Multiplying every light colour by 2^e multiplies every light term by exactly 2^e
        // (no overflow or underflow at these magnitudes).
        let k = 2f64.powi(e);
        for (precision, one, scaled, tiny) in [
            ("f32", eval::<f32>(&c), eval::<f32>(&scaled_lights(&c, k)), f32::MIN_POSITIVE as f64),
            ("f64", eval::<f64>(&c), eval::<f64>(&scaled_lights(&c, k)), f64::MIN_POSITIVE),
        ] {
            for comp in [2, 3] {
                for i in 0..3 {
                    let want = one[comp][i] * k;
                    // Exact, except where a term is subnormal (t^128 of a spot can be).
                    prop_assert!(
                        scaled[comp][i] == want || (scaled[comp][i] - want).abs() < 64.0 * tiny,
                        "{}: {}[{}] scaled by {}: {} against {}",
                        precision, NAMES[comp], i, k, scaled[comp][i], want
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Rigid motion
// ---------------------------------------------------------------------------------------

/// The case moved by `x -> q x + t` (directions by `q`), exactly in f64.
fn moved(c: &Case, q: DQuat, t: DVec3) -> Case {
    let point = |p: DVec3| q * p + t;
    // Not renormalised: the inputs keep their (f32-rounded) lengths.
    let dir = |d: DVec3| q * d;
    let mut m = c.clone();
    m.p = point(c.p);
    m.n = dir(c.n);
    m.eye = c.eye.map(point);
    m.v = dir(c.v);
    for l in &mut m.lights {
        if let Some(p) = position_mut(l) {
            *p = point(DVec3::from(*p)).to_array();
        }
        if let Some(d) = direction_mut(l) {
            *d = dir(DVec3::from(*d)).to_array();
        }
    }
    m
}

fn rounded(c: &Case) -> Case {
    let mut m = c.clone();
    m.p = r32v(c.p);
    m.n = r32v(c.n);
    m.eye = c.eye.map(r32v);
    m.v = r32v(c.v);
    for l in &mut m.lights {
        if let Some(p) = position_mut(l) {
            *p = r32a(*p);
        }
        if let Some(d) = direction_mut(l) {
            *d = r32a(*d);
        }
    }
    m
}

fn compare(a: &Comps, b: &Comps, tol: impl Fn(f64) -> f64, what: &str) -> Result<(), String> {
    for k in 0..4 {
        for i in 0..3 {
            let t = tol(b[k][i]);
            if (a[k][i] - b[k][i]).abs() > t || a[k][i].is_nan() {
                return Err(format!(
                    "{what}: {}[{i}] = {} against {} (difference {:e}, tolerance {t:e})",
                    NAMES[k],
                    a[k][i],
                    b[k][i],
                    (a[k][i] - b[k][i]).abs()
                ));
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1500))]

    #[test]
    fn invariant_under_rigid_motion(
        c in case(),
        axis in unit_vector(),
        angle in -std::f64::consts::PI..std::f64::consts::PI,
        t in prop::array::uniform3(-4.0..4.0f64),
    ) {
        // Away from the thresholds (with a margin for the rounding of the moved inputs).
        prop_assume!(!hard(&c, 1e-4));
        let q = DQuat::from_axis_angle(axis, angle);
        let m = moved(&c, q, DVec3::from(t));
        let n = effective_n(&c);
        // f64: the moved case exactly, up to the rounding of the motion itself.
        compare(
            &eval::<f64>(&m),
            &eval::<f64>(&c),
            |v| 1e-9 * v.abs().max(1.0) * (n / 32.0).max(1.0),
            "f64",
        )
        .map_err(TestCaseError::fail)?;
        // f32: the moved case rounded to f32 (so the inputs differ by a rounding too):
        // within twice `docs/lighting.md`'s tolerance of the f64 result.
        compare(
            &eval::<f32>(&rounded(&m)),
            &eval::<f64>(&c),
            |v| 2.0 * tolerance(v, n),
            "f32",
        )
        .map_err(TestCaseError::fail)?;
    }
}

// ---------------------------------------------------------------------------------------
// f32 against f64
// ---------------------------------------------------------------------------------------

/// Also prints the worst error as a fraction of the tolerance (`--nocapture`).
#[test]
fn f32_is_within_tolerance_of_f64() {
    let worst = RefCell::new((0.0f64, String::new()));
    let mut runner = TestRunner::new(config(3000));
    let result = runner.run(&case(), |c| {
        prop_assume!(!hard(&c, 1e-4));
        let n = effective_n(&c);
        let (a, b) = (eval::<f32>(&c), eval::<f64>(&c));
        compare(&a, &b, |v| tolerance(v, n), "f32 vs f64").map_err(TestCaseError::fail)?;
        for k in 0..4 {
            for i in 0..3 {
                let ratio = (a[k][i] - b[k][i]).abs() / tolerance(b[k][i], n);
                if ratio > worst.borrow().0 {
                    let what = format!(
                        "{}[{i}] = {} (f64 {}), shininess {}, n with spot exponents {n}",
                        NAMES[k], a[k][i], b[k][i], c.shininess
                    );
                    *worst.borrow_mut() = (ratio, what);
                }
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (ratio, what) = worst.into_inner();
    println!("f32 against f64: worst error {ratio:.3} of the tolerance, at {what}");
}

// ---------------------------------------------------------------------------------------
// raylit shade: the normal's length does not matter
// ---------------------------------------------------------------------------------------

const SHADE_SCENE: &str = r#"
[image]
width = 64
height = 48

[camera]
position = [0.5, 1.0, 8.0]
look_at = [0, 0, 0]

[shading]
model = "MODEL"
local_viewer = LOCAL
ambient = [0.1, 0.15, 0.2]

[[light]]
type = "point"
position = [2, 3, 4]
ambient = [0.1, 0.1, 0.1]
attenuation = [1, 0.05, 0.01]

[[light]]
type = "spot"
position = [-3, 2, 3]
direction = [1, -0.6, -1]
cutoff = 40
exponent = 7
diffuse = [0.6, 0.5, 0.4]

[[light]]
type = "directional"
direction = [-0.3, -1, -0.4]
diffuse = [0.3, 0.3, 0.35]
specular = [0.5, 0.5, 0.5]

[[material]]
name = "m"
ambient = [0.3, 0.2, 0.1]
diffuse = [0.7, 0.5, 0.3]
specular = [0.9, 0.8, 0.7]
emission = [0.01, 0.02, 0.03]
shininess = SHININESS
"#;

#[test]
fn shade_query_ignores_the_normal_length() {
    let dir = tempfile::tempdir().unwrap();
    let strategy = (
        prop::collection::vec(
            (
                prop::array::uniform3(-3.0..3.0f64),
                prop::array::uniform3(-1.0..1.0f64),
            ),
            100,
        ),
        any::<bool>(),
        any::<bool>(),
        prop_oneof![
            Just(0.0),
            Just(1.0),
            Just(128.0),
            Just(10_000.0),
            0.0..200.0f64
        ],
    );
    let mut runner = TestRunner::new(config(6));
    let result = runner.run(&strategy, |(points, phong, local, shininess)| {
        let text = SHADE_SCENE
            .replace("MODEL", if phong { "phong" } else { "blinn" })
            .replace("LOCAL", if local { "true" } else { "false" })
            .replace("SHININESS", &format!("{shininess:?}"));
        let path = dir.path().join("shade.toml");
        std::fs::write(&path, text).unwrap();
        let mut input = String::new();
        for (p, n) in &points {
            let n = if DVec3::from(*n).length() < 1e-3 {
                [0.0, 0.0, 1.0]
            } else {
                *n
            };
            let long = n.map(|x| x * 7.3);
            for normal in [n, long] {
                input += &serde_json::json!({"position": p, "normal": normal, "material": "m"})
                    .to_string();
                input.push('\n');
            }
        }
        for precision in ["f32", "f64"] {
            let out = shade_lines(&path, precision, &input);
            prop_assert_eq!(out.len(), 2 * points.len());
            for (k, pair) in out.chunks(2).enumerate() {
                prop_assert!(!pair[0].contains("error"), "{}", pair[0]);
                if precision == "f32" {
                    prop_assert_eq!(
                        &pair[0],
                        &pair[1],
                        "{}: point {:?}, normal {:?} and 7.3 times it",
                        precision,
                        points[k].0,
                        points[k].1
                    );
                } else {
                    // In f64 the two normalised normals may differ in the last bit (7.3 n
                    // is rounded before it is normalised): compare the numbers within a
                    // few f64 roundings.
                    same_numbers(&pair[0], &pair[1], 1e-13).map_err(TestCaseError::fail)?;
                }
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

/// Two JSON answers hold the same numbers within `rel` (relative to max(1, |x|)).
fn same_numbers(a: &str, b: &str, rel: f64) -> Result<(), String> {
    let (va, vb): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(a).unwrap(),
        serde_json::from_str(b).unwrap(),
    );
    for key in ["color", "emission", "ambient", "diffuse", "specular"] {
        let (xa, xb) = (va[key].as_array().unwrap(), vb[key].as_array().unwrap());
        for (x, y) in xa.iter().zip(xb) {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (x - y).abs() > rel * x.abs().max(1.0) {
                return Err(format!("{key}: {a} against {b}"));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Scene values never panic
// ---------------------------------------------------------------------------------------

/// The shape of a key's value in a valid scene.
#[derive(Clone, Copy, Debug)]
enum Shape {
    Int,
    Num,
    Vec(usize),
    Text(&'static [&'static str]),
    Bool,
}

/// Every key of a scene file, with a valid value: `(table, key, shape, value)`.
const KEYS: &[(&str, &str, Shape, &str)] = &[
    ("image", "width", Shape::Int, "16"),
    ("image", "height", Shape::Int, "12"),
    ("image", "samples", Shape::Int, "1"),
    ("image", "background", Shape::Vec(4), "[0, 0, 0, 0]"),
    ("output", "exposure", Shape::Num, "0.0"),
    (
        "output",
        "tonemap",
        Shape::Text(&["clamp", "reinhard", "aces"]),
        "\"clamp\"",
    ),
    (
        "camera",
        "type",
        Shape::Text(&["perspective", "orthographic"]),
        "\"perspective\"",
    ),
    ("camera", "position", Shape::Vec(3), "[0, 0, 5]"),
    ("camera", "look_at", Shape::Vec(3), "[0, 0, 0]"),
    ("camera", "up", Shape::Vec(3), "[0, 1, 0]"),
    ("camera", "fov", Shape::Num, "45"),
    (
        "shading",
        "mode",
        Shape::Text(&[
            "lit",
            "unlit",
            "depth",
            "normals",
            "components",
            "wireframe",
            "primid",
        ]),
        "\"lit\"",
    ),
    (
        "shading",
        "model",
        Shape::Text(&["phong", "blinn"]),
        "\"phong\"",
    ),
    ("shading", "ambient", Shape::Vec(4), "[0.2, 0.2, 0.2, 1]"),
    ("shading", "local_viewer", Shape::Bool, "true"),
    ("shading", "two_sided", Shape::Bool, "false"),
    ("light", "type", Shape::Text(&["spot"]), "\"spot\""),
    ("light", "position", Shape::Vec(3), "[2, 4, 3]"),
    ("light", "direction", Shape::Vec(3), "[-2, -4, -3]"),
    ("light", "ambient", Shape::Vec(3), "[0.1, 0.1, 0.1]"),
    ("light", "diffuse", Shape::Vec(3), "[1, 1, 1]"),
    ("light", "specular", Shape::Vec(3), "[1, 1, 1]"),
    ("light", "attenuation", Shape::Vec(3), "[1, 0.1, 0.01]"),
    ("light", "cutoff", Shape::Num, "30"),
    ("light", "exponent", Shape::Num, "2"),
    ("material", "name", Shape::Text(&["m"]), "\"m\""),
    ("material", "ambient", Shape::Vec(3), "[0.2, 0.2, 0.2]"),
    ("material", "diffuse", Shape::Vec(4), "[0.8, 0.5, 0.2, 1]"),
    ("material", "specular", Shape::Vec(3), "[0.5, 0.5, 0.5]"),
    ("material", "emission", Shape::Vec(3), "[0, 0, 0]"),
    ("material", "shininess", Shape::Num, "20"),
    ("mesh", "file", Shape::Text(&["tri.obj"]), "\"tri.obj\""),
    ("mesh", "material", Shape::Text(&["m"]), "\"m\""),
    (
        "mesh",
        "normals",
        Shape::Text(&["auto", "smooth", "flat"]),
        "\"auto\"",
    ),
    ("mesh", "translate", Shape::Vec(3), "[0, 0, 0]"),
    ("mesh", "rotate", Shape::Vec(3), "[10, 20, 30]"),
    ("mesh", "scale", Shape::Vec(3), "[1, 1, 1]"),
    ("sphere", "center", Shape::Vec(3), "[0.5, 0, 0]"),
    ("sphere", "radius", Shape::Num, "0.5"),
    ("sphere", "material", Shape::Text(&["m"]), "\"m\""),
    (
        "depth_cue",
        "mode",
        Shape::Text(&["linear", "exp", "exp2"]),
        "\"linear\"",
    ),
    ("depth_cue", "start", Shape::Num, "1"),
    ("depth_cue", "end", Shape::Num, "10"),
    ("depth_cue", "color", Shape::Vec(3), "[0, 0, 0]"),
    ("depth_shading", "axis", Shape::Vec(3), "[0, 1, 0]"),
    ("depth_shading", "range", Shape::Vec(2), "[1, 10]"),
];

const ARRAY_TABLES: [&str; 4] = ["light", "material", "mesh", "sphere"];

/// A number as TOML writes it: negative, zero, nan and inf included, and with `extreme`
/// tiny and huge ones (beyond f32's range, up to f64's limits).
fn toml_number(extreme: bool) -> BoxedStrategy<String> {
    let mut special = vec![
        "0", "-0.0", "0.0", "1", "-1", "0.5", "-0.5", "90", "90.5", "180", "1e6", "-1e6", "1e-6",
        "nan", "+nan", "-nan", "inf", "+inf", "-inf", "32768", "32769", "4096", "4097",
    ];
    if extreme {
        special.extend([
            "1e308",
            "-1e308",
            "1.7976931348623157e308",
            "1e-320",
            "5e-324",
            "-5e-324",
            "1e-45",
            "1e38",
            "3.5e38",
            "1e30",
            "-1e30",
            "1e-30",
            "9223372036854775807",
            "-9223372036854775808",
        ]);
    }
    let special = prop::sample::select(special).prop_map(str::to_string);
    if !extreme {
        return prop_oneof![
            4 => special,
            3 => (-1e3..1e3f64).prop_map(|x| format!("{x:?}")),
        ]
        .boxed();
    }
    prop_oneof![
        4 => special,
        2 => (-1e3..1e3f64).prop_map(|x| format!("{x:?}")),
        1 => any::<f64>().prop_map(|x| {
            if x.is_nan() {
                "nan".to_string()
            } else if x.is_infinite() {
                if x > 0.0 { "inf".into() } else { "-inf".into() }
            } else {
                format!("{x:?}")
            }
        }),
        1 => any::<i64>().prop_map(|x| x.to_string()),
    ]
    .boxed()
}

fn toml_value(shape: Shape, extreme: bool) -> BoxedStrategy<String> {
    let array = move |len: std::ops::RangeInclusive<usize>| {
        prop::collection::vec(toml_number(extreme), len).prop_map(|v| format!("[{}]", v.join(", ")))
    };
    let matched: BoxedStrategy<String> = match shape {
        Shape::Int => {
            let mut ints = vec!["0", "1", "-1", "2", "7", "32768", "32769", "4096", "4097"];
            if extreme {
                ints.extend(["9223372036854775807", "-9223372036854775808"]);
            }
            prop_oneof![
                3 => prop::sample::select(ints).prop_map(str::to_string),
                1 => toml_number(extreme),
            ]
            .boxed()
        }
        Shape::Num => toml_number(extreme),
        Shape::Vec(n) => prop_oneof![4 => array(n..=n), 1 => array(0..=5)].boxed(),
        Shape::Text(options) => prop::sample::select(options.to_vec())
            .prop_map(|s| format!("{s:?}"))
            .boxed(),
        Shape::Bool => any::<bool>().prop_map(|b| b.to_string()).boxed(),
    };
    prop_oneof![
        6 => matched,
        1 => toml_number(extreme),
        1 => array(0..=5),
        1 => Just("\"x\"".to_string()),
        1 => Just("true".to_string()),
        1 => Just("{}".to_string()),
    ]
    .boxed()
}

/// A scene text: every key of [`KEYS`] with its valid value, some of them replaced by
/// random values (mostly numbers of the right shape) and some left out; one light of a
/// random type.
fn scene_text(extreme: bool) -> impl Strategy<Value = String> {
    let edits = prop::collection::vec(
        (0..KEYS.len()).prop_flat_map(move |k| (Just(k), toml_value(KEYS[k].2, extreme), 0..8u8)),
        1..8,
    );
    (
        edits,
        prop::sample::select(vec!["directional", "point", "spot"]),
        any::<bool>(),
    )
        .prop_map(|(edits, light_type, cue)| {
            let mut values: Vec<Option<String>> =
                KEYS.iter().map(|k| Some(k.3.to_string())).collect();
            let mut edited = vec![false; KEYS.len()];
            for (k, value, action) in edits {
                // Mostly replaced; now and then left out.
                values[k] = (action != 0).then_some(value);
                edited[k] = true;
            }
            // Keys that do not apply to the light's type are left out, unless edited.
            let inapplicable: &[&str] = match light_type {
                "directional" => &["position", "attenuation", "cutoff", "exponent"],
                "point" => &["direction", "cutoff", "exponent"],
                _ => &[],
            };
            let mut text = String::new();
            let mut table = "";
            for (i, (t, key, _, _)) in KEYS.iter().enumerate() {
                if *t == "depth_cue" && !cue {
                    continue;
                }
                if *t != table {
                    table = t;
                    if ARRAY_TABLES.contains(t) {
                        text += &format!("\n[[{t}]]\n");
                    } else {
                        text += &format!("\n[{t}]\n");
                    }
                }
                if *t == "light" && inapplicable.contains(key) && !edited[i] {
                    continue;
                }
                let mut value = values[i].clone();
                if (*t, *key) == ("light", "type") && !edited[i] {
                    value = Some(format!("\"{light_type}\""));
                }
                if let Some(v) = value {
                    text += &format!("{key} = {v}\n");
                }
            }
            text
        })
}

const TRIANGLE_OBJ: &str =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 4//1 2//1\n";

/// Loads `cases` random scene texts; renders those that load (8x6 pixels, both
/// precisions). With `finite`, every pixel must be finite.
fn random_scenes(extreme: bool, finite: bool, cases: u32) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tri.obj"), TRIANGLE_OBJ).unwrap();
    let path = dir.path().join("scene.toml");
    let mut runner = TestRunner::new(config(cases));
    let (ok, err) = (Cell::new(0), Cell::new(0));
    let result = runner.run(&scene_text(extreme), |text| {
        // Ok or Err, never a panic (a panic fails the case).
        let Ok(mut scene) = Scene::from_str(&text, &path, &[]) else {
            err.set(err.get() + 1);
            return Ok(());
        };
        ok.set(ok.get() + 1);
        scene.image.width = scene.image.width.min(8);
        scene.image.height = scene.image.height.min(6);
        scene.image.samples = scene.image.samples.min(2);
        for precision in [Precision::F32, Precision::F64] {
            let film = Renderer::new(&scene, None, precision).render(&|_| {});
            if finite {
                for (i, c) in film.color.iter().enumerate() {
                    prop_assert!(
                        c.iter().all(|x| x.is_finite()),
                        "{:?}: pixel {} is {:?} in\n{}",
                        precision,
                        i,
                        c,
                        text
                    );
                }
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (ok, err) = (ok.get(), err.get());
    println!(
        "random scene texts (extreme numbers: {extreme}): {ok} loaded and rendered, {err} refused"
    );
    assert!(
        ok * 20 > cases,
        "too few random scenes were valid ({ok}) to test the renderer"
    );
}

/// Scene texts with random numbers (negative, zero, huge, tiny, nan, inf) in random keys:
/// `Scene::from_str` returns Ok or Err and never panics, nor does rendering what it accepts.
#[test]
fn random_scene_values_never_panic() {
    random_scenes(true, false, 1500);
}

/// Numbers within f32's range (|x| <= 1e6, nan and inf refused by validation): every
/// pixel of what loads is finite.
#[test]
fn random_moderate_scene_values_render_finite_pixels() {
    random_scenes(false, true, 1000);
}

/// Numbers up to f64's limits: every pixel of what loads is finite. (Scene validation
/// refuses colours, coordinates and attenuation beyond f32's reach, which would give inf
/// or NaN pixels.)
#[test]
fn random_scene_values_render_finite_pixels() {
    random_scenes(true, true, 1500);
}
