//! Pinhole camera with Brown–Conrady distortion, in the OpenCV convention.
//!
//! Pose is world→camera, `x_cam = R · x_world + t`; the camera looks along +z with x right and
//! y down; pixel (0, 0) is the centre of the top-left pixel. Distortion (`k1 k2 p1 p2 k3`) is
//! applied to normalised coordinates `(x/z, y/z)` exactly as `cv2.projectPoints` does.

use nalgebra::{Matrix3, Point3, Vector3};

use crate::error::{FusionError, Result};

/// Intrinsics and distortion of one sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

/// A projected point: pixel coordinates, camera depth and undistorted normalised coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    pub u: f64,
    pub v: f64,
    /// Depth along the optical axis (camera z), metres.
    pub depth: f64,
    /// Undistorted normalised coordinates `x/z`, `y/z`.
    pub x: f64,
    pub y: f64,
}

/// Brown–Conrady distortion of normalised image coordinates `(x, y)` with radial `k` and
/// tangential `p` coefficients, as `cv2.projectPoints`; in f64 for the camera, in f32 for the
/// depth buffers (`one` is 1 in the type).
#[inline(always)]
pub fn brown_conrady<T>(x: T, y: T, [k1, k2, k3]: [T; 3], [p1, p2]: [T; 2], one: T) -> (T, T)
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<Output = T>,
{
    let two = one + one;
    let r2 = x * x + y * y;
    let radial = one + r2 * (k1 + r2 * (k2 + r2 * k3));
    let xy = x * y;
    (x * radial + two * p1 * xy + p2 * (r2 + two * x * x), y * radial + p1 * (r2 + two * y * y) + two * p2 * xy)
}

impl Intrinsics {
    /// From the 11 numbers `width, height, fx, fy, cx, cy, k1, k2, p1, p2, k3`.
    pub fn from_slice(a: &[f64]) -> Result<Self> {
        if a.len() != 11 {
            return Err(FusionError::InvalidInput(format!(
                "a sensor has 11 parameters, got {}",
                a.len()
            )));
        }
        if !a.iter().all(|v| v.is_finite()) || a[0] < 1.0 || a[1] < 1.0 || a[2] <= 0.0 || a[3] <= 0.0
        {
            return Err(FusionError::InvalidInput(
                "sensor size and focal lengths must be positive and finite".into(),
            ));
        }
        Ok(Self {
            width: a[0] as u32,
            height: a[1] as u32,
            fx: a[2],
            fy: a[3],
            cx: a[4],
            cy: a[5],
            k1: a[6],
            k2: a[7],
            p1: a[8],
            p2: a[9],
            k3: a[10],
        })
    }

    /// An undistorted pinhole sensor.
    pub fn pinhole(width: u32, height: u32, f: f64) -> Self {
        Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: (f64::from(width) - 1.0) / 2.0,
            cy: (f64::from(height) - 1.0) / 2.0,
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        }
    }

    /// True when all distortion terms are zero.
    pub fn is_pinhole(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0 && self.p1 == 0.0 && self.p2 == 0.0 && self.k3 == 0.0
    }

    /// The lens model's fold: the largest undistorted `r² = x² + y²` (exclusive) the model
    /// maps one-to-one, `f64::INFINITY` when it never folds.
    ///
    /// The radial mapping `d(r) = r (1 + k1 r² + k2 r⁴ + k3 r⁶)` of Brown–Conrady (as in
    /// `cv2.projectPoints`) is increasing from r = 0 until its first stationary point, where
    /// `d'(r) = 1 + 3 k1 s + 5 k2 s² + 7 k3 s³ = 0` with `s = r²`; beyond it rays fold back into
    /// the frame (a strong barrel lens "sees" points 60° off its axis near its centre). This is
    /// the smallest positive root of that cubic in `s`. Every projection (f64 and f32) and
    /// [`Intrinsics::undistort`] reject points at or beyond it.
    pub fn fold_r2(&self) -> f64 {
        smallest_positive_root([1.0, 3.0 * self.k1, 5.0 * self.k2, 7.0 * self.k3])
    }

    /// Apply the distortion to normalised coordinates.
    #[inline]
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        brown_conrady(x, y, [self.k1, self.k2, self.k3], [self.p1, self.p2], 1.0)
    }

    /// Invert [`Intrinsics::distort`] by Newton's method (converges to machine precision inside
    /// the valid field of view). Returns `None` when the iteration does not converge or its
    /// root lies at or beyond the fold ([`Intrinsics::fold_r2`]).
    pub fn undistort(&self, xd: f64, yd: f64) -> Option<(f64, f64)> {
        if self.is_pinhole() {
            return Some((xd, yd));
        }
        let (mut x, mut y) = (xd, yd);
        for _ in 0..50 {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            // d(radial)/d(r2)
            let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
            let (fx_, fy_) = self.distort(x, y);
            let (ex, ey) = (fx_ - xd, fy_ - yd);
            let j11 = radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
            let j12 = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let j21 = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let j22 = radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
            let det = j11 * j22 - j12 * j21;
            if !det.is_finite() || det.abs() < 1e-300 {
                return None;
            }
            let dx = (j22 * ex - j12 * ey) / det;
            let dy = (j11 * ey - j21 * ex) / det;
            x -= dx;
            y -= dy;
            if dx.abs() < 1e-15 && dy.abs() < 1e-15 {
                break;
            }
        }
        let (fx_, fy_) = self.distort(x, y);
        // A root at or beyond the model's fold is no physical ray.
        let ok = (fx_ - xd).abs() < 1e-10 && (fy_ - yd).abs() < 1e-10 && x * x + y * y < self.fold_r2();
        ok.then_some((x, y))
    }

    /// Normalised undistorted coordinates → pixel.
    #[inline]
    pub fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        if self.is_pinhole() {
            return (self.fx * x + self.cx, self.fy * y + self.cy);
        }
        let (xd, yd) = self.distort(x, y);
        (self.fx * xd + self.cx, self.fy * yd + self.cy)
    }

    /// Pixel → normalised undistorted coordinates.
    pub fn from_pixel(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        self.undistort((u - self.cx) / self.fx, (v - self.cy) / self.fy)
    }

    /// Whether a pixel coordinate lies on the image (which spans −0.5 … size − 0.5).
    #[inline]
    pub fn contains(&self, u: f64, v: f64) -> bool {
        u >= -0.5 && v >= -0.5 && u < f64::from(self.width) - 0.5 && v < f64::from(self.height) - 0.5
    }
}

/// The smallest positive root of `c[0] + c[1] s + c[2] s² + c[3] s³` with `c[0] > 0`
/// (`f64::INFINITY` when none): bisection on the first interval, between the roots of the
/// derivative, where the sign changes.
fn smallest_positive_root(c: [f64; 4]) -> f64 {
    let g = |s: f64| c[0] + s * (c[1] + s * (c[2] + s * c[3]));
    let deg = (1..4).rev().find(|&k| c[k] != 0.0).unwrap_or(0);
    if deg == 0 {
        return f64::INFINITY;
    }
    // Every root lies below Cauchy's bound 1 + max |c_k / c_deg|.
    let bound = 1.0 + (0..deg).map(|k| (c[k] / c[deg]).abs()).fold(0.0, f64::max);
    // Stationary points of g: roots of c1 + 2 c2 s + 3 c3 s².
    let (a, b, q) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let mut ends = vec![];
    if a != 0.0 {
        let disc = b * b - 4.0 * a * q;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            ends.extend([(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)]);
        }
    } else if b != 0.0 {
        ends.push(-q / b);
    }
    ends.retain(|&s| s > 0.0 && s < bound);
    ends.sort_by(f64::total_cmp);
    ends.push(bound);
    let mut lo = 0.0;
    for hi in ends {
        if g(hi) <= 0.0 {
            // g(lo) > 0 ≥ g(hi) and g is monotonic between: bisect to the last bit.
            let (mut a, mut b) = (lo, hi);
            loop {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    return b;
                }
                if g(m) > 0.0 { a = m } else { b = m }
            }
        }
        lo = hi;
    }
    f64::INFINITY
}

/// A posed camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub intr: Intrinsics,
    /// World→camera rotation.
    pub r: Matrix3<f64>,
    /// World→camera translation.
    pub t: Vector3<f64>,
    /// [`Intrinsics::fold_r2`] of `intr`, computed once by [`Camera::new`].
    fold_r2: f64,
}

impl Camera {
    /// A camera from intrinsics and a world→camera pose; checks that `r` is a rotation.
    pub fn new(intr: Intrinsics, r: Matrix3<f64>, t: Vector3<f64>) -> Result<Self> {
        let ortho = (r * r.transpose() - Matrix3::identity()).abs().max();
        if ortho.is_nan() || ortho >= 1e-6 || r.determinant() < 0.0 || !t.iter().all(|v| v.is_finite()) {
            return Err(FusionError::InvalidInput(
                "a camera pose needs a rotation matrix (orthonormal, det +1) and a finite t".into(),
            ));
        }
        Ok(Self { intr, r, t, fold_r2: intr.fold_r2() })
    }

    /// The largest undistorted `r²` this camera projects ([`Intrinsics::fold_r2`]).
    #[inline]
    pub fn fold_r2(&self) -> f64 {
        self.fold_r2
    }

    /// Camera centre in world coordinates, `−Rᵀ t`.
    pub fn center(&self) -> Point3<f64> {
        Point3::from(-(self.r.transpose() * self.t))
    }

    /// Viewing direction (camera +z) in world coordinates.
    pub fn axis(&self) -> Vector3<f64> {
        self.r.row(2).transpose()
    }

    /// Project a world point; `None` when it lies at or behind the camera plane or at or
    /// beyond the lens model's fold ([`Intrinsics::fold_r2`]).
    #[inline]
    pub fn project(&self, p: &Point3<f64>) -> Option<Projection> {
        let c = self.r * p.coords + self.t;
        if c.z <= 1e-9 {
            return None;
        }
        let iz = 1.0 / c.z;
        let (x, y) = (c.x * iz, c.y * iz);
        if x * x + y * y >= self.fold_r2 {
            return None;
        }
        let (u, v) = self.intr.to_pixel(x, y);
        Some(Projection { u, v, depth: c.z, x, y })
    }

    /// The world ray through a pixel: origin (the camera centre) and unit direction.
    pub fn pixel_ray(&self, u: f64, v: f64) -> Option<(Point3<f64>, Vector3<f64>)> {
        let (x, y) = self.intr.from_pixel(u, v)?;
        let d = self.r.transpose() * Vector3::new(x, y, 1.0);
        Some((self.center(), d.normalize()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn cam() -> Camera {
        let intr = Intrinsics {
            width: 640,
            height: 512,
            fx: 1090.0,
            fy: 1085.0,
            cx: 320.3,
            cy: 255.1,
            k1: -0.21,
            k2: 0.08,
            p1: 0.0012,
            p2: -0.0007,
            k3: -0.01,
        };
        let r = *Rotation3::from_euler_angles(0.3, -0.2, 1.1).matrix();
        Camera::new(intr, r, Vector3::new(1.0, -2.0, 30.0)).unwrap()
    }

    #[test]
    fn pinhole_projects_the_axis_to_the_principal_point() {
        let c = Camera::new(Intrinsics::pinhole(640, 512, 1000.0), Matrix3::identity(), Vector3::zeros())
            .unwrap();
        let p = c.project(&Point3::new(0.0, 0.0, 10.0)).unwrap();
        assert_eq!((p.u, p.v, p.depth), (319.5, 255.5, 10.0));
        // 1 m right at 10 m depth is 100 px right with f = 1000 px.
        let q = c.project(&Point3::new(1.0, -0.5, 10.0)).unwrap();
        assert!((q.u - 419.5).abs() < 1e-12 && (q.v - 205.5).abs() < 1e-12);
        assert!(c.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn undistort_inverts_distort() {
        let c = cam();
        for i in 0..50 {
            for j in 0..40 {
                let (u, v) = (f64::from(i) * 13.0 - 0.5, f64::from(j) * 13.0 - 0.5);
                let (x, y) = c.intr.from_pixel(u, v).unwrap();
                let (u2, v2) = c.intr.to_pixel(x, y);
                assert!((u - u2).abs() < 1e-9 && (v - v2).abs() < 1e-9, "{u} {v} {u2} {v2}");
            }
        }
    }

    #[test]
    fn pixel_ray_meets_the_projected_point() {
        let c = cam();
        let p = Point3::new(3.0, 4.0, -5.0);
        let pr = c.project(&p).unwrap();
        let (o, d) = c.pixel_ray(pr.u, pr.v).unwrap();
        let along = (p - o).dot(&d);
        let miss = ((p - o) - d * along).norm();
        assert!(miss < 1e-9, "ray misses by {miss}");
    }

    fn lens(k1: f64, k2: f64, k3: f64) -> Intrinsics {
        Intrinsics { k1, k2, k3, ..Intrinsics::pinhole(640, 512, 500.0) }
    }

    #[test]
    fn the_fold_is_the_first_stationary_point_of_the_radial_model() {
        // d'(r) = 1 + 3 k1 s + 5 k2 s² + 7 k3 s³: barrel k1 = −0.25 folds at s = 4/3; pincushion
        // k1 = 0.25, k2 = −0.05 at s = 4 (1 + 0.75 s − 0.25 s² = 0).
        assert!((lens(-0.25, 0.0, 0.0).fold_r2() - 4.0 / 3.0).abs() < 1e-15);
        assert!((lens(0.25, -0.05, 0.0).fold_r2() - 4.0).abs() < 1e-14);
        for (k1, k2, k3) in [(0.0, 0.0, 0.0), (0.25, 0.0, 0.0), (-0.12, 0.03, 0.0), (0.1, 0.02, 0.001)] {
            assert_eq!(lens(k1, k2, k3).fold_r2(), f64::INFINITY, "{k1} {k2} {k3}");
        }
        // (1 − s)(1 − s/2)(1 − s/3): three positive roots, the first is 1.
        assert!((smallest_positive_root([1.0, -11.0 / 6.0, 1.0, -1.0 / 6.0]) - 1.0).abs() < 1e-15);
        // The test lens: d' vanishes at its fold and is positive below it.
        let i = cam().intr;
        let s = i.fold_r2();
        let dprime = |s: f64| 1.0 + 3.0 * i.k1 * s + 5.0 * i.k2 * s * s + 7.0 * i.k3 * s * s * s;
        assert!(s.is_finite() && dprime(s).abs() < 1e-12, "{s}");
        assert!((0..1000).all(|k| dprime(s * f64::from(k) / 1000.0) > 0.0));
    }

    #[test]
    fn points_beyond_the_fold_do_not_project() {
        // k1 = −0.25 (fold at r = 1.1547, 49° off the axis): a point at x/z = 2.05 (64°) would
        // land at u = 267, inside the frame, by the polynomial; the camera refuses it.
        let c = Camera::new(lens(-0.25, 0.0, 0.0), Matrix3::identity(), Vector3::zeros()).unwrap();
        let (u, v) = c.intr.to_pixel(2.05, 0.0);
        assert!(c.intr.contains(u, v) && (u - 267.5).abs() < 1.0, "{u} {v}");
        assert!(c.project(&Point3::new(20.5, 0.0, 10.0)).is_none());
        let near = c.project(&Point3::new(11.5, 0.0, 10.0)).unwrap();
        assert!((near.u - (319.5 + 500.0 * 1.15 * (1.0 - 0.25 * 1.15 * 1.15))).abs() < 1e-9);
        // Undistortion never returns a ray beyond it: every pixel maps inside.
        for u in (0..640).step_by(7) {
            if let Some((x, y)) = c.intr.from_pixel(f64::from(u), 3.0) {
                assert!(x * x + y * y < c.fold_r2());
            }
        }
        // A pincushion lens with no fold projects far off-axis points (off the frame).
        let p = Camera::new(lens(0.25, 0.0, 0.0), Matrix3::identity(), Vector3::zeros()).unwrap();
        assert!(p.project(&Point3::new(20.5, 0.0, 10.0)).is_some_and(|q| q.u > 640.0));
    }

    #[test]
    fn rejects_a_non_rotation() {
        let m = Matrix3::new(1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0);
        assert!(Camera::new(Intrinsics::pinhole(10, 10, 10.0), m, Vector3::zeros()).is_err());
    }
}
