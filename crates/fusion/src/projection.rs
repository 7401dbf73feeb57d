//! Batched projection of a tile's points into one camera: the inner loop of the z-buffer
//! fusion.
//!
//! Points are stored as structure-of-arrays (f64 coordinates, f32 unit normals) and each loop
//! is branch-free so that the compiler vectorises it; copies compiled for AVX-512 and AVX2 are
//! chosen at run time ([`crate::simd`]: the same IEEE operations in every copy, in the same
//! order, so results do not depend on the CPU). Pixel coordinates stay f64 — a discontinuity in the image
//! (a roof edge) turns any rounding of them into a temperature error.

use std::ops::{Add, Div, Mul, Range};

use nalgebra::Vector3;

use crate::camera::{brown_conrady, Camera};
use crate::fusion::acos_deg;
use crate::image::Taps;
use crate::simd::{f32_at_most, multiversion};

/// The cloud as structure-of-arrays, in sorted order.
#[derive(Clone, Debug, Default)]
pub struct PointsSoA {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub nx: Vec<f32>,
    pub ny: Vec<f32>,
    pub nz: Vec<f32>,
}

impl PointsSoA {
    /// From points and their unit normals.
    pub fn new(points: &[[f64; 3]], normals: &[Vector3<f64>]) -> Self {
        Self {
            x: points.iter().map(|p| p[0]).collect(),
            y: points.iter().map(|p| p[1]).collect(),
            z: points.iter().map(|p| p[2]).collect(),
            nx: normals.iter().map(|v| v.x as f32).collect(),
            ny: normals.iter().map(|v| v.y as f32).collect(),
            nz: normals.iter().map(|v| v.z as f32).collect(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Point `i` (the coordinates it was built from, to the bit).
    #[inline]
    pub fn point(&self, i: usize) -> [f64; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }
}

/// The arithmetic a [`Lens`] projects in: f64 for sampled values, f32 for depth buffers.
pub trait Real: Copy + PartialOrd + Add<Output = Self> + Mul<Output = Self> + Div<Output = Self> + From<f32> {}
impl Real for f32 {}
impl Real for f64 {}

/// A camera's pose and lens (pinhole + Brown–Conrady) as plain numbers of type `T`.
#[derive(Clone, Copy, Debug)]
pub struct Lens<T> {
    /// World→camera rotation (row-major) and translation.
    pub r: [T; 9],
    pub t: [T; 3],
    pub fx: T,
    pub fy: T,
    pub cx: T,
    pub cy: T,
    pub k: [T; 3],
    pub p: [T; 2],
    /// The lens model's fold ([`crate::camera::Intrinsics::fold_r2`]): points whose
    /// undistorted `r²` is not below it are rejected (`∞` = none).
    pub fold: T,
}

impl Lens<f64> {
    pub fn new(cam: &Camera) -> Self {
        let (r, i) = (cam.r, &cam.intr);
        Self {
            r: [r[(0, 0)], r[(0, 1)], r[(0, 2)], r[(1, 0)], r[(1, 1)], r[(1, 2)], r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            t: [cam.t.x, cam.t.y, cam.t.z],
            fx: i.fx,
            fy: i.fy,
            cx: i.cx,
            cy: i.cy,
            k: [i.k1, i.k2, i.k3],
            p: [i.p1, i.p2],
            fold: cam.fold_r2(),
        }
    }

    /// The same lens rounded to f32 (the translation is usually replaced, see
    /// [`Lens::at_origin`]).
    pub fn to_f32(&self) -> Lens<f32> {
        let f = |x: f64| x as f32;
        Lens {
            r: self.r.map(f),
            t: self.t.map(f),
            fx: f(self.fx),
            fy: f(self.fy),
            cx: f(self.cx),
            cy: f(self.cy),
            k: self.k.map(f),
            p: self.p.map(f),
            // rounded down, so that the f32 projections never accept more than the f64 ones
            fold: f32_at_most(self.fold),
        }
    }

    /// The translation that takes points given relative to `o` into the camera frame, `R o + t`.
    pub fn at_origin(&self, o: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [0, 1, 2].map(|i| r[3 * i] * o[0] + r[3 * i + 1] * o[1] + r[3 * i + 2] * o[2] + self.t[i])
    }
}

impl<T: Real> Lens<T> {
    /// `(u, v, z, 1 / z, unfolded)` of a point: pixel coordinates (meaningless unless the
    /// camera-frame depth `z` is positive and `unfolded`), depth, inverse depth (Brown–Conrady
    /// as in `Intrinsics::distort` when `DISTORT`) and whether the point lies inside the lens
    /// model's fold (always true without `DISTORT`, where the model has none).
    #[inline(always)]
    pub fn project<const DISTORT: bool>(&self, x: T, y: T, z: T) -> (T, T, T, T, bool) {
        let (r, t) = (&self.r, &self.t);
        let qx = r[0] * x + r[1] * y + r[2] * z + t[0];
        let qy = r[3] * x + r[4] * y + r[5] * z + t[1];
        let qz = r[6] * x + r[7] * y + r[8] * z + t[2];
        let one = T::from(1.0);
        let iz = one / qz;
        let (mut a, mut b) = (qx * iz, qy * iz);
        let mut unfolded = true;
        if DISTORT {
            unfolded = a * a + b * b < self.fold;
            (a, b) = brown_conrady(a, b, self.k, self.p, one);
        }
        (self.fx * a + self.cx, self.fy * b + self.cy, qz, iz, unfolded)
    }
}

/// A camera unpacked into plain numbers for the vectorised loops.
#[derive(Clone, Copy, Debug)]
pub struct FlatCamera {
    pub(crate) lens: Lens<f64>,
    pub(crate) centre: [f64; 3],
    pub(crate) pinhole: bool,
    pub(crate) width: usize,
    pub(crate) height: usize,
}

impl FlatCamera {
    pub fn new(cam: &Camera) -> Self {
        let c = cam.center();
        Self {
            lens: Lens::new(cam),
            centre: [c.x, c.y, c.z],
            pinhole: cam.intr.is_pinhole(),
            width: cam.intr.width as usize,
            height: cam.intr.height as usize,
        }
    }
}

/// Projections of one tile's points (scratch reused across tiles and cameras). `u`, `v` are NaN
/// for points at or behind the camera plane or beyond the lens model's fold; `range` and `angle` are filled only by
/// [`project`] with `geometry = true`.
#[derive(Clone, Debug, Default)]
pub struct Projected {
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    /// Row-major index of the pixel containing the point, `u32::MAX` off the image (which spans
    /// −0.5 … size − 0.5) or behind the camera.
    pub pix: Vec<u32>,
    /// Bilinear taps ([`Taps`] as structure-of-arrays).
    pub x0: Vec<u32>,
    pub y0: Vec<u32>,
    pub fx: Vec<f32>,
    pub fy: Vec<f32>,
    /// Depth along the optical axis (camera z), m.
    pub depth: Vec<f32>,
    /// 1 / depth.
    pub iz: Vec<f32>,
    /// Camera-to-point distance, m.
    pub range: Vec<f32>,
    /// Incidence angle between the view ray and the normal (either side), degrees.
    pub angle: Vec<f32>,
    /// The pixels containing points on the image span columns `cols[0]..=cols[1]` and rows
    /// `rows[0]..=rows[1]` (`cols[0] > cols[1]` when there is none).
    pub cols: [u32; 2],
    pub rows: [u32; 2],
}

impl Projected {
    /// The bilinear taps of point `k`.
    #[inline(always)]
    pub fn taps(&self, k: usize) -> Taps {
        Taps { x0: self.x0[k], y0: self.y0[k], fx: self.fx[k], fy: self.fy[k] }
    }

    /// The pixels the points on the image fall on (inclusive `[x0, y0, x1, y1]`, widened by one
    /// pixel for bilinear sampling and clipped to a `w`×`h` image); `None` when no point lands
    /// on the image or the box exceeds `max_pixels`.
    pub fn pixel_box(&self, w: usize, h: usize, max_pixels: usize) -> Option<[usize; 4]> {
        if self.cols[0] > self.cols[1] {
            return None;
        }
        let [x0, x1] = self.cols.map(|c| c as usize);
        let [y0, y1] = self.rows.map(|r| r as usize);
        let b = [x0.saturating_sub(1), y0.saturating_sub(1), (x1 + 1).min(w - 1), (y1 + 1).min(h - 1)];
        ((b[2] - b[0] + 1) * (b[3] - b[1] + 1) <= max_pixels).then_some(b)
    }
}

/// Project points `idx` of `pts` with `cam` into `out` (resized to `idx.len()`); with `geometry`
/// also their range and incidence angle.
pub fn project(cam: &FlatCamera, pts: &PointsSoA, idx: Range<usize>, out: &mut Projected, geometry: bool) {
    let n = idx.len();
    for v in [&mut out.u, &mut out.v] {
        v.resize(n, 0.0);
    }
    for v in [&mut out.pix, &mut out.x0, &mut out.y0] {
        v.resize(n, 0);
    }
    for v in [&mut out.fx, &mut out.fy, &mut out.depth, &mut out.iz, &mut out.range, &mut out.angle] {
        v.resize(n, 0.0);
    }
    project_simd(cam, pts, idx, out, geometry);
}

multiversion! {
    fn project_simd(cam: &FlatCamera, pts: &PointsSoA, idx: Range<usize>, out: &mut Projected, geometry: bool) = project_body;
}

#[inline(always)]
fn project_body(cam: &FlatCamera, pts: &PointsSoA, idx: Range<usize>, out: &mut Projected, geometry: bool) {
    if cam.pinhole {
        pixels::<false>(cam, pts, idx.clone(), out);
    } else {
        pixels::<true>(cam, pts, idx.clone(), out);
    }
    if geometry {
        viewing(cam, pts, idx, out);
    }
}

/// Pixel coordinates and depth (Brown–Conrady distortion as in `Intrinsics::distort` when
/// `DISTORT`), and the bilinear taps.
#[inline(always)]
fn pixels<const DISTORT: bool>(cam: &FlatCamera, pts: &PointsSoA, idx: Range<usize>, out: &mut Projected) {
    let n = idx.len();
    let (xs, ys, zs) = (&pts.x[idx.clone()], &pts.y[idx.clone()], &pts.z[idx]);
    let (us, vs, ds, izs) = (&mut out.u[..n], &mut out.v[..n], &mut out.depth[..n], &mut out.iz[..n]);
    let pix = &mut out.pix[..n];
    let (x0s, y0s, fxs, fys) = (&mut out.x0[..n], &mut out.y0[..n], &mut out.fx[..n], &mut out.fy[..n]);
    let (w, h) = (cam.width, cam.height);
    let (wlim, hlim) = (w as f64 - 0.5, h as f64 - 0.5);
    let lens = cam.lens;
    let (mut c0, mut c1, mut r0, mut r1) = (u32::MAX, 0, u32::MAX, 0);
    for i in 0..n {
        let (u, v, qz, iz, unfolded) = lens.project::<DISTORT>(xs[i], ys[i], zs[i]);
        let front = qz > 1e-9 && unfolded;
        let (u, v) = if front { (u, v) } else { (f64::NAN, f64::NAN) };
        let t = Taps::new(u, v, w, h);
        // On the image, the taps' nearest pixel is the one containing (u, v).
        let (px, py) = t.nearest();
        let inside = u >= -0.5 && v >= -0.5 && u < wlim && v < hlim; // false for NaN
        pix[i] = if inside { py * w as u32 + px } else { u32::MAX };
        (c0, c1) = (if inside { c0.min(px) } else { c0 }, if inside { c1.max(px) } else { c1 });
        (r0, r1) = (if inside { r0.min(py) } else { r0 }, if inside { r1.max(py) } else { r1 });
        (us[i], vs[i]) = (u, v);
        ds[i] = qz as f32;
        izs[i] = iz as f32;
        (x0s[i], y0s[i], fxs[i], fys[i]) = (t.x0, t.y0, t.fx, t.fy);
    }
    (out.cols, out.rows) = ([c0, c1], [r0, r1]);
}

/// Range and incidence angle ([`acos_deg`]).
#[inline(always)]
fn viewing(cam: &FlatCamera, pts: &PointsSoA, idx: Range<usize>, out: &mut Projected) {
    let n = idx.len();
    let (xs, ys, zs) = (&pts.x[idx.clone()], &pts.y[idx.clone()], &pts.z[idx.clone()]);
    let (nx, ny, nz) = (&pts.nx[idx.clone()], &pts.ny[idx.clone()], &pts.nz[idx]);
    let (rs, angles) = (&mut out.range[..n], &mut out.angle[..n]);
    let c = cam.centre;
    for i in 0..n {
        let (dx, dy, dz) = (c[0] - xs[i], c[1] - ys[i], c[2] - zs[i]);
        let range = (dx * dx + dy * dy + dz * dz).sqrt();
        let dot = f64::from(nx[i]) * dx + f64::from(ny[i]) * dy + f64::from(nz[i]) * dz;
        rs[i] = range as f32;
        angles[i] = acos_deg((dot / range).abs().min(1.0)) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;
    use crate::image::nearest_pixel;
    use crate::tiles::make_tiles;
    use nalgebra::{Point3, Rotation3};

    #[test]
    fn matches_the_f64_camera() {
        let intr = Intrinsics {
            width: 640, height: 512, fx: 1090.0, fy: 1085.0, cx: 320.3, cy: 255.1,
            k1: -0.21, k2: 0.08, p1: 0.0012, p2: -0.0007, k3: -0.01,
        };
        // Points a few hundred metres from the frame origin, seen from 60 m.
        let pts: Vec<[f64; 3]> = (0..5000)
            .map(|i| {
                let f = f64::from(i);
                [300.0 + (f * 0.37).sin() * 20.0, -450.0 + (f * 0.11).cos() * 20.0, 100.0 + (f * 0.05).sin() * 5.0]
            })
            .collect();
        let normals: Vec<Vector3<f64>> =
            (0..5000).map(|i| Vector3::new(0.1, f64::from(i % 7) * 0.1, 1.0).normalize()).collect();
        let tiles = make_tiles(&pts);
        let local = PointsSoA::new(&pts, &normals);
        for pinhole in [false, true] {
            let intr = if pinhole { Intrinsics { k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, k3: 0.0, ..intr } } else { intr };
            let r = *Rotation3::from_euler_angles(3.0, 0.2, 1.1).matrix();
            let centre = Vector3::new(305.0, -440.0, 160.0);
            let cam = Camera::new(intr, r, -(r * centre)).unwrap();
            let mut out = Projected::default();
            let mut seen = 0;
            for t in &tiles {
                project(&FlatCamera::new(&cam), &local, t.start..t.end, &mut out, true);
                for (k, i) in (t.start..t.end).enumerate() {
                    let p = Point3::from(pts[i]);
                    let pr = cam.project(&p).unwrap();
                    if !cam.intr.contains(pr.u, pr.v) {
                        continue;
                    }
                    seen += 1;
                    let (x, y) = (nearest_pixel(pr.u), nearest_pixel(pr.v));
                    assert_eq!(out.pix[k], (y * 640 + x) as u32);
                    assert_eq!(out.taps(k), Taps::new(out.u[k], out.v[k], 640, 512));
                    assert!((out.u[k] - pr.u).abs() < 1e-9, "{} {}", out.u[k], pr.u);
                    assert!((out.v[k] - pr.v).abs() < 1e-9);
                    assert!((f64::from(out.depth[k]) - pr.depth).abs() < 1e-5 * pr.depth);
                    let ray = centre - p.coords;
                    assert!((f64::from(out.range[k]) - ray.norm()).abs() < 1e-5 * ray.norm());
                    let angle = acos_deg((normals[i].dot(&ray) / ray.norm()).abs().min(1.0));
                    assert!((f64::from(out.angle[k]) - angle).abs() < 1e-4, "{} {angle}", out.angle[k]);
                }
            }
            assert!(seen > 1000, "{seen}");
        }
    }

    #[test]
    fn points_beyond_the_lens_fold_are_off_the_image() {
        // A strong barrel (k1 = −0.25, fold at 49° off the axis) and a pincushion with a fold
        // (k1 = 0.25, k2 = −0.05, at 63°) look straight down from 4 m on a ±20 m ground
        // plane: the polynomial wraps points 55–70° off the axis back into the frame.
        let pts: Vec<[f64; 3]> =
            (0..161 * 161).map(|i| [f64::from(i % 161) * 0.25 - 20.0, f64::from(i / 161) * 0.25 - 20.0, 0.0]).collect();
        let local = PointsSoA::new(&pts, &vec![Vector3::z(); pts.len()]);
        let r = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        for (k1, k2) in [(-0.25, 0.0), (0.25, -0.05)] {
            let intr = Intrinsics { k1, k2, ..Intrinsics::pinhole(64, 48, 50.0) };
            let cam = Camera::new(intr, r, -(r * Vector3::new(0.3, -0.2, 4.0))).unwrap();
            let mut out = Projected::default();
            project(&FlatCamera::new(&cam), &local, 0..pts.len(), &mut out, false);
            let (mut wrapped, mut seen) = (0, 0);
            for (k, p) in pts.iter().enumerate() {
                let q = cam.r * Vector3::from(*p) + cam.t;
                let (x, y) = (q.x / q.z, q.y / q.z);
                let (u, v) = cam.intr.to_pixel(x, y);
                let beyond = x * x + y * y >= cam.fold_r2();
                wrapped += usize::from(beyond && cam.intr.contains(u, v));
                assert_eq!(cam.project(&Point3::from(*p)).is_none(), beyond);
                if beyond {
                    assert!(out.u[k].is_nan() && out.pix[k] == u32::MAX, "{k1}: point {k}");
                } else if cam.intr.contains(u, v) {
                    seen += 1;
                    assert_eq!(out.pix[k], (nearest_pixel(v) * 64 + nearest_pixel(u)) as u32);
                }
            }
            assert!(wrapped > 100 && seen > 100, "{k1}: {wrapped} wrapped, {seen} seen");
        }
    }

    #[test]
    fn points_behind_the_camera_project_to_nan() {
        let pts = [[0.0, 0.0, 5.0], [0.0, 0.0, -5.0]];
        let local = PointsSoA::new(&pts, &[Vector3::z(); 2]);
        let cam = Camera::new(Intrinsics::pinhole(64, 48, 50.0), nalgebra::Matrix3::identity(), Vector3::zeros())
            .unwrap();
        let mut out = Projected::default();
        project(&FlatCamera::new(&cam), &local, 0..2, &mut out, false);
        assert_eq!((out.u[0], out.v[0], out.depth[0]), (31.5, 23.5, 5.0));
        assert!(out.u[1].is_nan() && out.v[1].is_nan());
        assert_eq!((out.pix[0], out.pix[1]), (24 * 64 + 32, u32::MAX));
    }
}
