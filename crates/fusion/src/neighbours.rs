//! Neighbourhood work on the cloud: nearest points, local point spacing and PCA normals.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::features::eigen3;
use crate::grid::{Grid, MAX_K};
use crate::kdtree::{d2, KdTree};

/// A KD-tree over the cloud's points (local coordinates).
pub struct Neighbours {
    tree: KdTree,
}

impl Neighbours {
    /// Build the tree.
    pub fn new(points: &[[f64; 3]]) -> Self {
        Self { tree: KdTree::new(points) }
    }

    /// Index of the point nearest to `q` and its distance.
    #[inline]
    pub fn nearest(&self, q: &[f64; 3]) -> (u32, f64) {
        let (i, d2) = self.tree.nearest(q).unwrap_or((u32::MAX, f64::INFINITY));
        (i, d2.sqrt())
    }

    /// Indices of the `k` nearest points (the point itself included when it is in the cloud).
    pub fn knn(&self, q: &[f64; 3], k: usize) -> Vec<(u32, f64)> {
        self.tree.knn(q, k).into_iter().map(|(i, d2)| (i, d2.sqrt())).collect()
    }
}

/// Points closer than this (metres) count as duplicates.
pub const DUPLICATE: f64 = 1e-6;

/// Per-point local spacing (mean distance to the 4 nearest points at other positions) and, when `normals`
/// is true, unit normals from PCA over the `k` nearest neighbours (oriented z ≥ 0).
///
/// The neighbours come from a uniform grid ([`Grid::knn_all`]: cell by cell over the
/// threads, no allocation per point); a query the grid
/// gives up on (far outliers, overfull cells) and every query when `k` > [`MAX_K`] goes to a
/// KD-tree, built only then. Both order the neighbours by (squared distance, coordinates), so
/// the results are those of [`spacing_and_normals_kd`] to the bit.
pub fn spacing_and_normals(points: &[[f64; 3]], k: usize, normals: bool) -> (Vec<f32>, Option<Vec<Vector3<f64>>>) {
    let n = points.len();
    let k = k.max(8).min(n.max(1));
    if n == 0 || k > MAX_K {
        return spacing_and_normals_kd(points, &Neighbours::new(points), k, normals);
    }
    let grid = Grid::new(points, k);
    if !normals {
        return (per_point(&grid, points, k, |_, nn| spacing_of(nn)), None);
    }
    let rows = per_point(&grid, points, k, |pts, nn| (spacing_of(nn), pca_normal(|i| &pts[i as usize], nn)));
    (rows.par_iter().map(|r| r.0).collect(), Some(rows.par_iter().map(|r| r.1).collect()))
}

/// `f(storage points, neighbours)` of every point's `k` nearest (storage slots, nearest
/// first) by `grid` ([`Grid::knn_all`]), in the order of `points`; queries the grid gives up
/// on are answered by a KD-tree over `points` (built only when there is one).
fn per_point<T: Copy + Default + Send + Sync>(
    grid: &Grid,
    points: &[[f64; 3]],
    k: usize,
    f: impl Fn(&[[f64; 3]], &[(u32, f64)]) -> T + Sync,
) -> Vec<T> {
    let (ord, missed) = grid.knn_all(k, &f);
    // back to the order of `points`: a gather over the threads
    let mut out: Vec<T> = grid.slots().par_iter().map(|&s| ord[s as usize]).collect();
    drop(ord);
    for (i, v) in grid.knn_by_tree(points, k, &missed, |tree, nn| f(tree.points(), nn)) {
        out[i] = v;
    }
    out
}

/// [`spacing_and_normals`] by the KD-tree of `nb` alone (the reference route).
///
/// The points are queried in the tree's storage order (neighbouring queries touch the same
/// leaves), in chunks over the threads, each chunk with one reused neighbour buffer; the
/// results are scattered back to the order of `points`.
pub fn spacing_and_normals_kd(
    points: &[[f64; 3]],
    nb: &Neighbours,
    k: usize,
    normals: bool,
) -> (Vec<f32>, Option<Vec<Vector3<f64>>>) {
    let n = points.len();
    let tree = &nb.tree;
    assert_eq!(tree.len(), n, "the tree is built over other points");
    let k = k.max(8).min(n.max(1));
    // Computed in the tree's storage order, scattered back to the order of `points`.
    let order = tree.order();
    let mut spacing = vec![0f32; n];
    if !normals {
        for (&i, s) in order.iter().zip(per_slot(tree, k, spacing_of)) {
            spacing[i as usize] = s;
        }
        return (spacing, None);
    }
    let rows = per_slot(tree, k, |nn| (spacing_of(nn), pca_normal(|i| tree.point_at(i), nn)));
    let mut normal = vec![Vector3::z(); n];
    for (&i, (s, v)) in order.iter().zip(rows) {
        (spacing[i as usize], normal[i as usize]) = (s, v);
    }
    (spacing, Some(normal))
}

/// `f` of every point's `k` nearest neighbours (storage slots, nearest first), in the tree's
/// storage order (neighbouring queries walk the same leaves, and the previous query's
/// neighbours bound the next search: [`KdTree::knn_slots_within`]), in chunks over the
/// threads with one neighbour buffer per chunk (no allocation per point).
fn per_slot<T: Copy + Default + Send>(tree: &KdTree, k: usize, f: impl Fn(&[(u32, f64)]) -> T + Sync) -> Vec<T> {
    const CHUNK: usize = 2048;
    let mut ord = vec![T::default(); tree.len()];
    ord.par_chunks_mut(CHUNK).enumerate().for_each(|(c, part)| {
        let mut buf = Vec::with_capacity(k);
        for (s, out) in part.iter_mut().enumerate() {
            let q = tree.point_at((c * CHUNK + s) as u32);
            // The previous query's neighbours (a point close by) bound this one's search.
            let reach = buf.iter().map(|&(slot, _)| d2(tree.point_at(slot), q)).fold(
                if buf.len() == k { 0.0 } else { f64::INFINITY },
                f64::max,
            );
            tree.knn_slots_within(q, k, reach, &mut buf);
            *out = f(&buf);
        }
    });
    ord
}

/// Mean distance to the first 4 neighbours at other positions (`nn`: slots and squared
/// distances, nearest first); 0 when every neighbour coincides with the point.
#[inline]
fn spacing_of(nn: &[(u32, f64)]) -> f32 {
    // Duplicates (distance 0) say nothing about the spacing: skip them.
    let (mut sum, mut m) = (0.0f64, 0usize);
    for d in nn.iter().map(|&(_, d2)| d2.sqrt()).filter(|&d| d > DUPLICATE).take(4) {
        sum += d;
        m += 1;
    }
    if m == 0 { 0.0 } else { (sum / m as f64) as f32 }
}

/// The unit normal of the neighbourhood `nn` (storage slots of `point`): the eigenvector of
/// the smallest eigenvalue of its covariance (centred on the first neighbour, the point
/// itself, for precision), in closed form ([`crate::features::eigen3`]) with nalgebra's
/// iterative solver where that is ill-conditioned; oriented so that z ≥ 0 (the fusion uses
/// it sign-free: incidence |cos|, planar splats).
fn pca_normal<'a>(point: impl Fn(u32) -> &'a [f64; 3], nn: &[(u32, f64)]) -> Vector3<f64> {
    if nn.len() < 3 {
        return Vector3::z();
    }
    let o = Vector3::from(*point(nn[0].0));
    let mut c = Vector3::zeros();
    for &(i, _) in nn {
        c += Vector3::from(*point(i)) - o;
    }
    c /= nn.len() as f64;
    let mut cov = Matrix3::zeros();
    for &(i, _) in nn {
        let d = Vector3::from(*point(i)) - o - c;
        cov += d * d.transpose();
    }
    let v = match eigen3(&cov) {
        Some((_, _, _, v)) => v,
        None => {
            let eig = SymmetricEigen::new(cov);
            let (imin, _) = eig
                .eigenvalues
                .iter()
                .enumerate()
                .fold((0, f64::INFINITY), |acc, (i, &v)| if v < acc.1 { (i, v) } else { acc });
            eig.eigenvectors.column(imin).into_owned()
        }
    };
    let norm = v.norm();
    if !(norm > 0.0 && norm.is_finite()) {
        return Vector3::z();
    }
    let v = v / norm;
    if v.z < 0.0 { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_clouds::survey_block;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn spacing_and_normals_equal_a_brute_force_search_per_point() {
        // A noisy roof plane, a quantised (tied) grid, a vertical wall and exact duplicates.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut pts: Vec<[f64; 3]> = (0..3000)
            .map(|_| {
                let (x, y) = (rng.gen_range(0.0..6.0), rng.gen_range(0.0..6.0));
                [x, y, 8.0 + 0.3 * x + rng.gen_range(-0.01..0.01)]
            })
            .collect();
        pts.extend((0..900).map(|i| [20.0 + f64::from(i % 30) * 0.1, f64::from(i / 30) * 0.1, 0.0]));
        pts.extend((0..900).map(|i| [30.0, f64::from(i % 30) * 0.1, f64::from(i / 30) * 0.1]));
        pts.extend(std::iter::repeat_n([21.0, 1.0, 0.0], 5));
        let nb = Neighbours::new(&pts);
        let (spacing, normals) = spacing_and_normals_kd(&pts, &nb, 12, true);
        // the grid route gives the same to the bit
        assert_eq!(spacing_and_normals(&pts, 12, true), (spacing.clone(), normals.clone()));
        let normals = normals.unwrap();
        let lex = |a: &[f64; 3], b: &[f64; 3]| a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne());
        for (i, p) in pts.iter().enumerate() {
            // the 12 nearest by (squared distance, coordinates), as the tree orders ties
            let mut all: Vec<(f64, [f64; 3])> =
                pts.iter().map(|q| ((0..3).map(|k| (q[k] - p[k]).powi(2)).sum(), *q)).collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(lex(&a.1, &b.1).unwrap_or(std::cmp::Ordering::Equal)));
            let nn = &all[..12];
            let others: Vec<f64> = nn.iter().map(|(d, _)| d.sqrt()).filter(|&d| d > DUPLICATE).take(4).collect();
            let want = if others.is_empty() { 0.0 } else { (others.iter().sum::<f64>() / others.len() as f64) as f32 };
            assert_eq!(spacing[i], want, "spacing of point {i}");
            // the normal: the covariance's eigenvector of the smallest eigenvalue, z ≥ 0
            let c = nn.iter().fold(Vector3::zeros(), |c, (_, q)| c + Vector3::from(*q)) / 12.0;
            let cov = nn.iter().fold(Matrix3::zeros(), |m, (_, q)| {
                let d = Vector3::from(*q) - c;
                m + d * d.transpose()
            });
            let eig = SymmetricEigen::new(cov);
            let imin = (0..3).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b])).unwrap();
            let (l0, l1) = {
                let mut ev: Vec<f64> = eig.eigenvalues.iter().copied().collect();
                ev.sort_by(f64::total_cmp);
                (ev[0], ev[1])
            };
            let n = normals[i];
            assert!((n.norm() - 1.0).abs() < 1e-12 && n.z >= 0.0);
            if l1 - l0 > 1e-6 * l1.max(1e-300) {
                // a well separated smallest eigenvalue: one direction, up to sign
                let v = eig.eigenvectors.column(imin).into_owned().normalize();
                assert!(1.0 - n.dot(&v).abs() < 1e-10, "normal of point {i}: {n:?} vs {v:?}");
            }
        }
        // the plane z = 8 + 0.3 x has normal (−0.3, 0, 1)/|·|; the wall x = 30 has (±1, 0, 0)
        let up = Vector3::new(-0.3, 0.0, 1.0).normalize();
        assert!(normals[100].dot(&up) > 0.99);
        assert!(normals[3000 + 900 + 450].x.abs() > 0.999_999);
    }

    #[test]
    fn the_grid_route_equals_the_kd_route_to_the_bit() {
        // Drone-like UTM coordinates (a roof, a wall, ground quantised to mm), duplicates, far
        // outliers and a heap of coincident points (both answered by the KD fallback), k = 8,
        // 12, 30 and one beyond the grid's limit (KD route): spacing and normals bitwise equal.
        let (pts, _) = survey_block(4, 6000, 200, 2500);
        let nb = Neighbours::new(&pts);
        for k in [8, 12, 30, 40] {
            let kd = spacing_and_normals_kd(&pts, &nb, k, true);
            assert_eq!(spacing_and_normals(&pts, k, true), kd, "k = {k}");
            assert_eq!(spacing_and_normals(&pts, k, false), (kd.0, None), "k = {k}");
        }
    }

    #[test]
    fn a_grid_has_its_spacing_and_a_vertical_normal() {
        let pts: Vec<[f64; 3]> = (0..400)
            .map(|i| [f64::from(i % 20) * 0.1, f64::from(i / 20) * 0.1, 5.0])
            .collect();
        let nb = Neighbours::new(&pts);
        let (sp, nr) = spacing_and_normals(&pts, 12, true);
        let mid = 10 * 20 + 10;
        assert!((f64::from(sp[mid]) - 0.1).abs() < 1e-6, "spacing {}", sp[mid]);
        assert!(nr.unwrap()[mid].z.abs() > 0.999_999);
        let (i, d) = nb.nearest(&[0.51, 0.49, 5.0]);
        assert_eq!(pts[i as usize], [0.5, 0.5, 5.0]);
        assert!((d - 0.02f64.hypot(0.0) / 2.0f64.sqrt() * 1.0).abs() < 0.01);
    }

    #[test]
    fn a_sphere_has_radial_normals_and_a_plane_its_own() {
        // A Fibonacci sphere (radius 10, 20 000 points) and a tilted plane z = 0.5 x − 0.25 y:
        // each normal is the radial direction (up to the neighbourhood's curvature) or the
        // plane's normal (to rounding), oriented z ≥ 0.
        let n = 20_000;
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let sphere: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (f64::from(i) + 0.5) / f64::from(n);
                let (r, t) = ((1.0 - z * z).sqrt(), golden * f64::from(i));
                [10.0 * r * t.cos(), 10.0 * r * t.sin(), 10.0 * z]
            })
            .collect();
        let (_, normals) = spacing_and_normals(&sphere, 12, true);
        for (p, v) in sphere.iter().zip(normals.unwrap()) {
            let radial = Vector3::from(*p).normalize();
            assert!(v.z >= 0.0 && (v.norm() - 1.0).abs() < 1e-12);
            assert!(v.dot(&radial).abs() > 0.9999, "{p:?}: {v:?}");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let plane: Vec<[f64; 3]> = (0..5000)
            .map(|_| {
                let (x, y): (f64, f64) = (rng.gen_range(0.0..10.0), rng.gen_range(0.0..10.0));
                [x, y, 0.5 * x - 0.25 * y]
            })
            .collect();
        let want = Vector3::new(-0.5, 0.25, 1.0).normalize();
        let (spacing, normals) = spacing_and_normals(&plane, 12, true);
        for v in normals.unwrap() {
            assert!((v - want).norm() < 1e-9, "{v:?}");
        }
        // 5 000 random points on 10 × 10 (on the plane, × √(1 + 0.5² + 0.25²)): in a planar
        // Poisson process of density λ the j-th nearest lies on average at
        // Γ(j + ½) / (Γ(j) √(πλ)) (Haenggi 2005, IEEE Trans. Inf. Theory 51(10)): 0.5, 0.75,
        // 0.9375, 1.09375 over √λ, mean 0.8203 / √λ (a little more at the edges)
        let density = 5000.0 / (100.0 * (1.0f64 + 0.25 + 0.0625).sqrt());
        let mean = spacing.iter().map(|&s| f64::from(s)).sum::<f64>() / 5000.0;
        assert!((mean * density.sqrt() - 0.8203).abs() < 0.05, "mean spacing {mean}");
    }
}
