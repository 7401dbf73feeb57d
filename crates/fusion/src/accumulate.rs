//! Streaming, mergeable per-point statistics of thermal observations.
//!
//! Sums of deviations from a shift (the point's first observation) — the "shifted data"
//! algorithm of Chan, Golub & LeVeque (1983, "Algorithms for computing the sample variance",
//! The American Statistician 37:242) — stable like Welford's because the shift lies within the
//! data's spread, and free of Welford's division per observation. Merging follows Chan et al.
//! (1979) after moving one side to the other's shift.

use crate::simd::multiversion;

/// Running statistics of one point's observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    pub count: u32,
    /// The first observation: sums below are of deviations from it.
    pub shift: f32,
    /// Σ (x − shift) and Σ (x − shift)².
    pub s1: f64,
    pub s2: f64,
    pub min: f32,
    pub max: f32,
    /// Sums for the mean viewing geometry.
    pub angle_sum: f64,
    pub range_sum: f64,
}

impl Default for Stats {
    fn default() -> Self {
        Self {
            count: 0,
            shift: 0.0,
            s1: 0.0,
            s2: 0.0,
            min: f32::INFINITY,
            max: f32::NEG_INFINITY,
            angle_sum: 0.0,
            range_sum: 0.0,
        }
    }
}

impl Stats {
    /// Add one observation (temperature in °C, incidence angle in degrees, range in metres).
    #[inline]
    pub fn push(&mut self, value: f32, angle_deg: f32, range: f32) {
        self.shift = if self.count == 0 { value } else { self.shift };
        self.count += 1;
        let d = f64::from(value) - f64::from(self.shift);
        self.s1 += d;
        self.s2 += d * d;
        self.min = if value < self.min { value } else { self.min };
        self.max = if value > self.max { value } else { self.max };
        self.angle_sum += f64::from(angle_deg);
        self.range_sum += f64::from(range);
    }

    /// Merge another point's statistics into this one.
    pub fn merge(&mut self, o: &Stats) {
        if o.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *o;
            return;
        }
        // o's deviations from our shift: d + δ
        let delta = f64::from(o.shift) - f64::from(self.shift);
        let nb = f64::from(o.count);
        self.s1 += o.s1 + nb * delta;
        self.s2 += o.s2 + 2.0 * delta * o.s1 + nb * delta * delta;
        self.count += o.count;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
        self.angle_sum += o.angle_sum;
        self.range_sum += o.range_sum;
    }

    /// Mean of the observations (NaN for none).
    pub fn mean(&self) -> f64 {
        if self.count == 0 {
            f64::NAN
        } else {
            f64::from(self.shift) + self.s1 / f64::from(self.count)
        }
    }

    /// Population standard deviation (0 for a single observation, NaN for none).
    pub fn sd(&self) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        let n = f64::from(self.count);
        let m2 = self.s2 - self.s1 * self.s1 / n;
        (m2.max(0.0) / n).sqrt()
    }
}

/// The statistics of a run of points (one tile, one threshold) as structure-of-arrays, so that
/// one frame's observations of the whole run are added by one vectorised loop
/// ([`Columns::add_within`]). The arithmetic is that of [`Stats::push`], term for term.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    pub count: Vec<u32>,
    pub shift: Vec<f32>,
    pub s1: Vec<f64>,
    pub s2: Vec<f64>,
    pub min: Vec<f32>,
    pub max: Vec<f32>,
    pub angle_sum: Vec<f64>,
    pub range_sum: Vec<f64>,
}

impl Columns {
    /// `n` points without observations.
    pub fn new(n: usize) -> Self {
        Self {
            count: vec![0; n],
            shift: vec![0.0; n],
            s1: vec![0.0; n],
            s2: vec![0.0; n],
            min: vec![f32::INFINITY; n],
            max: vec![f32::NEG_INFINITY; n],
            angle_sum: vec![0.0; n],
            range_sum: vec![0.0; n],
        }
    }

    /// The statistics of point `k`.
    pub fn get(&self, k: usize) -> Stats {
        Stats {
            count: self.count[k],
            shift: self.shift[k],
            s1: self.s1[k],
            s2: self.s2[k],
            min: self.min[k],
            max: self.max[k],
            angle_sum: self.angle_sum[k],
            range_sum: self.range_sum[k],
        }
    }

    /// Add one observation to point `k`.
    #[inline]
    pub fn push(&mut self, k: usize, value: f32, angle_deg: f32, range: f32) {
        let mut s = self.get(k);
        s.push(value, angle_deg, range);
        self.set(k, &s);
    }

    fn set(&mut self, k: usize, s: &Stats) {
        self.count[k] = s.count;
        self.shift[k] = s.shift;
        self.s1[k] = s.s1;
        self.s2[k] = s.s2;
        self.min[k] = s.min;
        self.max[k] = s.max;
        self.angle_sum[k] = s.angle_sum;
        self.range_sum[k] = s.range_sum;
    }

    /// Add observation `k` (value, angle, range) to point `k` for every `k` whose distance
    /// `dist[k]` is within `limit` (NaN = no observation); returns how many were added.
    /// Branch-free, so that it vectorises (compiled for AVX-512 or AVX2 where the CPU has them;
    /// the same IEEE operations either way); an observation left out adds exact zeros.
    pub fn add_within(&mut self, limit: f64, dist: &[f32], value: &[f32], angle: &[f32], range: &[f32]) -> u64 {
        add_within_simd(self, limit, dist, value, angle, range)
    }

    #[inline(always)]
    fn add_within_body(&mut self, limit: f64, dist: &[f32], value: &[f32], angle: &[f32], range: &[f32]) -> u64 {
        let n = self.count.len();
        let (dist, value, angle, range) = (&dist[..n], &value[..n], &angle[..n], &range[..n]);
        let (shift, s1, s2) = (&mut self.shift[..n], &mut self.s1[..n], &mut self.s2[..n]);
        let (min, max) = (&mut self.min[..n], &mut self.max[..n]);
        let (asum, rsum) = (&mut self.angle_sum[..n], &mut self.range_sum[..n]);
        let count = &mut self.count[..n];
        // the f32 bound equivalent to the f64 limit (an f32 compare per element)
        let limit = crate::simd::f32_at_most(limit);
        let mut added = 0u64;
        for k in 0..n {
            let m = dist[k] <= limit; // false for NaN
            let x = value[k];
            shift[k] = if m && count[k] == 0 { x } else { shift[k] };
            count[k] += u32::from(m);
            let d = if m { f64::from(x) - f64::from(shift[k]) } else { 0.0 };
            s1[k] += d;
            s2[k] += d * d;
            min[k] = if m && x < min[k] { x } else { min[k] };
            max[k] = if m && x > max[k] { x } else { max[k] };
            asum[k] += if m { f64::from(angle[k]) } else { 0.0 };
            rsum[k] += if m { f64::from(range[k]) } else { 0.0 };
            added += u64::from(m);
        }
        added
    }
}

multiversion! {
    fn add_within_simd(cols: &mut Columns, limit: f64, dist: &[f32], value: &[f32], angle: &[f32], range: &[f32]) -> u64 = Columns::add_within_body;
}

/// Finalised per-point arrays (NaN where a point was never observed).
#[derive(Clone, Debug, Default)]
pub struct FusedArrays {
    pub count: Vec<u32>,
    pub mean: Vec<f32>,
    pub sd: Vec<f32>,
    pub min: Vec<f32>,
    pub max: Vec<f32>,
    pub angle: Vec<f32>,
    pub range: Vec<f32>,
}

impl FusedArrays {
    /// Finalise statistics given in output order.
    pub fn from_stats<'a>(stats: impl ExactSizeIterator<Item = &'a Stats>) -> Self {
        let n = stats.len();
        let mut out = Self {
            count: Vec::with_capacity(n),
            mean: Vec::with_capacity(n),
            sd: Vec::with_capacity(n),
            min: Vec::with_capacity(n),
            max: Vec::with_capacity(n),
            angle: Vec::with_capacity(n),
            range: Vec::with_capacity(n),
        };
        for s in stats {
            out.count.push(s.count);
            if s.count == 0 {
                for v in [&mut out.mean, &mut out.sd, &mut out.min, &mut out.max, &mut out.angle, &mut out.range] {
                    v.push(f32::NAN);
                }
            } else {
                let c = f64::from(s.count);
                out.mean.push(s.mean() as f32);
                out.sd.push(s.sd() as f32);
                out.min.push(s.min);
                out.max.push(s.max);
                out.angle.push((s.angle_sum / c) as f32);
                out.range.push((s.range_sum / c) as f32);
            }
        }
        out
    }
}

/// Single observations (a point seen in an image), kept when asked for
/// ([`crate::Fuser::add_frames_observed`]), as structure-of-arrays: one entry per observation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observations {
    /// Point index, in the order the points were given.
    pub point: Vec<u32>,
    /// Image index within the batch (the position of its frame in the batch).
    pub image: Vec<u32>,
    /// Sampled temperature, °C.
    pub value: Vec<f32>,
    /// Distance between the point and the surface the pixel sees (m): the quantity
    /// `max_distance` is compared with.
    pub gap: Vec<f32>,
    /// Incidence angle between the view ray and the normal, degrees.
    pub angle: Vec<f32>,
    /// Camera-to-point distance, m.
    pub range: Vec<f32>,
    /// Row-major index (`y · width + x`) of the image pixel the observation came from: the
    /// pixel containing the point's projection (z-buffer) or the pixel whose ray went to the
    /// point (ray). Lets any per-pixel data of the view (class probabilities) follow the
    /// fusion's visibility.
    pub pixel: Vec<u32>,
}

impl Observations {
    /// Number of observations.
    pub fn len(&self) -> usize {
        self.point.len()
    }

    /// True when there is none.
    pub fn is_empty(&self) -> bool {
        self.point.is_empty()
    }

    /// Add one observation.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, point: u32, image: u32, value: f32, gap: f32, angle: f32, range: f32, pixel: u32) {
        self.point.push(point);
        self.pixel.push(pixel);
        self.image.push(image);
        self.value.push(value);
        self.gap.push(gap);
        self.angle.push(angle);
        self.range.push(range);
    }

    /// Add the observations of a run of points seen in image `image`: entry `k` of the slices
    /// (point `points[k]`, at pixel `pixel[k]`) is kept when `gap[k] ≤ limit` (NaN = no
    /// observation), the test [`Columns::add_within`] makes, so the kept records are those the
    /// statistics counted.
    #[allow(clippy::too_many_arguments)]
    pub fn extend_within(&mut self, limit: f64, image: u32, points: &[u32], gap: &[f32], value: &[f32], angle: &[f32], range: &[f32], pixel: &[u32]) {
        let limit = crate::simd::f32_at_most(limit);
        for (k, &g) in gap.iter().enumerate().take(points.len()) {
            if g <= limit {
                self.push(points[k], image, value[k], g, angle[k], range[k], pixel[k]);
            }
        }
    }

    /// Move the observations of `other` to the end of these.
    pub fn append(&mut self, other: &mut Observations) {
        self.point.append(&mut other.point);
        self.image.append(&mut other.image);
        self.value.append(&mut other.value);
        self.gap.append(&mut other.gap);
        self.angle.append(&mut other.angle);
        self.range.append(&mut other.range);
        self.pixel.append(&mut other.pixel);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welford_matches_the_two_pass_formulas() {
        let xs = [20.5f32, 21.0, 19.75, 22.25, 20.0];
        let mut s = Stats::default();
        for &x in &xs {
            s.push(x, 10.0, 50.0);
        }
        let mean = xs.iter().map(|&x| f64::from(x)).sum::<f64>() / 5.0;
        let var = xs.iter().map(|&x| (f64::from(x) - mean).powi(2)).sum::<f64>() / 5.0;
        assert_eq!(s.count, 5);
        assert!((s.mean() - mean).abs() < 1e-12);
        assert!((s.sd() - var.sqrt()).abs() < 1e-12);
        assert_eq!((s.min, s.max), (19.75, 22.25));
    }

    #[test]
    fn a_small_spread_on_a_large_value_keeps_its_digits() {
        // 30 000 observations of 1000 °C ± 2⁻⁷: plain Σx² in f64 would lose most digits of
        // the variance; the shifted sums keep them.
        let mut s = Stats::default();
        for i in 0..30_000 {
            let d = 0.007_812_5f32; // 2⁻⁷: 1000 ± d is exact in f32
            s.push(if i % 2 == 0 { 1000.0 + d } else { 1000.0 - d }, 0.0, 1.0);
        }
        assert_eq!(s.mean(), 1000.0);
        assert!((s.sd() - 0.007_812_5).abs() < 1e-12, "{}", s.sd());
        let mut outlier_first = Stats::default();
        for x in [40.0f32, 20.0, 20.5, 19.5, 20.0] {
            outlier_first.push(x, 0.0, 1.0);
        }
        assert!((outlier_first.mean() - 24.0).abs() < 1e-12);
        assert!((outlier_first.sd() - 64.1f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn columns_add_exactly_what_stats_push_adds() {
        let xs: Vec<f32> = (0..64).map(|i| (i as f32 * 0.37).sin() * 5.0 + 10.0).collect();
        let dist: Vec<f32> = (0..64).map(|i| if i % 5 == 0 { f32::NAN } else { i as f32 * 0.01 }).collect();
        let angle: Vec<f32> = (0..64).map(|i| i as f32).collect();
        let range: Vec<f32> = (0..64).map(|i| 50.0 + i as f32).collect();
        let mut cols = Columns::new(64);
        let mut one = vec![Stats::default(); 64];
        for frame in 0..3 {
            let vals: Vec<f32> = xs.iter().map(|&x| x + frame as f32 * 0.25).collect();
            let added = cols.add_within(0.3, &dist, &vals, &angle, &range);
            let mut expect = 0;
            for k in 0..64 {
                if f64::from(dist[k]) <= 0.3 {
                    one[k].push(vals[k], angle[k], range[k]);
                    expect += 1;
                }
            }
            assert_eq!(added, expect);
        }
        cols.push(3, 99.0, 1.0, 2.0);
        one[3].push(99.0, 1.0, 2.0);
        for (k, s) in one.iter().enumerate() {
            assert_eq!(cols.get(k), *s, "{k}");
        }
        assert_eq!(cols.get(0), Stats::default());
    }

    #[test]
    fn merging_equals_streaming() {
        let xs: Vec<f32> = (0..100).map(|i| (i as f32 * 0.37).sin() * 5.0 + 10.0).collect();
        let mut all = Stats::default();
        xs.iter().for_each(|&x| all.push(x, 1.0, 2.0));
        let (mut a, mut b) = (Stats::default(), Stats::default());
        xs[..37].iter().for_each(|&x| a.push(x, 1.0, 2.0));
        xs[37..].iter().for_each(|&x| b.push(x, 1.0, 2.0));
        a.merge(&b);
        assert_eq!(a.count, all.count);
        assert!((a.mean() - all.mean()).abs() < 1e-12 && (a.sd() - all.sd()).abs() < 1e-12);
        let mut empty = Stats::default();
        empty.merge(&all);
        assert_eq!(empty, all);
    }

    #[test]
    fn observations_keep_what_the_columns_count() {
        let dist = [0.0f32, f32::NAN, 0.25, 0.300_001, 2.0];
        let value = [1.0f32, 2.0, 3.0, 4.0, 5.0];
        let (angle, range) = ([10.0f32; 5], [50.0f32; 5]);
        let mut cols = Columns::new(5);
        let added = cols.add_within(0.3, &dist, &value, &angle, &range);
        let mut obs = Observations::default();
        obs.extend_within(0.3, 7, &[40, 41, 42, 43, 44], &dist, &value, &angle, &range, &[5, 6, 7, 8, 9]);
        assert_eq!(obs.len() as u64, added);
        assert_eq!((obs.point.as_slice(), obs.value.as_slice()), ([40, 42].as_slice(), [1.0, 3.0].as_slice()));
        assert_eq!((obs.image.as_slice(), obs.gap.as_slice()), ([7, 7].as_slice(), [0.0, 0.25].as_slice()));
        assert_eq!(obs.pixel, [5, 7]);
        let mut more = obs.clone();
        obs.append(&mut more);
        assert_eq!(obs.len(), 4);
        assert!(more.is_empty());
    }
}
