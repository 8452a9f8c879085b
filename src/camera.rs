//! The camera and the sample pattern: which ray each sample of each pixel shoots.

use glam::{DVec2, DVec3, Vec2, Vec3A, Vec4};
use wide::{f32x8, f64x4};

/// Perspective (pinhole) or orthographic projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// Rays from the eye through the image plane; vertical `fov`.
    Perspective,
    /// Parallel rays along the view direction; the view is `height` world units tall.
    Orthographic,
}

/// `[camera]` as validated: world space, degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraDesc {
    /// Perspective or orthographic.
    pub projection: Projection,
    /// The eye.
    pub position: [f64; 3],
    /// A point on the view axis.
    pub look_at: [f64; 3],
    /// Up, not parallel to the view direction.
    pub up: [f64; 3],
    /// Vertical field of view in degrees, 0 < fov < 180 (perspective).
    pub fov: f64,
    /// Height of the view in world units (orthographic).
    pub height: f64,
    /// A pinhole camera given by `K` and `pose`: it makes the rays, and `position`,
    /// `look_at` (one unit along the view axis), `up` (the camera's -y) and `fov` (the
    /// vertical field of view `2 atan(cy / fy)`) describe it.
    pub pinhole: Option<Pinhole>,
}

/// A pinhole camera's intrinsics and orientation (the `[camera]` keys `K`, `pose`,
/// `convention`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// `K`'s focal lengths and principal point, pixels.
    pub intrinsics: Intrinsics,
    /// Camera x (right), y (down) and z (forward) in world space, in OpenCV's convention:
    /// the columns of the pose's rotation.
    pub axes: [DVec3; 3],
}

impl Pinhole {
    /// The same camera for an image `sx` times as wide and `sy` times as tall (components
    /// mode's quadrants): `K`'s rows scaled.
    #[must_use]
    pub fn scaled(&self, sx: f64, sy: f64) -> Pinhole {
        let Intrinsics { focal, center } = self.intrinsics;
        Pinhole {
            intrinsics: Intrinsics {
                focal: [focal[0] * sx, focal[1] * sy],
                center: [center[0] * sx, center[1] * sy],
            },
            axes: self.axes,
        }
    }
}

/// A camera ready to make rays for a `width` x `height` image, in coordinates relative to
/// the eye (add [`Camera::eye`] for world space).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// The eye, world space.
    pub eye: DVec3,
    /// Unit view direction `f`.
    pub forward: DVec3,
    right: DVec3,
    up: DVec3,
    projection: Projection,
    /// Half extents of the image plane: at distance 1 (perspective) or in world units.
    half: [f64; 2],
    size: [f64; 2],
    /// `2 / size`: image positions to `[0, 2]` by a product instead of a division per ray.
    scale: [f64; 2],
}

impl Camera {
    /// `f = normalize(look_at - position)`, `r = normalize(f x up)`, `u = r x f`; a
    /// pinhole's [`Camera::from_intrinsics`] (its `K` is in pixels: the size only crops).
    #[must_use]
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Camera {
        if let Some(p) = desc.pinhole {
            return Camera::from_intrinsics(p.intrinsics, DVec3::from(desc.position), p.axes);
        }
        let eye = DVec3::from(desc.position);
        let forward = (DVec3::from(desc.look_at) - eye).normalize();
        let right = forward.cross(DVec3::from(desc.up)).normalize();
        let up = right.cross(forward);
        let aspect = width as f64 / height as f64;
        let half_height = match desc.projection {
            Projection::Perspective => (desc.fov.to_radians() / 2.0).tan(),
            Projection::Orthographic => desc.height / 2.0,
        };
        Camera {
            eye,
            forward,
            right,
            up,
            projection: desc.projection,
            half: [half_height * aspect, half_height],
            size: [width as f64, height as f64],
            scale: [2.0 / width as f64, 2.0 / height as f64],
        }
    }

    /// The projection.
    #[must_use]
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// The ray through image position `(x, y)` in pixels (row 0 at the top, pixel `(i, j)`
    /// spans `[i, i+1] x [j, j+1]`): origin relative to the eye, and unit direction, f64.
    #[must_use]
    pub fn ray_f64(&self, x: f64, y: f64) -> (DVec3, DVec3) {
        let sx = (x * self.scale[0] - 1.0) * self.half[0];
        let sy = (1.0 - y * self.scale[1]) * self.half[1];
        match self.projection {
            Projection::Perspective => (
                DVec3::ZERO,
                (self.forward + self.right * sx + self.up * sy).normalize(),
            ),
            Projection::Orthographic => (self.right * sx + self.up * sy, self.forward),
        }
    }

    /// The size of one pixel, in world units, at eye-relative point `p`.
    #[must_use]
    pub fn pixel_size(&self, p: DVec3) -> f64 {
        let scale = 2.0 * self.half[1] / self.size[1];
        match self.projection {
            Projection::Perspective => scale * p.dot(self.forward),
            Projection::Orthographic => scale,
        }
    }

    /// The image positions (pixels) of the edges `v[k] v[k + 1]` of the triangle `v`
    /// (eye-relative), each as [`Camera::project_segment`] gives it: when no edge needs
    /// clipping, from the three corners projected once each (the same values; wireframe
    /// projects every hit triangle).
    #[must_use]
    pub fn project_edges(&self, v: [DVec3; 3]) -> [Option<(DVec2, DVec2)>; 3] {
        let z = v.map(|p| p.dot(self.forward));
        // At most each edge's own `near` of `project_segment`: no edge is clipped.
        let near = 1e-6 * z.iter().fold(0.0, |m: f64, z| m.max(z.abs()));
        let unclipped = match self.projection {
            Projection::Orthographic => true,
            Projection::Perspective => z.iter().all(|&z| z > near),
        };
        if unclipped {
            let p = v.map(|p| self.project(p));
            return [0, 1, 2].map(|k| Some((p[k], p[(k + 1) % 3])));
        }
        [0, 1, 2].map(|k| self.project_segment(v[k], v[(k + 1) % 3]))
    }

    /// The image positions (pixels) of the segment `a b` (eye-relative), clipped to the part
    /// in front of the eye; `None` if it is wholly behind.
    #[must_use]
    pub fn project_segment(&self, a: DVec3, b: DVec3) -> Option<(DVec2, DVec2)> {
        let (za, zb) = (a.dot(self.forward), b.dot(self.forward));
        let (a, b) = match self.projection {
            Projection::Orthographic => (a, b),
            Projection::Perspective => {
                let near = 1e-6 * za.abs().max(zb.abs());
                if za <= near && zb <= near {
                    return None;
                }
                let clip = |p: DVec3, zp: f64, q: DVec3, zq: f64| {
                    if zp > near {
                        p
                    } else {
                        p + (q - p) * ((near - zp) / (zq - zp))
                    }
                };
                (clip(a, za, b, zb), clip(b, zb, a, za))
            }
        };
        Some((self.project(a), self.project(b)))
    }

    /// Image position (pixels) of eye-relative point `p`, in front of the eye.
    fn project(&self, p: DVec3) -> DVec2 {
        let z = match self.projection {
            Projection::Perspective => p.dot(self.forward),
            Projection::Orthographic => 1.0,
        };
        let sx = p.dot(self.right) / (z * self.half[0]);
        let sy = p.dot(self.up) / (z * self.half[1]);
        DVec2::new(
            (sx + 1.0) * 0.5 * self.size[0],
            (1.0 - sy) * 0.5 * self.size[1],
        )
    }

    /// The rays through image positions `at` (pixels), in order, each given to `emit` as
    /// (origin, direction), in f32: [`Camera::ray_f64`], with a perspective direction
    /// normalised in f32, four at a time (SIMD), instead of in f64 one by one (several times
    /// faster): each component within `3 * 2^-24` of `ray_f64`'s (relative, for origins).
    pub fn rays(&self, at: &[Vec2], mut emit: impl FnMut(Vec3A, Vec3A)) {
        let splat = |v: DVec3| [v.x, v.y, v.z].map(f64x4::splat);
        let (right, up, forward) = (splat(self.right), splat(self.up), splat(self.forward));
        let (scale, half) = (self.scale.map(f64x4::splat), self.half.map(f64x4::splat));
        let one = f64x4::ONE;
        for four in at.chunks(4) {
            // `ray_f64`'s unnormalised direction (perspective) or origin (orthographic), in
            // f64 four lanes at a time: the same operations in the same order, so the same
            // values as one by one (a tenth of a frame's time fewer, terrain 1080p depth).
            let lane = |k: usize, axis: usize| f64::from(four[k.min(four.len() - 1)][axis]);
            let [px, py] = [0, 1].map(|axis| f64x4::from(std::array::from_fn(|k| lane(k, axis))));
            let sx = (px * scale[0] - one) * half[0];
            let sy = (one - py * scale[1]) * half[1];
            let d: [f64x4; 3] = std::array::from_fn(|k| right[k] * sx + up[k] * sy);
            let narrow = |v: f64x4| Vec4::from_array(v.to_array().map(|x| x as f32));
            match self.projection {
                Projection::Perspective => {
                    let [x, y, z] = [0, 1, 2].map(|k| narrow(forward[k] + d[k]));
                    let inverse = Vec4::ONE / (x * x + y * y + z * z).sqrt();
                    let [x, y, z] = [x * inverse, y * inverse, z * inverse];
                    for i in 0..four.len() {
                        emit(Vec3A::ZERO, Vec3A::new(x[i], y[i], z[i]));
                    }
                }
                Projection::Orthographic => {
                    let [x, y, z] = d.map(narrow);
                    let forward = self.forward.as_vec3a();
                    for i in 0..four.len() {
                        emit(Vec3A::new(x[i], y[i], z[i]), forward);
                    }
                }
            }
        }
    }

    /// Half-spaces `n . p >= k` of eye-relative points `p` whose intersection holds every
    /// ray through the image rectangle `[x0, x1] x [y0, y1]` (pixels) beyond its origin:
    /// the sides of its frustum (perspective; `k = 0`) or prism (orthographic), as `(n, k)`;
    /// and the largest coordinate of such a ray's origin, in absolute value.
    #[must_use]
    pub fn sides(&self, [x0, y0, x1, y1]: [f64; 4]) -> ([(DVec3, f64); 4], f64) {
        let sx = |x: f64| (x * self.scale[0] - 1.0) * self.half[0];
        let sy = |y: f64| (1.0 - y * self.scale[1]) * self.half[1];
        let (left, right, top, bottom) = (sx(x0), sx(x1), sy(y0), sy(y1));
        let (r, u, f) = (self.right, self.up, self.forward);
        match self.projection {
            // `d . r >= left (d . f)` and so on: the four hold together only in front.
            Projection::Perspective => (
                [
                    (r - f * left, 0.0),
                    (f * right - r, 0.0),
                    (u - f * bottom, 0.0),
                    (f * top - u, 0.0),
                ],
                0.0,
            ),
            Projection::Orthographic => {
                let corners = [(left, top), (right, top), (left, bottom), (right, bottom)];
                let far = corners
                    .iter()
                    .map(|&(s, t)| (r * s + u * t).abs().max_element())
                    .fold(0.0, f64::max);
                ([(r, left), (-r, -right), (u, bottom), (-u, -top)], far)
            }
        }
    }

    /// The rays through the centres of the pixels `x0 <= x < x1`, `y0 <= y < y1`, row by
    /// row, into `out` (resized to their number), as (origin, direction): [`Camera::rays`]
    /// at the centres, bit for bit. Eight columns at a time: `right * sx` once per column
    /// and `up * sy` once per row of them, the f32 steps eight lanes wide.
    pub fn centre_rays(&self, [x0, y0, x1, y1]: [u32; 4], out: &mut Vec<(Vec3A, Vec3A)>) {
        let width = x1.saturating_sub(x0) as usize;
        let n = width * y1.saturating_sub(y0) as usize;
        out.resize(n, (Vec3A::ZERO, Vec3A::ZERO));
        let (scale, half) = (self.scale, self.half);
        let (right, up, forward) = (self.right, self.up, self.forward);
        // Each half narrowed at once (one conversion of a vector).
        let narrow = |v: [f64x4; 2]| bytemuck::cast::<_, f32x8>(v.map(crate::simd::narrow));
        let perspective = self.projection == Projection::Perspective;
        let f = [forward.x, forward.y, forward.z].map(f64x4::splat);
        for c0 in (x0..x1).step_by(8) {
            let lanes = (x1 - c0).min(8) as usize;
            // `rays`' `sx` of each column (lanes beyond the block repeat its last), and its
            // product with `right`.
            let sx: [f64x4; 2] = std::array::from_fn(|h| {
                f64x4::from(std::array::from_fn::<f64, 4, _>(|l| {
                    let x = c0 + (4 * h + l).min(lanes - 1) as u32;
                    let px = f64::from(x as f32 + 0.5);
                    (px * scale[0] - 1.0) * half[0]
                }))
            });
            let across = |k: f64| sx.map(|s| f64x4::splat(k) * s);
            let rx = [across(right.x), across(right.y), across(right.z)];
            for y in y0..y1 {
                let py = f64::from(y as f32 + 0.5);
                let sy = (1.0 - py * scale[1]) * half[1];
                // `right * sx + up * sy`, each axis's two halves.
                let u = [up.x, up.y, up.z].map(|u| f64x4::splat(u * sy));
                let d = |k: usize| [rx[k][0] + u[k], rx[k][1] + u[k]];
                let start = (y - y0) as usize * width + (c0 - x0) as usize;
                let rays = &mut out[start..start + lanes];
                if perspective {
                    let dx = narrow(d(0).map(|v| f[0] + v));
                    let dy = narrow(d(1).map(|v| f[1] + v));
                    let dz = narrow(d(2).map(|v| f[2] + v));
                    let inverse = f32x8::ONE / (dx * dx + dy * dy + dz * dz).sqrt();
                    let d = vectors([dx * inverse, dy * inverse, dz * inverse]);
                    store(rays, |l| (Vec3A::ZERO, d[l]));
                } else {
                    let o = vectors([narrow(d(0)), narrow(d(1)), narrow(d(2))]);
                    let forward = forward.as_vec3a();
                    store(rays, |l| (o[l], forward));
                }
            }
        }
    }
}

/// The eight vectors whose coordinates are the lanes of `[x, y, z]`, each as
/// [`Vec3A::new`] makes it (its fourth lane `z`). With AVX: eight shuffles, rays `l` and
/// `l + 4` side by side in the two halves of one register.
#[inline(always)]
fn vectors([x, y, z]: [f32x8; 3]) -> [Vec3A; 8] {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use safe_arch::{m256, shuffle_m256, unpack_hi_m256, unpack_lo_m256};
        let [x, y, z] = [x, y, z].map(bytemuck::cast::<f32x8, m256>);
        // Per half: `x y` of two rays, then `z z` of the same two.
        let (xy0, xy1) = (unpack_lo_m256(x, y), unpack_hi_m256(x, y));
        let (zz0, zz1) = (unpack_lo_m256(z, z), unpack_hi_m256(z, z));
        let pairs: [[Vec4; 2]; 4] = [
            shuffle_m256::<0x44>(xy0, zz0),
            shuffle_m256::<0xEE>(xy0, zz0),
            shuffle_m256::<0x44>(xy1, zz1),
            shuffle_m256::<0xEE>(xy1, zz1),
        ]
        .map(bytemuck::cast);
        let [p0, p1, p2, p3] = pairs;
        // Written out: `from_fn` here stayed a loop through memory.
        let v = Vec3A::from_vec4;
        [
            v(p0[0]),
            v(p1[0]),
            v(p2[0]),
            v(p3[0]),
            v(p0[1]),
            v(p1[1]),
            v(p2[1]),
            v(p3[1]),
        ]
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        use wide::f32x4;
        let [x, y, z] = [x, y, z].map(f32x8::to_array);
        let half = |v: &[f32; 8], h: usize| f32x4::from(std::array::from_fn(|l| v[4 * h + l]));
        let [a, b] = [0, 1].map(|h| {
            let z = half(&z, h);
            f32x4::transpose([half(&x, h), half(&y, h), z, z])
        });
        std::array::from_fn(|l| {
            let v = if l < 4 { a[l] } else { b[l - 4] };
            Vec3A::from_vec4(Vec4::from_array(v.to_array()))
        })
    }
}

/// `rays[l] = ray(l)` for each of `rays` (at most eight), unrolled for eight.
#[inline(always)]
fn store(rays: &mut [(Vec3A, Vec3A)], ray: impl Fn(usize) -> (Vec3A, Vec3A)) {
    match <&mut [_; 8]>::try_from(&mut *rays) {
        Ok(eight) => {
            for (l, r) in eight.iter_mut().enumerate() {
                *r = ray(l);
            }
        }
        Err(_) => (0..).zip(rays).for_each(|(l, r)| *r = ray(l)),
    }
}

/// The sample pattern of `n` samples per pixel: sample `k` of pixel `(i, j)` is an offset
/// in `[0, 1)^2` within the pixel. One sample is the centre; more follow correlated
/// multi-jittered sampling (Kensler, "Correlated Multi-Jittered Sampling", Pixar 2013),
/// stratified in 2-D and in each axis, seeded by the pixel, so every run and every thread
/// count gives the same pattern. What depends on `n` alone is computed once.
#[derive(Clone, Copy, Debug)]
pub struct SamplePattern {
    /// Samples, columns `floor(sqrt(n))` and rows `ceil(n / columns)`, each with the mask
    /// of its bit length that the permutation walks within.
    n: Side,
    m: Side,
    rows: Side,
}

/// A length `l >= 1` and `next_power_of_two(l) - 1`.
#[derive(Clone, Copy, Debug)]
struct Side {
    l: u32,
    w: u32,
}

impl Side {
    fn new(l: u32) -> Side {
        Side {
            l,
            w: l.next_power_of_two() - 1,
        }
    }
}

/// Most columns or rows whose permutations [`SamplePattern::pixel`] keeps per pixel (a
/// scene file allows 4096 samples per pixel: 64 columns of 64).
const MAX_SIDE: usize = 66;

impl SamplePattern {
    /// The pattern of `n >= 1` samples per pixel.
    #[must_use]
    pub fn new(n: u32) -> SamplePattern {
        let m = ((n as f32).sqrt() as u32).max(1);
        SamplePattern {
            n: Side::new(n),
            m: Side::new(m),
            rows: Side::new(n.div_ceil(m)),
        }
    }

    /// Sample `k` (`< n`) of pixel `(i, j)`.
    #[must_use]
    pub fn offset(&self, i: u32, j: u32, k: u32) -> Vec2 {
        if self.n.l == 1 {
            return Vec2::splat(0.5);
        }
        let seed = seed(i, j);
        let s = permute(k, self.n, seed.wrapping_mul(0x51633e2d));
        let (column, row) = self.stratum(s);
        let sx = permute(column, self.m, seed.wrapping_mul(0x68bc21eb));
        let sy = permute(row, self.rows, seed.wrapping_mul(0x02e5be93));
        self.place(s, sx, sy, seed)
    }

    /// Every sample of pixel `(i, j)`, `k = 0..n` in turn, given to `emit`: each
    /// [`SamplePattern::offset`], with the permutations of the columns and of the rows
    /// computed once per pixel instead of once per sample.
    #[inline]
    pub fn pixel(&self, i: u32, j: u32, mut emit: impl FnMut(Vec2)) {
        if self.n.l == 1 {
            return emit(Vec2::splat(0.5));
        }
        if self.m.l as usize > MAX_SIDE || self.rows.l as usize > MAX_SIDE {
            // More samples than a scene file allows (a scene built in code): one by one.
            return (0..self.n.l).for_each(|k| emit(self.offset(i, j, k)));
        }
        let seed = seed(i, j);
        let (mut columns, mut rows) = ([0; MAX_SIDE], [0; MAX_SIDE]);
        for (c, x) in (0..self.m.l).zip(&mut columns) {
            *x = permute(c, self.m, seed.wrapping_mul(0x68bc21eb));
        }
        for (r, y) in (0..self.rows.l).zip(&mut rows) {
            *y = permute(r, self.rows, seed.wrapping_mul(0x02e5be93));
        }
        for k in 0..self.n.l {
            let s = permute(k, self.n, seed.wrapping_mul(0x51633e2d));
            let (column, row) = self.stratum(s);
            emit(self.place(s, columns[column as usize], rows[row as usize], seed));
        }
    }

    /// The samples of the pixels `(i0 + p, j)` for `p < out.len() / n` (at most [`ROW`]
    /// pixels), into `out`: sample `k` of pixel `p` at `out[p * n + k]`, each
    /// [`SamplePattern::offset`] bit for bit. When the count, the columns and the rows are
    /// powers of two (1, 2, 4, 8, 16, 64, 256, ... samples) no permutation needs a second
    /// round, and the pixels' `k`-th samples are made together, one pixel per SIMD lane (the
    /// loop over the lanes compiles to AVX2: a sixth of the instructions per sample of
    /// [`SamplePattern::pixel`]); otherwise pixel by pixel.
    pub fn row(&self, i0: u32, j: u32, out: &mut [Vec2]) {
        let n = self.n.l as usize;
        let count = out.len() / n;
        assert!(
            count <= ROW && out.len() == count * n,
            "whole pixels, at most {ROW}"
        );
        let sides = [self.n, self.m, self.rows];
        if n == 1 || !sides.iter().all(|s| s.l.is_power_of_two()) {
            for (p, samples) in (0..).zip(out.chunks_mut(n)) {
                let mut k = 0;
                self.pixel(i0.wrapping_add(p), j, |o| {
                    samples[k] = o;
                    k += 1;
                });
            }
            return;
        }
        let seeds: [u32; ROW] = std::array::from_fn(|p| seed(i0.wrapping_add(p as u32), j));
        let times = |c: u32| seeds.map(|s| s.wrapping_mul(c));
        let (ps, pc, pr) = (times(0x51633e2d), times(0x68bc21eb), times(0x02e5be93));
        let shift = self.m.l.trailing_zeros();
        for k in 0..n {
            let mut at = [Vec2::ZERO; ROW];
            for p in 0..ROW {
                let s = permute_pow2(k as u32, self.n, ps[p]);
                let sx = permute_pow2(s & self.m.w, self.m, pc[p]);
                let sy = permute_pow2(s >> shift, self.rows, pr[p]);
                at[p] = self.place(s, sx, sy, seeds[p]);
            }
            for (p, o) in at.iter().take(count).enumerate() {
                out[p * n + k] = *o;
            }
        }
    }

    /// The column and row of stratum `s`.
    #[inline(always)]
    fn stratum(&self, s: u32) -> (u32, u32) {
        let m = self.m.l;
        if m.is_power_of_two() {
            (s & (m - 1), s >> m.trailing_zeros())
        } else {
            (s % m, s / m)
        }
    }

    /// The offset of stratum `s`, permuted to column `sx` and row `sy`, jittered.
    #[inline(always)]
    fn place(&self, s: u32, sx: u32, sy: u32, seed: u32) -> Vec2 {
        let jx = rand_float(s, seed.wrapping_mul(0x967a889b));
        let jy = rand_float(s, seed.wrapping_mul(0x368cc8b7));
        let (m, rows) = (self.m.l as f32, self.rows.l as f32);
        let x = (sx as f32 + (sy as f32 + jx) / rows) / m;
        let y = (s as f32 / m).floor() + (sx as f32 + jy) / m;
        Vec2::new(x.min(0.999_999_9), (y / rows).min(0.999_999_9))
    }
}

/// The hash seed of pixel `(i, j)`.
#[inline(always)]
fn seed(i: u32, j: u32) -> u32 {
    i.wrapping_mul(0x9e37_79b9) ^ j.wrapping_mul(0x85eb_ca6b) ^ 0x27d4_eb2d
}

/// Pixels whose samples [`SamplePattern::row`] makes together.
pub const ROW: usize = 8;

/// Kensler's hash permutation of `0..l` (`side.l`; `side.w` its mask).
#[inline(always)]
fn permute(mut i: u32, side: Side, p: u32) -> u32 {
    let l = side.l;
    loop {
        i = permute_round(i, side.w, p);
        if i < l {
            break;
        }
    }
    // A power of two's remainder by its mask: the same value without a division (the
    // sample counts users pick, 4, 16, 64, are powers of two, and so are their sides).
    let i = i.wrapping_add(p);
    if l.is_power_of_two() {
        i & side.w
    } else {
        i % l
    }
}

/// [`permute`] of a power of two `side.l`: its mask `w = l - 1` keeps every round's value
/// below `l`, so one round is the whole walk.
#[inline(always)]
fn permute_pow2(i: u32, side: Side, p: u32) -> u32 {
    permute_round(i, side.w, p).wrapping_add(p) & side.w
}

/// One round of [`permute`]'s walk: a hash of `i` within the mask `w`.
#[inline(always)]
fn permute_round(mut i: u32, w: u32, p: u32) -> u32 {
    i ^= p;
    i = i.wrapping_mul(0xe170893d);
    i ^= p >> 16;
    i ^= (i & w) >> 4;
    i ^= p >> 8;
    i = i.wrapping_mul(0x0929eb3f);
    i ^= p >> 23;
    i ^= (i & w) >> 1;
    i = i.wrapping_mul(1 | p >> 27);
    i = i.wrapping_mul(0x6935fa69);
    i ^= (i & w) >> 11;
    i = i.wrapping_mul(0x74dcb303);
    i ^= (i & w) >> 2;
    i = i.wrapping_mul(0x9e501cc3);
    i ^= (i & w) >> 2;
    i = i.wrapping_mul(0xc860a3df);
    i &= w;
    i ^= i >> 5;
    i
}

/// Kensler's hash to a float in `[0, 1)`.
#[inline(always)]
fn rand_float(mut i: u32, p: u32) -> f32 {
    i ^= p;
    i ^= i >> 17;
    i ^= i >> 10;
    i = i.wrapping_mul(0xb36534e5);
    i ^= i >> 12;
    i ^= i >> 21;
    i = i.wrapping_mul(0x93fc4795);
    i ^= 0xdf6e307f;
    i ^= i >> 17;
    i = i.wrapping_mul(1 | p >> 18);
    (i as f32 * (1.0 / 4_294_967_808.0)).min(0.999_999_9)
}

/// The intrinsics of a pinhole camera in pixels (OpenCV's `K` without skew).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal lengths in pixels, `K[0][0]` and `K[1][1]`, non-zero.
    pub focal: [f64; 2],
    /// Principal point in pixels (`K[0][2]`, `K[1][2]`), each non-zero; pixel `(i, j)` spans
    /// `[i, i + 1] x [j, j + 1]`, row 0 at the top.
    pub center: [f64; 2],
}

impl Camera {
    /// A pinhole camera from intrinsics and a rigid camera-to-world pose in OpenCV's
    /// convention: `right`, `down` and `forward` are the unit columns of its rotation (camera
    /// x, y, z in world space), `eye` its translation. The ray through image position
    /// `(x, y)` has the direction `forward + right (x - cx) / fx + down (y - cy) / fy`
    /// (normalised), that of `K^-1 [x, y, 1]`.
    ///
    /// The fields of [`Camera::new`] express this exactly: a view `2 cx` by `2 cy` pixels
    /// centred on the principal point, with half extents `cx / fx` and `cy / fy`.
    #[must_use]
    pub fn from_intrinsics(
        k: Intrinsics,
        eye: DVec3,
        [right, down, forward]: [DVec3; 3],
    ) -> Camera {
        let [fx, fy] = k.focal;
        let [cx, cy] = k.center;
        Camera {
            eye,
            forward,
            right,
            up: -down,
            projection: Projection::Perspective,
            half: [cx / fx, cy / fy],
            size: [2.0 * cx, 2.0 * cy],
            scale: [1.0 / cx, 1.0 / cy],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_stratified_in_each_axis() {
        for n in [2, 4, 9, 16, 64] {
            let mut xs = vec![0; n as usize];
            let mut ys = vec![0; n as usize];
            let pattern = SamplePattern::new(n);
            for k in 0..n {
                let o = pattern.offset(3, 7, k);
                assert!((0.0..1.0).contains(&o.x) && (0.0..1.0).contains(&o.y));
                xs[(o.x * n as f32) as usize] += 1;
                ys[(o.y * n as f32) as usize] += 1;
            }
            assert!(xs.iter().all(|&c| c == 1), "n={n}: x strata {xs:?}");
            assert!(ys.iter().all(|&c| c == 1), "n={n}: y strata {ys:?}");
        }
    }

    /// Kensler's `cmj` as his paper writes it (per call: the mask by smearing bits, `%` and
    /// `/` by the side, divisions by the counts): the reference for [`SamplePattern`].
    fn kensler(i: u32, j: u32, k: u32, n: u32) -> Vec2 {
        fn permute(mut i: u32, l: u32, p: u32) -> u32 {
            let mut w = l - 1;
            for shift in [1, 2, 4, 8, 16] {
                w |= w >> shift;
            }
            loop {
                i ^= p;
                i = i.wrapping_mul(0xe170893d);
                i ^= p >> 16;
                i ^= (i & w) >> 4;
                i ^= p >> 8;
                i = i.wrapping_mul(0x0929eb3f);
                i ^= p >> 23;
                i ^= (i & w) >> 1;
                i = i.wrapping_mul(1 | p >> 27);
                i = i.wrapping_mul(0x6935fa69);
                i ^= (i & w) >> 11;
                i = i.wrapping_mul(0x74dcb303);
                i ^= (i & w) >> 2;
                i = i.wrapping_mul(0x9e501cc3);
                i ^= (i & w) >> 2;
                i = i.wrapping_mul(0xc860a3df);
                i &= w;
                i ^= i >> 5;
                if i < l {
                    return i.wrapping_add(p) % l;
                }
            }
        }
        if n == 1 {
            return Vec2::splat(0.5);
        }
        let seed = i.wrapping_mul(0x9e37_79b9) ^ j.wrapping_mul(0x85eb_ca6b) ^ 0x27d4_eb2d;
        let m = ((n as f32).sqrt() as u32).max(1);
        let rows = n.div_ceil(m);
        let s = permute(k, n, seed.wrapping_mul(0x51633e2d));
        let sx = permute(s % m, m, seed.wrapping_mul(0x68bc21eb));
        let sy = permute(s / m, rows, seed.wrapping_mul(0x02e5be93));
        let jx = rand_float(s, seed.wrapping_mul(0x967a889b));
        let jy = rand_float(s, seed.wrapping_mul(0x368cc8b7));
        let x = (sx as f32 + (sy as f32 + jx) / rows as f32) / m as f32;
        let y = (s as f32 / m as f32).floor() + (sx as f32 + jy) / m as f32;
        Vec2::new(x.min(0.999_999_9), (y / rows as f32).min(0.999_999_9))
    }

    /// A pixel's samples, made one by one and all together, are Kensler's, bit for bit.
    #[test]
    fn the_pattern_is_kenslers_one_by_one_and_a_pixel_at_a_time() {
        for n in [1, 2, 3, 4, 5, 9, 16, 17, 64, 100, 4095, 4096, 5000] {
            let pattern = SamplePattern::new(n);
            for (i, j) in [(0, 0), (3, 7), (1919, 1079), (u32::MAX, 12345)] {
                let want: Vec<Vec2> = (0..n).map(|k| kensler(i, j, k, n)).collect();
                let one_by_one: Vec<Vec2> = (0..n).map(|k| pattern.offset(i, j, k)).collect();
                let mut together = Vec::new();
                pattern.pixel(i, j, |o| together.push(o));
                assert_eq!(one_by_one, want, "n={n}, pixel ({i}, {j}), one by one");
                assert_eq!(together, want, "n={n}, pixel ({i}, {j}), together");
            }
        }
    }

    /// A row of pixels' samples, made eight pixels at a time (power-of-two counts) or
    /// pixel by pixel, are Kensler's, bit for bit, for one to eight pixels.
    #[test]
    fn the_pattern_of_a_row_is_kenslers() {
        for n in [1, 2, 3, 4, 8, 9, 16, 32, 64, 256, 4096] {
            let pattern = SamplePattern::new(n);
            for (i0, j) in [(0, 0), (1912, 1079), (u32::MAX - 3, 77)] {
                for count in 1..=ROW as u32 {
                    let mut got = vec![Vec2::NAN; (count * n) as usize];
                    pattern.row(i0, j, &mut got);
                    let want: Vec<Vec2> = (0..count)
                        .flat_map(|p| (0..n).map(move |k| kensler(i0.wrapping_add(p), j, k, n)))
                        .collect();
                    let bits = |v: &[Vec2]| {
                        v.iter()
                            .map(|o| o.to_array().map(f32::to_bits))
                            .collect::<Vec<_>>()
                    };
                    assert!(
                        bits(&got) == bits(&want),
                        "n={n}, {count} pixels from ({i0}, {j})"
                    );
                }
            }
        }
    }

    /// A triangle's edges projected together are each edge's `project_segment`, bit for
    /// bit: in front of the eye, straddling it (clipped) and behind it, both projections.
    #[test]
    fn edges_projected_together_are_the_segments_projected_one_by_one() {
        let (mut clipped, mut behind) = (0, 0);
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let desc = CameraDesc {
                projection,
                position: [0.3, 0.2, 5.0],
                look_at: [0.0, 0.0, 0.0],
                up: [0.0, 1.0, 0.0],
                fov: 50.0,
                height: 3.0,
                pinhole: None,
            };
            let cam = Camera::new(&desc, 640, 480);
            let z = |k: u32| [-3.0, -0.5, 1e-7, 0.5, 2.0][k as usize % 5];
            for k in 0..125u32 {
                // Eye-relative corners at depths `z` along the view axis: behind the eye,
                // at it and in front, every combination.
                let v = [0, 1, 2].map(|j| {
                    let side = cam.right * (0.3 * j as f64 - 0.2) + cam.up * (0.1 * k as f64 % 0.7);
                    cam.forward * z(k / 5u32.pow(j)) + side
                });
                let want = [0, 1, 2].map(|j| cam.project_segment(v[j], v[(j + 1) % 3]));
                behind += want.iter().filter(|s| s.is_none()).count();
                let depths = v.map(|p| p.dot(cam.forward));
                clipped += usize::from(
                    depths.iter().any(|&d| d <= 1e-6) && depths.iter().any(|&d| d > 1.0),
                );
                let bits = |e: [Option<(DVec2, DVec2)>; 3]| {
                    e.map(|s| s.map(|(a, b)| [a.x, a.y, b.x, b.y].map(f64::to_bits)))
                };
                assert_eq!(
                    bits(cam.project_edges(v)),
                    bits(want),
                    "{projection:?}, {v:?}"
                );
            }
        }
        assert!(
            behind > 20 && clipped > 20,
            "{behind} edges behind, {clipped} triangles clipped"
        );
    }

    #[test]
    fn pixel_centre_ray_matches_the_definition() {
        let desc = CameraDesc {
            projection: Projection::Perspective,
            position: [1.0, 2.0, 3.0],
            look_at: [1.0, 2.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov: 90.0,
            height: 2.0,
            pinhole: None,
        };
        let cam = Camera::new(&desc, 4, 2);
        // pixel (3, 0): x = (2 * 3.5 / 4 - 1) * tan(45) * 2 = 1.5, y = (1 - 0.5) = 0.5
        let (_, d) = cam.ray_f64(3.5, 0.5);
        let expect = DVec3::new(1.5, 0.5, -1.0).normalize();
        assert!((d - expect).length() < 1e-12);
    }

    /// A 1920x1080 camera looking obliquely (no axis-aligned basis vector).
    fn oblique_camera(projection: Projection, pinhole: Option<Pinhole>) -> Camera {
        let desc = CameraDesc {
            projection,
            position: [0.3, -2.0, 5.0],
            look_at: [0.1, 0.4, -1.0],
            up: [0.2, 1.0, 0.1],
            fov: 70.0,
            height: 3.0,
            pinhole,
        };
        Camera::new(&desc, 1920, 1080)
    }

    /// Rays made four at a time are the f64 rays to within 3 ulp per component (unit
    /// directions: 3 * 2^-24 absolute), for both projections and any count of positions.
    #[test]
    fn rays_four_at_a_time_are_the_f64_rays() {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let cam = oblique_camera(projection, None);
            let at: Vec<Vec2> = (0..4001u32)
                .map(|k| Vec2::new((k * 37 % 1920) as f32 + 0.25, (k * 11 % 1080) as f32 + 0.75))
                .collect();
            let mut rays = Vec::new();
            cam.rays(&at, |o, d| rays.push((o, d)));
            assert_eq!(rays.len(), at.len());
            for (&(o, d), p) in rays.iter().zip(&at) {
                let (eo, ed) = cam.ray_f64(f64::from(p.x), f64::from(p.y));
                let ulp = 3.0 * f64::from(f32::EPSILON) / 2.0;
                assert!(
                    (d.as_dvec3() - ed).abs().max_element() <= ulp,
                    "{p}: {d} vs {ed}"
                );
                let scale = eo.abs().max_element().max(1.0);
                assert!((o.as_dvec3() - eo).abs().max_element() <= ulp * scale);
            }
        }
    }

    /// The rays through a rectangle's pixel centres are [`Camera::rays`] at the centres, bit
    /// for bit (both lanes of the origin and direction, and the unused fourth): both
    /// projections and a pinhole, rectangles narrower and wider than eight columns.
    #[test]
    fn centre_rays_are_the_rays_at_the_centres() {
        let pinhole = Pinhole {
            intrinsics: Intrinsics {
                focal: [610.0, 575.5],
                center: [301.7, 260.2],
            },
            axes: [DVec3::X, DVec3::NEG_Y, DVec3::NEG_Z],
        };
        for (projection, pinhole) in [
            (Projection::Perspective, None),
            (Projection::Orthographic, None),
            (Projection::Perspective, Some(pinhole)),
        ] {
            let cam = oblique_camera(projection, pinhole);
            for rect in [
                [0, 0, 16, 16],
                [1907, 1075, 1920, 1080],
                [5, 9, 8, 10],
                [40, 3, 61, 7],
            ] {
                let [x0, y0, x1, y1] = rect;
                let centres: Vec<Vec2> = (y0..y1)
                    .flat_map(|y| (x0..x1).map(move |x| Vec2::new(x as f32, y as f32) + 0.5))
                    .collect();
                let mut want = Vec::new();
                cam.rays(&centres, |o, d| want.push((o, d)));
                let mut got = vec![(Vec3A::NAN, Vec3A::NAN); 3];
                cam.centre_rays(rect, &mut got);
                let bits = |v: &[(Vec3A, Vec3A)]| {
                    v.iter()
                        .map(|(o, d)| {
                            // All four lanes where the vector has a fourth.
                            #[cfg(target_arch = "x86_64")]
                            let lanes = |v: &Vec3A| {
                                let m = std::arch::x86_64::__m128::from(*v);
                                bytemuck::cast::<_, [f32; 4]>(m).map(f32::to_bits)
                            };
                            #[cfg(not(target_arch = "x86_64"))]
                            let lanes = |v: &Vec3A| v.to_array().map(f32::to_bits);
                            (lanes(o), lanes(d))
                        })
                        .collect::<Vec<_>>()
                };
                assert!(bits(&got) == bits(&want), "{projection:?}, {rect:?}");
            }
        }
    }

    /// `K^-1 [x, y, 1]` rotated to world space, in f64: the definition, independent of
    /// the camera's fields.
    fn intrinsics_ray(k: [[f64; 3]; 3], r: [DVec3; 3], x: f64, y: f64) -> DVec3 {
        let (fx, cx, fy, cy) = (k[0][0], k[0][2], k[1][1], k[1][2]);
        let c = DVec3::new((x - cx) / fx, (y - cy) / fy, 1.0);
        (r[0] * c.x + r[1] * c.y + r[2] * c.z).normalize()
    }

    #[test]
    fn intrinsics_rays_are_k_inverse_rotated() {
        // An off-centre principal point, unequal focal lengths, a rotated pose.
        let k = [[610.0, 0.0, 301.7], [0.0, 575.5, 260.2], [0.0, 0.0, 1.0]];
        let q = glam::DQuat::from_euler(glam::EulerRot::YXZ, 0.7, -0.4, 0.25);
        let r = [q * DVec3::X, q * DVec3::Y, q * DVec3::Z];
        let eye = DVec3::new(0.5, -1.0, 3.0);
        let intrinsics = Intrinsics {
            focal: [k[0][0], k[1][1]],
            center: [k[0][2], k[1][2]],
        };
        let cam = Camera::from_intrinsics(intrinsics, eye, r);
        let at: Vec<Vec2> = (0..997u32)
            .map(|n| Vec2::new((n * 37 % 640) as f32 + 0.5, (n * 11 % 480) as f32 + 0.25))
            .collect();
        let mut rays = Vec::new();
        cam.rays(&at, |o, d| rays.push((o, d)));
        for (&(o, d), p) in rays.iter().zip(&at) {
            let want = intrinsics_ray(k, r, f64::from(p.x), f64::from(p.y));
            let (o64, d64) = cam.ray_f64(f64::from(p.x), f64::from(p.y));
            assert!(
                (d64 - want).abs().max_element() < 1e-14,
                "{p}: {d64} vs {want}"
            );
            assert!(
                (d.as_dvec3() - want).abs().max_element() < 4e-7,
                "{p}: {d} vs {want}"
            );
            assert_eq!((o, o64), (Vec3A::ZERO, DVec3::ZERO));
        }
        // Projection is the inverse of the ray: the point 2 units along a ray lands on its
        // image position.
        let p = intrinsics_ray(k, r, 100.25, 400.75) * 2.0;
        let (a, _) = cam.project_edges([p, p + DVec3::X * 1e-9, p + DVec3::Y * 1e-9])[0]
            .expect("in front of the eye");
        assert!(
            (a - DVec2::new(100.25, 400.75)).abs().max_element() < 1e-9,
            "{a}"
        );
        // One pixel at depth z is z / fy world units.
        assert!((cam.pixel_size(r[2] * 4.0) - 4.0 / 575.5).abs() < 1e-15);
    }
}
