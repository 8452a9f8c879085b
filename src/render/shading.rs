//! The scene's lights, light model and materials in one precision, relative to the eye, and
//! the fixed-function steps around the lighting sum: the side seen (two-sided lighting's
//! reversed normal and back material), colour material and depth cueing. The renderer and
//! the shading query (`raylit shade`) shade through these alone.

use glam::Vec3;

use super::contributes;
use crate::camera::{Camera, Projection};
use crate::modes::DepthCue;
use crate::real::{Lanes, Real, Vector};
use crate::scene::{LightDesc, Scene};
use crate::shade::{Components, Light, LightModel, Lights, Material, Viewer};

/// What shading needs of a scene in precision `R`, relative to the eye.
#[derive(Clone)]
pub(crate) struct Shading<R: Real> {
    pub(crate) lights: Lights<R>,
    pub(crate) model: LightModel<R>,
    /// Each scene material's front and back side.
    pub(crate) materials: Vec<[Material<R>; 2]>,
    /// Whether a back face is lit as its own side (its normal reversed, its back material).
    two_sided: bool,
    depth_cue: Option<DepthCue>,
    /// What fog fades to without a colour of its own.
    background: [f32; 4],
    /// The camera's unit view axis.
    forward: R::V3,
}

impl<R: Real> Shading<R> {
    /// `scene`'s lights that contribute, then those of `eye_lights` (positions already
    /// relative to the eye), its light model and materials, seen by `camera`.
    pub(crate) fn new(scene: &Scene, camera: &Camera, eye_lights: &[LightDesc]) -> Self {
        let eye = camera.eye;
        let lights: Vec<Light<R>> = (scene.lights.iter())
            .filter(|l| contributes(l))
            .map(|l| l.relative_to(eye))
            .chain(eye_lights.iter().filter(|l| contributes(l)).copied())
            .map(|l| l.to_light())
            .collect();
        let s = &scene.shading;
        let viewer = if s.local_viewer && camera.projection() == Projection::Perspective {
            Viewer::Local(R::V3::ZERO)
        } else {
            Viewer::Infinite(R::V3::of((-camera.forward).to_array()))
        };
        let [r, g, b, _] = s.ambient;
        let model = LightModel {
            ambient: R::V3::of([r, g, b]),
            viewer,
            specular_model: s.model,
        };
        Shading {
            lights: Lights::new(&lights, &model),
            model,
            materials: scene
                .materials
                .iter()
                .map(|m| [m.front.to_material(), m.back.to_material()])
                .collect(),
            two_sided: s.two_sided,
            depth_cue: scene.depth_cue,
            background: scene.image.background,
            forward: R::V3::of(camera.forward.to_array()),
        }
    }

    /// The side of a surface that is seen, as lighting takes it: the unit shading normal
    /// `n` (reversed on a back face under two-sided lighting) and that side of scene
    /// material `material`, with the vertex colour `color`, if any, as its ambient and
    /// diffuse colour (`GL_COLOR_MATERIAL`, `GL_AMBIENT_AND_DIFFUSE`).
    #[inline]
    pub(crate) fn side(
        &self,
        n: R::V3,
        material: u32,
        back_facing: bool,
        color: Option<Vec3>,
    ) -> (R::V3, Material<R>) {
        let (n, back) = self.facing(n, back_facing);
        let material = self.material(material, back);
        (n, color.map_or(*material, |c| colored(material, c)))
    }

    /// [`Shading::side`]'s normal, and whether the side seen is the back.
    #[inline]
    pub(crate) fn facing(&self, n: R::V3, back_facing: bool) -> (R::V3, bool) {
        let back = self.two_sided && back_facing;
        (if back { -n } else { n }, back)
    }

    /// [`Shading::facing`] of normals in lanes (`[x, y, z]`) whose rays met the back in the
    /// lanes of `back_facing`: the normals, and the lanes whose back side is seen (lane `i`
    /// bit `i`).
    #[inline(always)]
    pub(crate) fn facing_lanes<L: Lanes<R>>(
        &self,
        n: [L; 3],
        back_facing: L::Mask,
    ) -> ([L; 3], u32) {
        if !self.two_sided {
            return (n, 0);
        }
        let side = |v: L| L::select(back_facing, -v, v);
        ([side(n[0]), side(n[1]), side(n[2])], L::bits(back_facing))
    }

    /// The front or (`back`) back side of scene material `material`.
    #[inline]
    pub(crate) fn material(&self, material: u32, back: bool) -> &Material<R> {
        &self.materials[material as usize][back as usize]
    }

    /// The lighting sum at eye-relative point `p` with unit normal `n`: the lights one after
    /// another in the scene's order, as the renderer sums them among other hits
    /// ([`Lights::shade_as_four`], the same bits).
    #[inline]
    pub(crate) fn light(&self, p: R::V3, n: R::V3, material: &Material<R>) -> Components<R> {
        self.lights.shade_as_four(p, n, material, &self.model)
    }

    /// The planar depth of eye-relative point `p`: `|p . forward|` in this precision.
    #[inline]
    pub(crate) fn depth(&self, p: R::V3) -> f64 {
        p.dot(self.forward).abs().wide()
    }

    /// `p . forward` of eye-relative points `p` in lanes (`[x, y, z]`): lane by lane what
    /// [`Shading::depth`] takes the absolute value of, the same bits.
    #[inline]
    pub(crate) fn along_view<L: Lanes<R>>(&self, p: [L; 3]) -> L {
        let f = self.forward;
        p[0] * L::splat(f[0]) + p[1] * L::splat(f[1]) + p[2] * L::splat(f[2])
    }

    /// `rgb` (linear RGB in precision `F`) at eye-relative point `p` of planar `depth`, depth
    /// cued ([`DepthCue::apply`]); `rgb` itself without `[depth_cue]`.
    #[inline]
    pub(crate) fn fog<F: Real>(&self, rgb: F::V3, p: R::V3, depth: f64) -> F::V3 {
        self.fog_at::<F>(rgb, || p, depth)
    }

    /// Whether colours are depth cued ([`Shading::fog`] changes them).
    #[inline]
    pub(crate) fn fogs(&self) -> bool {
        self.depth_cue.is_some()
    }

    /// [`Shading::fog`] with the point `p()` made only if depth cueing needs it.
    #[inline]
    pub(crate) fn fog_at<F: Real>(&self, rgb: F::V3, p: impl Fn() -> R::V3, depth: f64) -> F::V3 {
        match &self.depth_cue {
            None => rgb,
            Some(cue) => cue.apply::<F>(rgb, depth, || p().length().wide(), self.background),
        }
    }
}

/// `material` with the vertex colour `color` as its ambient and diffuse colour
/// (`GL_COLOR_MATERIAL`, `GL_AMBIENT_AND_DIFFUSE`).
#[inline]
pub(crate) fn colored<R: Real>(material: &Material<R>, color: Vec3) -> Material<R> {
    let c = R::V3::of(color.as_dvec3().to_array());
    Material {
        ambient: c,
        diffuse: c,
        ..*material
    }
}
