//! Per-image depth buffer from splatted points: the visible surface of the cloud.

use nalgebra::Point3;

use crate::camera::Camera;
use crate::image::nearest_pixel;
use crate::tiles::Tile;

/// Largest splat half-width in pixels (bounds the cost of very near or very sparse points).
pub const MAX_HALF: i64 = 6;

/// Camera-z depth of the nearest splatted point per pixel (∞ where none).
pub struct DepthMap {
    pub width: usize,
    pub height: usize,
    pub z: Vec<f32>,
}

impl DepthMap {
    /// Splat every point of the visible tiles as a square of half-width
    /// `round(splat_scale · spacing · f / depth / 2)` pixels (at least the point's own pixel).
    pub fn splat(
        cam: &Camera,
        points: &[[f64; 3]],
        spacing: &[f32],
        tiles: &[Tile],
        visible: &[bool],
        splat_scale: f64,
    ) -> Self {
        let (w, h) = (cam.intr.width as usize, cam.intr.height as usize);
        let mut z = vec![f32::INFINITY; w * h];
        let f = cam.intr.fx.max(cam.intr.fy);
        for (tile, _) in tiles.iter().zip(visible).filter(|(_, &v)| v) {
            for i in tile.start..tile.end {
                let Some(pr) = cam.project(&Point3::from(points[i])) else { continue };
                // round-half-up of a non-negative number without a libm call
                let half = ((splat_scale * f64::from(spacing[i]) * f / pr.depth) * 0.5 + 0.5) as i64;
                let half = half.clamp(0, MAX_HALF);
                let (cu, cv) = (nearest_pixel(pr.u), nearest_pixel(pr.v));
                if cu + half < 0 || cv + half < 0 || cu - half >= w as i64 || cv - half >= h as i64 {
                    continue;
                }
                let d = pr.depth as f32;
                let (y0, y1) = ((cv - half).max(0) as usize, ((cv + half) as usize).min(h - 1));
                let (x0, x1) = ((cu - half).max(0) as usize, ((cu + half) as usize).min(w - 1));
                for y in y0..=y1 {
                    let row = &mut z[y * w + x0..=y * w + x1];
                    for cell in row {
                        if d < *cell {
                            *cell = d;
                        }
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
