//! Shading one hit in the scene's mode ([`Renderer::sample`]), and the kernel of the modes
//! that shade each hit alone: `unlit`, `normals`, `primid` and `wireframe`.

use std::ops::Range;

use glam::{DVec3, Vec2, Vec3, Vec4};

use super::tile::{Kernel, Output, Shaded, Sink, Taken, Traced};
use super::trace::{Seen, Trace};
use super::{Mode, Quadrant, Renderer};
use crate::camera::Camera;
use crate::film::{Band, LayerSum, PixelSum, Sample, SampleHit};
use crate::geometry::{Hit, SurfacePoint};
use crate::modes::{primid_color, sphere_coverage, triangle_coverage};
use crate::real::{Real, Vector};
use crate::shade::Components;

/// The kernel of `unlit`, `normals`, `primid` and `wireframe`: each hit shaded alone
/// ([`Renderer::sample`]).
pub(super) struct PerHit {
    /// Whether the shading normal is shown (`normals`, or the film's normal layer): else a
    /// triangle's vertex normals are not interpolated.
    shading_normal: bool,
}

impl PerHit {
    pub(super) fn new(shading_normal: bool) -> Self {
        PerHit { shading_normal }
    }
}

impl<'a, R: Trace> Kernel<'a, R> for PerHit {
    type Shaded = Sample;

    fn miss(&self, r: &Renderer) -> Sample {
        r.miss()
    }

    fn shade<O: Output, T: Taken<'a>>(
        &mut self,
        r: &Renderer,
        block: &Traced<'_, 'a, R, T>,
        sink: &mut Sink<'_, '_, Sample, O>,
    ) {
        block.for_each(|t| {
            let Some(hit) = t.hit else {
                sink.put_miss(t.slot());
                return;
            };
            let (org, dir) = R::ends(t.ray);
            let sp = surface_at(r, hit, org, dir, self.shading_normal);
            let sample = r.sample(&sp, org, dir, t.pos, &t.at.seen, None);
            sink.put(t.slot(), sample);
        });
    }
}

/// The surface at `hit` of the ray `org + t dir`: with the triangle's interpolated shading
/// normal when `shading_normal`, else with its geometric normal ([`Accel::surface_unshaded`]).
///
/// [`Accel::surface_unshaded`]: crate::geometry::Accel::surface_unshaded
#[inline]
fn surface_at<R: Trace>(
    r: &Renderer,
    hit: &Hit<R>,
    org: R::V3,
    dir: R::V3,
    shading_normal: bool,
) -> SurfacePoint<R> {
    let (tris, spheres) = (&r.scene.triangles, &r.scene.spheres);
    if shading_normal {
        r.accel.surface(hit, org, dir, tris, spheres)
    } else {
        r.accel.surface_unshaded(hit, org, dir, tris, spheres)
    }
}

/// The kernel of a render without colour ([`Renderer::with_color`]): each hit's planar
/// depth and the shading normal of the side seen, as [`Renderer::sample`] gives them,
/// nothing lit or coloured.
pub(super) struct GeometryOnly {
    /// Whether the film has a normal layer: else a triangle's vertex normals are not
    /// interpolated.
    shading_normal: bool,
}

impl GeometryOnly {
    pub(super) fn new(shading_normal: bool) -> Self {
        GeometryOnly { shading_normal }
    }
}

/// A sample of [`GeometryOnly`]: its hit's planar depth and unit shading normal, `None`
/// for a miss.
#[derive(Clone, Copy, Default)]
pub(super) struct Geometry(Option<(f32, Vec3)>);

impl Shaded for Geometry {
    #[inline]
    fn store(&self, band: &mut Band, i: usize) {
        band.set_geometry(i, self.0);
    }
    #[inline]
    fn add_to(&self, pixel: &mut PixelSum, layers: Option<&mut LayerSum>) {
        // A colourless sample with this depth and normal: the film's colour and components
        // are not asked for.
        let s = Sample {
            color: [0.0; 4],
            hit: self.0.map(|(depth, normal)| SampleHit {
                depth,
                normal,
                components: [Vec3::ZERO; 4],
            }),
        };
        s.add_to(pixel, layers);
    }
    #[inline]
    fn miss_color(&self) -> [f32; 4] {
        [0.0; 4]
    }
    #[inline]
    fn store_miss(band: &mut Band, i: usize, _: [f32; 4]) {
        band.set_geometry(i, None);
    }
    #[inline]
    fn store_misses(band: &mut Band, pixels: Range<usize>, _: [f32; 4]) {
        pixels.for_each(|i| band.set_geometry(i, None));
    }
}

impl<'a, R: Trace> Kernel<'a, R> for GeometryOnly {
    type Shaded = Geometry;

    fn miss(&self, _: &Renderer) -> Geometry {
        Geometry(None)
    }

    fn shade<O: Output, T: Taken<'a>>(
        &mut self,
        r: &Renderer,
        block: &Traced<'_, 'a, R, T>,
        sink: &mut Sink<'_, '_, Geometry, O>,
    ) {
        let prepared = R::shading(r);
        block.for_each(|t| {
            let Some(hit) = t.hit else {
                sink.put_miss(t.slot());
                return;
            };
            let (org, dir) = R::ends(t.ray);
            let sp = surface_at(r, hit, org, dir, self.shading_normal);
            let n = prepared.facing(sp.n, sp.back_facing).0;
            let depth = prepared.depth(sp.p) as f32;
            sink.put(t.slot(), Geometry(Some((depth, f32s::<R>(n)))));
        });
    }
}

impl Renderer<'_> {
    /// Shades one hit, of the ray from `org` along `dir`, in the scene's mode. `at`: the
    /// image position in the image of `seen`'s camera; `lit`: the hit's lighting when
    /// already computed (else it is, here, in modes that light).
    pub(super) fn sample<R: Trace>(
        &self,
        sp: &SurfacePoint<R>,
        org: R::V3,
        dir: R::V3,
        at: Vec2,
        seen: &Seen,
        lit: Option<Components<R>>,
    ) -> Sample {
        let shading = &self.scene.shading;
        let prepared = R::shading(self);
        let (n, material) = prepared.side(sp.n, sp.material, sp.back_facing, sp.color);
        let depth = prepared.depth(sp.p);
        let desc = &self.scene.materials[sp.material as usize];
        let texel = desc.texture.zip(sp.uv).map(|(i, uv)| {
            let uv = desc
                .uv_transform
                .map_or(uv, |[scale, offset]| uv * scale + offset);
            self.scene.textures[i].sample(uv)
        });
        let alpha = material.alpha.wide() as f32 * texel.map_or(1.0, |t| t.w);
        let mut components = [Vec3::ZERO; 4];
        let rgb = match shading.mode {
            Mode::Lit | Mode::Components => {
                // Alone, as it would be lit among other hits (the same bits).
                let mut c = lit.unwrap_or_else(|| prepared.light(sp.p, n, &material));
                if let Some(t) = texel {
                    let t = R::V3::of(t.truncate().as_dvec3().to_array());
                    c = c.modulate(t, shading.separate_specular);
                }
                // Not `[..].map(f32s)`: the compiler left that a call per hit.
                let f = f32s::<R>;
                components = [f(c.emission), f(c.ambient), f(c.diffuse), f(c.specular)];
                match seen.quadrant {
                    Quadrant::Ambient => components[1],
                    Quadrant::Diffuse => components[2],
                    Quadrant::Specular => components[3],
                    Quadrant::Combined => prepared.fog::<f32>(f32s::<R>(c.total()), sp.p, depth),
                }
            }
            Mode::Unlit => {
                let d = f32s::<R>(material.diffuse) * texel.map_or(Vec3::ONE, |t| t.truncate());
                prepared.fog::<f32>(d, sp.p, depth)
            }
            Mode::Normals => f32s::<R>(n) * 0.5 + 0.5,
            Mode::Depth => Vec3::ZERO,
            Mode::Wireframe => {
                let c = self.edge_coverage::<R>(sp.prim_id, org, dir, at, seen.view) as f32;
                let background = Vec4::from(self.scene.image.background);
                return Sample {
                    color: background.lerp(Vec4::ONE, c).to_array(),
                    hit: Some(SampleHit {
                        depth: depth as f32,
                        normal: f32s::<R>(n),
                        components,
                    }),
                };
            }
            Mode::Primid => primid_color(sp.prim_id),
        };
        let alpha = match shading.mode {
            Mode::Lit | Mode::Unlit | Mode::Components => alpha,
            _ => 1.0,
        };
        Sample {
            color: [rgb.x, rgb.y, rgb.z, alpha],
            hit: Some(SampleHit {
                depth: depth as f32,
                normal: f32s::<R>(n),
                components,
            }),
        }
    }

    /// Wireframe: how much of the edge colour the sample at image position `at` (pixels, in
    /// `view`'s image) on primitive `prim_id` takes, in `[0, 1]`
    /// ([`triangle_coverage`], [`sphere_coverage`]).
    fn edge_coverage<R: Real>(
        &self,
        prim_id: u32,
        org: R::V3,
        dir: R::V3,
        at: Vec2,
        view: &Camera,
    ) -> f64 {
        let faces = self.scene.triangles.faces.len();
        let local = |p: DVec3| R::V3::of((p - self.accel.origin()).to_array());
        let wide = |v: R::V3| DVec3::from(v.to_array().map(R::wide));
        if prim_id as usize >= faces {
            let s = &self.scene.spheres[prim_id as usize - faces];
            let c = local(s.center);
            let rho = (org + dir * (c - org).dot(dir) - c).length();
            sphere_coverage((R::of(s.radius) - rho).wide(), view.pixel_size(wide(c)))
        } else {
            let f = &self.scene.triangles.faces[prim_id as usize];
            let v = self.scene.triangles.corners(f).map(|p| wide(local(p)));
            triangle_coverage(at.as_dvec2(), view.project_edges(v).into_iter().flatten())
        }
    }
}

/// A vector rounded to f32.
#[inline]
pub(super) fn f32s<R: Real>(v: R::V3) -> Vec3 {
    let [x, y, z] = v.to_array();
    Vec3::new(x.wide() as f32, y.wide() as f32, z.wide() as f32)
}
