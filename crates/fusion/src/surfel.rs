//! Oriented splats (surfels): the depth at which a pixel's ray meets a point's tangent plane.
//!
//! A square splat at one depth hides the neighbours of a point on a surface seen at a grazing
//! angle (a facade from a drone): they lie deeper than the splat by spacing · tan(incidence).
//! Giving each splatted pixel the depth of the point's tangent plane instead keeps a surface's
//! own points visible however large the splats, so splats can be made large enough to close
//! the holes through which occluded points would otherwise be seen.

/// A point prepared for splatting in one camera: `a = n·P̂` with `P̂ = (x, y, 1)` its
/// normalised image coordinates, the normal's image-plane components, its depth and the
/// largest depth change allowed within its splat.
#[derive(Clone, Copy, Debug)]
pub struct Surfel {
    a: f64,
    nx: f64,
    ny: f64,
    z: f64,
    reach: f64,
}

impl Surfel {
    /// `n_cam`: unit normal in the camera frame; `(x, y)`: normalised coordinates of the point;
    /// `z`: its depth; `reach`: the depth change allowed across the splat (metres).
    #[inline]
    pub fn new(n_cam: [f64; 3], x: f64, y: f64, z: f64, reach: f64) -> Self {
        let a = n_cam[0] * x + n_cam[1] * y + n_cam[2];
        Self { a, nx: n_cam[0], ny: n_cam[1], z, reach }
    }

    /// Depth (camera z) where the ray through normalised coordinates `(x + dx, y + dy)` meets the
    /// tangent plane, clamped to `z ± reach` (grazing planes, or a plane seen edge-on).
    #[inline]
    pub fn depth_at(&self, dx: f64, dy: f64) -> f64 {
        let denom = self.a + self.nx * dx + self.ny * dy;
        let s = self.z * self.a / denom;
        if s.is_finite() && denom * self.a > 0.0 {
            s.clamp(self.z - self.reach, self.z + self.reach)
        } else {
            self.z + self.reach
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fronto_parallel_surfel_is_flat() {
        let s = Surfel::new([0.0, 0.0, -1.0], 0.1, -0.2, 10.0, 1.0);
        assert!((s.depth_at(0.01, 0.02) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn a_tilted_plane_gives_the_exact_ray_depth() {
        // Plane through P = (1, 0, 10) with normal (1, 0, -1)/√2: points with x − z = −9.
        let k = 1.0 / 2f64.sqrt();
        let s = Surfel::new([k, 0.0, -k], 0.1, 0.0, 10.0, 5.0);
        // Ray (0.12, 0, 1)·t meets x − z = −9 at t = −9 / (0.12 − 1).
        let want = -9.0 / (0.12 - 1.0);
        assert!((s.depth_at(0.02, 0.0) - want).abs() < 1e-12);
        // Clamped near grazing.
        let g = Surfel::new([0.999, 0.0, -0.0447], 0.0, 0.0, 10.0, 0.2);
        assert!((g.depth_at(0.1, 0.0) - 10.2).abs() < 1e-12 || (g.depth_at(0.1, 0.0) - 9.8).abs() < 1e-12);
    }
}
