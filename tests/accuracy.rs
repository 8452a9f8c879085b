//! Accuracy: the hard cases with the answers of `docs/lighting.md`,
//! watertight intersection of a closed mesh from 200 random views, and the same scene
//! rendered far from the origin (up to 1e6) and scaled down by 1e-4 against the f64
//! reference. `cargo test --release --test accuracy -- --nocapture` prints the measured
//! errors (the table of docs/accuracy.md).

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use common::shade_lines;
use glam::{DVec3, Vec3A};
use raylit::camera::Camera;
use raylit::geometry::BvhPreset;
use raylit::real::{Real, Vector};
use raylit::scene::{LightDesc, LightType};
use raylit::shade::{
    shade, Components, Emitter, Light, LightModel, Material, SpecularModel, Viewer,
};
use raylit::{Film, Precision, Renderer, Scene};

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

const A_CM: [f64; 3] = [0.2, 0.3, 0.4];
const D_CM: [f64; 3] = [0.5, 0.6, 0.7];
const S_CM: [f64; 3] = [0.8, 0.9, 1.0];
const A_CL: [f64; 3] = [0.25, 0.25, 0.25];
const D_CL: [f64; 3] = [1.0, 0.9, 0.8];
const S_CL: [f64; 3] = [0.7, 0.8, 0.9];
const A_CS: [f64; 3] = [0.1, 0.2, 0.3];

fn material<R: Real>(shininess: f64) -> Material<R> {
    Material {
        emission: R::V3::of([0.0; 3]),
        ambient: R::V3::of(A_CM),
        diffuse: R::V3::of(D_CM),
        alpha: R::one(),
        specular: R::V3::of(S_CM),
        shininess: R::of(shininess),
    }
}

fn light<R: Real>(emitter: Emitter<R>, attenuation: [f64; 3]) -> Light<R> {
    Light {
        emitter,
        ambient: R::V3::of(A_CL),
        diffuse: R::V3::of(D_CL),
        specular: R::V3::of(S_CL),
        attenuation: attenuation.map(R::of),
    }
}

fn directional<R: Real>(to_light: R::V3) -> Light<R> {
    light(Emitter::Directional { to_light }, [1.0, 0.0, 0.0])
}

fn model<R: Real>(viewer: Viewer<R>, specular_model: SpecularModel) -> LightModel<R> {
    LightModel {
        ambient: R::V3::of(A_CS),
        viewer,
        specular_model,
    }
}

fn v<R: Real>(a: [f64; 3]) -> R::V3 {
    R::V3::of(a)
}

/// A vector of precision `R`, widened to f64 (exactly).
fn w<R: Real>(x: R::V3) -> DVec3 {
    DVec3::from(x.to_array().map(R::wide))
}

fn mul(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    a.map(|x| x * k)
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn is_f32<R: Real>() -> bool {
    R::epsilon().wide() > 1e-10
}

/// `docs/lighting.md`'s tolerance in f32; a few f64 roundings in f64.
fn tol<R: Real>(value: f64, n: f64) -> f64 {
    let base = if is_f32::<R>() { 1e-5 } else { 1e-12 };
    base * value.abs().max(1.0) * (n / 32.0).max(1.0)
}

#[track_caller]
fn assert_close<R: Real>(got: R::V3, want: [f64; 3], n: f64, what: &str) {
    let got = got.to_array().map(R::wide);
    for i in 0..3 {
        let t = tol::<R>(want[i], n);
        assert!(
            (got[i] - want[i]).abs() <= t,
            "{} {what}[{i}]: got {}, expected {} (tolerance {t:e})",
            std::any::type_name::<R>(),
            got[i],
            want[i]
        );
    }
}

#[track_caller]
fn assert_zero<R: Real>(got: R::V3, what: &str) {
    let got = got.to_array().map(R::wide);
    assert_eq!(got, [0.0; 3], "{} {what}", std::any::type_name::<R>());
}

/// The global ambient term plus `k` times the light's ambient, `a_cm (a_cs + k a_cl)`.
fn ambient_with(k: f64) -> [f64; 3] {
    add(mul(A_CM, A_CS), scale(mul(A_CM, A_CL), k))
}

fn both(f: fn(SpecularModel)) {
    f(SpecularModel::Phong);
    f(SpecularModel::Blinn);
}

/// The specular base in f64 from the given (already rounded) vectors: `V.R` or `N.H`.
fn base(n: DVec3, l: DVec3, v: DVec3, m: SpecularModel) -> f64 {
    match m {
        SpecularModel::Phong => v.dot(n * (2.0 * n.dot(l)) - l),
        SpecularModel::Blinn => {
            let h = l + v;
            if h.length() > 0.0 {
                n.dot(h / h.length())
            } else {
                0.0
            }
        }
    }
}

fn raylit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_raylit"))
}

fn output(cmd: &mut Command) -> Output {
    cmd.output().expect("could not start raylit")
}

/// `raylit shade SCENE --precision P` with `lines` on stdin: one JSON value per line.
fn shade_query(scene: &Path, precision: &str, lines: &[String]) -> Vec<serde_json::Value> {
    let mut input = lines.join("\n");
    input.push('\n');
    let text = shade_lines(scene, precision, &input);
    let values: Vec<serde_json::Value> = text
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(values.len(), lines.len(), "one answer per line:\n{text:?}");
    values
}

fn query(position: [f64; 3], normal: [f64; 3], material: &str) -> String {
    serde_json::json!({"position": position, "normal": normal, "material": material}).to_string()
}

/// A numeric array of an answer; `None` for a non-number (`null` is how NaN comes out).
fn numbers(answer: &serde_json::Value, key: &str) -> Vec<Option<f64>> {
    answer[key]
        .as_array()
        .unwrap_or_else(|| panic!("no {key} in {answer}"))
        .iter()
        .map(serde_json::Value::as_f64)
        .collect()
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

// ---------------------------------------------------------------------------------------
// (a) Hard cases: the kernel
// ---------------------------------------------------------------------------------------

/// Grazing light, `N.L = +1e-7, -1e-7, 0`: diffuse `N.L d_cm d_cl` (0 unless positive),
/// specular only where `N.L > 0` (f = 1), even with shininess 0.
fn grazing<R: Real>(m: SpecularModel) {
    let n = v::<R>([0.0, 0.0, 1.0]);
    let viewer = v::<R>(DVec3::new(0.3, -0.2, 1.0).normalize().to_array());
    for z in [1e-7, -1e-7, 0.0] {
        let l = v::<R>([(1.0f64 - z * z).sqrt(), 0.0, z]);
        let nl = w::<R>(n).dot(w::<R>(l));
        assert_eq!(nl, R::of(z).wide(), "N.L is exactly the z of L");
        for shininess in [0.0, 1.0, 10.0, 10_000.0] {
            let c = shade(
                v::<R>([0.0; 3]),
                n,
                &material::<R>(shininess),
                &[directional::<R>(l)],
                &model::<R>(Viewer::Infinite(viewer), m),
            );
            let what = format!("N.L = {z:e}, n = {shininess}, {m:?}");
            assert_close::<R>(
                c.ambient,
                ambient_with(1.0),
                0.0,
                &format!("ambient, {what}"),
            );
            if nl > 0.0 {
                let b = base(w::<R>(n), w::<R>(l), w::<R>(viewer), m);
                let spec = b.clamp(0.0, 1.0).powf(shininess);
                assert_close::<R>(c.diffuse, scale(mul(D_CM, D_CL), nl), 0.0, &what);
                assert_close::<R>(c.specular, scale(mul(S_CM, S_CL), spec), shininess, &what);
                if shininess == 0.0 {
                    // 0^0 and x^0 are 1: the whole highlight, however grazing.
                    assert_close::<R>(c.specular, mul(S_CM, S_CL), 0.0, &what);
                }
            } else {
                assert_zero::<R>(c.diffuse, &format!("diffuse, {what}"));
                assert_zero::<R>(c.specular, &format!("specular, {what}"));
            }
        }
    }
}

#[test]
fn grazing_light() {
    both(grazing::<f32>);
    both(grazing::<f64>);
}

/// Shininess 0, 1, 128 and 10 000 at a `V.R` or `N.H` that makes each visible.
fn shininess<R: Real>(m: SpecularModel) {
    for (n, target) in [
        (0.0, 0.5f64),
        (1.0, 0.8),
        (128.0, 0.995),
        (10_000.0, 0.9999),
    ] {
        let normal = DVec3::Z;
        let at = |angle: f64| DVec3::new(angle.sin(), 0.0, angle.cos());
        let (l, view) = match m {
            SpecularModel::Phong => {
                // L at +a, R at -a, V at -a + acos(target): V.R = target.
                let a = 0.6;
                (at(a), at(-a + target.acos()))
            }
            SpecularModel::Blinn => {
                // H halfway between L and V, at acos(target) from N.
                let h = target.acos();
                (at(h + 0.5), at(h - 0.5))
            }
        };
        let (n3, l3, v3) = (
            v::<R>(normal.to_array()),
            v::<R>(l.to_array()),
            v::<R>(view.to_array()),
        );
        let c = shade(
            v::<R>([0.0; 3]),
            n3,
            &material::<R>(n),
            &[directional::<R>(l3)],
            &model::<R>(Viewer::Infinite(v3), m),
        );
        // The answer for the rounded inputs, in f64.
        let b = base(w::<R>(n3), w::<R>(l3), w::<R>(v3), m);
        assert!(
            (b - target).abs() < 1e-6,
            "the case is set up at {target}: {b}"
        );
        let spec = b.clamp(0.0, 1.0).powf(n);
        assert!(
            spec > 0.3,
            "shininess {n}: the highlight is visible ({spec})"
        );
        let what = format!("shininess {n}, {m:?}");
        assert_close::<R>(c.specular, scale(mul(S_CM, S_CL), spec), n, &what);
        let nl = w::<R>(n3).dot(w::<R>(l3));
        assert_close::<R>(c.diffuse, scale(mul(D_CM, D_CL), nl), 0.0, &what);
    }
}

#[test]
fn shininess_0_1_128_10000() {
    both(shininess::<f32>);
    both(shininess::<f64>);
}

/// `N.H = 1` or `V.R = 1` exactly (N = L = V), and above 1 by rounding: the specular term
/// is `s_cm s_cl` and never more, even with shininess 10 000.
fn highlight_peak<R: Real>(m: SpecularModel) {
    let z = v::<R>([0.0, 0.0, 1.0]);
    for n in [0.0, 1.0, 128.0, 10_000.0] {
        let c = shade(
            v::<R>([0.0; 3]),
            z,
            &material::<R>(n),
            &[directional::<R>(z)],
            &model::<R>(Viewer::Infinite(z), m),
        );
        let peak = (v::<R>(S_CM) * v::<R>(S_CL)).to_array();
        assert_eq!(c.specular.to_array(), peak, "{m:?} n = {n}: exactly 1");
    }
    // Unit vectors (normalised in R) whose base comes out above 1.
    let mut found = 0;
    let mut seed = 1u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..20_000 {
        let raw = v::<R>([next(), next(), next()]);
        let u = raw * (R::one() / raw.length());
        // The kernel's arithmetic for L = V = N = u.
        let b = match m {
            SpecularModel::Phong => {
                let nl = u.dot(u);
                u.dot(u * (nl + nl) - u)
            }
            SpecularModel::Blinn => {
                let h = u + u;
                u.dot(h) / h.length()
            }
        };
        if b <= R::one() {
            continue;
        }
        found += 1;
        for n in [1.0, 128.0, 10_000.0] {
            let c = shade(
                v::<R>([0.0; 3]),
                u,
                &material::<R>(n),
                &[directional::<R>(u)],
                &model::<R>(Viewer::Infinite(u), m),
            );
            let peak = (v::<R>(S_CM) * v::<R>(S_CL)).to_array();
            let got = c.specular.to_array();
            for i in 0..3 {
                assert!(
                    got[i] <= peak[i],
                    "{m:?} base {b:?} > 1, n = {n}: specular {got:?} exceeds s_cm s_cl {peak:?}"
                );
            }
            assert_eq!(got, peak, "{m:?} base {b:?}: clamped to exactly 1");
        }
    }
    assert!(
        found >= 10,
        "{m:?}: found only {found} unit vectors with a base above 1"
    );
}

#[test]
fn highlight_exactly_one_and_above_one_by_rounding() {
    both(highlight_peak::<f32>);
    both(highlight_peak::<f64>);
}

/// `0^0 = 1`: shininess 0 gives the whole highlight wherever `N.L > 0`, also where `N.H` or
/// `V.R` is 0 or negative and where `L + V = 0`; any other shininess gives none there.
fn zero_to_the_zero<R: Real>(m: SpecularModel) {
    let a = std::f64::consts::FRAC_1_SQRT_2;
    let n = v::<R>([0.0, 0.0, 1.0]);
    let l = v::<R>([a, 0.0, a]);
    let views: Vec<(&str, [f64; 3])> = match m {
        // N.H = 0 exactly (L + V along x), and L + V = 0 (N.H taken as 0).
        SpecularModel::Blinn => vec![("N.H = 0", [a, 0.0, -a]), ("L + V = 0", [-a, 0.0, -a])],
        // V.R = 0 exactly (R = (-a, 0, a)), and V.R < 0.
        SpecularModel::Phong => vec![("V.R = 0", [a, 0.0, a]), ("V.R < 0", [a, 0.0, -a])],
    };
    for (what, view) in views {
        let view = v::<R>(view);
        let b = base(w::<R>(n), w::<R>(l), w::<R>(view), m);
        assert!(b <= 1e-7, "{what}: the base is {b}");
        for (shininess, want) in [(0.0, 1.0), (3.0, 0.0), (0.5, 0.0)] {
            let c = shade(
                v::<R>([0.0; 3]),
                n,
                &material::<R>(shininess),
                &[directional::<R>(l)],
                &model::<R>(Viewer::Infinite(view), m),
            );
            let expect = scale(mul(S_CM, S_CL), want);
            // b may be a rounding above 0 (1e-8): b^0.5 is then 1e-4, b^3 nothing.
            let slack = if shininess == 0.5 {
                b.max(0.0).sqrt()
            } else {
                0.0
            };
            let got = c.specular.to_array().map(R::wide);
            for i in 0..3 {
                assert!(
                    (got[i] - expect[i]).abs() <= tol::<R>(expect[i], 0.0) + slack,
                    "{m:?} {what}, n = {shininess}: specular {got:?}, expected {expect:?}"
                );
            }
        }
    }
}

#[test]
fn zero_to_the_zero_is_one() {
    both(zero_to_the_zero::<f32>);
    both(zero_to_the_zero::<f64>);
}

fn spot_desc(position: [f64; 3], direction: [f64; 3], cutoff: f64, exponent: f64) -> LightDesc {
    LightDesc {
        kind: LightType::Spot {
            position,
            attenuation: [1.0, 0.0, 0.0],
            direction,
            cutoff,
            exponent,
        },
        enabled: true,
        ambient: A_CL,
        diffuse: D_CL,
        specular: S_CL,
    }
}

/// The light of a scene with this one `[[light]]` table and the colours of [`spot_desc`], as
/// validation makes it.
fn validated_light(table: &str) -> LightDesc {
    let text = format!(
        "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[light]]\n{table}\n\
         ambient = {A_CL:?}\ndiffuse = {D_CL:?}\nspecular = {S_CL:?}\n"
    );
    let scene = Scene::from_str(&text, Path::new("light.toml"), &[]).unwrap();
    scene.lights[0]
}

/// Shades `p` (normal `n`) under one light with no specular, returning the components.
fn under<R: Real>(p: [f64; 3], n: [f64; 3], l: &Light<R>) -> Components<R> {
    let mut mat = material::<R>(1.0);
    mat.specular = v::<R>([0.0; 3]);
    shade(
        v::<R>(p),
        v::<R>(n),
        &mat,
        std::slice::from_ref(l),
        &model::<R>(
            Viewer::Infinite(v::<R>([0.0, 0.0, 1.0])),
            SpecularModel::Blinn,
        ),
    )
}

/// Lit with `spot` times the full light: ambient, and diffuse at `N.L = nl`.
#[track_caller]
fn assert_lit<R: Real>(c: &Components<R>, spot: f64, nl: f64, what: &str) {
    assert_close::<R>(
        c.ambient,
        ambient_with(spot),
        0.0,
        &format!("{what}: ambient"),
    );
    let d = scale(mul(D_CM, D_CL), spot * nl);
    assert_close::<R>(c.diffuse, d, 0.0, &format!("{what}: diffuse"));
}

#[track_caller]
fn assert_unlit<R: Real>(c: &Components<R>, what: &str) {
    assert_close::<R>(
        c.ambient,
        ambient_with(0.0),
        0.0,
        &format!("{what}: ambient"),
    );
    assert_zero::<R>(c.diffuse, &format!("{what}: diffuse"));
}

/// Spots: exactly at the cutoff (lit), cutoff 0 (only the axis), cutoff 90 (the half-space
/// in front of the apex, `t = 0` lit) and exponent 0 at `t = 0` (`0^0 = 1`).
fn spots<R: Real>() {
    // Cutoff 0: the axis itself is lit, anything off it is not.
    let l = spot_desc([0.0, 0.0, 2.0], [0.0, 0.0, -1.0], 0.0, 5.0).to_light::<R>();
    assert_lit::<R>(
        &under([0.0; 3], [0.0, 0.0, 1.0], &l),
        1.0,
        1.0,
        "cutoff 0, on the axis",
    );
    assert_unlit::<R>(
        &under([1e-3, 0.0, 0.0], [0.0, 0.0, 1.0], &l),
        "cutoff 0, off the axis",
    );
    // Cutoff 90: cos 90 is exactly 0.
    let desc = spot_desc([0.0; 3], [0.0, 0.0, -1.0], 90.0, 0.0);
    let Emitter::Spot { cos_cutoff, .. } = desc.to_light::<R>().emitter else {
        panic!("a spot with cutoff 90 is a spot");
    };
    assert_eq!(cos_cutoff.wide(), 0.0, "cos 90 = 0 exactly");
    let side = [-1.0, 0.0, 0.0];
    for exponent in [0.0, 2.0] {
        let l = spot_desc([0.0; 3], [0.0, 0.0, -1.0], 90.0, exponent).to_light::<R>();
        // t = 0 exactly: on the cone's edge, lit; t^0 = 1 but t^2 = 0.
        let edge = under([1.0, 0.0, 0.0], side, &l);
        let spot = if exponent == 0.0 { 1.0 } else { 0.0 };
        assert_lit::<R>(
            &edge,
            spot,
            1.0,
            &format!("cutoff 90, t = 0, exponent {exponent}"),
        );
        // Just in front of the apex plane: lit; just behind: not.
        let front = under([1.0, 0.0, -1e-3], side, &l);
        let t = 1e-3 / (1.0f64 + 1e-6).sqrt();
        let nl = 1.0 / (1.0f64 + 1e-6).sqrt();
        assert_lit::<R>(&front, t.powf(exponent), nl, "cutoff 90, in front");
        assert_unlit::<R>(
            &under([1.0, 0.0, 1e-3], side, &l),
            "cutoff 90, behind the apex",
        );
    }
    // Exactly on the cone's edge: the cutoff's cosine equal to t as the kernel computes it.
    let (pos, axis, p) = (
        v::<R>([0.3, -0.2, 1.7]),
        {
            let a = v::<R>([0.1, 0.2, -1.0]);
            a * (R::one() / a.length())
        },
        v::<R>([0.5, 0.1, 0.0]),
    );
    let to = pos - p;
    let l_unit = to * (R::one() / to.length());
    let t = -l_unit.dot(axis);
    let n = l_unit.to_array().map(R::wide);
    for (cos_cutoff, lit) in [(t, true), (t + t * R::epsilon() * R::of(2.0), false)] {
        let spot = light(
            Emitter::Spot {
                position: pos,
                axis,
                cos_cutoff,
                exponent: R::zero(),
            },
            [1.0, 0.0, 0.0],
        );
        let c = under(p.to_array().map(R::wide), n, &spot);
        if lit {
            assert_lit::<R>(&c, 1.0, 1.0, "t = cos(cutoff) exactly");
        } else {
            assert_unlit::<R>(&c, "t just below cos(cutoff)");
        }
    }
}

#[test]
fn spot_cone_edge_cutoff_0_and_90_exponent_0() {
    spots::<f32>();
    spots::<f64>();
}

/// A light exactly at the shaded point: a point light (or a spot of cutoff 180) with
/// `kc > 0` adds `a_cm a_cl / kc` and nothing else; with `kc = 0`, or a spot with a cone,
/// nothing.
fn light_at_point<R: Real>() {
    let p = [0.5, -0.25, 0.75];
    let n = [0.0, 0.0, 1.0];
    let point = |attenuation: [f64; 3]| LightDesc {
        kind: LightType::Point {
            position: p,
            attenuation,
        },
        ..spot_desc(p, [0.0, 0.0, -1.0], 30.0, 3.0)
    };
    // A spot without a cone, as the scene file gives it.
    let spot_180 = |attenuation: [f64; 3]| {
        validated_light(&format!(
            "type = \"spot\"\nposition = {p:?}\ndirection = [0, 0, -1]\ncutoff = 180\n\
             exponent = 3\nattenuation = {attenuation:?}"
        ))
    };
    // (what, light, the factor of a_cm a_cl it adds)
    let cases = [
        ("point, kc = 2", point([2.0, 1.0, 1.0]), 0.5),
        ("point, kc = 0", point([0.0, 1.0, 1.0]), 0.0),
        ("spot 180, kc = 4", spot_180([4.0, 0.0, 0.0]), 0.25),
        ("spot 180, kc = 0", spot_180([0.0, 0.0, 1.0]), 0.0),
        ("spot 30", spot_desc(p, [0.0, 0.0, -1.0], 30.0, 3.0), 0.0),
        ("spot 90", spot_desc(p, [0.0, 0.0, -1.0], 90.0, 3.0), 0.0),
    ];
    for (what, desc, ambient) in cases {
        let l = desc.to_light::<R>();
        for m in [SpecularModel::Phong, SpecularModel::Blinn] {
            let c = shade(
                v::<R>(p),
                v::<R>(n),
                &material::<R>(10.0),
                &[l],
                &model::<R>(Viewer::Local(v::<R>([0.0, 0.0, 5.0])), m),
            );
            assert_close::<R>(c.ambient, ambient_with(ambient), 0.0, what);
            assert_zero::<R>(c.diffuse, what);
            assert_zero::<R>(c.specular, what);
        }
    }
}

#[test]
fn light_exactly_at_the_shaded_point() {
    light_at_point::<f32>();
    light_at_point::<f64>();
}

// ---------------------------------------------------------------------------------------
// (a) Hard cases: scenes and `raylit shade`
// ---------------------------------------------------------------------------------------

const QUERY_SCENE: &str = r#"
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]

[shading]
ambient = [0.1, 0.2, 0.3, 1]
model = "blinn"

[[light]]
type = "point"
position = [1, 2, 3]
ambient = [0.5, 0.5, 0.5]
attenuation = [2, 1, 1]

[[light]]
type = "spot"
position = [1, 2, 3]
direction = [0, -1, 0]
cutoff = 30
ambient = [0.7, 0.7, 0.7]

[[light]]
type = "point"
position = [-3, 1, 2]
attenuation = [1, 0.1, 0.01]

[[material]]
name = "m"
ambient = [0.2, 0.3, 0.4]
diffuse = [0.5, 0.6, 0.7]
specular = [0.8, 0.9, 1.0]
shininess = 40
"#;

/// `raylit shade` at the position of two lights: the point light (kc = 2) adds only
/// `a_cm a_cl / 2`, the spot nothing; the third light shades as usual.
#[test]
fn query_at_a_light() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "q.toml", QUERY_SCENE);
    // Only the third light: the same scene without the first two.
    let third = QUERY_SCENE.replacen("[[light]]", "[[light]]\nenabled = false", 2);
    let scene3 = write(dir.path(), "q3.toml", &third);
    let line = query([1.0, 2.0, 3.0], [-0.6, 0.0, 0.8], "m");
    for precision in ["f32", "f64"] {
        let all = &shade_query(&scene, precision, std::slice::from_ref(&line))[0];
        let only = &shade_query(&scene3, precision, std::slice::from_ref(&line))[0];
        let a = numbers(all, "ambient");
        let a3 = numbers(only, "ambient");
        for i in 0..3 {
            let want = a3[i].unwrap() + [0.2, 0.3, 0.4][i] * 0.5 / 2.0;
            let got = a[i].unwrap();
            assert!(
                (got - want).abs() < 1e-6,
                "{precision} ambient[{i}]: {got}, expected {want}"
            );
        }
        for key in ["diffuse", "specular", "emission"] {
            assert_eq!(numbers(all, key), numbers(only, key), "{precision} {key}");
        }
    }
}

#[test]
fn zero_attenuation_denominator_is_a_scene_error() {
    let dir = tempfile::tempdir().unwrap();
    for light in [
        "type = \"point\"\nposition = [0, 1, 0]\nattenuation = [0, 0, 0]",
        "type = \"spot\"\nposition = [0, 1, 0]\ncutoff = 30\nattenuation = [0.0, 0.0, 0.0]",
        "type = \"point\"\nposition = [0, 1, 0]\nattenuation = [-1, 1, 0]",
    ] {
        let text = format!(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[light]]\n{light}\n\
             [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n"
        );
        let path = write(dir.path(), "zero.toml", &text);
        let err = Scene::from_str(&text, &path, &[])
            .expect_err(light)
            .to_string();
        assert!(
            err.contains("attenuation"),
            "the error names the key: {err}"
        );
        let out = output(raylit().arg("shade").arg(&path).stdin(Stdio::null()));
        assert_eq!(out.status.code(), Some(1), "{light}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("light[0].attenuation"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

/// A zero normal is an error object on its line; the lines around it are answered.
#[test]
fn zero_normal_in_the_query_is_an_error_object() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "q.toml", QUERY_SCENE);
    let lines = [
        query([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "m"),
        query([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], "m"),
        query([0.0, 0.0, 0.0], [0.0, -0.0, 0.0], "m"),
        query([0.1, 0.0, 0.0], [0.0, 1.0, 1.0], "m"),
    ];
    for precision in ["f32", "f64"] {
        let out = shade_query(&scene, precision, &lines);
        for k in [1, 2] {
            assert!(out[k]["error"].is_string(), "{precision}: {}", out[k]);
            assert!(out[k].get("color").is_none(), "{precision}: {}", out[k]);
        }
        for k in [0, 3] {
            assert!(out[k].get("error").is_none(), "{precision}: {}", out[k]);
            assert!(numbers(&out[k], "color").iter().all(Option::is_some));
        }
    }
}

fn same_answers(precision: &str, a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    if precision == "f32" {
        assert_eq!(a, b, "{precision}: {what}");
        return;
    }
    // In f64 the normalised normals may differ in the last bit.
    for key in ["color", "emission", "ambient", "diffuse", "specular"] {
        for (x, y) in numbers(a, key).iter().zip(numbers(b, key)) {
            let (x, y) = (x.unwrap(), y.unwrap());
            assert!(
                (x - y).abs() <= 1e-13 * x.abs().max(1.0),
                "{precision} {key}: {what}: {a} against {b}"
            );
        }
    }
}

fn normal_lengths(lengths: &[f64]) {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "q.toml", QUERY_SCENE);
    let n = [0.3, -0.4, 0.5];
    let mut lines = vec![query([0.1, 0.2, 0.3], n, "m")];
    for k in lengths {
        lines.push(query([0.1, 0.2, 0.3], n.map(|x| x * k), "m"));
    }
    for precision in ["f32", "f64"] {
        let out = shade_query(&scene, precision, &lines);
        for (i, k) in lengths.iter().enumerate() {
            same_answers(
                precision,
                &out[i + 1],
                &out[0],
                &format!("normal times {k:e}"),
            );
        }
    }
}

/// Non-unit normals in the query are normalised: any length gives the unit normal's answer.
#[test]
fn non_unit_normals_in_the_query() {
    normal_lengths(&[1e-150, 1e-30, 1e-3, 0.5, 7.3, 1e3, 1e30, 1e150]);
}

#[test]
fn non_unit_normals_in_the_query_at_f64_extremes() {
    normal_lengths(&[1e-200, 3e-160, 1e160, 1e200]);
}

/// A spot with cutoff 90 lights the point exactly in its apex plane, through the scene
/// path (`cos 90 = 0` exactly); with exponent 2 it does not (`0^2`).
#[test]
fn query_on_a_90_degree_cone_edge() {
    let dir = tempfile::tempdir().unwrap();
    for (exponent, lit) in [(0, true), (2, false)] {
        let text = format!(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[shading]\nambient = [0, 0, 0, 1]\n\
             [[light]]\ntype = \"spot\"\nposition = [0, 0, 0]\ndirection = [0, 0, -1]\n\
             cutoff = 90\nexponent = {exponent}\n\
             [[material]]\nname = \"m\"\ndiffuse = [0.5, 0.5, 0.5]\n"
        );
        let scene = write(dir.path(), "spot.toml", &text);
        for precision in ["f32", "f64"] {
            let out = shade_query(
                &scene,
                precision,
                &[query([2.0, 0.0, 0.0], [-1.0, 0.0, 0.0], "m")],
            );
            let d = numbers(&out[0], "diffuse")[0].unwrap();
            assert_eq!(
                d,
                if lit { 0.5 } else { 0.0 },
                "{precision} exponent {exponent}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// (a) Hard cases: meshes
// ---------------------------------------------------------------------------------------

fn film_is_finite(film: &Film) -> Result<(), String> {
    for (i, c) in film.color.iter().enumerate() {
        if !c.iter().all(|x| x.is_finite()) {
            return Err(format!("pixel {i}: colour {c:?}"));
        }
        if film.depth[i].is_nan() || film.depth[i] == f32::NEG_INFINITY {
            return Err(format!("pixel {i}: depth {}", film.depth[i]));
        }
        if !film.normal[i].is_finite() {
            return Err(format!("pixel {i}: normal {}", film.normal[i]));
        }
        for (k, layer) in film.components.iter().enumerate() {
            if !layer[i].is_finite() {
                return Err(format!("pixel {i}: component {k} = {}", layer[i]));
            }
        }
    }
    Ok(())
}

const MESH_SCENE: &str = r#"
[image]
width = 96
height = 72
background = [0, 0, 0, 0]

[camera]
position = [0.4, 0.3, 4]
look_at = [0.2, 0.1, 0]
fov = 50

[[light]]
type = "point"
position = [2, 3, 4]
ambient = [0.1, 0.1, 0.1]

[[material]]
name = "m"
specular = [0.5, 0.5, 0.5]
shininess = 30

[[mesh]]
file = "MESH"
material = "m"
"#;

fn mesh_scene(dir: &Path, name: &str, obj: &str) -> Scene {
    write(dir, name, obj);
    let text = MESH_SCENE.replace("MESH", name);
    let path = write(dir, &format!("{name}.toml"), &text);
    Scene::from_str(&text, &path, &[]).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Zero-area triangles (repeated indices, repeated positions, collinear corners, a point)
/// are never hit: the image is the one without them, and rays aimed at them miss.
#[test]
fn degenerate_triangles_are_never_hit() {
    let dir = tempfile::tempdir().unwrap();
    let good = "v -1 -1 0\nv 0 -1 0\nv -1 0 0\n";
    let faces_good = "f 1 2 3\n";
    // Collinear (4 5 6), a repeated index (4 4 5), repeated positions (7 8 9), one point
    // (10 10 10), and a quad with a repeated corner; dyadic numbers, so that the corners
    // are exactly collinear or equal after any rounding.
    let degenerate = "\
v 0.25 0.25 0.5\nv 1.25 0.75 0.5\nv 0.75 0.5 0.5\n\
v 0.5 -0.5 0.25\nv 0.5 -0.5 0.25\nv 1.0 0.0 0.25\n\
v 0.375 0.875 0.125\n\
f 4 5 6\n\
f 4 4 5\n\
f 7 8 9\n\
f 10 10 10\n\
f 4 5 6 6\n";
    let mut only_good = mesh_scene(dir.path(), "good.obj", &format!("{good}{faces_good}"));
    let mut with_bad = mesh_scene(
        dir.path(),
        "bad.obj",
        &format!("{good}{degenerate}{faces_good}"),
    );
    // A dyadic eye keeps the eye-relative corners exact; the other one rounds them.
    for (eye, dyadic) in [([0.5, 0.25, 4.0], true), ([0.4, 0.3, 3.7], false)] {
        only_good.camera.position = eye;
        with_bad.camera.position = eye;
        for precision in [Precision::F32, Precision::F64] {
            let r = Renderer::new(&with_bad, None, precision);
            if dyadic {
                assert_eq!(
                    r.triangle_count(),
                    1,
                    "only the good triangle is in the BVH"
                );
            }
            let (a, b) = (
                Renderer::new(&only_good, None, precision).render(&|_| {}),
                r.render(&|_| {}),
            );
            film_is_finite(&b).unwrap();
            assert_eq!(
                a.depth, b.depth,
                "{precision:?}: the same coverage and depth"
            );
            assert_eq!(a.color, b.color, "{precision:?}: the same colours");
            // Rays from the eye straight at points of the degenerate triangles.
            let targets = [
                [0.25, 0.25, 0.5],
                [0.75, 0.5, 0.5],
                [0.5, 0.375, 0.5],
                [1.0, 0.625, 0.5],
                [0.5, -0.5, 0.25],
                [0.75, -0.25, 0.25],
                [0.375, 0.875, 0.125],
            ];
            for t in targets {
                let d = (DVec3::from(t) - DVec3::from(eye)).normalize();
                let hit = r.accel().closest_hit(Vec3A::ZERO, d.as_vec3a());
                assert!(
                    hit.is_none(),
                    "a ray at {t:?} hit a zero-area triangle: {hit:?}"
                );
                let hit64 = r.accel().closest_hit_f64(
                    DVec3::ZERO,
                    d,
                    &with_bad.triangles,
                    &with_bad.spheres,
                );
                assert!(
                    hit64.is_none(),
                    "f64: a ray at {t:?} hit a zero-area triangle"
                );
            }
        }
    }
    assert!(
        with_bad.warnings.iter().any(|w| w.contains("no area")),
        "a warning names the degenerate faces: {:?}",
        with_bad.warnings
    );
}

/// A vertex that is NaN (and one that is infinite): the scene loads, the render succeeds,
/// and no EXR channel holds a NaN; the faces using them are left out, the others drawn.
#[test]
fn nan_in_an_obj_renders_a_finite_image() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "\
v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
v nan 0 0\nv 0 inf 0\nv 0.5 nan nan\n\
vn 0 0 1\nvn nan nan nan\n\
f 1//1 2//1 3//1\n\
f 1//2 3//2 4//2\n\
f 1//1 5//1 3//1\n\
f 2//1 6//1 7//1\n";
    write(dir.path(), "nan.obj", obj);
    let text = MESH_SCENE.replace("MESH", "nan.obj");
    let scene = write(dir.path(), "nan.toml", &text);
    for precision in ["f32", "f64"] {
        let exr = dir.path().join(format!("nan-{precision}.exr"));
        let out = output(
            raylit()
                .arg("render")
                .arg(&scene)
                .arg("-o")
                .arg(&exr)
                .args(["--precision", precision, "--quiet"]),
        );
        assert!(
            out.status.success(),
            "{precision}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let image = exr::prelude::read_all_flat_layers_from_file(&exr).unwrap();
        let layer = &image.layer_data[0];
        let mut hits = 0;
        for c in &layer.channel_data.list {
            let name = c.name.to_string();
            for x in c.sample_data.values_as_f32() {
                assert!(!x.is_nan(), "{precision}: NaN in channel {name}");
                if name == "Z" {
                    assert!(x.is_finite() || x == f32::INFINITY, "{precision}: Z = {x}");
                    hits += x.is_finite() as usize;
                } else {
                    assert!(x.is_finite(), "{precision}: {x} in channel {name}");
                }
            }
        }
        assert!(
            hits > 500,
            "{precision}: the good faces are drawn ({hits} pixels)"
        );
    }
}

/// Interpolated normals that face away from the viewer (and from the light), one-sided:
/// the surface is shaded with the normal as it is (no diffuse, no highlight), finitely.
#[test]
fn normals_facing_away_from_the_viewer() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "\
v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
vn 0 0 -1\nvn 0.1 0 -1\nvn 0 0.1 -1\n\
f 1//1 2//2 3//3\nf 1//1 3//3 4//1\n";
    let scene = mesh_scene(dir.path(), "away.obj", obj);
    let film = Renderer::new(&scene, None, Precision::F32).render(&|_| {});
    film_is_finite(&film).unwrap();
    let hit: Vec<usize> = (0..film.depth.len())
        .filter(|&i| film.depth[i].is_finite())
        .collect();
    assert!(hit.len() > 1000);
    for &i in &hit {
        assert!(
            film.normal[i].z < -0.9,
            "the normal as it is: {}",
            film.normal[i]
        );
        assert_eq!(film.components[2][i], glam::Vec3::ZERO, "no diffuse");
        assert_eq!(film.components[3][i], glam::Vec3::ZERO, "no highlight");
        // ambient: a_cm (a_cs + a_cl) = 0.2 (0.2 + 0.1 att), att = 1
        assert!((film.components[1][i].x - 0.06).abs() < 1e-6);
    }
}

// ---------------------------------------------------------------------------------------
// (a) Known bugs: finite input, non-finite output
// ---------------------------------------------------------------------------------------

fn shade_one(text: &str, precision: &str, line: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "s.toml", text);
    shade_query(&scene, precision, &[line.to_string()]).remove(0)
}

fn assert_finite_answer(answer: &serde_json::Value, what: &str) {
    for key in ["color", "ambient", "diffuse", "specular"] {
        assert!(
            numbers(answer, key).iter().all(Option::is_some),
            "{what}: {key} is not a number in {answer}"
        );
    }
}

/// The f32 answer is finite and within `docs/lighting.md`'s tolerance of the f64 one.
fn assert_f32_matches_f64(text: &str, line: &str, what: &str) {
    let (a64, a32) = (shade_one(text, "f64", line), shade_one(text, "f32", line));
    assert_finite_answer(&a64, &format!("f64, {what}"));
    assert_finite_answer(&a32, &format!("f32, {what}"));
    for key in ["color", "ambient", "diffuse", "specular"] {
        for (x, y) in numbers(&a32, key).iter().zip(numbers(&a64, key)) {
            let (x, y) = (x.unwrap(), y.unwrap());
            assert!(
                (x - y).abs() <= 1e-5 * y.abs().max(1.0),
                "{what}: f32 {key} {a32} against f64 {a64}"
            );
        }
    }
}

/// A point light 1e20 from the shaded point: a scene with the light there is refused
/// (coordinates beyond a limit) or renders finitely; a query point 1e20 from the light is
/// an error object or is shaded as in f64 (full diffuse: the normal faces the light).
#[test]
fn far_light_shades_like_f64() {
    let dir = tempfile::tempdir().unwrap();
    let far = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n\
               [[light]]\ntype = \"point\"\nposition = [1e20, 0, 0]\n\
               [[material]]\nname = \"m\"\n\
               [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n";
    let path = write(dir.path(), "far.toml", far);
    if let Ok(mut scene) = Scene::from_str(far, &path, &[]) {
        scene.image.width = 32;
        scene.image.height = 24;
        let film = Renderer::new(&scene, None, Precision::F32).render(&|_| {});
        film_is_finite(&film).unwrap();
        let line = query([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], "m");
        assert_f32_matches_f64(far, &line, "light at 1e20");
    }
    for attenuation in ["[1, 0, 0]", "[1, 0, 1e-30]", "[0, 1e-10, 0]"] {
        let text = format!(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n\
             [[light]]\ntype = \"point\"\nposition = [0, 0, 0]\nattenuation = {attenuation}\n\
             [[material]]\nname = \"m\"\n"
        );
        let line = query([-1e20, 0.0, 0.0], [1.0, 0.0, 0.0], "m");
        if shade_one(&text, "f32", &line)["error"].is_string() {
            continue;
        }
        assert_f32_matches_f64(
            &text,
            &line,
            &format!("point 1e20 from a light, {attenuation}"),
        );
    }
}

/// A light next to the shaded point with a valid attenuation whose denominator underflows
/// in f32 (`kq d^2` with `d = 1e-20`, the query point at the eye with a viewer at
/// infinity), and `kc` below f32's range with the light at the point: the light's ambient
/// term is `0 * att = 0`, whatever att is; no NaN (nor inf, which JSON cannot hold) in the
/// answer. A scene that refuses such values passes too.
#[test]
fn light_next_to_the_point_gives_no_nan() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\n\
             [shading]\nlocal_viewer = false\n\
             [[light]]\ntype = \"point\"\nposition = [0, 0, 1e-20]\nattenuation = [0, 0, 1]\n\
             [[material]]\nname = \"m\"\n",
            "kq d^2 underflows",
        ),
        (
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n\
             [[light]]\ntype = \"point\"\nposition = [0, 0, 0]\nattenuation = [1e-45, 0, 0]\n\
             [[material]]\nname = \"m\"\n",
            "kc = 1e-45, light at the point",
        ),
    ];
    for (text, what) in cases {
        let path = write(dir.path(), "near.toml", text);
        if Scene::from_str(text, &path, &[]).is_err() {
            continue;
        }
        let line = query([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "m");
        let (a32, a64) = (shade_one(text, "f32", &line), shade_one(text, "f64", &line));
        if a32["error"].is_string() {
            continue;
        }
        assert_finite_answer(&a32, &format!("f32, {what}"));
        // The ambient term is a_cm a_cs (+ a_cm * 0 * att): the same in f64.
        for (x, y) in numbers(&a32, "ambient")
            .iter()
            .zip(numbers(&a64, "ambient"))
        {
            assert!(
                (x.unwrap() - y.unwrap()).abs() < 1e-6,
                "{what}: {a32} against {a64}"
            );
        }
    }
}

/// A colour beyond f32's range is either refused by the scene or shaded finitely (in f32
/// it would be inf, and inf * 0 NaN: a material ambient of 1e39 under a global ambient of
/// 0).
#[test]
fn colours_beyond_f32_are_refused_or_finite() {
    let text = "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n\
                [shading]\nambient = [0, 0, 0, 1]\n\
                [[light]]\ntype = \"point\"\nposition = [0, 0, 3]\n\
                [[material]]\nname = \"m\"\nambient = [1e39, 0.2, 0.2]\n";
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "big.toml", text);
    if Scene::from_str(text, &path, &[]).is_err() {
        return;
    }
    let a = shade_one(text, "f32", &query([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "m"));
    assert_finite_answer(&a, "f32, ambient 1e39");
}

// ---------------------------------------------------------------------------------------
// (b) Watertightness: a closed icosphere from 200 random views
// ---------------------------------------------------------------------------------------

/// An icosphere of radius 1 at the origin: the icosahedron subdivided `levels` times.
fn icosphere(levels: u32) -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<DVec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|a| DVec3::from(*a).normalize())
    .collect();
    let mut f: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(f.len() * 4);
        let mut midpoint = |a: usize, b: usize, p: &mut Vec<DVec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a] + p[b]) * 0.5).normalize());
                p.len() - 1
            })
        };
        for [a, b, c] in f {
            let ab = midpoint(a, b, &mut p);
            let bc = midpoint(b, c, &mut p);
            let ca = midpoint(c, a, &mut p);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    (p, f)
}

fn obj_text(p: &[DVec3], f: &[[usize; 3]]) -> String {
    let mut s = String::with_capacity(40 * (p.len() + f.len()));
    for v in p {
        s += &format!("v {:.9} {:.9} {:.9}\n", v.x, v.y, v.z);
    }
    for [a, b, c] in f {
        s += &format!("f {} {} {}\n", a + 1, b + 1, c + 1);
    }
    s
}

struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            if v.length() > 0.1 && v.length() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

/// Distance from `c` to the ray `o + t d` (`d` unit), and the `t` of the closest point.
fn ray_distance(o: DVec3, d: DVec3, c: DVec3) -> (f64, f64) {
    let t = (c - o).dot(d);
    ((o + d * t - c).length(), t)
}

/// The icosphere of 5 subdivisions (20 480 triangles) as a scene of 64x64 pixels, and the
/// inradius of the mesh as loaded (its vertices rounded to f32 by the OBJ reader).
fn icosphere_scene(dir: &Path) -> (Scene, f64) {
    let (p, f) = icosphere(5);
    write(dir, "ico.obj", &obj_text(&p, &f));
    let text = "[image]\nwidth = 64\nheight = 64\nbackground = [0, 0, 0, 0]\n\
                [camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\n\
                [[light]]\ntype = \"directional\"\ndirection = [-1, -1, -1]\n\
                [[mesh]]\nfile = \"ico.obj\"\nnormals = \"flat\"\n";
    let path = write(dir, "ico.toml", text);
    let scene = Scene::from_str(text, &path, &[]).unwrap();
    assert_eq!(scene.triangles.faces.len(), 20_480);
    let inradius = scene
        .triangles
        .faces
        .iter()
        .map(|face| {
            let [a, b, c] = scene.triangles.corners(face);
            let n = (b - a).cross(c - a).normalize();
            n.dot(a).abs()
        })
        .fold(f64::INFINITY, f64::min);
    assert!(inradius > 0.99 && inradius < 1.0, "inradius {inradius}");
    (scene, inradius)
}

/// A random view: the eye 2 to 6 from the centre, looking within 0.3 of it, a random up.
fn random_view(rng: &mut Lcg, scene: &mut Scene) -> DVec3 {
    let eye = rng.direction() * rng.range(2.0, 6.0);
    let look = rng.direction() * rng.range(0.0, 0.3);
    let up = loop {
        let up = rng.direction();
        if up.cross((look - eye).normalize()).length() > 0.2 {
            break up;
        }
    };
    scene.camera.position = eye.to_array();
    scene.camera.look_at = look.to_array();
    scene.camera.up = up.to_array();
    eye
}

/// The BVH preset of view `k`: the automatic one, or each of obvhs's presets in turn (the
/// trees differ, and so do the boxes a ray must enter).
fn preset_of(k: usize) -> Option<BvhPreset> {
    if k.is_multiple_of(2) {
        None
    } else {
        Some(BvhPreset::ALL[(k / 2) % BvhPreset::ALL.len()])
    }
}

/// 200 random views of a closed icosphere of 20 480 triangles, 64x64 pixels each: every
/// pixel whose ray passes within 0.95 of the mesh's inradius of the centre must hit, and
/// hit the near side of the shell (a crack there would show the far side, or the
/// background through a second crack). The BVH preset cycles through obvhs's presets;
/// every tenth view is rendered in f64 too.
#[test]
fn closed_mesh_leaks_no_background() {
    let dir = tempfile::tempdir().unwrap();
    let (mut scene, inradius) = icosphere_scene(dir.path());
    let limit = 0.95 * inradius;
    let mut rng = Lcg(0x5eed_1234);
    let (mut pixels_checked, mut leaks) = (0u64, 0u64);
    let mut first_leaks = Vec::new();
    let (w, h) = (scene.image.width, scene.image.height);
    let started = std::time::Instant::now();
    for view in 0..200 {
        let eye = random_view(&mut rng, &mut scene);
        let preset = preset_of(view);
        let precisions: &[Precision] = if view % 10 == 0 {
            &[Precision::F32, Precision::F64]
        } else {
            &[Precision::F32]
        };
        let camera = Camera::new(&scene.camera, w, h);
        for &precision in precisions {
            let film = Renderer::new(&scene, preset, precision).render(&|_| {});
            for j in 0..h {
                for i in 0..w {
                    let (o, d) = camera.ray_f64(i as f64 + 0.5, j as f64 + 0.5);
                    let (dist, t) = ray_distance(o, d, -eye);
                    if t <= 0.0 || dist >= limit {
                        continue;
                    }
                    pixels_checked += 1;
                    // On the near side: before the ray's closest approach to the centre.
                    let z = film.depth[film.index(i, j)] as f64;
                    let t_hit = z / d.dot(camera.forward);
                    if t_hit.is_nan() || t_hit >= t {
                        leaks += 1;
                        if first_leaks.len() < 10 {
                            first_leaks.push(format!(
                                "view {view} ({precision:?}, {preset:?}): pixel ({i}, {j}), eye \
                                 {eye}, ray {d} passes {dist:.4} from the centre; hit at \
                                 {t_hit} (near side before {t})"
                            ));
                        }
                    }
                }
            }
        }
    }
    println!(
        "watertightness: 200 views, {pixels_checked} pixels inside the inscribed region, \
         {leaks} leaks ({:.1} s)",
        started.elapsed().as_secs_f64()
    );
    assert!(
        pixels_checked > 100_000,
        "only {pixels_checked} pixels were checked"
    );
    assert_eq!(
        leaks,
        0,
        "background or the far side shows through the closed mesh:\n{}",
        first_leaks.join("\n")
    );
}

/// Rays from random eyes aimed exactly at the icosphere's vertices, at its edges'
/// midpoints and at random points of its edges (rounded to f32, they pass within a
/// rounding of them): where a test that is not watertight leaks first. The first hit must
/// be on the near side, at the target if the target is on it.
fn aimed_rays(views: usize, per_view: usize) -> ([u64; 3], [u64; 3], u64, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let (mut scene, inradius) = icosphere_scene(dir.path());
    let limit = 0.95 * inradius;
    let mut rng = Lcg(0xa1_4ed);
    let (mut aimed, mut leaks, mut leaks64) = ([0u64; 3], [0u64; 3], 0u64);
    let mut by_preset = std::collections::BTreeMap::new();
    let mut first = Vec::new();
    for view in 0..views {
        let eye = random_view(&mut rng, &mut scene);
        let preset = preset_of(view);
        let r = Renderer::new(&scene, preset, Precision::F32);
        let faces = &scene.triangles.faces;
        for _ in 0..per_view {
            // (the loaded faces: the OBJ reader renumbers the vertices)
            let face = faces[(rng.unit() * faces.len() as f64) as usize % faces.len()];
            let k = (rng.unit() * 3.0) as usize % 3;
            let (a, b) = (
                scene.triangles.positions[face.p[k] as usize],
                scene.triangles.positions[face.p[(k + 1) % 3] as usize],
            );
            let kind = (rng.unit() * 3.0) as usize % 3;
            let s = [0.0, 0.5, rng.unit()][kind];
            let target = a + (b - a) * s;
            let d = (target - eye).normalize();
            let (dist, t) = ray_distance(DVec3::ZERO, d, -eye);
            if t <= 0.0 || dist >= limit {
                continue;
            }
            aimed[kind] += 1;
            let t_target = (target - eye).length();
            let hit = r.accel().closest_hit(Vec3A::ZERO, d.as_vec3a());
            let near = |t_hit: f64| {
                t_hit < t && (t_target > t || (t_hit - t_target).abs() < 1e-4 * t_target)
            };
            let ok = hit.is_some_and(|h| near(h.t as f64));
            // The f64 reference path: f64 tests, but the same f32 tree.
            let hit64 = r
                .accel()
                .closest_hit_f64(DVec3::ZERO, d, &scene.triangles, &scene.spheres);
            leaks64 += !hit64.is_some_and(|h| near(h.t)) as u64;
            if !ok {
                leaks[kind] += 1;
                *by_preset.entry(format!("{preset:?}")).or_insert(0) += 1;
                if first.len() < 10 {
                    first.push(format!(
                        "view {view} ({preset:?}): a ray from {eye:?} at {target:?} ({}, {} \
                         away) hit {:?} (the near side is before {t})",
                        ["a vertex", "an edge midpoint", "a point of an edge"][kind],
                        t_target,
                        hit.map(|h| h.t)
                    ));
                }
            }
        }
    }
    println!("aimed rays that leak, by BVH preset: {by_preset:?}");
    (aimed, leaks, leaks64, first)
}

/// 200 views, 300 aimed rays each.
#[test]
fn rays_at_vertices_and_edges_hit_the_near_side() {
    let (aimed, leaks, leaks64, first) = aimed_rays(200, 300);
    println!(
        "aimed rays: vertices {} of {} leak, edge midpoints {} of {}, other edge points {} of \
         {}; in f64 {leaks64} of all",
        leaks[0], aimed[0], leaks[1], aimed[1], leaks[2], aimed[2]
    );
    assert!(
        aimed.iter().sum::<u64>() > 20_000,
        "only {aimed:?} aimed rays"
    );
    assert_eq!(
        leaks,
        [0; 3],
        "rays leak through the mesh:\n{}",
        first.join("\n")
    );
}

// ---------------------------------------------------------------------------------------
// (c) Large and small coordinates
// ---------------------------------------------------------------------------------------

/// A torus of radii 1 and 0.35 about the z axis, smooth normals from the file.
fn torus_obj() -> String {
    let (nu, nv) = (48, 24);
    let (big, small) = (1.0, 0.35);
    let mut s = String::new();
    for i in 0..nu {
        let u = i as f64 / nu as f64 * std::f64::consts::TAU;
        for j in 0..nv {
            let v = j as f64 / nv as f64 * std::f64::consts::TAU;
            let n = DVec3::new(u.cos() * v.cos(), u.sin() * v.cos(), v.sin());
            let c = DVec3::new(u.cos(), u.sin(), 0.0) * big;
            let p = c + n * small;
            s += &format!(
                "v {:.9} {:.9} {:.9}\nvn {:.9} {:.9} {:.9}\n",
                p.x, p.y, p.z, n.x, n.y, n.z
            );
        }
    }
    let idx = |i: usize, j: usize| (i % nu) * nv + (j % nv) + 1;
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            s += &format!("f {a}//{a} {b}//{b} {c}//{c}\nf {a}//{a} {c}//{c} {d}//{d}\n");
        }
    }
    s
}

fn vec_toml(v: DVec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

/// A sphere and a torus mesh, one point light, a local viewer; every position is
/// `x * scale + offset`, the attenuation compensates the scale (`kl / scale`,
/// `kq / scale^2`) so that the image is the same.
fn placed_scene(offset: DVec3, scale: f64) -> String {
    let at = |x: f64, y: f64, z: f64| vec_toml(DVec3::new(x, y, z) * scale + offset);
    format!(
        r#"
[image]
width = 160
height = 120
background = [0, 0, 0, 0]

[camera]
position = {camera}
look_at = {look}
fov = 40

[shading]
model = "blinn"
local_viewer = true
ambient = [0.2, 0.2, 0.2, 1]

[[light]]
type = "point"
position = {light}
ambient = [0.1, 0.1, 0.1]
diffuse = [1, 0.95, 0.9]
specular = [1, 1, 1]
attenuation = [1, {kl:?}, {kq:?}]

[[material]]
name = "shiny"
diffuse = [0.8, 0.3, 0.2]
specular = [0.7, 0.7, 0.7]
shininess = 60

[[material]]
name = "matte"
diffuse = [0.2, 0.5, 0.8]
specular = [0.3, 0.3, 0.3]
shininess = 12

[[sphere]]
center = {sphere}
radius = {radius:?}
material = "shiny"

[[mesh]]
file = "torus.obj"
material = "matte"
translate = {torus}
rotate = [60, 0, 20]
scale = {torus_scale:?}
"#,
        camera = at(0.0, 0.5, 3.2),
        look = at(0.0, 0.0, 0.0),
        light = at(2.5, 3.0, 3.5),
        kl = 0.08 / scale,
        kq = 0.02 / (scale * scale),
        sphere = at(-0.85, 0.0, 0.0),
        radius = 0.7 * scale,
        torus = at(0.9, 0.0, 0.0),
        torus_scale = 0.45 * scale,
    )
}

/// Max abs RGBA difference of `test` from `reference` over the pixels away from
/// silhouettes: both covered or both not, the same for all 8 neighbours, and no neighbour
/// farther than 5% in depth (the reference's). Returns it, the covered pixels compared,
/// and the pixels whose coverage differs.
fn masked_error(test: &Film, reference: &Film) -> (f64, usize, usize) {
    let (w, h) = (reference.width as i64, reference.height as i64);
    let covered = |f: &Film, i: i64, j: i64| f.depth[(j * w + i) as usize].is_finite();
    let mut worst = 0.0f64;
    let mut compared = 0;
    let mut coverage = 0;
    for j in 0..h {
        for i in 0..w {
            let k = (j * w + i) as usize;
            if covered(test, i, j) != covered(reference, i, j) {
                coverage += 1;
                continue;
            }
            let near_edge = (-1..=1).any(|dj| {
                (-1..=1).any(|di| {
                    let (x, y) = (i + di, j + dj);
                    if x < 0 || y < 0 || x >= w || y >= h {
                        return false;
                    }
                    let c = covered(reference, x, y);
                    if c != covered(test, x, y) || c != covered(reference, i, j) {
                        return true;
                    }
                    let (z0, z1) = (
                        reference.depth[k] as f64,
                        reference.depth[(y * w + x) as usize] as f64,
                    );
                    c && (z0 - z1).abs() > 0.05 * z0
                })
            });
            if near_edge {
                continue;
            }
            compared += covered(reference, i, j) as usize;
            for c in 0..4 {
                worst = worst.max((test.color[k][c] as f64 - reference.color[k][c] as f64).abs());
            }
        }
    }
    (worst, compared, coverage)
}

#[test]
fn far_from_the_origin_and_scaled_down() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "torus.obj", &torus_obj());
    let load = |name: &str, offset: DVec3, scale: f64| {
        let text = placed_scene(offset, scale);
        let path = write(dir.path(), name, &text);
        Scene::from_str(&text, &path, &[]).unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let origin = load("origin.toml", DVec3::ZERO, 1.0);
    let reference = Renderer::new(&origin, None, Precision::F64).render(&|_| {});
    let covered = reference.depth.iter().filter(|z| z.is_finite()).count();
    assert!(covered > 2000, "the scene covers {covered} pixels");
    // A direction with every axis large.
    let axis = DVec3::new(1.0, 0.7, -0.5);
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    let cases: Vec<(String, DVec3, f64, bool)> = [0.0, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e10, 1e12]
        .iter()
        .map(|&o| (format!("offset {o:e}"), axis * o, 1.0, o <= 1e6))
        .chain([
            ("scale 1e-4".to_string(), DVec3::ZERO, 1e-4, true),
            (
                "scale 1e-4, offset 1e2".to_string(),
                axis * 1e2,
                1e-4,
                false,
            ),
        ])
        .collect();
    for (name, offset, scale, asserted) in cases {
        let scene = load("placed.toml", offset, scale);
        let mut errors = Vec::new();
        for precision in [Precision::F32, Precision::F64] {
            let film = Renderer::new(&scene, None, precision).render(&|_| {});
            film_is_finite(&film).unwrap_or_else(|e| panic!("{name} {precision:?}: {e}"));
            let (masked, compared, coverage) = masked_error(&film, &reference);
            let (layers, _) = raylit::compare::compare(&film, &reference);
            let all = layers.iter().find(|l| l.layer == "RGBA").unwrap().max_abs;
            errors.push((masked, compared, coverage, all));
        }
        let (m32, compared, cov32, all32) = errors[0];
        let (m64, _, cov64, _) = errors[1];
        println!(
            "{name:>24}: f32 max abs RGBA {m32:.2e} over {compared} covered pixels away \
             from silhouettes ({cov32} pixels differ in coverage, {all32:.2e} over all covered \
             pixels); f64 {m64:.2e} ({cov64} differ in coverage)"
        );
        rows.push(format!(
            "| {name} | {m32:.1e} | {cov32} | {all32:.1e} | {m64:.1e} |"
        ));
        if asserted && (m32.is_nan() || m32 >= 1e-3) {
            failures.push(format!("{name}: {m32:e}"));
        }
        assert!(
            compared > covered / 2,
            "{name}: too few pixels compared ({compared} of {covered})"
        );
    }
    println!("| case | f32 max abs RGBA (away from silhouettes) | coverage differs | f32 max abs RGBA (all covered) | f64 max abs RGBA |");
    println!("|---|---|---|---|---|");
    for r in rows {
        println!("{r}");
    }
    assert!(failures.is_empty(), "errors of 1e-3 or more: {failures:?}");
}

/// A triangle 1e13 across, 1e12 in front of the eye, covering the whole image: hit by
/// every pixel in f32 as in f64.
#[test]
fn huge_far_triangle_is_hit_in_f32() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "huge.obj",
        "v -1e13 -1e13 -1e12\nv 1e13 -1e13 -1e12\nv 0 1e13 -1e12\nf 1 2 3\n",
    );
    let text = "[image]\nwidth = 16\nheight = 12\n[camera]\nposition = [0, 0, 5]\n\
                look_at = [0, 0, 0]\n[[light]]\ntype = \"directional\"\ndirection = [0, 0, -1]\n\
                [[mesh]]\nfile = \"huge.obj\"\n";
    let path = write(dir.path(), "huge.toml", text);
    let scene = Scene::from_str(text, &path, &[]).unwrap();
    for precision in [Precision::F64, Precision::F32] {
        let film = Renderer::new(&scene, None, precision).render(&|_| {});
        let hits = film.depth.iter().filter(|z| z.is_finite()).count();
        assert_eq!(hits, 16 * 12, "{precision:?}: {hits} pixels hit");
    }
}
