//! The z-buffer test and bilinear sampling of one tile's projections in one frame.
//!
//! Branch-free over the tile's points (every point reads its depth cell and four texels, those
//! off the image a clamped stand-in), so that it vectorises with gathers; compiled for AVX-512
//! or AVX2 where the CPU has them (the same IEEE operations in every copy).

use crate::image::{bilinear_taps, ImageView, Taps};
use crate::projection::Projected;
use crate::simd::{f32_at_most, fmax, multiversion};

/// Which observations count: how far behind the visible surface (m), the incidence angle (°)
/// and the range (m) may be, as f32 bounds equivalent to the f64 limits.
#[derive(Clone, Copy, Debug)]
pub struct SampleLimits {
    pub behind: f32,
    pub angle: f32,
    pub range: f32,
}

impl SampleLimits {
    /// From f64 limits (`f64::INFINITY` = none).
    pub fn new(behind: f64, angle: f64, range: f64) -> Self {
        Self { behind: f32_at_most(behind), angle: f32_at_most(angle), range: f32_at_most(range) }
    }
}

/// Per point of `pr`: `dist` = how far it lies behind the visible surface along its ray (NaN =
/// no observation: off the image, occluded beyond `lim.behind`, no data in the image, or a
/// viewing-geometry limit) and `value` = the sampled temperature (0 where no observation).
/// `depth` is the frame's depth buffer (row-major, the image's size).
pub fn sample_tile(image: &ImageView, depth: &[f32], pr: &Projected, lim: SampleLimits, dist: &mut Vec<f32>, value: &mut Vec<f32>) {
    let n = pr.pix.len();
    dist.resize(n, 0.0);
    value.resize(n, 0.0);
    assert!(image.width > 0 && image.height > 0);
    assert_eq!(image.data.len(), image.width * image.height);
    assert_eq!(depth.len(), image.data.len());
    sample_simd(image, depth, pr, lim, dist, value);
}

multiversion! {
    fn sample_simd(image: &ImageView, depth: &[f32], pr: &Projected, lim: SampleLimits, dist: &mut [f32], value: &mut [f32]) = sample_body;
}

/// Callers guarantee `image.data.len() == depth.len() == width · height > 0`.
#[inline(always)]
fn sample_body(image: &ImageView, depth: &[f32], pr: &Projected, lim: SampleLimits, dist: &mut [f32], value: &mut [f32]) {
    let n = pr.pix.len();
    let (pix, x0s, y0s, fxs, fys) = (&pr.pix[..n], &pr.x0[..n], &pr.y0[..n], &pr.fx[..n], &pr.fy[..n]);
    let (ds, izs, rs, angles) = (&pr.depth[..n], &pr.iz[..n], &pr.range[..n], &pr.angle[..n]);
    let (dist, value) = (&mut dist[..n], &mut value[..n]);
    let (w, h) = (image.width as u32, image.height as u32);
    let data = image.data;
    for k in 0..n {
        let valid = pix[k] != u32::MAX;
        let p = if valid { pix[k] } else { 0 };
        // SAFETY (every unchecked read below): `pix` is a pixel of the image when valid (the
        // projection's contract) and the taps lie on the image (`Taps` clamps them), so every
        // index is < width · height = the length of `depth` and `data`.
        let zb = unsafe { *depth.get_unchecked(p as usize) };
        let behind = fmax(ds[k] - zb, 0.0) * rs[k] * izs[k];
        let taps = Taps { x0: x0s[k], y0: y0s[k], fx: fxs[k], fy: fys[k] };
        let val = bilinear_taps(taps, w, h, |x, y| unsafe { *data.get_unchecked((y * w + x) as usize) });
        let ok = valid && behind <= lim.behind && val.is_finite() && angles[k] <= lim.angle && rs[k] <= lim.range;
        dist[k] = if ok { behind } else { f32::NAN };
        value[k] = if ok { val } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_bounds_are_equivalent_to_the_f64_limits() {
        for limit in [0.3, 70.0, 70.3, 1e-9, 123.456_789, 0.0, 1e300] {
            let b = f32_at_most(limit);
            assert!(f64::from(b) <= limit);
            assert!(f64::from(b.next_up()) > limit, "{limit}");
        }
        assert_eq!(f32_at_most(f64::INFINITY), f32::INFINITY);
    }

    #[test]
    fn samples_and_depth_tests_like_the_scalar_path() {
        let (w, h) = (7usize, 5usize);
        let mut data: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 + 10.0 * (i / w) as f32).collect();
        data[2 * w + 3] = f32::NAN;
        let image = ImageView { width: w, height: h, data: &data };
        let mut depth = vec![5.0f32; w * h];
        depth[w + 1] = 4.0; // something nearer in front of pixel (1, 1)
        // points: plain, next to no-data, occluded by 1 m (range/depth 1), off the image,
        // too oblique, at the far corner
        let pts = [(1.2, 3.4, 5.0), (2.7, 2.2, 5.0), (1.1, 0.9, 5.0), (-3.0, 1.0, 5.0), (4.5, 1.5, 5.0), (6.0, 4.0, 5.0)];
        let mut pr = Projected::default();
        for &(u, v, d) in &pts {
            let t = Taps::new(u, v, w, h);
            let inside = u >= -0.5 && v >= -0.5 && u < w as f64 - 0.5 && v < h as f64 - 0.5;
            let (px, py) = t.nearest();
            pr.pix.push(if inside { py * w as u32 + px } else { u32::MAX });
            pr.x0.push(t.x0);
            pr.y0.push(t.y0);
            pr.fx.push(t.fx);
            pr.fy.push(t.fy);
            pr.depth.push(d);
            pr.iz.push(1.0 / d);
            pr.range.push(d);
        }
        pr.angle = vec![10.0, 10.0, 10.0, 10.0, 80.0, 10.0];
        let (mut dist, mut value) = (Vec::new(), Vec::new());
        sample_tile(&image, &depth, &pr, SampleLimits::new(0.3, 70.0, f64::INFINITY), &mut dist, &mut value);
        assert_eq!(dist[0], 0.0);
        assert_eq!(value[0], image.bilinear(1.2, 3.4));
        // (2.7, 2.2) has the NaN texel (3, 2) among its taps and as its nearest texel: no
        // observation
        assert!(dist[1].is_nan());
        assert!(dist[2].is_nan(), "1 m behind the visible surface");
        assert!(dist[3].is_nan() && dist[4].is_nan());
        assert_eq!((dist[5], value[5]), (0.0, data[4 * w + 6]));
        // With a 2 m threshold the occluded point counts, 1 m behind.
        sample_tile(&image, &depth, &pr, SampleLimits::new(2.0, 70.0, f64::INFINITY), &mut dist, &mut value);
        assert!((dist[2] - 1.0).abs() < 1e-6);
        assert_eq!(value[2], image.bilinear(1.1, 0.9));
    }
}
