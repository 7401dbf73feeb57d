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
        self.sample(Taps::new(u, v, self.width, self.height))
    }

    /// The bilinear sample at precomputed taps (see [`ImageView::bilinear`]).
    #[inline]
    pub fn sample(&self, t: Taps) -> f32 {
        bilinear_taps(t, self.width as u32, self.height as u32, |x, y| self.at(x as usize, y as usize))
    }
}

/// The bilinear sample at taps `t` on a `w`×`h` image whose texels `at(x, y)` reads; where a
/// neighbour is no-data, the nearest texel (NaN when that too is). Branch-free, for
/// [`ImageView::sample`] and the vectorised sampler alike.
#[inline(always)]
pub fn bilinear_taps(t: Taps, w: u32, h: u32, at: impl Fn(u32, u32) -> f32) -> f32 {
    let x1 = if t.x0 + 1 < w { t.x0 + 1 } else { w - 1 };
    let y1 = if t.y0 + 1 < h { t.y0 + 1 } else { h - 1 };
    let (fx, fy) = (t.fx, t.fy);
    let (a, b, c, d) = (at(t.x0, t.y0), at(x1, t.y0), at(t.x0, y1), at(x1, y1));
    let val = (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy;
    let (nx, ny) = t.nearest();
    let nearest = at(nx, ny);
    if val.is_finite() { val } else { nearest }
}

/// Where a bilinear sample reads: the top-left texel and the weights towards the next ones.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Taps {
    pub x0: u32,
    pub y0: u32,
    pub fx: f32,
    pub fy: f32,
}

impl Taps {
    /// The taps of pixel coordinates (u, v) on a `width`×`height` image, clamped to its edges
    /// (branch-free, so that the projection loop computes it vectorised).
    #[inline(always)]
    pub fn new(u: f64, v: f64, width: usize, height: usize) -> Self {
        // max/min (not clamp) map NaN to 0, so uc, vc are always in [0, size − 1]
        let uc = u.max(0.0).min((width - 1) as f64);
        let vc = v.max(0.0).min((height - 1) as f64);
        // SAFETY: uc, vc are finite and in [0, size − 1] ⊂ i32; truncation of them is floor.
        // (A saturating `as` cast would not vectorise.)
        let (x0, y0) = unsafe { (uc.to_int_unchecked::<i32>() as u32, vc.to_int_unchecked::<i32>() as u32) };
        Self { x0, y0, fx: (uc - f64::from(x0)) as f32, fy: (vc - f64::from(y0)) as f32 }
    }

    /// The pixel nearest to the sample point (clamped to the image).
    #[inline(always)]
    pub fn nearest(&self) -> (u32, u32) {
        (self.x0 + u32::from(self.fx >= 0.5), self.y0 + u32::from(self.fy >= 0.5))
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
        let t = Taps::new(7.8, -0.3, w, h);
        assert_eq!((t.x0, t.y0, t.fx, t.fy, t.nearest()), (7, 0, 0.0, 0.0, (7, 0)));
        let t = Taps::new(2.6, 3.25, w, h);
        assert_eq!((t.x0, t.y0, t.nearest()), (2, 3, (3, 3)));
        assert!((t.fx - 0.6).abs() < 1e-6 && t.fy == 0.25);
    }
}
