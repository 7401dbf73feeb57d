//! A uniform-grid (counting-sort) k-nearest-neighbour search for the set-up of a whole cloud.
//!
//! The cloud's box (per axis the 0.1 % and 99.9 % quantiles of a sample, so far outliers do
//! not stretch it) is cut into cells of a size chosen from the density: on a 2.5-D surface of
//! `n` points over an area `A`, a cell of side `h` holds about `n h² / A` points; `h` is
//! chosen for about 0.7 k points per cell (the mean load a point sees, checked after counting
//! and corrected once). Where cubic cells would make more than `2 n + 64` cells (memory O(n)),
//! the cells grow along the box's smallest extent first (z on a drone cloud), then the
//! others. Points outside the box go to its border cells. The points are stored cell by cell
//! (a counting sort), f64 coordinates as given, so the distances are the KD-tree's to the bit.
//!
//! [`Grid::knn_all`] answers every point, cell by cell: the points of the cell's 3×3×3 block
//! are gathered once, each query computes its distances to all of them in one loop and keeps
//! those within a bound (see there). [`Grid::knn_within`] answers one query: it visits the
//! cells in Chebyshev rings around its own, skipping a cell whose box is farther than the
//! current k-th distance, and stops after ring `r` once the k-th distance is below the ring's
//! guaranteed reach (every point not yet visited lies beyond a face of the visited block).
//! Both order the neighbours as [`crate::kdtree::KdTree`] does: by squared distance, then by
//! coordinates (x, y, z), then by id (exactly coincident points), so both give the KD-tree's
//! neighbours, ids included, in its order. A query that would scan more
//! than a fixed budget of cells or points (a far outlier, an overfull cell) gives up, and the
//! caller answers it with the KD-tree: the work per query is bounded whatever the density.

use rayon::prelude::*;

use crate::kdtree::{d2, key_less, KdTree};

/// Largest `k` of the grid search (its neighbour list lives on the stack).
pub const MAX_K: usize = 32;
/// Most cells one query may visit before it gives up.
const CELL_BUDGET: usize = 1024;
/// Most points one query may scan before it gives up.
const POINT_BUDGET: usize = 2048;

/// The grid: points stored cell by cell.
pub struct Grid {
    pts: Vec<[f64; 3]>,
    ids: Vec<u32>,
    /// Per cell (x fastest, then y, then z), the first slot; one more entry at the end.
    start: Vec<u32>,
    dims: [usize; 3],
    lo: [f64; 3],
    /// Cell size per axis (m): cubic where the grid can afford it, taller along the
    /// smallest extent (z on a 2.5-D cloud) where cubic cells would exceed the cell cap.
    h: [f64; 3],
    inv_h: [f64; 3],
    /// Margin (m) taken off every guaranteed distance for the rounding of cell indices.
    eps: f64,
}

/// A query's neighbour list: `(slot, squared distance)`, nearest first.
pub type Best = [(u32, f64); MAX_K];

impl Grid {
    /// The grid over `points` (finite coordinates) for searches of about `k` neighbours.
    pub fn new(points: &[[f64; 3]], k: usize) -> Self {
        let n = points.len();
        let (lo, hi) = core_box(points);
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        // The largest face of the box is the surface of a 2.5-D cloud.
        let area = (ext[0] * ext[1]).max(ext[0] * ext[2]).max(ext[1] * ext[2]);
        // 0.7 k per cell: measured best of 0.25–2.5 k on the campus cloud (docs/performance.md)
        let target = 0.7 * k.clamp(4, MAX_K) as f64;
        let mut h = if area > 0.0 { (target * area / n.max(1) as f64).sqrt() } else { ext.iter().copied().fold(0.0, f64::max) };
        if !(h > 0.0 && h.is_finite()) {
            h = 1.0;
        }
        let scale = lo.iter().chain(&hi).fold(0.0f64, |m, v| m.max(v.abs()));
        let grid = Self::with_cell(points, lo, ext, h, scale);
        // Mean load of a point's cell; a surface far from the box's face (a hilly cloud,
        // holes) changes it: correct h once, assuming the load scales as h².
        let load = grid.start.windows(2).map(|w| f64::from(w[1] - w[0]).powi(2)).sum::<f64>() / n.max(1) as f64;
        if load > 0.0 && !(0.5 * target..=2.0 * target).contains(&load) {
            let h2 = h * (target / load).sqrt();
            if h2 > 0.0 && h2.is_finite() {
                drop(grid);
                return Self::with_cell(points, lo, ext, h2, scale);
            }
        }
        grid
    }

    fn with_cell(points: &[[f64; 3]], lo: [f64; 3], ext: [f64; 3], h: f64, scale: f64) -> Self {
        let n = points.len();
        // cell indices are u32
        let cap = (2 * n + 64).min(u32::MAX as usize);
        let mut h = [h; 3];
        let dims_of = |h: &[f64; 3]| [0, 1, 2].map(|a| ((ext[a] / h[a]).floor() as usize).saturating_add(1).max(1));
        let mut dims = dims_of(&h);
        let mut axes = [0, 1, 2];
        axes.sort_by(|&a, &b| ext[a].total_cmp(&ext[b]));
        for a in axes {
            while dims[a] > 1 && dims.iter().try_fold(1usize, |p, &d| p.checked_mul(d)).is_none_or(|c| c > cap) {
                h[a] *= 1.25;
                dims = dims_of(&h);
            }
        }
        let inv_h = h.map(|v| 1.0 / v);
        let cell_of = |p: &[f64; 3]| {
            let i = |a: usize| (((p[a] - lo[a]) * inv_h[a]).floor().max(0.0) as usize).min(dims[a] - 1);
            (i(2) * dims[1] + i(1)) * dims[0] + i(0)
        };
        let cells: Vec<u32> = points.par_iter().map(|p| cell_of(p) as u32).collect();
        let ncell = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; ncell + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut ids = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            let s = &mut next[c as usize];
            ids[*s as usize] = i as u32;
            *s += 1;
        }
        let pts = ids.par_iter().map(|&i| points[i as usize]).collect();
        // Cell indices are rounded: a point within a few ulps of a face may sit in the cell
        // beside; 1e-12 of the coordinates' magnitude is far above that.
        let eps = 1e-12 * (scale + h.iter().copied().fold(0.0, f64::max)) + 1e-300;
        Self { pts, ids, start, dims, lo, h, inv_h, eps }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.pts.len()
    }

    /// True when the grid holds no point.
    pub fn is_empty(&self) -> bool {
        self.pts.is_empty()
    }

    /// The points in storage (cell) order.
    pub fn points(&self) -> &[[f64; 3]] {
        &self.pts
    }

    /// The item id (index into the points given to [`Grid::new`]) stored at `slot`.
    #[inline]
    pub fn id_at(&self, slot: u32) -> u32 {
        self.ids[slot as usize]
    }

    /// The storage slot of every point given to [`Grid::new`], in their order: the gather that
    /// puts results computed in storage order back into the points' order.
    pub fn slots(&self) -> Vec<u32> {
        let mut slot = vec![0u32; self.ids.len()];
        for (s, &id) in self.ids.iter().enumerate() {
            slot[id as usize] = s as u32;
        }
        slot
    }

    /// The queries a [`Grid::knn_all`] gave up on (`missed`, storage slots) answered by a
    /// KD-tree over `points` (those given to [`Grid::new`]; built only when there is a query):
    /// per query its index into `points` and `f(tree, its k nearest as the tree's slots)`.
    pub fn knn_by_tree<R: Send>(
        &self,
        points: &[[f64; 3]],
        k: usize,
        missed: &[u32],
        f: impl Fn(&KdTree, &[(u32, f64)]) -> R + Sync,
    ) -> Vec<(usize, R)> {
        if missed.is_empty() {
            return Vec::new();
        }
        let tree = KdTree::new(points);
        missed
            .par_iter()
            .map_init(Vec::new, |buf, &s| {
                let i = self.id_at(s) as usize;
                tree.knn_slots_into(&points[i], k, buf);
                (i, f(&tree, buf))
            })
            .collect()
    }

    /// The grid's shape: cells per axis and the cell size per axis (m).
    pub fn shape(&self) -> ([usize; 3], [f64; 3]) {
        (self.dims, self.h)
    }

    /// The cell of `q` (points outside the grid's box: its border cell).
    #[inline]
    fn cell_of(&self, q: &[f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|a| ((((q[a] - self.lo[a]) * self.inv_h[a]).floor().max(0.0)) as usize).min(self.dims[a] - 1))
    }

    /// Along axis `a`, the distance from `q` (in cell `c`) to the lower face of cell index `i`
    /// (i > c) or its upper face (i < c), less the rounding margin: a lower bound for every
    /// point in cells beyond, clamped into the border cells or not.
    #[inline]
    fn gap(&self, q: &[f64; 3], c: &[usize; 3], a: usize, i: usize) -> f64 {
        let (lo, h, eps) = (self.lo[a], self.h[a], self.eps);
        if i > c[a] {
            (lo + i as f64 * h - q[a] - eps).max(0.0)
        } else if i < c[a] {
            (q[a] - (lo + (i + 1) as f64 * h) - eps).max(0.0)
        } else {
            0.0
        }
    }

    /// A distance within which every point lies in the block of cells at most `r` from `c`
    /// (per axis): every point outside it lies in a cell beyond one of the block's faces;
    /// infinite when the block covers the grid.
    #[inline]
    fn reach_after(&self, q: &[f64; 3], c: &[usize; 3], r: usize) -> f64 {
        let mut reach = f64::INFINITY;
        for a in 0..3 {
            if c[a] > r {
                reach = reach.min(self.gap(q, c, a, c[a] - r - 1));
            }
            if c[a] + r + 1 < self.dims[a] {
                reach = reach.min(self.gap(q, c, a, c[a] + r + 1));
            }
        }
        reach
    }

    /// `f(storage points, neighbours)` of every stored point's `k` (≤ [`MAX_K`], ≤ number of
    /// points) nearest (slots, nearest first), in storage order, over the threads in chunks of
    /// whole cells; with the slots given up on (their results left at the default).
    ///
    /// The points of a cell's 3×3×3 block are gathered once (structure of arrays) for all the
    /// cell's queries; each query computes its distances to all of them in one loop, keeps
    /// those within a bound (its predecessor's neighbours' farthest distance from it, or the
    /// block's guaranteed reach) and sorts the few kept. A query whose k nearest are not
    /// certain to lie in the block, or whose block is overfull, is searched ring by ring
    /// ([`Grid::knn_within`]).
    pub fn knn_all<T: Copy + Default + Send>(
        &self,
        k: usize,
        f: impl Fn(&[[f64; 3]], &[(u32, f64)]) -> T + Sync,
    ) -> (Vec<T>, Vec<u32>) {
        let (out, _, missed) = self.knn_all_impl(k, 0, f);
        (out, missed)
    }

    /// [`Grid::knn_all`] and, per slot, the neighbours' ids (indices into the points given to
    /// [`Grid::new`], nearest first): `k` per slot, row-major in storage order (the rows of
    /// the slots given up on left at 0).
    pub fn knn_all_ids<T: Copy + Default + Send>(
        &self,
        k: usize,
        f: impl Fn(&[[f64; 3]], &[(u32, f64)]) -> T + Sync,
    ) -> (Vec<T>, Vec<u32>, Vec<u32>) {
        self.knn_all_impl(k, k, f)
    }

    /// [`Grid::knn_all`] with `width` (0 or `k`) neighbour ids per slot.
    fn knn_all_impl<T: Copy + Default + Send>(
        &self,
        k: usize,
        width: usize,
        f: impl Fn(&[[f64; 3]], &[(u32, f64)]) -> T + Sync,
    ) -> (Vec<T>, Vec<u32>, Vec<u32>) {
        const CHUNK: usize = 4096;
        let n = self.pts.len();
        let ncell = self.start.len() - 1;
        let mut out = vec![T::default(); n];
        // chunks of whole cells, about CHUNK points each
        let mut cuts = vec![0usize];
        while let Some(&last) = cuts.last() {
            let next = self.start[last] as usize + CHUNK;
            let c = self.start.partition_point(|&s| (s as usize) < next).min(ncell);
            cuts.push(c.max(last + 1));
            if c >= ncell {
                break;
            }
        }
        let mut ids = vec![0u32; n * width];
        let mut parts = Vec::with_capacity(cuts.len());
        let (mut rest, mut rest_ids) = (&mut out[..], &mut ids[..]);
        for w in cuts.windows(2) {
            let len = (self.start[w[1]] - self.start[w[0]]) as usize;
            let (part, tail) = rest.split_at_mut(len);
            let (part_ids, tail_ids) = rest_ids.split_at_mut(len * width);
            parts.push((w[0], w[1], part, part_ids));
            (rest, rest_ids) = (tail, tail_ids);
        }
        let missed = parts
            .into_par_iter()
            .flat_map_iter(|(c0, c1, part, part_ids)| self.knn_cells(c0..c1, k, &f, part, part_ids))
            .collect();
        (out, ids, missed)
    }

    /// [`Grid::knn_all`] for the cells `cells` into `out` (their slots) and, when `ids` is not
    /// empty, their neighbours' ids into `ids` (`k` per slot); the slots given up on.
    fn knn_cells<T>(
        &self,
        cells: std::ops::Range<usize>,
        k: usize,
        f: &impl Fn(&[[f64; 3]], &[(u32, f64)]) -> T,
        out: &mut [T],
        ids: &mut [u32],
    ) -> Vec<u32> {
        let (pts, dims) = (&self.pts[..], self.dims);
        let base = self.start[cells.start] as usize;
        let (mut xs, mut ys, mut zs, mut sl) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut d, mut idx) = (Vec::new(), Vec::new());
        let mut best: Best = [(0, 0.0); MAX_K];
        let mut have = false;
        let mut missed = Vec::new();
        for cell in cells {
            let (a, b) = (self.start[cell] as usize, self.start[cell + 1] as usize);
            if a == b {
                continue;
            }
            let c = [cell % dims[0], (cell / dims[0]) % dims[1], cell / (dims[0] * dims[1])];
            // the 3×3×3 block's rows of cells (a row's cells are contiguous in storage)
            let (x0, x1) = (c[0].saturating_sub(1), (c[0] + 1).min(dims[0] - 1));
            let rows = (c[2].saturating_sub(1)..=(c[2] + 1).min(dims[2] - 1)).flat_map(|z| {
                (c[1].saturating_sub(1)..=(c[1] + 1).min(dims[1] - 1)).map(move |y| (z * dims[1] + y) * dims[0])
            });
            let span = |row: usize| (self.start[row + x0] as usize, self.start[row + x1 + 1] as usize);
            let m: usize = rows.clone().map(|row| span(row).1 - span(row).0).sum();
            // an overfull block is not gathered (its queries go ring by ring, and give up)
            let gathered = m <= POINT_BUDGET;
            if gathered {
                xs.clear();
                ys.clear();
                zs.clear();
                sl.clear();
                for row in rows {
                    let (s0, s1) = span(row);
                    xs.extend(pts[s0..s1].iter().map(|p| p[0]));
                    ys.extend(pts[s0..s1].iter().map(|p| p[1]));
                    zs.extend(pts[s0..s1].iter().map(|p| p[2]));
                    sl.extend(s0 as u32..s1 as u32);
                }
                d.resize(m, 0.0);
                idx.resize(m, 0u32);
            }
            for s in a..b {
                let q = &pts[s];
                // The previous query's neighbours (a point close by) bound this one's search.
                let prev = if have {
                    best[..k].iter().map(|&(t, _)| d2(&pts[t as usize], q)).fold(0.0, f64::max)
                } else {
                    f64::INFINITY
                };
                have = false;
                if gathered {
                    let reach = self.reach_after(q, &c, 1);
                    let reach2 = reach * reach;
                    // as d2(p, q), to the bit
                    for (((di, x), y), z) in d.iter_mut().zip(&xs).zip(&ys).zip(&zs) {
                        let (dx, dy, dz) = (x - q[0], y - q[1], z - q[2]);
                        *di = dx * dx + dy * dy + dz * dz;
                    }
                    // Kept: within `prev` (all such points lie in the block when prev <
                    // reach², and there are k of them), else nearer than the block's reach.
                    let mut cnt = 0;
                    if prev < reach2 {
                        for (i, &di) in d.iter().enumerate() {
                            idx[cnt] = i as u32;
                            cnt += usize::from(di <= prev);
                        }
                    } else {
                        for (i, &di) in d.iter().enumerate() {
                            idx[cnt] = i as u32;
                            cnt += usize::from(di < reach2);
                        }
                    }
                    if cnt >= k {
                        let mut filled = 0usize;
                        for &i in &idx[..cnt] {
                            insert(&mut best, &mut filled, k, self, sl[i as usize], d[i as usize]);
                        }
                        have = true;
                    }
                }
                if !have {
                    have = self.knn_within(q, k, prev, &mut best);
                }
                if have {
                    out[s - base] = f(pts, &best[..k]);
                    if !ids.is_empty() {
                        let row = &mut ids[(s - base) * k..(s - base + 1) * k];
                        for (o, &(t, _)) in row.iter_mut().zip(&best[..k]) {
                            *o = self.ids[t as usize];
                        }
                    }
                } else {
                    missed.push(s as u32);
                }
            }
        }
        missed
    }

    /// The `k` (≤ [`MAX_K`], ≤ number of points) nearest points to `q` into `best[..k]`
    /// (storage slots, nearest first; ties by coordinates and id, as the KD-tree); `false` when the
    /// query gave up (budget spent), `best` then meaningless.
    pub fn knn(&self, q: &[f64; 3], k: usize, best: &mut Best) -> bool {
        self.knn_within(q, k, f64::INFINITY, best)
    }

    /// [`Grid::knn`] given `reach`, a squared distance within which `q` is known to have at
    /// least `k` points (as [`crate::kdtree::KdTree::knn_slots_within`]): cells and points
    /// beyond it are skipped from the start; the result is the same.
    pub fn knn_within(&self, q: &[f64; 3], k: usize, reach: f64, best: &mut Best) -> bool {
        debug_assert!((1..=MAX_K).contains(&k) && k <= self.pts.len());
        let c = self.cell_of(q);
        let gap = |a: usize, i: usize| self.gap(q, &c, a, i);
        let mut worst = reach;
        let (mut cells, mut scanned) = (0usize, 0usize);
        let (pts, dims) = (&self.pts, self.dims);
        // Scan one cell into `best`; false when the budget would be exceeded.
        // best[..m] filled, sorted; `worst`: the bound (below k) or the k-th distance
        let mut m = 0usize;
        let mut scan = |cell: usize, worst: &mut f64| -> bool {
            let (a, b) = (self.start[cell] as usize, self.start[cell + 1] as usize);
            cells += 1;
            scanned += b - a;
            if scanned > POINT_BUDGET || cells > CELL_BUDGET {
                return false;
            }
            for (s, p) in pts.iter().enumerate().take(b).skip(a) {
                let d = d2(p, q);
                if d > *worst {
                    continue;
                }
                if insert(best, &mut m, k, self, s as u32, d) && m == k {
                    *worst = best[k - 1].1;
                }
            }
            true
        };
        let mut r = 0usize;
        loop {
            let (z0, z1) = (c[2].saturating_sub(r), (c[2] + r).min(dims[2] - 1));
            let (y0, y1) = (c[1].saturating_sub(r), (c[1] + r).min(dims[1] - 1));
            let (x0, x1) = (c[0].saturating_sub(r), (c[0] + r).min(dims[0] - 1));
            // the two ends of a row inside the ring (r ≥ 1), where they exist
            let ends = [(c[0] >= r).then(|| c[0] - r), (c[0] + r < dims[0]).then_some(c[0] + r)];
            for z in z0..=z1 {
                let gz = gap(2, z);
                let gz2 = gz * gz;
                if gz2 > worst {
                    continue;
                }
                let z_on_ring = z.abs_diff(c[2]) == r;
                for y in y0..=y1 {
                    let gy = gap(1, y);
                    let gzy2 = gz2 + gy * gy;
                    if gzy2 > worst {
                        continue;
                    }
                    let row = (z * dims[1] + y) * dims[0];
                    let mut visit = |x: usize| {
                        let gx = gap(0, x);
                        gzy2 + gx * gx > worst || scan(row + x, &mut worst)
                    };
                    let ok = if z_on_ring || y.abs_diff(c[1]) == r {
                        (x0..=x1).all(&mut visit)
                    } else {
                        ends.iter().flatten().all(|&x| visit(x))
                    };
                    if !ok {
                        return false;
                    }
                }
            }
            let reach = self.reach_after(q, &c, r);
            if reach == f64::INFINITY || worst < reach * reach {
                // (fewer than k only where `reach` was wrong)
                return m == k;
            }
            r += 1;
        }
    }
}

/// Insert `(slot, d)` into the sorted list `best[..*filled]` of at most `k` entries, ordered
/// by (squared distance, coordinates of `pts[slot]`) as the KD-tree orders ties; false when it
/// does not enter (the list full and it comes after the last).
#[inline]
fn insert(best: &mut Best, filled: &mut usize, k: usize, grid: &Grid, slot: u32, d: f64) -> bool {
    let (pts, ids) = (&grid.pts, &grid.ids);
    let p = &pts[slot as usize];
    // (d, p) comes before entry e: nearer, or as near with smaller (coordinates, id)
    let before = |e: (u32, f64)| {
        d < e.1 || (d == e.1 && key_less(p, ids[slot as usize], &pts[e.0 as usize], ids[e.0 as usize]))
    };
    let mut j = if *filled < k {
        *filled += 1;
        *filled - 1
    } else if before(best[k - 1]) {
        k - 1
    } else {
        return false;
    };
    while j > 0 && before(best[j - 1]) {
        best[j] = best[j - 1];
        j -= 1;
    }
    best[j] = (slot, d);
    true
}

/// Per axis the 0.1 % and 99.9 % quantiles of (a sample of) the points: a box that far
/// outliers do not stretch. With few points, the whole extent.
fn core_box(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let n = points.len();
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    if n == 0 {
        return (lo, hi);
    }
    let step = (n / 65_536).max(1);
    for a in 0..3 {
        let mut v: Vec<f64> = points.iter().step_by(step).map(|p| p[a]).collect();
        v.sort_unstable_by(f64::total_cmp);
        let m = v.len();
        let cut = if m >= 2000 { m / 1000 } else { 0 };
        (lo[a], hi[a]) = (v[cut], v[m - 1 - cut]);
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kdtree::KdTree;
    use crate::test_clouds::survey_block;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The `k` nearest of `q` by a full sort: (squared distance, coordinates), ordered by
    /// distance, then x, y, z (coincident points are interchangeable: compared by coordinates).
    fn brute(pts: &[[f64; 3]], q: &[f64; 3], k: usize) -> Vec<(f64, [f64; 3])> {
        let mut all: Vec<(f64, [f64; 3])> = pts.iter().map(|p| (d2(p, q), *p)).collect();
        all.sort_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(a.1[0].total_cmp(&b.1[0]))
                .then(a.1[1].total_cmp(&b.1[1]))
                .then(a.1[2].total_cmp(&b.1[2]))
        });
        all.truncate(k);
        all
    }

    fn clouds() -> Vec<(&'static str, Vec<[f64; 3]>)> {
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        let uniform: Vec<[f64; 3]> = (0..2000).map(|_| [rng.gen(), rng.gen(), rng.gen()]).collect();
        // a drone-like 2.5-D surface at UTM-like coordinates with a wall, quantised to mm, and
        // duplicates (its far outliers left out: the grid gives up on them, "outliers" below)
        let (mut planar, parts) = survey_block(16, 2500, 100, 0);
        planar.truncate(parts.outliers);
        // tight clusters far apart, one much denser than the rest
        let mut clustered: Vec<[f64; 3]> = (0..1500)
            .map(|i| {
                let c = f64::from(i % 5) * 50.0;
                [c + rng.gen_range(0.0..2.0), c + rng.gen_range(0.0..2.0), rng.gen_range(0.0..0.3)]
            })
            .collect();
        clustered.extend((0..2500).map(|_| [rng.gen_range(0.0..0.02), rng.gen_range(0.0..0.02), rng.gen_range(0.0..0.02)]));
        // a gridded plane (ties at every distance) and a few outliers kilometres away
        let mut outliers: Vec<[f64; 3]> =
            (0..2500).map(|i| [f64::from(i % 50) * 0.1, f64::from(i / 50) * 0.1, 2.0]).collect();
        outliers.extend([[3000.0, -2000.0, 900.0], [-5000.0, 10.0, -300.0], [2.5, 2.5, 4000.0], [3000.5, -2000.0, 900.0]]);
        // all the same point, and the same point with a dense duplicate heap on a small grid
        let identical = vec![[1.5, -2.0, 7.25]; 300];
        let mut heap: Vec<[f64; 3]> = (0..400).map(|i| [f64::from(i % 20), f64::from(i / 20), 0.0]).collect();
        heap.extend(std::iter::repeat_n([10.0, 10.0, 0.0], 3000));
        vec![("uniform", uniform), ("planar", planar), ("clustered", clustered), ("outliers", outliers),
             ("identical", identical), ("heap", heap)]
    }

    #[test]
    fn every_point_of_random_clouds_has_the_brute_force_neighbours() {
        // Each point's k nearest by the grid (or, where it gives up, by the KD-tree, as the
        // set-up does) equal a full sort: distances, coordinates and order.
        for (name, pts) in clouds() {
            let tree = KdTree::new(&pts);
            for k in [1, 8, 12, 30] {
                let grid = Grid::new(&pts, k);
                let mut best: Best = [(0, 0.0); MAX_K];
                let mut gave_up = 0;
                // all points at once, as the set-up asks (given-up slots by the KD-tree)
                let (all, missed) = grid.knn_all(k, |p, nn| {
                    let mut v = [(0.0, [0.0; 3]); MAX_K];
                    for (o, &(s, d)) in v.iter_mut().zip(nn) {
                        *o = (d, p[s as usize]);
                    }
                    v
                });
                for (s, row) in all.iter().enumerate() {
                    let q = &grid.points()[s];
                    let want = brute(&pts, q, k);
                    if missed.binary_search(&(s as u32)).is_err() {
                        assert_eq!(row[..k], want[..], "{name}, k = {k}, all, slot {s}");
                    }
                }
                if matches!(name, "uniform" | "planar") {
                    assert!(missed.is_empty(), "{name}, k = {k}");
                }
                for (i, q) in pts.iter().enumerate().step_by(if pts.len() > 2600 { 3 } else { 1 }) {
                    let want = brute(&pts, q, k);
                    let got: Vec<(f64, [f64; 3])> = if grid.knn(q, k, &mut best) {
                        best[..k].iter().map(|&(s, d)| (d, grid.points()[s as usize])).collect()
                    } else {
                        gave_up += 1;
                        tree.knn(q, k).into_iter().map(|(id, d)| (d, pts[id as usize])).collect()
                    };
                    assert_eq!(got, want, "{name}, k = {k}, point {i}");
                }
                // far outliers (k > 1: their nearest is themselves) and the heap of 3 000
                // coincident points (over the budget) give up, ordinary clouds never do
                match name {
                    "uniform" | "planar" => assert_eq!(gave_up, 0, "{name}, k = {k}"),
                    "outliers" if k > 1 => assert!(gave_up > 0, "{name}, k = {k}"),
                    "heap" => assert!(gave_up > 0, "{name}, k = {k}"),
                    _ => {}
                }
            }
        }
    }

    #[test]
    fn the_grid_stays_within_memory_and_finds_ids() {
        // Outliers 10 km away do not stretch the grid; its cells hold about k points of a
        // surface; the stored slots map back to the input ids.
        let mut pts: Vec<[f64; 3]> =
            (0..40_000).map(|i| [f64::from(i % 200) * 0.1, f64::from(i / 200) * 0.1, 0.0]).collect();
        pts.push([1.0e4, 1.0e4, 1.0e4]);
        pts.push([-1.0e4, 0.0, 0.0]);
        let grid = Grid::new(&pts, 12);
        let (dims, h) = grid.shape();
        assert!(dims.iter().product::<usize>() <= 2 * pts.len() + 64);
        // 100 points/m²: 0.7 × 12 points per cell is a side of about √0.084 = 0.29 m
        assert!((0.2..0.4).contains(&h[0]), "cell size {h:?}");
        assert!(dims[0] < 100 && dims[1] < 100, "{dims:?}");
        for s in 0..grid.len() as u32 {
            assert_eq!(pts[grid.id_at(s) as usize], grid.points()[s as usize]);
        }
    }
}
