//! Streaming, mergeable per-point statistics of thermal observations (Welford / Chan et al.).

/// Running statistics of one point's observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    pub count: u32,
    pub mean: f64,
    /// Sum of squared deviations from the mean.
    pub m2: f64,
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
            mean: 0.0,
            m2: 0.0,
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
        self.count += 1;
        let x = f64::from(value);
        let delta = x - self.mean;
        self.mean += delta / f64::from(self.count);
        self.m2 += delta * (x - self.mean);
        self.min = self.min.min(value);
        self.max = self.max.max(value);
        self.angle_sum += f64::from(angle_deg);
        self.range_sum += f64::from(range);
    }

    /// Merge another point's statistics into this one (Chan, Golub & LeVeque 1979).
    pub fn merge(&mut self, o: &Stats) {
        if o.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *o;
            return;
        }
        let (na, nb) = (f64::from(self.count), f64::from(o.count));
        let n = na + nb;
        let delta = o.mean - self.mean;
        self.mean += delta * nb / n;
        self.m2 += o.m2 + delta * delta * na * nb / n;
        self.count += o.count;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
        self.angle_sum += o.angle_sum;
        self.range_sum += o.range_sum;
    }

    /// Population standard deviation (0 for a single observation, NaN for none).
    pub fn sd(&self) -> f64 {
        if self.count == 0 {
            f64::NAN
        } else {
            (self.m2.max(0.0) / f64::from(self.count)).sqrt()
        }
    }
}

/// Add one observation at distance `dist` (point ↔ surface the pixel sees) to the statistics of
/// every limit it is within: `stats[j]` and `counts[j]` belong to `limits[j]`
/// (`f64::INFINITY` = no threshold). The same observation order for every limit keeps each
/// limit's result bit-identical to a fusion with that limit alone.
#[inline]
pub fn push_within(
    stats: &mut [Stats],
    counts: &mut [u64],
    limits: &[f64],
    dist: f64,
    value: f32,
    angle_deg: f32,
    range: f32,
) {
    for ((s, n), &m) in stats.iter_mut().zip(counts.iter_mut()).zip(limits) {
        if dist <= m {
            s.push(value, angle_deg, range);
            *n += 1;
        }
    }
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
                out.mean.push(s.mean as f32);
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
        assert!((s.mean - mean).abs() < 1e-12);
        assert!((s.sd() - var.sqrt()).abs() < 1e-12);
        assert_eq!((s.min, s.max), (19.75, 22.25));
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
        assert!((a.mean - all.mean).abs() < 1e-12 && (a.sd() - all.sd()).abs() < 1e-12);
        let mut empty = Stats::default();
        empty.merge(&all);
        assert_eq!(empty, all);
    }
}
