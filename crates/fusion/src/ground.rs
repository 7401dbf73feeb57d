//! Bare-earth terrain by a progressive morphological filter, and heights above it.
//!
//! Zhang et al. 2003 ("A progressive morphological filter for removing nonground measurements
//! from airborne LIDAR data", IEEE TGRS 41(4)): a raster of the lowest point per cell is opened
//! (erosion then dilation, square window) with growing windows; a cell whose surface drops by
//! more than the elevation threshold dh_k = min(dh0 + s·(w_k − w_{k−1})·c, dh_max) is not
//! ground. The terrain is the lowest point of the ground cells, with the other cells filled
//! from their neighbours ring by ring; heights are bilinear in the cell centres.
//! Windows grow as 3, 5, 9, 17, … cells (2^k + 1, Zhang's exponential series) up to the
//! largest window. Running minima/maxima use van Herk / Gil–Werman (O(1) per cell).

use rayon::prelude::*;

/// Parameters of the filter (metres; `slope` is rise per metre).
#[derive(Clone, Copy, Debug)]
pub struct GroundOptions {
    pub cell: f64,
    pub max_window: f64,
    pub slope: f64,
    pub initial_threshold: f64,
    pub max_threshold: f64,
}

impl Default for GroundOptions {
    fn default() -> Self {
        Self { cell: 1.0, max_window: 40.0, slope: 0.2, initial_threshold: 0.15, max_threshold: 2.5 }
    }
}

/// The terrain raster: `z[row * nx + col]`, cell centres at `origin + (col + ½, row + ½)·cell`.
pub struct Terrain {
    pub origin: [f64; 2],
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
    pub z: Vec<f64>,
    /// Cells kept as ground by the filter (the others were filled from them).
    pub ground: Vec<bool>,
}

impl Terrain {
    /// Terrain height at (x, y): bilinear between cell centres, clamped at the edges.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let fx = ((x - self.origin[0]) / self.cell - 0.5).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((y - self.origin[1]) / self.cell - 0.5).clamp(0.0, (self.ny - 1) as f64);
        let (c0, r0) = (fx.floor() as usize, fy.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(self.nx - 1), (r0 + 1).min(self.ny - 1));
        let (tx, ty) = (fx - c0 as f64, fy - r0 as f64);
        let z = |r: usize, c: usize| self.z[r * self.nx + c];
        let a = z(r0, c0) * (1.0 - tx) + z(r0, c1) * tx;
        let b = z(r1, c0) * (1.0 - tx) + z(r1, c1) * tx;
        a * (1.0 - ty) + b * ty
    }

    /// Height of every point above the terrain.
    pub fn heights(&self, points: &[[f64; 3]]) -> Vec<f64> {
        points.par_iter().map(|p| p[2] - self.height_at(p[0], p[1])).collect()
    }
}

/// Filter `points` (non-empty, finite) into a terrain raster.
pub fn terrain(points: &[[f64; 3]], opts: &GroundOptions) -> Terrain {
    let c = opts.cell;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let nx = (((x1 - x0) / c).floor() as usize + 1).max(1);
    let ny = (((y1 - y0) / c).floor() as usize + 1).max(1);
    let mut minz = vec![f64::INFINITY; nx * ny];
    for p in points {
        let col = (((p[0] - x0) / c) as usize).min(nx - 1);
        let row = (((p[1] - y0) / c) as usize).min(ny - 1);
        let m = &mut minz[row * nx + col];
        *m = m.min(p[2]);
    }
    let occupied: Vec<bool> = minz.iter().map(|z| z.is_finite()).collect();
    let mut surface = minz.clone();
    fill(&mut surface, &occupied, nx, ny);
    let mut ground = occupied.clone();
    let max_cells = ((opts.max_window / c).round() as usize).max(1) | 1;
    let mut windows = Vec::new();
    let mut w = 3usize;
    while w < max_cells {
        windows.push(w);
        w = 2 * w - 1;
    }
    windows.push(max_cells.max(3));
    let mut prev = 1usize;
    for &w in &windows {
        let opened = open(&surface, nx, ny, w / 2);
        let dh = (opts.initial_threshold + opts.slope * (w - prev) as f64 * c).min(opts.max_threshold);
        for i in 0..nx * ny {
            if surface[i] - opened[i] > dh {
                ground[i] = false;
            }
        }
        surface = opened;
        prev = w;
    }
    let mut z: Vec<f64> = minz.iter().zip(&ground).map(|(&m, &g)| if g { m } else { f64::NAN }).collect();
    if !ground.iter().any(|&g| g) {
        // Nothing survived (e.g. a single roof): the lowest surface is the best guess.
        z = surface;
    } else {
        fill(&mut z, &ground, nx, ny);
    }
    Terrain { origin: [x0, y0], cell: c, nx, ny, z, ground }
}

/// Fill the cells not `known` from their known 8-neighbours, ring by ring (mean of the
/// neighbours known at the previous ring).
fn fill(z: &mut [f64], known: &[bool], nx: usize, ny: usize) {
    let mut have = known.to_vec();
    let mut todo: Vec<usize> = (0..nx * ny).filter(|&i| !have[i]).collect();
    if todo.len() == nx * ny {
        return;
    }
    while !todo.is_empty() {
        let mut updates = Vec::new();
        let mut rest = Vec::new();
        for &i in &todo {
            let (r, c) = ((i / nx) as isize, (i % nx) as isize);
            let (mut s, mut n) = (0.0, 0u32);
            for dr in -1..=1isize {
                for dc in -1..=1isize {
                    let (rr, cc) = (r + dr, c + dc);
                    if rr < 0 || cc < 0 || rr >= ny as isize || cc >= nx as isize {
                        continue;
                    }
                    let j = rr as usize * nx + cc as usize;
                    if have[j] {
                        s += z[j];
                        n += 1;
                    }
                }
            }
            if n > 0 {
                updates.push((i, s / f64::from(n)));
            } else {
                rest.push(i);
            }
        }
        for &(i, v) in &updates {
            z[i] = v;
            have[i] = true;
        }
        todo = rest;
    }
}

/// Morphological opening with a (2r+1)² square: erosion then dilation, each separable.
fn open(z: &[f64], nx: usize, ny: usize, r: usize) -> Vec<f64> {
    let e = filter2(z, nx, ny, r, true);
    filter2(&e, nx, ny, r, false)
}

fn filter2(z: &[f64], nx: usize, ny: usize, r: usize, min: bool) -> Vec<f64> {
    let mut rows = vec![0.0; nx * ny];
    rows.par_chunks_mut(nx).zip(z.par_chunks(nx)).for_each(|(out, line)| running(line, r, min, out));
    // Columns: transpose, filter rows, transpose back.
    let t = transpose(&rows, nx, ny);
    let mut tf = vec![0.0; nx * ny];
    tf.par_chunks_mut(ny).zip(t.par_chunks(ny)).for_each(|(out, line)| running(line, r, min, out));
    transpose(&tf, ny, nx)
}

/// The transpose of a row-major raster of `ny` rows and `nx` columns.
fn transpose(z: &[f64], nx: usize, ny: usize) -> Vec<f64> {
    let mut t = vec![0.0; nx * ny];
    for row in 0..ny {
        for col in 0..nx {
            t[col * ny + row] = z[row * nx + col];
        }
    }
    t
}

/// Running min (or max) over [i − r, i + r] of `line` (van Herk / Gil–Werman), cells beyond
/// the ends ignored.
fn running(line: &[f64], r: usize, min: bool, out: &mut [f64]) {
    let n = line.len();
    let w = 2 * r + 1;
    let pad = if min { f64::INFINITY } else { f64::NEG_INFINITY };
    let op = |a: f64, b: f64| if min { a.min(b) } else { a.max(b) };
    // Padded line: r pads on each side, rounded up to whole blocks of w.
    let len = (n + 2 * r).div_ceil(w) * w;
    let mut p = vec![pad; len];
    p[r..r + n].copy_from_slice(line);
    let mut g = p.clone(); // prefix within blocks
    let mut h = p.clone(); // suffix within blocks
    for b in (0..len).step_by(w) {
        for i in b + 1..b + w {
            g[i] = op(g[i - 1], p[i]);
        }
        for i in (b..b + w - 1).rev() {
            h[i] = op(h[i + 1], p[i]);
        }
    }
    // Window of output i in padded coordinates: [i, i + 2r].
    for (i, o) in out.iter_mut().enumerate() {
        *o = op(h[i], g[i + 2 * r]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_matches_the_naive_window() {
        let line: Vec<f64> = (0..37).map(|i| f64::from((i * 7919) % 23)).collect();
        for r in [0usize, 1, 2, 5, 40] {
            let mut out = vec![0.0; line.len()];
            running(&line, r, true, &mut out);
            for (i, got) in out.iter().enumerate() {
                let lo = i.saturating_sub(r);
                let hi = (i + r).min(line.len() - 1);
                let want = line[lo..=hi].iter().copied().fold(f64::INFINITY, f64::min);
                assert_eq!(*got, want, "r {r} i {i}");
            }
        }
    }

    #[test]
    fn a_box_on_a_sloped_plane_is_not_ground() {
        // Plane z = 0.05·x over 60 × 60 m at 0.5 m, a 12 × 8 m box 6 m tall in the middle.
        let mut pts = Vec::new();
        for i in 0..120 {
            for j in 0..120 {
                let (x, y) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
                let inside = (24.0..36.0).contains(&x) && (26.0..34.0).contains(&y);
                pts.push([x, y, 0.05 * x + if inside { 6.0 } else { 0.0 }]);
            }
        }
        let t = terrain(&pts, &GroundOptions::default());
        let h = t.heights(&pts);
        for (p, h) in pts.iter().zip(&h) {
            let inside = (24.0..36.0).contains(&p[0]) && (26.0..34.0).contains(&p[1]);
            // Under the box the terrain is filled from the ring around it: a slope stays
            // within 0.2 m; elsewhere the lowest point of a cell biases it by up to slope·cell/2.
            let (want, tol) = if inside { (6.0, 0.2) } else { (0.0, 0.05) };
            assert!((h - want).abs() < tol, "{p:?}: {h}");
        }
        assert!(!t.ground[30 * t.nx + 30] && t.ground[5 * t.nx + 5]);
    }
}
