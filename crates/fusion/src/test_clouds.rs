//! Point clouds shared by the neighbour-search tests (test builds only).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Where the parts of a [`survey_block`] begin in its points.
pub(crate) struct BlockParts {
    /// the wall (after the ground and roof points)
    pub wall: usize,
    /// exact copies of earlier ground and roof points
    pub duplicates: usize,
    /// coincident points on the ground
    pub heap: usize,
    /// three points kilometres away
    pub outliers: usize,
}

/// A drone survey's block at UTM-like coordinates, quantised to mm as LAS stores them: `n`
/// points on 40 × 40 m, ground with gentle waves (x < 20) and a pitched roof 12 m up (x > 20),
/// then a wall of `n / 8` points along x = 20, exact duplicates of `duplicates` ground and roof
/// points, a heap of `heap` coincident points on the ground and three far outliers.
pub(crate) fn survey_block(seed: u64, n: usize, duplicates: usize, heap: usize) -> (Vec<[f64; 3]>, BlockParts) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mm = |p: [f64; 3]| p.map(|v| (v * 1000.0).round() / 1000.0);
    let mut pts: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let (x, y): (f64, f64) = (rng.gen_range(0.0..40.0), rng.gen_range(0.0..40.0));
            let z = if x > 20.0 { 12.0 + 0.2 * y } else { 0.05 * (y * 0.7).sin() };
            mm([5.0e5 + x, 5.7e6 + y, 30.0 + z])
        })
        .collect();
    let wall = pts.len();
    pts.extend((0..n / 8).map(|_| mm([5.0e5 + 20.0, 5.7e6 + rng.gen_range(0.0..40.0), 30.0 + rng.gen_range(0.0..12.0)])));
    let dup_start = pts.len();
    let step = (n / duplicates.max(1)).clamp(1, 7);
    let copies: Vec<[f64; 3]> = (0..duplicates).map(|i| pts[(i * step) % n]).collect();
    pts.extend(copies);
    let heap_start = pts.len();
    pts.extend(std::iter::repeat_n([5.0e5 + 5.0, 5.7e6 + 5.0, 30.0], heap));
    let outliers = pts.len();
    pts.extend([[5.0e5 - 3000.0, 5.7e6, 0.0], [5.0e5 + 10.0, 5.7e6 + 2500.0, 900.0], [5.0e5, 5.7e6, 3000.0]]);
    (pts, BlockParts { wall, duplicates: dup_start, heap: heap_start, outliers })
}
