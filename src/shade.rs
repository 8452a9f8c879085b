//! The local illumination sum of `docs/lighting.md`, for one surface point.
//!
//! This is the only place the lighting equations are written. It is generic over the float
//! type ([`Real`]): the renderer uses it in `f32`, the reference in `f64`, and the shading
//! query in either. Everything is in world space; colours are linear RGB.

use crate::real::{Lanes, Real, Vector};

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

/// Shades point `p` with unit normal `n` (world space) under `lights`: [`Lights::shade`]
/// of `Lights::new(lights, model)`. To shade many points under the same lights, make the
/// [`Lights`] once.
#[must_use]
pub fn shade<R: Real>(
    p: R::V3,
    n: R::V3,
    material: &Material<R>,
    lights: &[Light<R>],
    model: &LightModel<R>,
) -> Components<R> {
    Lights::new(lights, model).shade(p, n, material, model)
}

/// Lights made ready for [`Lights::shade`]: grouped by kind into fours, each group's
/// values side by side, so that four lights are evaluated at once (SIMD lanes in f32).
/// What is left of each kind is grouped in fours of mixed kinds; a last light alone is
/// evaluated in the same equations on one lane.
#[derive(Clone, Debug)]
pub struct Lights<R: Real> {
    fours: Vec<Group<R, R::V4>>,
    ones: Vec<Group<R, R::V1>>,
    /// Each light alone in every lane, for [`Lights::shade_four`].
    each: Vec<Group<R, R::V4>>,
    /// The same eight lanes wide, for [`Lights::shade_eight_total`].
    each_eight: Vec<Group<R, R::V8>>,
}

/// What the lights of a group are; the group evaluates only what its kind needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Directional,
    /// Directional under Blinn's model and a viewer at infinity: `H` is the same at every
    /// point, computed once.
    DirectionalHalf,
    Point,
    Spot,
    /// Lights of different kinds (the few of each left over from groups of four): every
    /// lane as a spot light, a directional one with `w = 0`, no attenuation and no cone.
    Mixed,
}

/// Lights of one kind, one per lane. Lanes beyond the lights repeat light 0 with black
/// colours: they add exact zeros.
#[derive(Clone, Copy, Debug)]
struct Group<R: Real, L: Lanes<R>> {
    kind: Kind,
    /// Lights in use.
    count: usize,
    /// Directional: the unit `L`; point and spot: the position. `[x, y, z]`.
    at: [L; 3],
    /// `Mixed`: 1 for a point or spot light, 0 for a directional one.
    w: L,
    /// `Mixed`: whether some light is a spot light.
    spots: bool,
    /// `DirectionalHalf`: `H = L + V` (not normalised) and `|H|`.
    half: [L; 3],
    half_length: L,
    /// `a_cl`, `d_cl`, `s_cl`, each `[r, g, b]`.
    ambient: [L; 3],
    diffuse: [L; 3],
    specular: [L; 3],
    /// Whether some light of the group has an ambient or a specular colour: a term whose
    /// colour is zero in every lane adds exactly zero (factors are finite and >= 0), so
    /// it is skipped.
    has_ambient: bool,
    has_specular: bool,
    /// `kc`, `kl`, `kq`.
    attenuation: [L; 3],
    /// Whether some light of the group has `kl` or `kq` non-zero (else `att = 1 / kc`).
    distance_terms: bool,
    /// The ambient factor of a point light at the shaded point: `1 / kc` (at most the
    /// largest float) where `kc > 0`, else 0; 0 for spots.
    ambient_at_light: L,
    /// Spot: unit axis `S`, `cos(cutoff)`, exponent `x`, and `Some(x)` when all share it.
    axis: [L; 3],
    cos_cutoff: L,
    exponent: L,
    shared_exponent: Option<Exponent<R>>,
}

impl<R: Real> Lights<R> {
    /// `lights` for shading under `model`, specialised: with Blinn's model and a viewer at
    /// infinity a directional light's half vector is computed here once, and a group of
    /// lights whose `kl` and `kq` are all zero skips the distance terms. The results are
    /// those of [`Lights::general`] bit for bit.
    #[must_use]
    pub fn new(lights: &[Light<R>], model: &LightModel<R>) -> Self {
        Self::build(lights, model, true)
    }

    /// `lights` evaluated without specialisation: every directional light computes `H`
    /// per point, every point and spot light its distance terms.
    #[must_use]
    pub fn general(lights: &[Light<R>], model: &LightModel<R>) -> Self {
        Self::build(lights, model, false)
    }

    /// How the lights are evaluated: groups of two to four side by side (SIMD lanes in
    /// f32), and lights alone (at most one).
    #[must_use]
    pub fn groups(&self) -> (usize, usize) {
        (self.fours.len(), self.ones.len())
    }

    /// How many lights have Blinn's half vector computed once.
    #[must_use]
    pub fn precomputed_halves(&self) -> usize {
        let fours = self
            .fours
            .iter()
            .filter(|g| g.kind == Kind::DirectionalHalf);
        let ones = self.ones.iter().filter(|g| g.kind == Kind::DirectionalHalf);
        fours.map(|g| g.count).sum::<usize>() + ones.map(|g| g.count).sum::<usize>()
    }

    fn build(lights: &[Light<R>], model: &LightModel<R>, specialise: bool) -> Self {
        let viewer_at_infinity = match model.viewer {
            Viewer::Infinite(v) if specialise && model.specular_model == SpecularModel::Blinn => {
                Some(v)
            }
            _ => None,
        };
        let kind = |l: &Light<R>| match l.emitter {
            Emitter::Directional { .. } if viewer_at_infinity.is_some() => Kind::DirectionalHalf,
            Emitter::Directional { .. } => Kind::Directional,
            Emitter::Point { .. } => Kind::Point,
            Emitter::Spot { .. } => Kind::Spot,
        };
        let (mut fours, mut ones, mut left) = (Vec::new(), Vec::new(), Vec::new());
        for k in [
            Kind::DirectionalHalf,
            Kind::Directional,
            Kind::Point,
            Kind::Spot,
        ] {
            let of_kind: Vec<&Light<R>> = lights.iter().filter(|l| kind(l) == k).collect();
            let whole = of_kind.len() / 4 * 4;
            for group in of_kind[..whole].chunks(4) {
                fours.push(Group::new(k, group, viewer_at_infinity, specialise));
            }
            left.extend_from_slice(&of_kind[whole..]);
        }
        // What is left of each kind, in fours of mixed kinds; one light alone on one lane.
        for group in left.chunks(4) {
            let k = kind(group[0]);
            let k = if group.iter().all(|l| kind(l) == k) {
                k
            } else {
                Kind::Mixed
            };
            if group.len() == 1 {
                ones.push(Group::new(k, group, viewer_at_infinity, specialise));
            } else {
                fours.push(Group::new(k, group, viewer_at_infinity, specialise));
            }
        }
        let each = lights
            .iter()
            .map(|l| Group::new(kind(l), &[l; 4], viewer_at_infinity, specialise))
            .collect();
        let each_eight = lights
            .iter()
            .map(|l| Group::new(kind(l), &[l; 8], viewer_at_infinity, specialise))
            .collect();
        Lights {
            fours,
            ones,
            each,
            each_eight,
        }
    }

    /// The local illumination sum at point `p` with unit normal `n` (world space).
    ///
    /// Preconditions: `n` is unit length; with a local viewer, `p` is not the eye. The hard
    /// cases of `docs/lighting.md` are answered here: `0^0 = 1`, dot products are clamped to at
    /// most 1 before a power, a light at `p` gives only its ambient term (point lights with
    /// `kc > 0`) or nothing, and the result is finite for finite input.
    #[inline]
    #[must_use]
    pub fn shade(
        &self,
        p: R::V3,
        n: R::V3,
        material: &Material<R>,
        model: &LightModel<R>,
    ) -> Components<R> {
        let zero = R::zero();
        let specular = has_specular(material);
        let v = viewer::<R, R::V1>(model, p.to_array().map(R::V1::splat), specular);
        let v = R::V3::new(v[0].lane(0), v[1].lane(0), v[2].lane(0));
        let specular = specular.then(|| (model.specular_model, Exponent::of(material.shininess)));
        // Sums over the lights of each light colour times its factor: ambient, diffuse,
        // specular, each [r, g, b].
        let mut sums = [[zero; 3]; 3];
        if !self.fours.is_empty() {
            sums = sum_over_fours(&self.fours, p, n, v, specular);
        }
        if !self.ones.is_empty() {
            let ones = sum_over(&self.ones, p, n, v, specular);
            sums = std::array::from_fn(|i| std::array::from_fn(|k| sums[i][k] + ones[i][k]));
        }
        let terms = components(sums.map(|s| s.map(R::V1::splat)), &[material], model);
        let [emission, ambient, diffuse, specular] =
            terms.map(|[r, g, b]| R::V3::new(r.lane(0), g.lane(0), b.lane(0)));
        Components {
            emission,
            ambient,
            diffuse,
            specular,
        }
    }

    /// [`Lights::shade`] at four points at once, one per SIMD lane in f32, the lights one
    /// after another: the same terms, summed in another order (so equal up to rounding).
    /// Each lane's result is that of its point alone, whatever the others are: points
    /// whose materials differ in shininess or in having a specular colour are each shaded
    /// in all four lanes ([`Lights::shade_as_four`]).
    #[must_use]
    pub fn shade_four(
        &self,
        p: [R::V3; 4],
        n: [R::V3; 4],
        materials: [&Material<R>; 4],
        model: &LightModel<R>,
    ) -> [Components<R>; 4] {
        let Some(terms) = self.in_lanes(&self.each, lanes(&p), lanes(&n), &materials, model) else {
            return std::array::from_fn(|i| self.shade_as_four(p[i], n[i], materials[i], model));
        };
        let at = |i: usize, [r, g, b]: [R::V4; 3]| R::V3::new(r.lane(i), g.lane(i), b.lane(i));
        std::array::from_fn(|i| Components {
            emission: at(i, terms[0]),
            ambient: at(i, terms[1]),
            diffuse: at(i, terms[2]),
            specular: at(i, terms[3]),
        })
    }

    /// The colours ([`Components::total`]) of eight points as [`Lights::shade_four`] shades
    /// them, bit for bit, in lanes: `[r, g, b]`, lane `i` point `i`'s (eight SIMD lanes in
    /// f32). For a renderer that needs only the colour.
    #[must_use]
    pub fn shade_eight_total(
        &self,
        p: [R::V3; 8],
        n: [R::V3; 8],
        materials: [&Material<R>; 8],
        model: &LightModel<R>,
    ) -> [R::V8; 3] {
        self.shade_lanes_total(lanes(&p), lanes(&n), &materials, model)
    }

    /// [`Lights::shade_eight_total`] of eight points given in lanes, bit for bit: `p` and `n`
    /// each `[x, y, z]`, lane `i` point `i`'s, and one to eight `materials`, lane `i`
    /// `materials[i]` and the lanes beyond the last that last one (one material: none is
    /// gathered per lane).
    #[must_use]
    pub fn shade_lanes_total(
        &self,
        p: [R::V8; 3],
        n: [R::V8; 3],
        materials: &[&Material<R>],
        model: &LightModel<R>,
    ) -> [R::V8; 3] {
        let Some([e, a, d, s]) = self.in_lanes(&self.each_eight, p, n, materials, model) else {
            let last = materials.len() - 1;
            let c = |i: usize| {
                let at = |v: [R::V8; 3]| R::V3::new(v[0].lane(i), v[1].lane(i), v[2].lane(i));
                let m = materials[i.min(last)];
                self.shade_as_four(at(p), at(n), m, model).total()
            };
            let c = [c(0), c(1), c(2), c(3), c(4), c(5), c(6), c(7)];
            return [0, 1, 2].map(|k| R::V8::from_fn(|i| c[i][k]));
        };
        let total = |k: usize| e[k] + a[k] + d[k] + s[k];
        [total(0), total(1), total(2)]
    }

    /// The emission, ambient, diffuse and specular terms (each `[r, g, b]`) at the points
    /// `p` with normals `n` (each `[x, y, z]` in lanes) and `materials`, lane `i` point `i`
    /// (lanes beyond the last material take the last), under
    /// `each` light alone in all lanes, where the materials agree in shininess and in
    /// having a specular colour; `None` where they do not.
    #[inline(always)]
    fn in_lanes<L: Lanes<R>>(
        &self,
        each: &[Group<R, L>],
        p: [L; 3],
        n: [L; 3],
        materials: &[&Material<R>],
        model: &LightModel<R>,
    ) -> Option<[[L; 3]; 4]> {
        let (specular, shininess) = (has_specular(materials[0]), materials[0].shininess);
        if materials[1..]
            .iter()
            .any(|m| has_specular(m) != specular || m.shininess != shininess)
        {
            return None;
        }
        let x = Point {
            p,
            n,
            v: viewer(model, p, specular),
            specular: specular.then(|| (model.specular_model, Exponent::of(shininess))),
        };
        let sums = sum_over_each(each, &x);
        Some(components(sums, materials, model))
    }

    /// One point as [`Lights::shade_four`] shades it among any three others.
    #[must_use]
    pub fn shade_as_four(
        &self,
        p: R::V3,
        n: R::V3,
        material: &Material<R>,
        model: &LightModel<R>,
    ) -> Components<R> {
        self.shade_four([p; 4], [n; 4], [material; 4], model)[0]
    }
}

/// Vectors side by side, `[x, y, z]`, lane `i` `v[i]` (`v` has `L::N` of them).
#[inline(always)]
fn lanes<R: Real, L: Lanes<R>>(v: &[R::V3]) -> [L; 3] {
    // Written out: as `[0, 1, 2].map(..)` the transposition stayed a call.
    let axis = |k: usize| L::from_fn(|i| v[i][k]);
    [axis(0), axis(1), axis(2)]
}

/// Whether `material` has a specular colour: without one, no V, R or H is needed.
#[inline(always)]
fn has_specular<R: Real>(material: &Material<R>) -> bool {
    colored::<R>(material.specular)
}

/// The unit direction from `p` to the eye (`docs/lighting.md`'s V), per lane; zero where no
/// specular term needs it and the viewer is local.
#[inline(always)]
fn viewer<R: Real, L: Lanes<R>>(model: &LightModel<R>, p: [L; 3], specular: bool) -> [L; 3] {
    match model.viewer {
        Viewer::Local(eye) if specular => {
            let d = [0, 1, 2].map(|k| L::splat(eye[k]) - p[k]);
            let inverse = L::splat(R::one()) / length(d);
            [d[0] * inverse, d[1] * inverse, d[2] * inverse]
        }
        Viewer::Infinite(v) => v.to_array().map(L::splat),
        Viewer::Local(_) => [L::splat(R::zero()); 3],
    }
}

/// The four terms (emission, ambient, diffuse, specular; each `[r, g, b]`, per lane) from
/// the sums over the lights of each light colour times its factor (ambient, diffuse,
/// specular; each `[r, g, b]`) and the materials, lane `i` `materials[i]` (the last one for
/// lanes beyond).
#[inline(always)]
fn components<R: Real, L: Lanes<R>>(
    [a, d, s]: [[L; 3]; 3],
    materials: &[&Material<R>],
    model: &LightModel<R>,
) -> [[L; 3]; 4] {
    // Written out: array `map`s and `from_fn`s here stayed calls per hit.
    let [emission, ambient, diffuse, specular] = match materials {
        // One material: its colours splat, not gathered lane by lane.
        [m] => {
            let splat = |c: R::V3| [L::splat(c[0]), L::splat(c[1]), L::splat(c[2])];
            let (e, am, dm, sm) = (m.emission, m.ambient, m.diffuse, m.specular);
            [splat(e), splat(am), splat(dm), splat(sm)]
        }
        _ => gathered(materials),
    };
    let global = |k: usize| L::splat(model.ambient[k]);
    // Absurd attenuations can exceed the float range: saturate before the material
    // colour multiplies (0 * inf would be NaN).
    let most = L::splat(R::max_value());
    let sat = |x: L| x.min(most);
    let term = |c: [L; 3], sum: [L; 3]| {
        [
            sat(c[0] * sat(sum[0])),
            sat(c[1] * sat(sum[1])),
            sat(c[2] * sat(sum[2])),
        ]
    };
    let ambient_term = |k: usize| sat(ambient[k] * global(k) + ambient[k] * sat(a[k]));
    [
        emission,
        [ambient_term(0), ambient_term(1), ambient_term(2)],
        term(diffuse, d),
        term(specular, s),
    ]
}

/// The emission, ambient, diffuse and specular colours (each `[r, g, b]`) of `materials`
/// in lanes, lane `i` `materials[i]` (the last one for lanes beyond). Not inlined: inlined,
/// the one material's splats of [`components`] were made as these gathers.
#[inline(never)]
fn gathered<R: Real, L: Lanes<R>>(materials: &[&Material<R>]) -> [[L; 3]; 4] {
    let last = materials.len() - 1;
    let lane =
        |c: fn(&Material<R>) -> R::V3, k: usize| L::from_fn(|i| c(materials[i.min(last)])[k]);
    let lanes = |c: fn(&Material<R>) -> R::V3| [lane(c, 0), lane(c, 1), lane(c, 2)];
    let (emission, ambient) = (lanes(|m| m.emission), lanes(|m| m.ambient));
    let (diffuse, specular) = (lanes(|m| m.diffuse), lanes(|m| m.specular));
    [emission, ambient, diffuse, specular]
}

/// Over `each` light (all lanes one light) at the points `x` (one per lane): per lane, the
/// sums of each light colour times its factor (ambient, diffuse, specular, each `[r, g,
/// b]`). Not inlined, as [`sum_over_fours`].
#[inline(never)]
fn sum_over_each<R: Real, L: Lanes<R>>(each: &[Group<R, L>], x: &Point<R, L>) -> [[L; 3]; 3] {
    let mut sums = [[L::splat(R::zero()); 3]; 3];
    for light in each {
        light.add(x, &mut sums);
    }
    sums
}

/// [`sum_over`] four lanes wide; not inlined (inlined, the loop measured slower).
#[inline(never)]
fn sum_over_fours<R: Real>(
    groups: &[Group<R, R::V4>],
    p: R::V3,
    n: R::V3,
    v: R::V3,
    specular: Option<(SpecularModel, Exponent<R>)>,
) -> [[R; 3]; 3] {
    sum_over(groups, p, n, v, specular)
}

/// Over `groups` at point `p`, normal `n`, viewer direction `v`: the sums of each light
/// colour times its factor (ambient, diffuse, specular, each `[r, g, b]`).
#[inline(always)]
fn sum_over<R: Real, L: Lanes<R>>(
    groups: &[Group<R, L>],
    p: R::V3,
    n: R::V3,
    v: R::V3,
    specular: Option<(SpecularModel, Exponent<R>)>,
) -> [[R; 3]; 3] {
    let x = Point::<R, L>::new(p, n, v, specular);
    let mut sums = [[L::splat(R::zero()); 3]; 3];
    for group in groups {
        group.add(&x, &mut sums);
    }
    sums.map(|s| s.map(L::sum))
}

/// The shaded point, its normal and `V` in every lane, and the specular model and
/// shininess when the material has specular.
struct Point<R: Real, L: Lanes<R>> {
    p: [L; 3],
    n: [L; 3],
    v: [L; 3],
    specular: Option<(SpecularModel, Exponent<R>)>,
}

impl<R: Real, L: Lanes<R>> Point<R, L> {
    #[inline(always)]
    fn new(p: R::V3, n: R::V3, v: R::V3, specular: Option<(SpecularModel, Exponent<R>)>) -> Self {
        let lanes = |v: R::V3| v.to_array().map(L::splat);
        Point {
            p: lanes(p),
            n: lanes(n),
            v: lanes(v),
            specular,
        }
    }
}

impl<R: Real, L: Lanes<R>> Group<R, L> {
    fn new(
        kind: Kind,
        lights: &[&Light<R>],
        viewer_at_infinity: Option<R::V3>,
        specialise: bool,
    ) -> Self {
        let zero = R::zero();
        // Lane i: light i, or light 0 with black colours.
        let light = |i: usize| match lights.get(i) {
            Some(&&l) => l,
            None => Light {
                ambient: R::V3::ZERO,
                diffuse: R::V3::ZERO,
                specular: R::V3::ZERO,
                ..*lights[0]
            },
        };
        let scalar = |f: &dyn Fn(&Light<R>) -> R| L::from_fn(|i| f(&light(i)));
        let vector = |f: &dyn Fn(&Light<R>) -> R::V3| [0, 1, 2].map(|k| scalar(&|l| f(l)[k]));
        let spot = |l: &Light<R>| match l.emitter {
            Emitter::Spot {
                axis,
                cos_cutoff,
                exponent,
                ..
            } => (axis, cos_cutoff, exponent),
            // No cone: every point inside, a factor of exactly 1.
            _ => (R::V3::ZERO, R::neg_infinity(), zero),
        };
        let directional = |l: &Light<R>| matches!(l.emitter, Emitter::Directional { .. });
        let at = vector(&|l| match l.emitter {
            Emitter::Directional { to_light } => to_light,
            Emitter::Point { position } | Emitter::Spot { position, .. } => position,
        });
        let (half, half_length) = match viewer_at_infinity {
            Some(v) if kind == Kind::DirectionalHalf => {
                let v = v.to_array().map(L::splat);
                let h = [0, 1, 2].map(|k| at[k] + v[k]);
                (h, length(h))
            }
            _ => ([L::splat(zero); 3], L::splat(zero)),
        };
        let exponent = scalar(&|l| spot(l).2);
        let shared = (0..L::N).all(|i| exponent.lane(i) == exponent.lane(0));
        // A directional light is not attenuated (its factors are ignored).
        let attenuation = |l: &Light<R>| {
            if directional(l) {
                [R::one(), zero, zero]
            } else {
                l.attenuation
            }
        };
        let distance_terms = !specialise
            || lights.iter().any(|l| {
                let [_, kl, kq] = attenuation(l);
                kl != zero || kq != zero
            });
        Group {
            kind,
            count: lights.len(),
            at,
            w: scalar(&|l| if directional(l) { zero } else { R::one() }),
            spots: lights
                .iter()
                .any(|l| matches!(l.emitter, Emitter::Spot { .. })),
            half,
            half_length,
            ambient: vector(&|l| l.ambient),
            diffuse: vector(&|l| l.diffuse),
            specular: vector(&|l| l.specular),
            has_ambient: !specialise || lights.iter().any(|l| colored::<R>(l.ambient)),
            has_specular: !specialise || lights.iter().any(|l| colored::<R>(l.specular)),
            attenuation: [0, 1, 2].map(|k| scalar(&|l| attenuation(l)[k])),
            distance_terms,
            ambient_at_light: scalar(&|l| {
                let kc = l.attenuation[0];
                if matches!(l.emitter, Emitter::Point { .. }) && kc > zero {
                    (R::one() / kc).min(R::max_value())
                } else {
                    zero
                }
            }),
            axis: vector(&|l| spot(l).0),
            cos_cutoff: scalar(&|l| spot(l).1),
            exponent,
            shared_exponent: shared.then(|| Exponent::of(exponent.lane(0))),
        }
    }

    /// Adds the group's terms at `x` to `sums` (ambient, diffuse, specular; each light
    /// colour times its factor, per lane).
    #[inline(always)]
    fn add(&self, x: &Point<R, L>, sums: &mut [[L; 3]; 3]) {
        // One straight-line body per kind (a body testing the kind at each step keeps every
        // kind's values live, and spills them).
        match self.kind {
            Kind::Directional => self.add_as::<{ Kind::Directional as u8 }>(x, sums),
            Kind::DirectionalHalf => self.add_as::<{ Kind::DirectionalHalf as u8 }>(x, sums),
            Kind::Point => self.add_as::<{ Kind::Point as u8 }>(x, sums),
            Kind::Spot => self.add_as::<{ Kind::Spot as u8 }>(x, sums),
            Kind::Mixed => self.add_as::<{ Kind::Mixed as u8 }>(x, sums),
        }
    }

    /// [`Group::add`] for the kind `K` (`Kind as u8`), known at compile time.
    #[inline(always)]
    fn add_as<const K: u8>(&self, x: &Point<R, L>, sums: &mut [[L; 3]; 3]) {
        let kind = match K {
            k if k == Kind::Directional as u8 => Kind::Directional,
            k if k == Kind::DirectionalHalf as u8 => Kind::DirectionalHalf,
            k if k == Kind::Point as u8 => Kind::Point,
            k if k == Kind::Spot as u8 => Kind::Spot,
            _ => Kind::Mixed,
        };
        let zero = L::splat(R::zero());
        let one = L::splat(R::one());
        // L, the factor `att spot` of all three terms, and whether the light is at the
        // point (L undefined: only a point light's ambient term remains).
        let (l, scale, at_light) = match kind {
            Kind::Directional | Kind::DirectionalHalf => (self.at, one, None),
            Kind::Point | Kind::Spot | Kind::Mixed => {
                let mixed = kind == Kind::Mixed;
                let to = if mixed {
                    [0, 1, 2].map(|k| self.at[k] - x.p[k] * self.w)
                } else {
                    [0, 1, 2].map(|k| self.at[k] - x.p[k])
                };
                let (d, l, regular) = distance_and_direction(to);
                let positional = self.w.gt(zero);
                // A directional lane's L is the light's own, exactly.
                let l = if mixed {
                    [0, 1, 2].map(|k| L::select(positional, l[k], self.at[k]))
                } else {
                    l
                };
                let [kc, kl, kq] = self.attenuation;
                // Where every lane's distance is a normal float below the largest, L is
                // finite and no lane is at the light (the common case, no test per lane).
                let at_light = (!regular).then(|| {
                    let finite = l[0].finite() & l[1].finite() & l[2].finite();
                    let at_light = !(d.gt(zero) & finite);
                    if mixed {
                        at_light & positional
                    } else {
                        at_light
                    }
                });
                // kl = kq = 0 (e.g. OpenGL's [1, 0, 0]): no distance terms; same value.
                let att = if self.distance_terms {
                    one / (kc + kl * d + kq * d * d)
                } else {
                    one / kc
                }
                // A denominator that underflows would give inf, and 0 * inf = NaN.
                .min(L::splat(R::max_value()));
                let scale = if kind == Kind::Spot || (mixed && self.spots) {
                    let t = -dot(l, self.axis);
                    let inside = t.ge(self.cos_cutoff);
                    let t = t.min(one);
                    let spot = match self.shared_exponent {
                        Some(e) => power_lanes(t, e),
                        None => L::from_fn(|i| power(t.lane(i), self.exponent.lane(i))),
                    };
                    att * L::select(inside, spot, zero)
                } else {
                    att
                };
                let scale = at_light.map_or(scale, |at| L::select(at, zero, scale));
                (l, scale, at_light)
            }
        };
        let ambient_scale = match at_light {
            Some(at) => L::select(at, self.ambient_at_light, scale),
            None => scale,
        };
        let n_dot_l = dot(x.n, l);
        if self.has_ambient {
            accumulate(&mut sums[0], self.ambient, ambient_scale);
        }
        let lit = match at_light {
            Some(at) => n_dot_l.gt(zero) & !at,
            None => n_dot_l.gt(zero),
        };
        if !L::any(lit) {
            // No diffuse or specular term: every one would add zero.
            return;
        }
        let diffuse = L::select(lit, n_dot_l * scale, zero);
        accumulate(&mut sums[1], self.diffuse, diffuse);
        let Some((model, shininess)) = x.specular.filter(|_| self.has_specular) else {
            return;
        };
        let base = match model {
            SpecularModel::Phong => {
                let twice = n_dot_l + n_dot_l;
                let r = [0, 1, 2].map(|k| x.n[k] * twice - l[k]);
                dot(x.v, r)
            }
            SpecularModel::Blinn => {
                let (h, len) = if kind == Kind::DirectionalHalf {
                    (self.half, self.half_length)
                } else {
                    let h = [0, 1, 2].map(|k| l[k] + x.v[k]);
                    (h, length(h))
                };
                L::select(len.gt(zero), dot(x.n, h) / len, zero)
            }
        };
        let spec = power_lanes(base.max(zero).min(one), shininess);
        let spec = L::select(lit, spec * scale, zero);
        accumulate(&mut sums[2], self.specular, spec);
    }
}

/// Whether some channel of colour `c` is not zero.
fn colored<R: Real>(c: R::V3) -> bool {
    c.to_array().iter().any(|&x| x != R::zero())
}

/// `sum += color * factor`, per channel and lane.
#[inline(always)]
fn accumulate<R, L: Lanes<R>>(sum: &mut [L; 3], color: [L; 3], factor: L) {
    for (s, c) in sum.iter_mut().zip(color) {
        *s = *s + c * factor;
    }
}

/// `a . b` per lane, summed x, y, z in that order.
#[inline(always)]
fn dot<R, L: Lanes<R>>(a: [L; 3], b: [L; 3]) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn length<R, L: Lanes<R>>(v: [L; 3]) -> L {
    dot(v, v).sqrt()
}

/// An exponent `n >= 0` of [`power`]: how the power is taken.
#[derive(Clone, Copy, Debug)]
enum Exponent<R> {
    /// A whole number up to 128 (OpenGL's range of shininess and spot exponents).
    Whole(u32),
    /// Any other.
    Real(R),
}

impl<R: Real> Exponent<R> {
    #[inline(always)]
    fn of(n: R) -> Self {
        match n.to_u32() {
            Some(k) if k <= 128 && R::of(f64::from(k)) == n => Exponent::Whole(k),
            _ => Exponent::Real(n),
        }
    }
}

/// `x^n` for `x` in `[0, 1]` and `n >= 0`: by repeated squaring when `n` is a whole number
/// up to 128 (several times faster than `powf`), else `powf`. Repeated squaring errs by up
/// to about `n` roundings relative (7.6e-6 at 128), as much as the rounding of `x` itself
/// is amplified by the power, and within `docs/lighting.md`'s tolerance `1e-5 max(1, n / 32)`.
/// `0^0 = 1` either way.
#[inline(always)]
fn power<R: Real>(x: R, n: R) -> R {
    power_lanes(R::V1::splat(x), Exponent::of(n)).lane(0)
}

/// [`power`] in each lane, with the same exponent.
#[inline(always)]
fn power_lanes<R: Real, L: Lanes<R>>(x: L, n: Exponent<R>) -> L {
    match n {
        Exponent::Whole(mut k) => {
            // Right to left binary powering.
            let (mut result, mut square) = (L::splat(R::one()), x);
            while k > 0 {
                if k & 1 == 1 {
                    result = result * square;
                }
                k >>= 1;
                if k > 0 {
                    square = square * square;
                }
            }
            result
        }
        Exponent::Real(n) => L::from_fn(|i| x.lane(i).powf(n)),
    }
}

/// Per lane `|v|` and `v / |v|`, also where squaring the components would overflow or
/// underflow (then lane by lane; the common case costs two comparisons more than the plain
/// formula), and whether every lane's `|v|` was a normal float below the largest.
#[inline(always)]
fn distance_and_direction<R: Real, L: Lanes<R>>(v: [L; 3]) -> (L, [L; 3], bool) {
    let d = length(v);
    let regular = d.ge(L::splat(R::min_positive_value())) & !d.ge(L::splat(R::max_value()));
    if L::all(regular) {
        let inverse = L::splat(R::one()) / d;
        return (d, [v[0] * inverse, v[1] * inverse, v[2] * inverse], true);
    }
    let (d, l) = lane_by_lane(v, d);
    (d, l, false)
}

/// [`distance_and_direction`] where some lane's length is not a normal float below the
/// largest.
#[cold]
#[inline(never)]
fn lane_by_lane<R: Real, L: Lanes<R>>(v: [L; 3], d: L) -> (L, [L; 3]) {
    let lane = |i: usize| scaled_distance_and_direction(v.map(|c| c.lane(i)), d.lane(i));
    let mut lanes = [(R::zero(), [R::zero(); 3]); 8];
    for (i, l) in lanes.iter_mut().enumerate().take(L::N) {
        *l = lane(i);
    }
    (
        L::from_fn(|i| lanes[i].0),
        [0, 1, 2].map(|k| L::from_fn(|i| lanes[i].1[k])),
    )
}

/// One lane of [`distance_and_direction`] given its plain length `d`: where `d` is not a
/// normal float below the largest, scaled by the largest component first.
fn scaled_distance_and_direction<R: Real>(v: [R; 3], d: R) -> (R, [R; 3]) {
    if d.is_normal() && d < R::max_value() {
        return (d, v.map(|c| c * (R::one() / d)));
    }
    let [x, y, z] = v;
    let scale = x.abs().max(y.abs()).max(z.abs());
    if scale == R::zero() || !scale.is_finite() {
        return (scale, [R::zero(); 3]);
    }
    let unit = v.map(|c| c * (R::one() / scale));
    let len = (unit[0] * unit[0] + unit[1] * unit[1] + unit[2] * unit[2]).sqrt();
    (scale * len, unit.map(|c| c * (R::one() / len)))
}

#[cfg(test)]
mod tests {
    use glam::{DVec3, Vec3};

    use super::*;

    /// Lights of every kind, some at the shaded point itself, spots with their own
    /// exponents (whole and not), with and without distance terms: `count` of them.
    fn mixed_lights(count: usize, seed: u64, p: DVec3) -> Vec<Light<f64>> {
        let mut state = seed;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..count)
            .map(|i| {
                let mut v = || DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() + 0.2) * 3.0;
                let position = if i % 5 == 3 { p } else { v() };
                let emitter = match i % 4 {
                    0 => Emitter::Directional {
                        to_light: v().normalize(),
                    },
                    1 => Emitter::Point { position },
                    _ => Emitter::Spot {
                        position,
                        axis: (p - position + v() * 0.2).normalize_or(DVec3::Z),
                        cos_cutoff: (0.2 + 0.7 * rnd()).acos().cos(),
                        exponent: [0.0, 3.0, 2.5, 40.0][i % 4],
                    },
                };
                let mut c = |k: f64| DVec3::new(0.3 + k, 0.6 - k, 0.4) * rnd();
                Light {
                    emitter,
                    ambient: c(0.1),
                    diffuse: c(0.2),
                    specular: c(0.3),
                    attenuation: if i % 3 == 0 {
                        [1.0, 0.0, 0.0]
                    } else {
                        [0.5, 0.3 * rnd(), 0.2 * rnd()]
                    },
                }
            })
            .collect()
    }

    /// Lights evaluated four to a group (of one kind or mixed; a last one alone) sum to what each
    /// light gives alone: padding lanes add nothing, a light at the point or outside its
    /// cone spoils no other lane. In f64 to 1e-12; in f32, four lanes (SIMD) against one
    /// lane, to 1e-6 relative.
    #[test]
    fn lights_in_groups_shade_as_the_sum_of_each_alone() {
        let material = Material {
            emission: DVec3::new(0.01, 0.0, 0.02),
            ambient: DVec3::new(0.2, 0.3, 0.1),
            diffuse: DVec3::new(0.7, 0.5, 0.3),
            alpha: 1.0,
            specular: DVec3::splat(0.8),
            shininess: 24.0,
        };
        let mut compared = 0;
        for (case, count) in (1..=9).cycle().take(90).enumerate() {
            let p = DVec3::new(0.1 * case as f64 - 4.0, 0.3, -2.0);
            let n = DVec3::new(0.2, 0.9, 0.4).normalize();
            let lights = mixed_lights(count, case as u64, p);
            let specular_model = [SpecularModel::Blinn, SpecularModel::Phong][case % 2];
            let viewer = [Viewer::Local(DVec3::ZERO), Viewer::Infinite(DVec3::Z)][case / 2 % 2];
            let model = LightModel {
                ambient: DVec3::splat(0.1),
                viewer,
                specular_model,
            };
            let together = Lights::new(&lights, &model).shade(p, n, &material, &model);
            let alone = lights.iter().fold(Components::<f64>::ZERO, |sum, l| {
                let c = Lights::new(&[*l], &model).shade(p, n, &material, &model);
                Components {
                    emission: material.emission,
                    ambient: sum.ambient + c.ambient - material.ambient * model.ambient,
                    diffuse: sum.diffuse + c.diffuse,
                    specular: sum.specular + c.specular,
                }
            });
            let alone = Components {
                ambient: alone.ambient + material.ambient * model.ambient,
                ..alone
            };
            let close = |a: DVec3, b: DVec3, tol: f64| (a - b).abs().max_element() <= tol;
            for (a, b) in [
                (together.ambient, alone.ambient),
                (together.diffuse, alone.diffuse),
                (together.specular, alone.specular),
            ] {
                assert!(close(a, b, 1e-12), "case {case}: {a} vs {b}");
            }
            // f32: the same lights four lanes wide and one at a time.
            let f = |v: DVec3| v.as_vec3();
            let lights32: Vec<Light<f32>> = lights.iter().map(light32).collect();
            let model32 = LightModel {
                ambient: Vec3::splat(0.1),
                viewer: match viewer {
                    Viewer::Local(e) => Viewer::Local(f(e)),
                    Viewer::Infinite(v) => Viewer::Infinite(f(v)),
                },
                specular_model,
            };
            let material32 = Material {
                emission: f(material.emission),
                ambient: f(material.ambient),
                diffuse: f(material.diffuse),
                alpha: 1.0,
                specular: f(material.specular),
                shininess: 24.0,
            };
            let (p32, n32) = (f(p), f(n));
            let wide = Lights::new(&lights32, &model32).shade(p32, n32, &material32, &model32);
            let narrow = lights32.iter().fold(Vec3::ZERO, |sum, l| {
                let c = Lights::new(&[*l], &model32).shade(p32, n32, &material32, &model32);
                sum + c.total() - c.emission - material32.ambient * model32.ambient
            }) + material32.emission
                + material32.ambient * model32.ambient;
            let (wide, narrow) = (wide.total().as_dvec3(), narrow.as_dvec3());
            assert!(
                close(wide, narrow, 1e-6 * narrow.abs().max_element().max(1.0)),
                "case {case}: {wide} vs {narrow}"
            );
            assert!(
                close(wide, together.total(), 1e-5),
                "case {case}: f32 {wide} vs f64"
            );
            compared += usize::from(together.specular != DVec3::ZERO);
        }
        assert!(compared > 30, "only {compared} cases with a highlight");
    }

    /// `Lights::shade_four` at four points against each point alone: bit for bit
    /// against `shade_as_four` (a lane's result does not depend on the other lanes), within
    /// `tol` (relative, at least absolute) of `shade` (the lights four to a lane).
    fn check_four<R: Real>(
        lights: &[Light<R>],
        model: &LightModel<R>,
        (ps, ns): ([R::V3; 4], [R::V3; 4]),
        materials: [&Material<R>; 4],
        tol: f64,
    ) where
        Components<R>: PartialEq + std::fmt::Debug,
    {
        let ls = Lights::new(lights, model);
        let four = ls.shade_four(ps, ns, materials, model);
        // The four and the four again, reversed, eight lanes wide: each colour bit for bit.
        let order = [0, 1, 2, 3, 3, 2, 1, 0];
        let totals = ls.shade_eight_total(
            order.map(|i| ps[i]),
            order.map(|i| ns[i]),
            order.map(|i| materials[i]),
            model,
        );
        // One material for all lanes, given once: the same bits.
        if materials.iter().all(|&m| std::ptr::eq(m, materials[0])) {
            let (p, n) = (order.map(|i| ps[i]), order.map(|i| ns[i]));
            let one = ls.shade_lanes_total(lanes(&p), lanes(&n), &[materials[0]], model);
            for lane in 0..8 {
                let (a, b) = (one.map(|c| c.lane(lane)), totals.map(|c| c.lane(lane)));
                assert_eq!(a, b, "lane {lane}, one material");
            }
        }
        for (lane, &i) in order.iter().enumerate() {
            let total = totals.map(|c| c.lane(lane));
            let alone = ls.shade_as_four(ps[i], ns[i], materials[i], model).total();
            assert_eq!(total, alone.to_array(), "lane {lane}, point {i}");
        }
        for i in 0..4 {
            let alone = ls.shade_as_four(ps[i], ns[i], materials[i], model);
            assert_eq!(four[i], alone, "point {i}");
            let one = ls.shade(ps[i], ns[i], materials[i], model);
            for (a, b) in [
                (four[i].ambient, one.ambient),
                (four[i].diffuse, one.diffuse),
                (four[i].specular, one.specular),
            ] {
                let (a, b) = (a.to_array().map(R::wide), b.to_array().map(R::wide));
                for k in 0..3 {
                    let e = (a[k] - b[k]).abs();
                    assert!(e <= tol * b[k].abs().max(1.0), "point {i}: {a:?} vs {b:?}");
                }
            }
        }
    }

    /// Four points lit together (and eight, for their colours) are each lit as alone, with
    /// lights at one of them, of every kind and count, under both models and viewers, with
    /// one material and with materials that differ in specular and shininess; f64 to 1e-12
    /// of `shade`, f32 to 1e-6.
    #[test]
    fn four_points_lit_together_are_each_lit_as_alone() {
        let shiny = Material {
            emission: DVec3::new(0.01, 0.0, 0.02),
            ambient: DVec3::new(0.2, 0.3, 0.1),
            diffuse: DVec3::new(0.7, 0.5, 0.3),
            alpha: 1.0,
            specular: DVec3::splat(0.8),
            shininess: 24.0,
        };
        let dull = Material {
            specular: DVec3::ZERO,
            ..shiny
        };
        let other = Material {
            shininess: 7.5,
            ..shiny
        };
        let f = |v: DVec3| v.as_vec3();
        let m32 = |m: &Material<f64>| Material {
            emission: f(m.emission),
            ambient: f(m.ambient),
            diffuse: f(m.diffuse),
            alpha: m.alpha as f32,
            specular: f(m.specular),
            shininess: m.shininess as f32,
        };
        for (case, count) in (1..=9).cycle().take(54).enumerate() {
            let p = DVec3::new(0.1 * case as f64 - 2.0, 0.3, -2.0);
            let ps = [0.0, 0.3, -0.2, 0.1].map(|d| p + DVec3::new(d, -d, 0.5 * d));
            let ns = [
                [0.2, 0.9, 0.4],
                [-0.3, 0.8, 0.5],
                [0.1, -0.2, 0.97],
                [0.6, 0.6, 0.5],
            ]
            .map(|n| DVec3::from(n).normalize());
            let lights = mixed_lights(count, case as u64, p);
            let model = LightModel {
                ambient: DVec3::splat(0.1),
                viewer: [Viewer::Local(DVec3::ZERO), Viewer::Infinite(DVec3::Z)][case / 2 % 2],
                specular_model: [SpecularModel::Blinn, SpecularModel::Phong][case % 2],
            };
            let materials = if case % 3 == 2 {
                [&shiny, &dull, &shiny, &other]
            } else {
                [&shiny; 4]
            };
            check_four(&lights, &model, (ps, ns), materials, 1e-12);
            let lights32: Vec<Light<f32>> = lights.iter().map(light32).collect();
            let model32 = LightModel {
                ambient: Vec3::splat(0.1),
                viewer: match model.viewer {
                    Viewer::Local(e) => Viewer::Local(f(e)),
                    Viewer::Infinite(v) => Viewer::Infinite(f(v)),
                },
                specular_model: model.specular_model,
            };
            let m = materials.map(m32);
            let m = [&m[0], &m[1], &m[2], &m[3]];
            check_four(&lights32, &model32, (ps.map(f), ns.map(f)), m, 1e-6);
        }
    }

    /// A light rounded to f32.
    fn light32(l: &Light<f64>) -> Light<f32> {
        let f = |v: DVec3| v.as_vec3();
        Light {
            emitter: match l.emitter {
                Emitter::Directional { to_light } => Emitter::Directional {
                    to_light: f(to_light),
                },
                Emitter::Point { position } => Emitter::Point {
                    position: f(position),
                },
                Emitter::Spot {
                    position,
                    axis,
                    cos_cutoff,
                    exponent,
                } => Emitter::Spot {
                    position: f(position),
                    axis: f(axis),
                    cos_cutoff: cos_cutoff as f32,
                    exponent: exponent as f32,
                },
            },
            ambient: f(l.ambient),
            diffuse: f(l.diffuse),
            specular: f(l.specular),
            attenuation: l.attenuation.map(|x| x as f32),
        }
    }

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
