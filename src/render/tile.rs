//! The tile driver: a tile of pixels, block by block of [`BLOCK`] x [`BLOCK`] pixels, each
//! block's samples made into rays, traced together, shaded by the frame's [`Kernel`] and
//! taken to the film by its [`Output`].

use std::ops::Range;

use glam::Vec2;

use super::depth::Span;
use super::trace::{Seen, Trace};
use super::{Mode, Renderer, BLOCK};
use crate::camera::{SamplePattern, ROW};
use crate::film::{Band, LayerSum, PixelHit, PixelSum, Sample};
use crate::geometry::Hit;

/// Where a sample was taken: its pixel (index in the band), which of the pixel's samples
/// it is, and where the pixel is seen from (its image position is kept beside, in
/// [`Block`]'s `at`).
#[derive(Clone, Copy)]
pub(super) struct SampleAt<'a> {
    pub(super) pixel: u32,
    pub(super) sample: u32,
    pub(super) seen: Seen<'a>,
}

impl SampleAt<'_> {
    /// The slot of this sample, sample `k` of its block.
    #[inline]
    pub(super) fn slot(&self, k: usize) -> Slot {
        Slot {
            sample: k as u32,
            pixel: self.pixel,
        }
    }
}

/// Where a shaded sample goes: its index in its block and its pixel's in the band.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Slot {
    pub(super) sample: u32,
    pub(super) pixel: u32,
}

/// A block's samples as they are traced: where each is taken, its ray and its hit, and
/// what it shades to when its pixel adds them up. Kept from block to block (no allocation
/// per block or tile).
pub(super) struct Block<'a, R: Trace, S> {
    samples: Vec<SampleAt<'a>>,
    /// Image positions, pixels: the camera makes the rays of a run of them at once.
    at: Vec<Vec2>,
    rays: Vec<R::Ray>,
    hits: Vec<Option<Hit<R>>>,
    shaded: Vec<S>,
}

impl<R: Trace, S> Default for Block<'_, R, S> {
    fn default() -> Self {
        Block {
            samples: Vec::new(),
            at: Vec::new(),
            rays: Vec::new(),
            hits: Vec::new(),
            shaded: Vec::new(),
        }
    }
}

/// Where a block's samples were taken: [`Centres`] or [`Listed`].
pub(super) trait Taken<'a>: Copy {
    /// The number of samples.
    fn len(&self) -> usize;
    /// Calls `f` with each sample in order, along `rays` to `hits`.
    fn for_each<'b, R: Trace>(
        &self,
        rays: &'b [R::Ray],
        hits: &'b [Option<Hit<R>>],
        f: impl FnMut(TracedSample<'b, 'a, R>),
    );
    /// Each sample's place, when they are listed.
    fn listed(&self) -> Option<&[SampleAt<'a>]>;
    /// The pixel centres, when the samples are those of [`Centres`].
    fn centres(&self) -> Option<&Centres<'a>>;
}

/// One sample at the centre of each pixel `(x, y)` of `rect` (`[x0, y0, x1, y1]`), row by
/// row, all seen through `seen`'s camera: the band's pixel `(y - top) * width + x - left`.
#[derive(Clone, Copy)]
pub(super) struct Centres<'a> {
    rect: [u32; 4],
    top: u32,
    left: u32,
    width: usize,
    seen: Seen<'a>,
}

impl<'a> Taken<'a> for Centres<'a> {
    #[inline]
    fn len(&self) -> usize {
        let [x0, y0, x1, y1] = self.rect;
        (x1 - x0) as usize * (y1 - y0) as usize
    }

    /// A loop per row: no sample's place stored or read.
    #[inline(always)]
    fn for_each<'b, R: Trace>(
        &self,
        rays: &'b [R::Ray],
        hits: &'b [Option<Hit<R>>],
        mut f: impl FnMut(TracedSample<'b, 'a, R>),
    ) {
        let [x0, y0, x1, _] = self.rect;
        let n = self.len();
        let w = (x1 - x0) as usize;
        let rows = rays[..n].chunks_exact(w).zip(hits[..n].chunks_exact(w));
        for (y, (rays, hits)) in (y0..).zip(rows) {
            let row = (y - self.top) as usize * self.width;
            let k0 = (y - y0) as usize * w;
            for (i, (ray, hit)) in rays.iter().zip(hits).enumerate() {
                let x = x0 + i as u32;
                f(TracedSample {
                    k: k0 + i,
                    at: SampleAt {
                        pixel: (row + (x - self.left) as usize) as u32,
                        sample: 0,
                        seen: self.seen,
                    },
                    pos: Vec2::new(x as f32, y as f32) + Vec2::splat(0.5),
                    ray,
                    hit: hit.as_ref(),
                });
            }
        }
    }

    fn listed(&self) -> Option<&[SampleAt<'a>]> {
        None
    }

    fn centres(&self) -> Option<&Centres<'a>> {
        Some(self)
    }
}

impl Centres<'_> {
    /// Each row's first sample and the band's pixels of the row.
    #[inline]
    pub(super) fn rows(&self) -> impl Iterator<Item = (usize, Range<usize>)> + '_ {
        let [x0, y0, x1, y1] = self.rect;
        let w = (x1 - x0) as usize;
        (y0..y1).map(move |y| {
            let first = (y - self.top) as usize * self.width + (x0 - self.left) as usize;
            ((y - y0) as usize * w, first..first + w)
        })
    }
}

/// Sample `k` taken at `samples[k]`, image position `at[k]`.
#[derive(Clone, Copy)]
pub(super) struct Listed<'s, 'a> {
    samples: &'s [SampleAt<'a>],
    at: &'s [Vec2],
}

impl<'a> Taken<'a> for Listed<'_, 'a> {
    #[inline]
    fn len(&self) -> usize {
        self.samples.len()
    }

    #[inline(always)]
    fn for_each<'b, R: Trace>(
        &self,
        rays: &'b [R::Ray],
        hits: &'b [Option<Hit<R>>],
        mut f: impl FnMut(TracedSample<'b, 'a, R>),
    ) {
        let n = self.len();
        // One length for all: no bounds check per sample.
        let (at, rays, hits) = (&self.at[..n], &rays[..n], &hits[..n]);
        let each = self.samples.iter().zip(at).zip(rays.iter().zip(hits));
        for (k, ((s, pos), (ray, hit))) in each.enumerate() {
            f(TracedSample {
                k,
                at: *s,
                pos: *pos,
                ray,
                hit: hit.as_ref(),
            });
        }
    }

    fn listed(&self) -> Option<&[SampleAt<'a>]> {
        Some(self.samples)
    }

    fn centres(&self) -> Option<&Centres<'a>> {
        None
    }
}

/// A block's traced samples, as a kernel shades them: sample `k` is taken as `taken` says,
/// along `rays[k]`, and meets `hits[k]`.
pub(super) struct Traced<'b, 'a, R: Trace, T> {
    taken: T,
    rays: &'b [R::Ray],
    hits: &'b [Option<Hit<R>>],
    _at: std::marker::PhantomData<&'a ()>,
}

/// A row of a block of pixel centres ([`Traced::centre_rows`]): the band's pixels, their
/// rays and hits.
pub(super) type Row<'b, R> = (Range<usize>, &'b [<R as Trace>::Ray], &'b [Option<Hit<R>>]);

/// One traced sample of a block ([`Traced::for_each`]).
pub(super) struct TracedSample<'b, 'a, R: Trace> {
    /// Its index in the block.
    k: usize,
    /// Where it was taken.
    pub(super) at: SampleAt<'a>,
    /// Its image position in the image of `at`'s camera, pixels.
    pub(super) pos: Vec2,
    pub(super) ray: &'b R::Ray,
    /// Its hit (`None` for a miss).
    pub(super) hit: Option<&'b Hit<R>>,
}

impl<R: Trace> TracedSample<'_, '_, R> {
    /// The slot its shaded sample goes to.
    #[inline]
    pub(super) fn slot(&self) -> Slot {
        self.at.slot(self.k)
    }
}

impl<'b, 'a, R: Trace, T: Taken<'a>> Traced<'b, 'a, R, T> {
    /// Calls `f` with each of the block's samples in order, with its position, ray and hit.
    #[inline(always)]
    pub(super) fn for_each(&self, f: impl FnMut(TracedSample<'b, 'a, R>)) {
        self.taken.for_each(self.rays, self.hits, f);
    }

    /// The block's rows when its samples are pixel centres ([`Centres`], one per pixel):
    /// each row's pixels in the band, rays and hits. `None` for listed samples.
    #[inline]
    pub(super) fn centre_rows(&self) -> Option<impl Iterator<Item = Row<'b, R>> + '_> {
        let (rays, hits) = (self.rays, self.hits);
        let rows = self.taken.centres()?.rows();
        Some(rows.map(move |(k, pixels)| {
            let w = pixels.len();
            (pixels, &rays[k..k + w], &hits[k..k + w])
        }))
    }
}

/// A per-mode kernel: shades a block's traced samples (taken through cameras that live
/// for `'a`).
pub(super) trait Kernel<'a, R: Trace> {
    /// What a sample shades to.
    type Shaded: Shaded;
    /// What a sample that hits nothing shades to in `r`'s frame.
    fn miss(&self, r: &Renderer) -> Self::Shaded;
    /// Shades every sample of `block`, misses too, into `sink` (some may wait in the kernel
    /// for others to be shaded with, until [`Kernel::flush`]).
    fn shade<O: Output, T: Taken<'a>>(
        &mut self,
        r: &Renderer,
        block: &Traced<'_, 'a, R, T>,
        sink: &mut Sink<'_, '_, Self::Shaded, O>,
    );
    /// Shades every sample of `block` as a miss: a block none of whose rays can hit
    /// anything (not traced).
    fn misses<O: Output>(&mut self, block: &Centres, sink: &mut Sink<'_, '_, Self::Shaded, O>) {
        for (k, pixels) in block.rows() {
            sink.put_misses(k, pixels);
        }
    }
    /// Shades the samples still waiting.
    fn flush<O: Output>(&mut self, _r: &Renderer, _sink: &mut Sink<'_, '_, Self::Shaded, O>) {}
    /// The span of depth shading's quantity over the hits shaded (empty in other modes).
    fn span(&self) -> Span {
        Span::EMPTY
    }
}

/// What a kernel shades a sample to.
pub(super) trait Shaded: Copy + Default {
    /// Stores pixel `i` of `band` from this, its one sample.
    fn store(&self, band: &mut Band, i: usize);
    /// Adds this to its pixel's sums (`layers` when the film has them).
    fn add_to(&self, pixel: &mut PixelSum, layers: Option<&mut LayerSum>);
    /// The colour [`Shaded::store`] writes for this, a miss (it writes an infinite depth
    /// and zero layers besides).
    fn miss_color(&self) -> [f32; 4];
    /// Stores pixel `i` of `band` from its one sample, a miss whose resolved colour is
    /// `color` ([`Shaded::miss_color`]).
    #[inline]
    fn store_miss(band: &mut Band, i: usize, color: [f32; 4]) {
        band.set_miss(i, color);
    }
    /// [`Shaded::store_miss`] of each of the band's `pixels`.
    #[inline]
    fn store_misses(band: &mut Band, pixels: Range<usize>, color: [f32; 4]) {
        band.set_misses(pixels, color);
    }
}

impl Shaded for Sample {
    #[inline]
    fn store(&self, band: &mut Band, i: usize) {
        band.set_sample(i, self);
    }
    #[inline]
    fn add_to(&self, pixel: &mut PixelSum, layers: Option<&mut LayerSum>) {
        pixel.add(self);
        if let Some(l) = layers {
            l.add(self);
        }
    }
    #[inline]
    fn miss_color(&self) -> [f32; 4] {
        self.resolve().0
    }
}

/// A frame's miss: what a sample that hits nothing shades to, and the colour its pixel
/// stores when it is the pixel's one sample ([`Shaded::miss_color`]), made once per tile.
#[derive(Clone, Copy)]
pub(super) struct Miss<S> {
    sample: S,
    color: [f32; 4],
}

/// How shaded samples reach the film.
pub(super) trait Output: Copy + Sync {
    /// Whether a block's samples must all be shaded before the next block is traced.
    const PER_BLOCK: bool;
    /// Takes the sample of `slot`, shaded to `s`; `shaded` has one entry per sample of the
    /// block when [`Output::PER_BLOCK`].
    fn put<S: Shaded>(self, band: &mut Band, shaded: &mut [S], slot: Slot, s: S);
    /// [`Output::put`] of a miss.
    fn put_miss<S: Shaded>(self, band: &mut Band, shaded: &mut [S], slot: Slot, miss: &Miss<S>);
    /// Writes the block's pixels, once all its `samples` are put.
    fn end_block<S: Shaded>(self, band: &mut Band, shaded: &[S], samples: &[SampleAt]);
    /// [`Output::put_miss`] of the block's samples `k..` of the band's `pixels`, one each.
    fn put_misses<S: Shaded>(
        self,
        band: &mut Band,
        shaded: &mut [S],
        k: usize,
        pixels: Range<usize>,
        miss: &Miss<S>,
    );
}

/// One sample per pixel: each goes straight into the band as it is shaded.
#[derive(Clone, Copy)]
pub(super) struct Direct;

impl Output for Direct {
    const PER_BLOCK: bool = false;
    #[inline]
    fn put<S: Shaded>(self, band: &mut Band, _: &mut [S], slot: Slot, s: S) {
        s.store(band, slot.pixel as usize);
    }
    #[inline]
    fn put_miss<S: Shaded>(self, band: &mut Band, _: &mut [S], slot: Slot, miss: &Miss<S>) {
        S::store_miss(band, slot.pixel as usize, miss.color);
    }
    fn end_block<S: Shaded>(self, _: &mut Band, _: &[S], _: &[SampleAt]) {}
    #[inline]
    fn put_misses<S: Shaded>(
        self,
        band: &mut Band,
        _: &mut [S],
        _: usize,
        pixels: Range<usize>,
        miss: &Miss<S>,
    ) {
        S::store_misses(band, pixels, miss.color);
    }
}

/// Several samples per pixel: a block's samples are kept as they are shaded, then each
/// pixel adds its own in their order (so a crop is exactly the whole image's window) and
/// writes what they resolve to.
#[derive(Clone, Copy)]
pub(super) struct Sums {
    /// Whether the film has normal and component layers.
    pub(super) layers: bool,
    /// Samples per pixel.
    pub(super) spp: usize,
}

impl Output for Sums {
    const PER_BLOCK: bool = true;
    #[inline]
    fn put<S: Shaded>(self, _: &mut Band, shaded: &mut [S], slot: Slot, s: S) {
        shaded[slot.sample as usize] = s;
    }
    #[inline]
    fn put_miss<S: Shaded>(self, _: &mut Band, shaded: &mut [S], slot: Slot, miss: &Miss<S>) {
        shaded[slot.sample as usize] = miss.sample;
    }
    fn put_misses<S: Shaded>(
        self,
        _: &mut Band,
        shaded: &mut [S],
        k: usize,
        pixels: Range<usize>,
        miss: &Miss<S>,
    ) {
        shaded[k..k + pixels.len()].fill(miss.sample);
    }
    fn end_block<S: Shaded>(self, band: &mut Band, shaded: &[S], samples: &[SampleAt]) {
        let spp = self.spp;
        for (shaded, at) in shaded.chunks_exact(spp).zip(samples.chunks_exact(spp)) {
            let (mut pixel, mut layers) = (PixelSum::default(), LayerSum::default());
            for s in shaded {
                s.add_to(&mut pixel, self.layers.then_some(&mut layers));
            }
            band.set(at[0].pixel as usize, &pixel, self.layers.then_some(&layers));
        }
    }
}

/// Where a kernel puts a block's shaded samples: the frame's output, the band and the
/// block's kept samples.
pub(super) struct Sink<'s, 'b, S, O> {
    output: O,
    pub(super) band: &'s mut Band<'b>,
    shaded: &'s mut [S],
    miss: Miss<S>,
    spp: usize,
}

impl<S: Shaded, O: Output> Sink<'_, '_, S, O> {
    /// Takes the sample of `slot`, shaded to `s`.
    #[inline]
    pub(super) fn put(&mut self, slot: Slot, s: S) {
        self.output.put(self.band, self.shaded, slot, s);
    }

    /// Takes the sample of `slot`, a miss.
    #[inline]
    pub(super) fn put_miss(&mut self, slot: Slot) {
        self.output
            .put_miss(self.band, self.shaded, slot, &self.miss);
    }

    /// Takes the block's samples `k..` of the band's `pixels`, one each, all misses.
    #[inline]
    pub(super) fn put_misses(&mut self, k: usize, pixels: Range<usize>) {
        self.output
            .put_misses(self.band, self.shaded, k, pixels, &self.miss);
    }

    /// Keeps depth shading's quantity `q` of sample `sample` of the band's pixel `pixel` in
    /// the film, to be coloured once the range is known.
    #[inline]
    pub(super) fn defer(&mut self, pixel: u32, sample: u32, q: f32) {
        self.band.quantity[pixel as usize * self.spp + sample as usize] = q;
    }
}

/// Traces and shades the tile `rect` of the band `band` (rows from `rect`'s top, columns
/// from `rx0`) with `kernel`, each block of pixels' samples traced together, and writes
/// its pixels through `output`.
pub(super) fn tile<'s, R: Trace, K: Kernel<'s, R>, O: Output>(
    r: &'s Renderer,
    rect: [u32; 4],
    rx0: u32,
    block: &mut Block<'s, R, K::Shaded>,
    kernel: &mut K,
    output: O,
    band: &mut Band,
) {
    let [x0, y0, x1, y1] = rect;
    let spp = r.scene.image.samples as usize;
    let mosaic = r.scene.shading.mode == Mode::Components;
    let pattern = SamplePattern::new(spp as u32);
    let miss = kernel.miss(r);
    let miss = Miss {
        sample: miss,
        color: miss.miss_color(),
    };
    let Block {
        samples,
        at,
        rays,
        hits,
        shaded,
    } = block;
    let centres = spp == 1 && !mosaic;
    for by in (y0..y1).step_by(BLOCK as usize) {
        for bx in (x0..x1).step_by(BLOCK as usize) {
            let rect = [bx, by, (bx + BLOCK).min(x1), (by + BLOCK).min(y1)];
            samples.clear();
            at.clear();
            if centres {
                // The common case: each pixel's one sample at its centre (`pattern.offset`
                // of one sample), its place known from its index.
                let taken = Centres {
                    rect,
                    top: y0,
                    left: rx0,
                    width: band.width,
                    seen: r.view_of(bx, by).0,
                };
                if R::culls(r) && !r.bounds.may_meet_block(&r.camera, rect) {
                    // No ray of the block can hit anything: none is made.
                    if !band.hits.is_empty() {
                        for (_, pixels) in taken.rows() {
                            band.hits[pixels].fill(PixelHit::MISS);
                        }
                    }
                    let mut sink = Sink {
                        output,
                        band,
                        shaded: &mut [],
                        miss,
                        spp,
                    };
                    kernel.misses(&taken, &mut sink);
                    continue;
                }
                R::centre_rays(&r.camera, rect, rays);
                let block = (&mut *rays, &mut *hits, &mut *shaded);
                shade_block(r, taken, block, kernel, (output, miss), band);
                continue;
            }
            take_samples(r, rect, (y0, rx0), &pattern, band.width, samples, at);
            rays.clear();
            if mosaic {
                // The rays of each run of samples seen through one camera (one for each
                // quadrant).
                let mut start = 0;
                while let Some(s) = samples.get(start) {
                    let view = s.seen.view;
                    let run = samples[start..]
                        .iter()
                        .take_while(|s| std::ptr::eq(s.seen.view, view))
                        .count();
                    R::rays(view, &at[start..start + run], rays);
                    start += run;
                }
            } else {
                R::rays(&r.camera, at, rays);
            }
            let taken = Listed { samples, at };
            let block = (&mut *rays, &mut *hits, &mut *shaded);
            shade_block(r, taken, block, kernel, (output, miss), band);
        }
    }
    let mut sink = Sink {
        output,
        band,
        shaded: &mut [],
        miss,
        spp,
    };
    kernel.flush(r, &mut sink);
}

/// A block's rays, hits and shaded samples ([`Block`]'s).
type Buffers<'v, R, S> = (
    &'v mut Vec<<R as Trace>::Ray>,
    &'v mut Vec<Option<Hit<R>>>,
    &'v mut Vec<S>,
);

/// Traces the block's `rays` (taken as `taken` says) to `hits`, shades them with `kernel`
/// and takes them to `band` through `output` (`shaded` keeps them for a per-block output).
fn shade_block<'s, R: Trace, K: Kernel<'s, R>, O: Output, T: Taken<'s>>(
    r: &Renderer,
    taken: T,
    (rays, hits, shaded): Buffers<'_, R, K::Shaded>,
    kernel: &mut K,
    (output, miss): (O, Miss<K::Shaded>),
    band: &mut Band,
) {
    let spp = r.scene.image.samples as usize;
    hits.resize(rays.len(), None);
    R::hits(r, rays, hits);
    let traced = Traced {
        taken,
        rays,
        hits,
        _at: std::marker::PhantomData,
    };
    if !band.hits.is_empty() {
        nearest_hits(r, spp, &traced, band);
    }
    if O::PER_BLOCK {
        shaded.clear();
        shaded.resize(taken.len(), K::Shaded::default());
    }
    let mut sink = Sink {
        output,
        band,
        shaded: &mut shaded[..],
        miss,
        spp,
    };
    kernel.shade(r, &traced, &mut sink);
    if O::PER_BLOCK {
        kernel.flush(r, &mut sink);
        let samples = taken
            .listed()
            .expect("several samples per pixel are listed");
        output.end_block(band, shaded, samples);
    }
}

/// The samples of the block `rect` (`[x0, y0, x1, y1]`) of a tile of a band whose top row
/// is `top` and first column `left` (rows of `width` pixels), pixel by pixel, each pixel's
/// by `pattern`: where each is taken into `samples`, its image position (in its view's
/// image) into `at`.
fn take_samples<'a>(
    r: &'a Renderer,
    [bx, by, bx1, by1]: [u32; 4],
    (top, left): (u32, u32),
    pattern: &SamplePattern,
    width: usize,
    samples: &mut Vec<SampleAt<'a>>,
    at: &mut Vec<Vec2>,
) {
    let spp = r.scene.image.samples as usize;
    for y in by..by1 {
        let xs = bx..bx1;
        let row = (y - top) as usize * width;
        let pixel = |x: u32| (row + (x - left) as usize) as u32;
        let first = at.len();
        at.resize(first + xs.len() * spp, Vec2::ZERO);
        // The pattern makes at most `ROW` pixels' samples at a time.
        for (x, row) in (bx..).step_by(ROW).zip(at[first..].chunks_mut(ROW * spp)) {
            pattern.row(x, y, row);
        }
        for (x, offsets) in xs.zip(at[first..].chunks_mut(spp)) {
            let (seen, px, py) = r.view_of(x, y);
            let corner = Vec2::new(px as f32, py as f32);
            for (k, o) in (0..).zip(offsets) {
                *o = corner + *o;
                samples.push(SampleAt {
                    pixel: pixel(x),
                    sample: k,
                    seen,
                });
            }
        }
    }
}

/// Stores each pixel's nearest hit in `band.hits`: its samples are `spp` consecutive
/// ones of the block, traced along `rays` to `hits`; the nearest is that of the least
/// z-depth of its point ([`Trace::point`]), the first in a tie.
fn nearest_hits<'a, R: Trace, T: Taken<'a>>(
    r: &Renderer,
    spp: usize,
    traced: &Traced<'_, 'a, R, T>,
    band: &mut Band,
) {
    if spp == 1 {
        // Each pixel's one sample: its hit, if any, is the nearest (a finite point's z).
        traced.for_each(|t| {
            band.hits[t.at.pixel as usize] = match t.hit {
                Some(hit) => PixelHit {
                    prim_id: r.accel.prim_id(hit),
                    point: R::point(r, hit, t.ray),
                },
                None => PixelHit::MISS,
            };
        });
        return;
    }
    let samples = (traced.taken.listed()).expect("several samples per pixel are listed");
    let pixels = samples.chunks_exact(spp).zip(
        traced
            .rays
            .chunks_exact(spp)
            .zip(traced.hits.chunks_exact(spp)),
    );
    for (at, (rays, hits)) in pixels {
        let forward = at[0].seen.view.forward;
        let mut nearest = (f64::INFINITY, PixelHit::MISS);
        for (ray, hit) in rays.iter().zip(hits) {
            if let Some(hit) = hit {
                let point = R::point(r, hit, ray);
                let z = point.dot(forward).abs();
                if z < nearest.0 {
                    let prim_id = r.accel.prim_id(hit);
                    nearest = (z, PixelHit { prim_id, point });
                }
            }
        }
        band.hits[at[0].pixel as usize] = nearest.1;
    }
}
