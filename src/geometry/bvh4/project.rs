//! A packet of rays from one origin (camera rays from the eye) seen as points of a plane in
//! front of it: ray `d` is `(x, y) = (d . R / d . F, d . U / d . F)` in a frame `R, U, F`,
//! and the packet's rays, [`COLUMNS`] to a row (a block of pixels, row by row), are kept as
//! the range of `x` over each column and of `y` over each row. A box in front of the origin
//! projects to a rectangle of that plane, and the rays that can meet the box are among those
//! of the columns and of the rows whose ranges meet it ([`Projection::rects`],
//! [`Projection::rays`]): a superset of them for any rays, as tight as the rays' grid is.

use glam::{DVec3, Vec3A, Vec4};
use wide::{f32x8, CmpGe, CmpGt, CmpLt};

use super::{groups_of, Mask, GROUPS, WORDS};

/// Rays to a row of a packet (ray `i` is in column `i % COLUMNS` and row `i / COLUMNS`):
/// half of each of four groups ([`super::ray_of`]).
pub const COLUMNS: usize = 16;
/// Rows of a full packet.
const ROWS: usize = super::PACKET / COLUMNS;

/// The margin, relative to `(M / f) (1 + |x|)`, by which a box's rectangle is widened (`M`
/// the box's largest coordinate from the origin, `f` its least `v . F`, `x` the rectangle's
/// coordinates), and by which the rays' ranges are (`M / f` taken as 1 for a ray, `|x|` the
/// largest of the packet). It covers the rounding of both sides with a wide margin: see
/// [`Projection::rects`].
const ETA: f32 = 1.0 / 65536.0;
/// A box is in front when its least `v . F` exceeds `TAU M`; the others are not projected.
const TAU: f32 = 1.0 / 1024.0;
/// A ray is projected when its `d . F` is at least `LEAN` times its largest coordinate.
const LEAN: f32 = 0.25;

/// Bit `32 (j / 2) + 4 (j % 2)` for each bit `j` of the index: a nibble of row bits spread
/// to the rows of a mask word (four rows of [`COLUMNS`] rays, two pairs of rows in groups of
/// 4 x 2, [`super::ray_of`]), where a row's columns are the bits `0x0f0f_0f0f` shifted by it.
const SPREAD: [u64; 16] = {
    let mut t = [0u64; 16];
    let mut n = 0;
    while n < 16 {
        let mut j = 0;
        while j < 4 {
            if n >> j & 1 != 0 {
                t[n] |= 1 << (32 * (j / 2) + 4 * (j % 2));
            }
            j += 1;
        }
        n += 1;
    }
    t
};

/// The frame of a packet and its rays' ranges per column and row.
#[derive(Clone, Copy)]
pub struct Projection {
    /// `R, U, F` by coordinate, splatted: `axes[a][k]` is coordinate `k` of vector `a`.
    axes: [[Vec4; 3]; 3],
    /// Per vector and coordinate, the planes of a box (`k` its least, `k + 3` its greatest
    /// coordinate `k`) where the vector's product with the box is least and greatest.
    low: [[usize; 3]; 3],
    high: [[usize; 3]; 3],
    /// The least and the greatest `x` of the rays of column `c`, lane `c % 8` of `[c / 8]`.
    cols: [[f32x8; 2]; 2],
    /// The least and the greatest `y` of the rays of row `r`, lane `r % 8` of `[r / 8]`.
    rows: [[f32x8; 2]; 2],
    /// Per group of eight rays, the least and greatest `x`, and `y`, of its rays.
    groups: [Vec4; GROUPS],
}

/// Four boxes' rectangles `[x0, x1] x [y0, y1]`, widened, lane by lane, and the lanes of
/// the boxes in front (bit per lane; the others have no rectangle).
pub struct Rects {
    x0: Vec4,
    x1: Vec4,
    y0: Vec4,
    y1: Vec4,
    /// The boxes in front, bit per lane.
    pub front: u32,
}

impl Projection {
    /// The projection of `rays` (all from one origin; at most [`super::PACKET`]), whose
    /// directions are also `dirs` by coordinate, by group ([`super::ray_of`]; lanes past
    /// the last ray repeat it); `None` when some ray leans too far from the frame's `F` (or is not
    /// finite). The frame: for rays through a pinhole camera's pixels, its forward, right
    /// and up directions (the column planes through the origin meet in the up line, the row
    /// planes in the right line), found from the four corner rays in f64; any frame serves
    /// (a worse one makes the ranges wider, never wrong).
    #[must_use]
    pub fn new(rays: &[(Vec3A, Vec3A)], dirs: &[[f32x8; GROUPS]; 3]) -> Option<Projection> {
        let [r, u, f] = frame(rays)?;
        let groups = groups_of(rays.len());
        let splat = |v: Vec3A| [v.x, v.y, v.z].map(f32x8::splat);
        let ([rx, ry, rz], [ux, uy, uz], [fx, fy, fz]) = (splat(r), splat(u), splat(f));
        let inf = f32x8::splat(f32::INFINITY);
        // Per column block (`g % 4`), the least and greatest `x` lane by lane.
        let mut blocks = [[inf; 4], [-inf; 4]];
        let (mut xs, mut ys) = ([f32x8::ZERO; GROUPS], [f32x8::ZERO; GROUPS]);
        let (mut bad, mut most) = (f32x8::ZERO, f32x8::ZERO);
        for g in 0..groups {
            let [dx, dy, dz] = [dirs[0][g], dirs[1][g], dirs[2][g]];
            let df = dx * fx + dy * fy + dz * fz;
            let big = dx.abs().fast_max(dy.abs()).fast_max(dz.abs());
            // Not `df < LEAN big`: a NaN is bad too.
            bad |= !df.cmp_ge(big * f32x8::splat(LEAN));
            let inv = f32x8::ONE / df;
            let x = (dx * rx + dy * ry + dz * rz) * inv;
            let y = (dx * ux + dy * uy + dz * uz) * inv;
            most = most.fast_max(x.abs()).fast_max(y.abs());
            let b = g % 4;
            blocks[0][b] = blocks[0][b].fast_min(x);
            blocks[1][b] = blocks[1][b].fast_max(x);
            (xs[g], ys[g]) = (x, y);
        }
        if bad.move_mask() != 0 {
            return None;
        }
        // The rays' own rounding (see `rects`).
        let most = most.to_array().into_iter().fold(0.0, f32::max);
        let w = ETA * (1.0 + most);
        // Each group's least and greatest x and y, eight groups at a time (a transpose puts
        // a group's lanes in one lane of eight vectors); groups past the last are empty.
        let mut ranges = [[
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ]; GROUPS];
        for eight in 0..groups.div_ceil(8) {
            let at = |v: &[f32x8; GROUPS]| {
                f32x8::transpose(std::array::from_fn(|j| v[(8 * eight + j).min(groups - 1)]))
            };
            let (tx, ty) = (at(&xs), at(&ys));
            let fold = |t: [f32x8; 8], f: fn(f32x8, f32x8) -> f32x8| {
                t[1..].iter().fold(t[0], |m, &v| f(m, v)).to_array()
            };
            let (x0, x1) = (fold(tx, f32x8::fast_min), fold(tx, f32x8::fast_max));
            let (y0, y1) = (fold(ty, f32x8::fast_min), fold(ty, f32x8::fast_max));
            for j in 0..8.min(groups - 8 * eight) {
                ranges[8 * eight + j] = [x0[j] - w, x1[j] + w, y0[j] - w, y1[j] + w];
            }
        }
        // A column's range from its block's lanes of both rows of a group; a row's from its
        // four groups' lanes of that row (lanes past the last ray repeat it), a row pair's
        // four groups folded lane by lane first.
        let halves = |v: f32x8, f: fn(f32, f32) -> f32| {
            let v = v.to_array();
            std::array::from_fn::<f32, 4, _>(|c| f(v[c], v[4 + c]))
        };
        let cols: [[f32x8; 2]; 2] = std::array::from_fn(|k| {
            let f = [f32::min, f32::max][k];
            std::array::from_fn(|h| {
                let (a, b) = (halves(blocks[k][2 * h], f), halves(blocks[k][2 * h + 1], f));
                f32x8::from([a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]])
            })
        });
        let (mut row_lo, mut row_hi) = ([f32::INFINITY; ROWS], [f32::NEG_INFINITY; ROWS]);
        for pair in 0..groups.div_ceil(4) {
            let four = &ys[4 * pair..(4 * pair + 4).min(groups)];
            let lo = four[1..]
                .iter()
                .fold(four[0], |m, &v| m.fast_min(v))
                .to_array();
            let hi = four[1..]
                .iter()
                .fold(four[0], |m, &v| m.fast_max(v))
                .to_array();
            let fold = |v: &[f32], f: fn(f32, f32) -> f32| f(f(v[0], v[1]), f(v[2], v[3]));
            for r in 0..2 {
                row_lo[2 * pair + r] = fold(&lo[4 * r..4 * r + 4], f32::min);
                row_hi[2 * pair + r] = fold(&hi[4 * r..4 * r + 4], f32::max);
            }
        }
        let rows = [row_lo, row_hi].map(|v| {
            [0, 1].map(|h| f32x8::from(std::array::from_fn::<f32, 8, _>(|l| v[8 * h + l])))
        });
        let w = f32x8::splat(w);
        let low = |v: Vec3A| [0, 1, 2].map(|k| if v[k] >= 0.0 { k } else { k + 3 });
        let high = |v: Vec3A| low(v).map(|k| (k + 3) % 6);
        Some(Projection {
            axes: [r, u, f].map(|v| [v.x, v.y, v.z].map(Vec4::splat)),
            low: [low(r), low(u), low(f)],
            high: [high(r), high(u), high(f)],
            cols: [cols[0].map(|v| v - w), cols[1].map(|v| v + w)],
            rows: [rows[0].map(|v| v - w), rows[1].map(|v| v + w)],
            groups: ranges.map(Vec4::from_array),
        })
    }

    /// The rectangles of four boxes, lane by lane, given as their planes minus the rays'
    /// origin (`[min x, min y, min z, max x, max y, max z]`, as [`super::Node4`]'s bounds).
    ///
    /// For `v` in a box, `v . A` lies between the sums of `A_k` times the box's planes
    /// chosen by the sign of `A_k` (`lo_A`, `hi_A`); with `lo_F > 0`, `x = v . R / v . F`
    /// is at least `lo_R / hi_F` or `lo_R / lo_F` (as `lo_R` is positive or not) and at most
    /// `hi_R / lo_F` or `hi_R / hi_F`. In f32 these are off by rounding: the planes minus the
    /// origin by `eps M`, the sums by `gamma_3 sqrt 3 M`, and the rays that the watertight
    /// test hits pass within the slab test's slack `2 gamma_3` of their distance `<= sqrt 3
    /// M` of the box (the premise of [`super::Bvh4::traverse`]): together less than
    /// `1.5e-6 M` on each of `v . R` and `v . F`, so less than `2e-6 (M / lo_F) (1 + |x|)` on
    /// `x` with the quotients' rounding (`lo_F > TAU M`); the margin `ETA = 1.5e-5` of that
    /// is seven times this. A ray's `x` is off by at most `22 eps (1 + |x|)` (`d . F >=
    /// LEAN` times its largest coordinate), inside the ranges' margin `ETA (1 + |x|)`. The
    /// column and row tests of [`Projection::rays`] are written to keep a NaN (a ray kept).
    #[inline(always)]
    #[must_use]
    pub fn rects(&self, rel: &[Vec4; 6]) -> Rects {
        let (r0, r1) = span(&self.axes[0], self.low[0], self.high[0], rel);
        let (u0, u1) = span(&self.axes[1], self.low[1], self.high[1], rel);
        let (f0, f1) = span(&self.axes[2], self.low[2], self.high[2], rel);
        let m = rel[0]
            .abs()
            .max(rel[1].abs())
            .max(rel[2].abs())
            .max(rel[3].abs().max(rel[4].abs()).max(rel[5].abs()));
        let front = f0.cmpgt(m * Vec4::splat(TAU)).bitmask();
        let (i0, i1) = (Vec4::ONE / f0, Vec4::ONE / f1);
        let zero = Vec4::ZERO;
        let low = |v: Vec4| v * Vec4::select(v.cmpge(zero), i1, i0);
        let high = |v: Vec4| v * Vec4::select(v.cmpge(zero), i0, i1);
        let (x0, x1, y0, y1) = (low(r0), high(r1), low(u0), high(u1));
        let most = x0.abs().max(x1.abs()).max(y0.abs().max(y1.abs()));
        let w = Vec4::splat(ETA) * m * i0 * (Vec4::ONE + most);
        Rects {
            x0: x0 - w,
            x1: x1 + w,
            y0: y0 - w,
            y1: y1 + w,
            front,
        }
    }

    /// The lanes of `rects` (bit per lane) whose rectangle meets the range of group `g`'s
    /// rays (a NaN keeps its lane).
    #[inline(always)]
    #[must_use]
    pub fn meets(&self, rects: &Rects, g: usize) -> u32 {
        let [x0, x1, y0, y1] = self.groups[g].to_array().map(Vec4::splat);
        let out = x0.cmpgt(rects.x1) | x1.cmplt(rects.x0) | y0.cmpgt(rects.y1) | y1.cmplt(rects.y0);
        !out.bitmask() & 15
    }

    /// The rays of `parent` whose column and row ranges meet rectangle `lane` of `rects`.
    #[inline(always)]
    #[must_use]
    pub fn rays(&self, rects: &Rects, lane: usize, parent: &Mask) -> Mask {
        // Out when wholly on one side; a NaN compares false and keeps the ray.
        let out = |[lo, hi]: &[[f32x8; 2]; 2], a: f32, b: f32| {
            let (a, b) = (f32x8::splat(a), f32x8::splat(b));
            let side = |h: usize| (lo[h].cmp_gt(b) | hi[h].cmp_lt(a)).move_mask() as u32;
            side(0) | (side(1) << 8)
        };
        let at = |v: &Vec4| v.as_ref()[lane];
        let cols = !out(&self.cols, at(&rects.x0), at(&rects.x1)) & 0xffff;
        let rows = !out(&self.rows, at(&rects.y0), at(&rects.y1));
        // Column block `b`'s four bits to byte `b` of a row of groups.
        let cols = u64::from(cols);
        let cols = (cols | cols << 8) & 0x00ff_00ff;
        let cols = (cols | cols << 4) & 0x0f0f_0f0f;
        std::array::from_fn(|w| parent[w] & (cols * SPREAD[(rows >> (4 * w)) as usize & 15]))
    }
}

/// The least and greatest of `v . A` over four boxes (`rel`, as [`Projection::rects`]), `A`
/// by coordinate in `axes`, `low` and `high` the planes where each product is least and
/// greatest.
#[inline(always)]
fn span(axes: &[Vec4; 3], low: [usize; 3], high: [usize; 3], rel: &[Vec4; 6]) -> (Vec4, Vec4) {
    (
        axes[0] * rel[low[0]] + axes[1] * rel[low[1]] + axes[2] * rel[low[2]],
        axes[0] * rel[high[0]] + axes[1] * rel[high[1]] + axes[2] * rel[high[2]],
    )
}

/// An orthonormal frame `R, U, F` (f32) for rays, `F` towards them; `None` for no rays or
/// rays whose directions cancel.
fn frame(rays: &[(Vec3A, Vec3A)]) -> Option<[Vec3A; 3]> {
    let rows = rays.len() / COLUMNS;
    let d = |i: usize| rays[i].1.as_dvec3();
    let ahead = d(0) + d(rays.len() - 1);
    let grid = (rows >= 2).then(|| {
        let (a, b) = (d(0), d(COLUMNS - 1));
        let (c, e) = (d((rows - 1) * COLUMNS), d(rows * COLUMNS - 1));
        let up = a.cross(c).cross(b.cross(e));
        let right = a.cross(b).cross(c.cross(e));
        let f = right.cross(up).normalize_or_zero();
        let f = if f.dot(ahead) < 0.0 { -f } else { f };
        let r = up.cross(f).normalize_or_zero();
        (f, r)
    });
    let (f, r) = match grid {
        Some((f, r)) if f != DVec3::ZERO && r != DVec3::ZERO => (f, r),
        _ => {
            let f = ahead.normalize_or_zero();
            (f, f.any_orthonormal_vector())
        }
    };
    if f == DVec3::ZERO {
        return None;
    }
    let u = f.cross(r);
    Some([r, u, f].map(DVec3::as_vec3a))
}

const _: () = assert!(ROWS == 16 && WORDS * 4 == ROWS && GROUPS == 2 * ROWS);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::bvh4::{bit_of, ray_of, PACKET};

    /// Floats in `[0, 1)` from `seed`.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A pinhole camera's rays through a `16 x rows` block of pixels, row by row, looking
    /// along `forward` with `up` and a pixel pitch of `pitch` (tangent units) from the
    /// block's top left at `(sx, sy)`; `jitter` moves each ray by up to that many pitches.
    fn block(
        forward: DVec3,
        up: DVec3,
        (sx, sy, pitch): (f64, f64, f64),
        rows: usize,
        jitter: &mut dyn FnMut() -> f64,
    ) -> Vec<(Vec3A, Vec3A)> {
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        (0..COLUMNS * rows)
            .map(|i| {
                let (c, r) = ((i % COLUMNS) as f64, (i / COLUMNS) as f64);
                let x = sx + pitch * (c + 0.5 + jitter());
                let y = sy - pitch * (r + 0.5 + jitter());
                let d = (forward + right * x + up * y).as_vec3a().normalize();
                (Vec3A::ZERO, d)
            })
            .collect()
    }

    fn dirs(rays: &[(Vec3A, Vec3A)]) -> [[f32x8; GROUPS]; 3] {
        std::array::from_fn(|k| {
            std::array::from_fn(|g| {
                f32x8::from(std::array::from_fn::<f32, 8, _>(|l| {
                    rays[ray_of(g, l).min(rays.len() - 1)].1[k]
                }))
            })
        })
    }

    /// Whether the ray from the origin along `d` meets the box `[lo, hi]` at some `t >= 0`,
    /// in f64 (exact for these inputs up to f64 rounding, far below f32's).
    fn meets(d: Vec3A, lo: [f32; 3], hi: [f32; 3]) -> bool {
        let (mut enter, mut exit) = (0.0f64, f64::INFINITY);
        for k in 0..3 {
            let (dk, a, b) = (f64::from(d[k]), f64::from(lo[k]), f64::from(hi[k]));
            if dk == 0.0 {
                if a > 0.0 || b < 0.0 {
                    return false;
                }
                continue;
            }
            let (t0, t1) = (a / dk, b / dk);
            enter = enter.max(t0.min(t1));
            exit = exit.min(t0.max(t1));
        }
        enter <= exit
    }

    /// Every ray that meets a box in front is in the box's mask, for pinhole blocks of
    /// every direction and pitch (up to 2 pixels of jitter, so not a grid) and boxes that
    /// graze them, are thin, far, near or straddle the eye's plane; and the masks drop
    /// most of the rays that miss.
    // Lanes of the boxes by index: the four boxes are the lanes of `rel`'s vectors.
    #[allow(clippy::needless_range_loop)]
    #[test]
    fn masks_hold_every_ray_that_meets_a_box() {
        let mut rnd = uniform(5);
        let (mut kept, mut met, mut dropped, mut behind) = (0u64, 0u64, 0u64, 0u64);
        for case in 0..600 {
            let unit = |rnd: &mut dyn FnMut() -> f64| {
                DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize()
            };
            let forward = unit(&mut rnd);
            let up = unit(&mut rnd);
            let pitch = [1e-4, 7.7e-4, 1e-2, 0.05][case % 4];
            let corner = (rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0, pitch);
            let amount = if case % 3 == 0 { 2.0 } else { 0.0 };
            let mut jitter = uniform(case as u64);
            let mut jitter = move || amount * (jitter() - 0.5);
            let rows = [16, 16, 8, 3][case % 4];
            let rays = block(forward, up, corner, rows, &mut jitter);
            let Some(view) = Projection::new(&rays, &dirs(&rays)) else {
                continue;
            };
            let mut all: Mask = [0; WORDS];
            for i in 0..rays.len() {
                all[bit_of(i) / 64] |= 1 << (bit_of(i) % 64);
            }
            for _ in 0..20 {
                // Four boxes around points along the block's rays, of sizes from a
                // thousandth of a pixel's footprint to many blocks.
                let mut rel = [Vec4::ZERO; 6];
                for lane in 0..4 {
                    let aim = rays[(rnd() * rays.len() as f64) as usize].1.as_dvec3();
                    let t = [1e-3, 0.1, 1.0, 100.0][lane] * (0.5 + rnd());
                    let at = aim * t + DVec3::new(rnd(), rnd(), rnd()) * t * pitch * 8.0;
                    let size = t * pitch * [1e-3, 0.3, 3.0, 40.0][(case + lane) % 4];
                    let half = DVec3::new(rnd(), rnd(), rnd()) * size;
                    let (lo, hi) = ((at - half).as_vec3(), (at + half).as_vec3());
                    for k in 0..3 {
                        rel[k][lane] = lo[k];
                        rel[k + 3][lane] = hi[k];
                    }
                }
                let rects = view.rects(&rel);
                for lane in 0..4 {
                    let lo = [0, 1, 2].map(|k| rel[k][lane]);
                    let hi = [3, 4, 5].map(|k| rel[k][lane]);
                    if rects.front & (1 << lane) == 0 {
                        behind += 1;
                        continue;
                    }
                    let mask = view.rays(&rects, lane, &all);
                    for (i, r) in rays.iter().enumerate() {
                        let inside = mask[bit_of(i) / 64] >> (bit_of(i) % 64) & 1 != 0;
                        if meets(r.1, lo, hi) {
                            assert!(inside, "case {case} lane {lane} ray {i}");
                            met += 1;
                        } else if inside {
                            kept += 1;
                        } else {
                            dropped += 1;
                        }
                    }
                }
            }
        }
        assert!(met > 100_000, "{met} rays met a box");
        assert!(
            dropped > 4 * kept,
            "{dropped} missing rays dropped, {kept} kept"
        );
        assert!(behind > 1000, "{behind} boxes not wholly in front");
    }

    /// For a pinhole block the frame is the camera's: each column's rays share their `x`
    /// and each row's their `y`, to the ranges' margin (a frame along the block's central
    /// ray instead spreads a column over pitches).
    #[test]
    fn pinhole_blocks_have_one_x_per_column_and_one_y_per_row() {
        let mut rnd = uniform(9);
        for case in 0..200 {
            let forward = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let up = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let pitch = 7.7e-4;
            let corner = (rnd() - 0.5, rnd() - 0.5, pitch);
            let rays = block(forward, up, corner, 16, &mut || 0.0);
            let view = Projection::new(&rays, &dirs(&rays)).expect("a block in front");
            for k in 0..2 {
                let [lo, hi] = [view.cols, view.rows][k].map(|h| h.map(f32x8::to_array));
                for c in 0..COLUMNS {
                    let width = hi[c / 8][c % 8] - lo[c / 8][c % 8];
                    // The ranges' margin is `2 ETA (1 + |x|)`, below a tenth of a pitch.
                    assert!(width < 0.25 * pitch as f32, "case {case} {k} {c}: {width}");
                }
            }
        }
        assert_eq!(PACKET, COLUMNS * ROWS);
    }
}
