//! Per-image depth buffer from splatted points: the visible surface of the cloud.

use crate::camera::Camera;
use crate::image::nearest_pixel;
use crate::projection::{project, FlatCamera, PointsSoA, Projected};
use crate::surfel::Surfel;
use crate::tiles::Tile;

/// Largest splat half-width in pixels (bounds the cost of very near or very sparse points).
pub const MAX_HALF: i64 = 6;

/// How far (in splat radii) an oriented splat's depth may depart from its point's depth: a
/// plane seen up to atan(4) ≈ 76° from its normal keeps its exact depth across the splat.
pub const SURFEL_REACH: f64 = 4.0;

/// The smaller of two depths (neither is NaN), branch-free.
#[inline(always)]
fn keep_nearer(cell: f32, d: f32) -> f32 {
    if d < cell { d } else { cell }
}

/// Camera-z depth of the nearest splatted point per pixel (∞ where none).
pub struct DepthMap {
    pub width: usize,
    pub height: usize,
    pub z: Vec<f32>,
}

impl DepthMap {
    /// Splat every point of the visible tiles as a square of half-width
    /// `round(splat_scale · spacing · f / depth / 2)` pixels (at least the point's own pixel).
    /// A splat larger than one pixel is oriented: each pixel takes the depth at which its ray
    /// meets the point's tangent plane (see [`crate::surfel`]).
    /// `points` and `spacing` are in sorted (tile) order.
    pub fn splat(
        cam: &Camera,
        points: &PointsSoA,
        spacing: &[f32],
        tiles: &[Tile],
        visible: &[bool],
        splat_scale: f64,
    ) -> Self {
        let (w, h) = (cam.intr.width as usize, cam.intr.height as usize);
        let mut z = vec![f32::INFINITY; w * h];
        let f = cam.intr.fx.max(cam.intr.fy);
        let scale = splat_scale * f * 0.5;
        let (fx, fy, cx, cy) = (cam.intr.fx, cam.intr.fy, cam.intr.cx, cam.intr.cy);
        let m = cam.r;
        let r = [m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], m[(2, 0)], m[(2, 1)], m[(2, 2)]];
        let mut pr = Projected::default();
        let flat = FlatCamera::new(cam);
        for (tile, _) in tiles.iter().zip(visible).filter(|(_, &v)| v) {
            project(&flat, points, tile.start..tile.end, &mut pr, false);
            for (k, &sp) in spacing[tile.start..tile.end].iter().enumerate() {
                let (u, v, d) = (pr.u[k], pr.v[k], pr.depth[k]);
                if u.is_nan() {
                    continue; // behind the camera
                }
                // half-width rounded half-up: round(x) = 0 ⟺ x + 0.5 < 1
                let half_up = scale * f64::from(sp) * f64::from(pr.iz[k]) + 0.5;
                if half_up < 1.0 && pr.pix[k] != u32::MAX {
                    // the common case: the one pixel containing the point
                    let cell = &mut z[pr.pix[k] as usize];
                    *cell = keep_nearer(*cell, d);
                    continue;
                }
                let half = (half_up as i64).clamp(0, MAX_HALF);
                let (cu, cv) = (nearest_pixel(u), nearest_pixel(v));
                if cu + half < 0 || cv + half < 0 || cu - half >= w as i64 || cv - half >= h as i64 {
                    continue;
                }
                let (y0, y1) = ((cv - half).max(0) as usize, ((cv + half) as usize).min(h - 1));
                let (x0, x1) = ((cu - half).max(0) as usize, ((cu + half) as usize).min(w - 1));
                // Oriented splat: each pixel gets the depth of the point's tangent plane.
                let i = tile.start + k;
                let n = [f64::from(points.nx[i]), f64::from(points.ny[i]), f64::from(points.nz[i])];
                let n_cam = [
                    r[0] * n[0] + r[1] * n[1] + r[2] * n[2],
                    r[3] * n[0] + r[4] * n[1] + r[5] * n[2],
                    r[6] * n[0] + r[7] * n[1] + r[8] * n[2],
                ];
                let depth = f64::from(d);
                let reach = SURFEL_REACH * (half as f64 + 0.5) * depth / f;
                let surfel = Surfel::new(n_cam, (u - cx) / fx, (v - cy) / fy, depth, reach);
                for y in y0..=y1 {
                    let dy = (y as f64 - v) / fy;
                    for x in x0..=x1 {
                        let dz = surfel.depth_at((x as f64 - u) / fx, dy) as f32;
                        let cell = &mut z[y * w + x];
                        *cell = keep_nearer(*cell, dz);
                    }
                }
            }
        }
        Self { width: w, height: h, z }
    }

    /// Depth at the pixel containing (u, v); ∞ outside or where nothing was splatted.
    #[inline]
    pub fn at(&self, u: f64, v: f64) -> f32 {
        let (x, y) = (nearest_pixel(u), nearest_pixel(v));
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return f32::INFINITY;
        }
        self.z[y as usize * self.width + x as usize]
    }
}
