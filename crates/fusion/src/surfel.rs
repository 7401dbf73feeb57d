//! Oriented splats (surfels): the depth at which a pixel's ray meets a point's tangent plane.
//!
//! A square splat at one depth hides the neighbours of a point on a surface seen at a grazing
//! angle (a facade from a drone): they lie deeper than the splat by spacing · tan(incidence).
//! Giving each splatted pixel the depth of the point's tangent plane instead keeps a surface's
//! own points visible however large the splats, so splats can be made large enough to close
//! the holes through which occluded points would otherwise be seen.
//!
//! The ray through normalised image coordinates `(x + δx, y + δy, 1)` meets the plane through
//! the point `z·(x, y, 1)` with camera-frame normal `n` at depth `s = z·a / (a + nₓ δx + n_y δy)`,
//! `a = n·(x, y, 1)`: the inverse depth `1/s = 1/z + nₓ δx/(z a) + n_y δy/(z a)` is affine in
//! the pixel offsets, so a splat is filled with two multiply-adds per pixel.

use crate::simd::{fmax, fmin};

/// A point prepared for splatting in one camera, in inverse depth per pixel offset (f32: the
/// depth buffer decides visibility, not values).
#[derive(Clone, Copy, Debug)]
pub struct InverseSurfel {
    q0: f32,
    gx: f32,
    gy: f32,
    lo: f32,
    hi: f32,
}

impl InverseSurfel {
    /// `n_cam`: unit normal in the camera frame; `[x, y]`: normalised coordinates of the point;
    /// `[ifx, ify]`: inverse focal lengths (normalised units per pixel); `z`, `iz`: its depth and
    /// inverse depth; `reach`: the relative change of inverse depth allowed across the splat.
    /// Inverse depths are clamped to `iz · (1 ± reach)` — depths within about `z · (1 ∓ reach)`
    /// — and pixels whose ray misses the plane in front of the camera get the far bound; a
    /// plane seen exactly edge-on is flat at the far bound.
    #[inline(always)]
    pub fn new(n_cam: [f32; 3], [x, y]: [f32; 2], [ifx, ify]: [f32; 2], z: f32, iz: f32, reach: f32) -> Self {
        let a = n_cam[0] * x + n_cam[1] * y + n_cam[2];
        let t = 1.0 / (z * a);
        let (gx, gy, q0) = (n_cam[0] * t * ifx, n_cam[1] * t * ify, a * t);
        let (lo, hi) = (iz * (1.0 - reach), iz * (1.0 + reach));
        if gx.is_finite() && gy.is_finite() && q0.is_finite() {
            Self { q0, gx, gy, lo, hi }
        } else {
            Self { q0: lo, gx: 0.0, gy: 0.0, lo, hi }
        }
    }

    /// The part of the inverse depth shared by a row `dy` pixels below the point.
    #[inline(always)]
    pub fn row(&self, dy: f32) -> f32 {
        self.q0 + self.gy * dy
    }

    /// Clamped inverse depth `dx` pixels right of the point on a row (see [`InverseSurfel::row`]).
    #[inline(always)]
    pub fn at(&self, row: f32, dx: f32) -> f32 {
        fmin(fmax(row + self.gx * dx, self.lo), self.hi)
    }

    /// Depth `(dx, dy)` pixels from the point.
    pub fn depth_at(&self, dx: f32, dy: f32) -> f32 {
        1.0 / self.at(self.row(dy), dx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fronto_parallel_surfel_is_flat() {
        let s = InverseSurfel::new([0.0, 0.0, -1.0], [0.1, -0.2], [1.0 / 500.0, 1.0 / 500.0], 10.0, 0.1, 0.1);
        assert!((s.depth_at(3.0, -2.0) - 10.0).abs() < 1e-4);
    }

    #[test]
    fn a_tilted_plane_gives_the_exact_ray_depth() {
        // Plane through P = (1, 0, 10) with normal (1, 0, -1)/√2: points with x − z = −9.
        let k = 1.0 / 2f32.sqrt();
        let f = 100.0f32;
        let s = InverseSurfel::new([k, 0.0, -k], [0.1, 0.0], [1.0 / f, 1.0 / f], 10.0, 0.1, 0.5);
        // Two pixels right: the ray (0.12, 0, 1)·t meets x − z = −9 at t = −9 / (0.12 − 1).
        let want = -9.0 / (0.12 - 1.0);
        assert!((s.depth_at(2.0, 0.0) - want).abs() < 1e-4 * want);
        // Clamped to z / (1 + reach) on the near side; the ray misses the plane in front of the camera on
        // the other side (z / (1 − reach)).
        let g = InverseSurfel::new([0.999, 0.0, -0.0447], [0.0, 0.0], [1.0 / f, 1.0 / f], 10.0, 0.1, 0.02);
        assert!((g.depth_at(-10.0, 0.0) - 10.0 / 1.02).abs() < 1e-4);
        assert!((g.depth_at(10.0, 0.0) - 10.0 / 0.98).abs() < 1e-4, "the ray misses the plane in front");
        // Edge-on (a = 0): flat at the far bound.
        let e = InverseSurfel::new([1.0, 0.0, 0.0], [0.0, 0.3], [1.0 / f, 1.0 / f], 10.0, 0.1, 0.05);
        assert!((e.depth_at(1.0, 1.0) - 10.0 / 0.95).abs() < 1e-4);
    }
}
