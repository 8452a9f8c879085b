//! The kernels of `lit` and `components`: hits lit in batches, the lights evaluated for
//! several hits at once (SIMD lanes in f32). Each hit's colour is that of the hit alone,
//! bit for bit, whatever the others in its batch.

use glam::{Vec2, Vec4};

use super::hit::f32s;
use super::shading::colored;
use super::tile::{Kernel, Output, Shaded, Sink, Slot, Taken, Traced};
use super::trace::{Seen, Trace};
use super::Renderer;
use crate::film::{fill_misses, Band, LayerSum, PixelSum, Sample, SampleHit};
use crate::geometry::{Hit, SurfacePoint};
use crate::real::{Lanes, Real, Vector};
use crate::shade::{Lights, Material};

/// Hits lit together by [`LitTotals`].
const TOTALS: usize = 8;
/// Hits lit together by [`LitTerms`].
const TERMS: usize = 4;

/// `lit` for a film of colour alone, without textures: hits lit [`TOTALS`] at a time, their
/// surfaces in lanes ([`Trace::lit_points`]), the colour alone
/// ([`Lights::shade_lanes_total`]), depth cued.
pub(super) struct LitTotals<R: Trace> {
    /// Each waiting hit, its ray and slot; the first `len` are in use.
    hit: [Hit<R>; TOTALS],
    ray: [R::Ray; TOTALS],
    slot: [Slot; TOTALS],
    /// The materials of the hits with a vertex colour ([`colored`]).
    own: [Material<R>; TOTALS],
    len: usize,
}

impl<R: Trace> Default for LitTotals<R> {
    fn default() -> Self {
        let (zero, none) = (R::V3::ZERO, R::zero());
        let material = Material {
            emission: zero,
            ambient: zero,
            diffuse: zero,
            alpha: none,
            specular: zero,
            shininess: none,
        };
        LitTotals {
            hit: [Hit::default(); TOTALS],
            ray: [R::Ray::default(); TOTALS],
            slot: [Slot::default(); TOTALS],
            own: [material; TOTALS],
            len: 0,
        }
    }
}

/// A sample of [`LitTotals`]: its colour and its hit's planar depth (NaN for a miss), the
/// [`Sample`] of that colour and depth, no normal or components, in 20 bytes.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Total {
    color: [f32; 4],
    depth: f32,
}

impl Total {
    /// The sample it stands for.
    #[inline]
    fn sample(&self) -> Sample {
        Sample {
            color: self.color,
            hit: (!self.depth.is_nan()).then(|| SampleHit {
                depth: self.depth,
                ..SampleHit::default()
            }),
        }
    }
}

impl Shaded for Total {
    #[inline]
    fn store(&self, band: &mut Band, i: usize) {
        if self.color[3] == 1.0 && !band.has_layers() && !self.depth.is_nan() {
            // [`Sample::resolve`]'s opaque case, without the sample.
            band.color[i] = (Vec4::ZERO + Vec4::from(self.color)).to_array();
            band.depth[i] = self.depth;
        } else {
            band.set_sample(i, &self.sample());
        }
    }
    #[inline]
    fn add_to(&self, pixel: &mut PixelSum, layers: Option<&mut LayerSum>) {
        self.sample().add_to(pixel, layers);
    }
    #[inline]
    fn miss_color(&self) -> [f32; 4] {
        self.sample().resolve().0
    }
}

impl<R: Trace> LitTotals<R> {
    /// Lights the waiting hits (lanes beyond them repeat the last) and puts each one's
    /// sample in its slot.
    #[inline(never)]
    fn light<S: Output>(&mut self, r: &Renderer, sink: &mut Sink<'_, '_, Total, S>) {
        let prepared = R::shading(r);
        let k = self.len;
        let last = (self.hit[k - 1], self.ray[k - 1]);
        self.hit[k..].fill(last.0);
        self.ray[k..].fill(last.1);
        let s = R::lit_points(r, &self.hit, &self.ray);
        let (n, back) = prepared.facing_lanes(s.n, s.back_facing);
        let side = |l: usize| (s.material[l], back >> l & 1 == 1);
        // One scene material for all: read once, not per lane.
        let used = (1u32 << k) - 1;
        let shared = s.color[..k].iter().all(Option::is_none)
            && s.material[1..k].iter().all(|&m| m == s.material[0])
            && (back & used == 0 || back & used == used);
        let (one, each): ([&Material<R>; 1], [&Material<R>; TOTALS]);
        let materials: &[&Material<R>] = if shared {
            let (material, back) = side(0);
            one = [prepared.material(material, back)];
            &one
        } else {
            for (l, c) in s.color.iter().enumerate().take(k) {
                if let Some(c) = c {
                    let (material, back) = side(l);
                    self.own[l] = colored(prepared.material(material, back), *c);
                }
            }
            each = std::array::from_fn(|l| {
                let l = l.min(k - 1);
                match s.color[l] {
                    None => {
                        let (material, back) = side(l);
                        prepared.material(material, back)
                    }
                    Some(_) => &self.own[l],
                }
            });
            &each
        };
        let lights: &Lights<R> = &prepared.lights;
        let total = lights.shade_lanes_total(s.p, n, materials, &prepared.model);
        let along = prepared.along_view(s.p);
        let (total, along) = (total.map(lanes_of::<R>), lanes_of::<R>(along));
        let opaque = materials.iter().all(|m| m.alpha == R::one());
        if !S::PER_BLOCK && !sink.band.has_layers() && opaque && !prepared.fogs() {
            // One opaque sample per pixel, no fog, no layers: each hit's colour and depth
            // written in place, what [`Total::store`] writes (a NaN depth as a miss's).
            let Band { color, depth, .. } = &mut *sink.band;
            // One length for both: one bounds check a pixel.
            let len = color.len().min(depth.len());
            let (color, depth) = (&mut color[..len], &mut depth[..len]);
            for (l, slot) in self.slot.iter().enumerate().take(k) {
                let rgb = f32s::<R>(R::V3::new(total[0][l], total[1][l], total[2][l]));
                let d = along[l].abs().wide() as f32;
                let i = slot.pixel as usize;
                color[i] = (Vec4::ZERO + rgb.extend(1.0)).to_array();
                depth[i] = if d.is_nan() { f32::INFINITY } else { d };
            }
            self.len = 0;
            return;
        }
        for (l, slot) in self.slot.iter().enumerate().take(k) {
            let rgb = R::V3::new(total[0][l], total[1][l], total[2][l]);
            let depth = along[l].abs().wide();
            let at = || R::V3::new(s.p[0].lane(l), s.p[1].lane(l), s.p[2].lane(l));
            let rgb = prepared.fog_at::<f32>(f32s::<R>(rgb), at, depth);
            let alpha = materials[l.min(materials.len() - 1)].alpha;
            let s = Total {
                color: [rgb.x, rgb.y, rgb.z, alpha.wide() as f32],
                depth: depth as f32,
            };
            sink.put(*slot, s);
        }
        self.len = 0;
    }
}

/// The lanes of `v` as an array.
#[inline(always)]
fn lanes_of<R: Real>(v: R::V8) -> [R; TOTALS] {
    std::array::from_fn(|i| v.lane(i))
}

impl<'a, R: Trace> Kernel<'a, R> for LitTotals<R> {
    type Shaded = Total;

    fn miss(&self, r: &Renderer) -> Total {
        Total {
            color: r.miss().color,
            depth: f32::NAN,
        }
    }

    fn shade<O: Output, T: Taken<'a>>(
        &mut self,
        r: &Renderer,
        block: &Traced<'_, 'a, R, T>,
        sink: &mut Sink<'_, '_, Total, O>,
    ) {
        if !O::PER_BLOCK && !sink.band.has_layers() {
            if let Some(rows) = block.centre_rows() {
                // One sample per pixel, straight into the band, row by row: the row's
                // pixels written as misses at once, its hits over them as they are lit.
                let miss = Kernel::<R>::miss(self, r).miss_color();
                for (row, rays, hits) in rows {
                    let band = &mut *sink.band;
                    fill_misses(
                        &mut band.color[row.clone()],
                        &mut band.depth[row.clone()],
                        miss,
                    );
                    for ((i, ray), hit) in row.zip(rays).zip(hits) {
                        let Some(hit) = hit else {
                            continue;
                        };
                        let slot = Slot {
                            sample: 0,
                            pixel: i as u32,
                        };
                        let l = self.len % TOTALS;
                        (self.hit[l], self.ray[l], self.slot[l]) = (*hit, *ray, slot);
                        self.len += 1;
                        if self.len == TOTALS {
                            self.light(r, sink);
                        }
                    }
                }
                return;
            }
        }
        block.for_each(|t| {
            let Some(hit) = t.hit else {
                sink.put_miss(t.slot());
                return;
            };
            // `len < TOTALS` always: the remainder only spares three bounds checks.
            let l = self.len % TOTALS;
            (self.hit[l], self.ray[l], self.slot[l]) = (*hit, *t.ray, t.slot());
            self.len += 1;
            if self.len == TOTALS {
                self.light(r, sink);
            }
        });
    }

    fn flush<O: Output>(&mut self, r: &Renderer, sink: &mut Sink<'_, '_, Total, O>) {
        if self.len > 0 {
            self.light(r, sink);
        }
    }
}

/// A hit waiting to be lit by [`LitTerms`]: its slot, image position and where it is seen
/// from, surface, and ray (origin, direction).
#[derive(Clone, Copy)]
struct Waiting<'a, R: Real> {
    slot: Slot,
    at: Vec2,
    seen: Seen<'a>,
    sp: SurfacePoint<R>,
    ends: (R::V3, R::V3),
}

/// `lit` with the terms apart (EXR layers, textures, the `components` mosaic): hits lit
/// [`TERMS`] at a time ([`Lights::shade_four`]), each then shaded as
/// [`Renderer::sample`] shades it with its lighting given.
pub(super) struct LitTerms<'a, R: Real> {
    waiting: [Option<Waiting<'a, R>>; TERMS],
    len: usize,
}

impl<R: Real> Default for LitTerms<'_, R> {
    fn default() -> Self {
        LitTerms {
            waiting: [None; TERMS],
            len: 0,
        }
    }
}

impl<R: Trace> LitTerms<'_, R> {
    /// Lights the waiting hits together and puts each one's sample in its slot.
    #[inline(never)]
    fn light<S: Output>(&mut self, r: &Renderer, sink: &mut Sink<'_, '_, Sample, S>) {
        let prepared = R::shading(r);
        let waiting = &self.waiting[..self.len];
        // Lanes beyond the hits repeat the last one.
        let sp = |i: usize| {
            &waiting[i.min(waiting.len() - 1)]
                .as_ref()
                .expect("a waiting hit")
                .sp
        };
        let side = |i: usize| {
            let sp = sp(i);
            prepared.side(sp.n, sp.material, sp.back_facing, sp.color)
        };
        let [a, b, c, d] = [0, 1, 2, 3].map(side);
        let lit = prepared.lights.shade_four(
            [sp(0).p, sp(1).p, sp(2).p, sp(3).p],
            [a.0, b.0, c.0, d.0],
            [&a.1, &b.1, &c.1, &d.1],
            &prepared.model,
        );
        for (h, c) in waiting.iter().flatten().zip(lit) {
            let s = r.sample(&h.sp, h.ends.0, h.ends.1, h.at, &h.seen, Some(c));
            sink.put(h.slot, s);
        }
        self.len = 0;
    }
}

impl<'a, R: Trace> Kernel<'a, R> for LitTerms<'a, R> {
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
        let (tris, spheres) = (&r.scene.triangles, &r.scene.spheres);
        block.for_each(|t| {
            let Some(hit) = t.hit else {
                sink.put_miss(t.slot());
                return;
            };
            let (org, dir) = R::ends(t.ray);
            self.waiting[self.len] = Some(Waiting {
                slot: t.slot(),
                at: t.pos,
                seen: t.at.seen,
                sp: r.accel.surface(hit, org, dir, tris, spheres),
                ends: (org, dir),
            });
            self.len += 1;
            if self.len == TERMS {
                self.light(r, sink);
            }
        });
    }

    fn flush<O: Output>(&mut self, r: &Renderer, sink: &mut Sink<'_, '_, Sample, O>) {
        if self.len > 0 {
            self.light(r, sink);
        }
    }
}
