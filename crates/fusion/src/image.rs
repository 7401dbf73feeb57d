//! A borrowed temperature image (f32 °C, NaN = no data) and its sampling.

/// `floor` as an integer without a libm call (inlined; exact for |x| < 2⁵³).
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
}

/// Index of the pixel whose centre is nearest to `x` (pixel centres at integers).
#[inline(always)]
pub fn nearest_pixel(x: f64) -> i64 {
    floor_i64(x + 0.5)
}

/// Ask the CPU to bring rows `y0..=y1`, columns `x0..=x1` of a row-major image of `width`
/// columns into its L2 cache (a hint: no effect on results, a no-op off x86-64). Sampling a
/// tile's pixels after this finds them cached instead of waiting for each line in turn.
#[inline]
pub fn prefetch_region(data: &[f32], width: usize, [x0, y0, x1, y1]: [usize; 4]) {
    #[cfg(target_arch = "x86_64")]
    for y in y0..=y1 {
        let row = &data[y * width + x0..=y * width + x1];
        // one hint per 64-byte line (16 floats), and the row's last line
        for p in row.iter().step_by(16).chain(row.last()) {
            // SAFETY: prefetching is a hint that never faults; the address lies in `data`.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T1 }>(
                    std::ptr::from_ref(p).cast::<i8>(),
                )
            };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, width, x0, y0, x1, y1);
}

/// Row-major H×W view.
#[derive(Clone, Copy)]
pub struct ImageView<'a> {
    pub width: usize,
    pub height: usize,
    pub data: &'a [f32],
}

impl<'a> ImageView<'a> {
    /// Value at integer pixel (x, y), which must be inside.
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Bilinear interpolation at pixel coordinates (u, v) (pixel centres at integers); edges are
    /// clamped. Where a neighbour is NaN, the nearest pixel's value is used instead (NaN when
    /// that too is NaN), so that no-data never leaks into a valid value.
    #[inline]
    pub fn bilinear(&self, u: f64, v: f64) -> f32 {
        let wmax = (self.width - 1) as f64;
        let hmax = (self.height - 1) as f64;
        let uc = u.clamp(0.0, wmax);
        let vc = v.clamp(0.0, hmax);
        let x0 = uc as usize; // uc, vc ≥ 0: truncation is floor
        let y0 = vc as usize;
        let x1 = (x0 + 1).min(self.width - 1);
        let y1 = (y0 + 1).min(self.height - 1);
        let fx = (uc - x0 as f64) as f32;
        let fy = (vc - y0 as f64) as f32;
        let (a, b, c, d) = (self.at(x0, y0), self.at(x1, y0), self.at(x0, y1), self.at(x1, y1));
        let val = (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy;
        if val.is_finite() {
            val
        } else {
            self.at((uc + 0.5).min(wmax) as usize, (vc + 0.5).min(hmax) as usize)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates_a_plane_exactly_and_avoids_nan() {
        let (w, h) = (8, 6);
        let data: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 * 2.0 + (i / w) as f32 * 0.5).collect();
        let img = ImageView { width: w, height: h, data: &data };
        let v = img.bilinear(2.25, 3.5);
        assert!((v - (4.5 + 1.75)).abs() < 1e-5);
        let mut d2 = data.clone();
        d2[3 * w + 3] = f32::NAN;
        let img2 = ImageView { width: w, height: h, data: &d2 };
        assert_eq!(img2.bilinear(2.2, 2.2), img2.at(2, 2));
        assert!(img2.bilinear(2.9, 2.9).is_nan());
        assert_eq!((nearest_pixel(-0.5), nearest_pixel(-0.51), nearest_pixel(2.49)), (0, -1, 2));
        assert_eq!(floor_i64(-2.5), -3);
    }
}
