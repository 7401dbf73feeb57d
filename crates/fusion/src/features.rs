//! Per-point local shape features from the covariance of the k nearest neighbours.
//!
//! With the covariance eigenvalues λ1 ≥ λ2 ≥ λ3 of a point's neighbourhood (Weinmann et al.
//! 2015, "Semantic point cloud interpretation based on optimal neighborhoods", ISPRS J. 105):
//! linearity (λ1 − λ2)/λ1, planarity (λ2 − λ3)/λ1, scattering λ3/λ1; the normal is the
//! eigenvector of λ3, oriented upwards (nz ≥ 0). The neighbour lists are kept, so later
//! steps (connected components, label smoothing) need no second search.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::grid::{Grid, MAX_K};
use crate::kdtree::KdTree;

/// Features of every point; `neighbours` holds `k` ids per point (row-major, nearest first,
/// the point itself included).
pub struct LocalFeatures {
    pub k: usize,
    pub neighbours: Vec<u32>,
    /// Distance to the farthest of the `k` neighbours (m): the neighbourhood's radius.
    pub radius: Vec<f32>,
    pub normal: Vec<[f32; 3]>,
    pub linearity: Vec<f32>,
    pub planarity: Vec<f32>,
    pub scattering: Vec<f32>,
}

/// Compute the features of every point of `points` over its `k` nearest neighbours
/// (`k` is clamped to 3 ≤ k ≤ number of points).
///
/// The neighbours come from the uniform grid ([`Grid::knn_all_ids`]; queries it gives up
/// on, and every query when `k` > [`MAX_K`], from a KD-tree built only then); both order
/// the neighbours by (squared distance, coordinates, id), so the features and the neighbours'
/// ids are those of [`local_features_kd`] to the bit.
pub fn local_features(points: &[[f64; 3]], k: usize) -> LocalFeatures {
    let n = points.len();
    let k = k.max(3).min(n.max(1));
    if n == 0 || k > MAX_K {
        return local_features_kd(points, k);
    }
    let grid = Grid::new(points, k);
    let (rows_ord, nb_ord, missed) = grid.knn_all_ids(k, |pts, nn| shape(|s| &pts[s as usize], nn));
    // back to the order of `points`: a gather over the threads
    let slot = grid.slots();
    let mut rows: Vec<Row> = slot.par_iter().map(|&s| rows_ord[s as usize]).collect();
    drop(rows_ord);
    let mut neighbours = vec![0u32; n * k];
    neighbours.par_chunks_mut(k).zip(slot.par_iter()).for_each(|(row, &s)| {
        let s = s as usize;
        row.copy_from_slice(&nb_ord[s * k..(s + 1) * k]);
    });
    drop(nb_ord);
    let found = grid.knn_by_tree(points, k, &missed, |tree, nn| {
        let ids: Vec<u32> = nn.iter().map(|&(t, _)| tree.id_at(t)).collect();
        (shape(|t| tree.point_at(t), nn), ids)
    });
    for (i, (row, ids)) in found {
        rows[i] = row;
        neighbours[i * k..(i + 1) * k].copy_from_slice(&ids);
    }
    assemble(k, neighbours, &rows)
}

/// [`local_features`] by a KD-tree alone (the reference route, and any `k`).
pub fn local_features_kd(points: &[[f64; 3]], k: usize) -> LocalFeatures {
    let n = points.len();
    let k = k.max(3).min(n.max(1));
    let tree = KdTree::new(points);
    // Query in the tree's storage order (cache friendly), then scatter to point order.
    let order = tree.order();
    const CHUNK: usize = 2048;
    let mut nb_ord = vec![0u32; n * k];
    let mut rows_ord: Vec<Row> = vec![Row::default(); n];
    nb_ord
        .par_chunks_mut(CHUNK * k)
        .zip(rows_ord.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (nb, rows))| {
            let mut buf = Vec::with_capacity(k);
            for s in 0..rows.len() {
                // Slots: the query's and the neighbours' coordinates are read from the tree's
                // own copy, stored in space order (close in memory), not from the input order.
                let q = tree.point_at((c * CHUNK + s) as u32);
                tree.knn_slots_into(q, k, &mut buf);
                rows[s] = shape(|slot| tree.point_at(slot), &buf);
                for (out, &(slot, _)) in nb[s * k..(s + 1) * k].iter_mut().zip(&buf) {
                    *out = tree.id_at(slot);
                }
            }
        });
    let mut neighbours = vec![0u32; n * k];
    let mut rows: Vec<Row> = vec![Row::default(); n];
    for (s, &i) in order.iter().enumerate() {
        let i = i as usize;
        neighbours[i * k..(i + 1) * k].copy_from_slice(&nb_ord[s * k..(s + 1) * k]);
        rows[i] = rows_ord[s];
    }
    assemble(k, neighbours, &rows)
}

fn assemble(k: usize, neighbours: Vec<u32>, rows: &[Row]) -> LocalFeatures {
    LocalFeatures {
        k,
        neighbours,
        radius: rows.iter().map(|r| r.radius).collect(),
        normal: rows.iter().map(|r| r.normal).collect(),
        linearity: rows.iter().map(|r| r.linearity).collect(),
        planarity: rows.iter().map(|r| r.planarity).collect(),
        scattering: rows.iter().map(|r| r.scattering).collect(),
    }
}

#[derive(Clone, Copy, Default)]
struct Row {
    radius: f32,
    normal: [f32; 3],
    linearity: f32,
    planarity: f32,
    scattering: f32,
}

fn shape<'a>(point: impl Fn(u32) -> &'a [f64; 3], nn: &[(u32, f64)]) -> Row {
    let radius = nn.last().map_or(0.0, |&(_, d2)| d2.sqrt() as f32);
    if nn.len() < 3 {
        return Row { radius, normal: [0.0, 0.0, 1.0], ..Default::default() };
    }
    // Centre on the first neighbour (the point itself) for precision with large coordinates.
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
    cov /= nn.len() as f64;
    let (l1, l2, l3, v) = match eigen3(&cov) {
        Some(e) => e,
        None => {
            let eig = SymmetricEigen::new(cov);
            let mut idx = [0usize, 1, 2];
            idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
            let v: Vector3<f64> = eig.eigenvectors.column(idx[2]).into_owned();
            (eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]], eig.eigenvalues[idx[2]], v)
        }
    };
    let (l1, l2, l3) = (l1.max(0.0), l2.max(0.0), l3.max(0.0));
    let norm = v.norm();
    if !(norm > 0.0 && norm.is_finite()) || l1 <= 0.0 {
        return Row { radius, normal: [0.0, 0.0, 1.0], ..Default::default() };
    }
    let mut v = v / norm;
    if v.z < 0.0 {
        v = -v;
    }
    Row {
        radius,
        normal: [v.x as f32, v.y as f32, v.z as f32],
        linearity: ((l1 - l2) / l1) as f32,
        planarity: ((l2 - l3) / l1) as f32,
        scattering: (l3 / l1) as f32,
    }
}

/// Eigenvalues (descending) of a symmetric 3×3 matrix in closed form (Smith 1961, "Eigenvalues
/// of a symmetric 3 × 3 matrix", CACM 4(4)) and the unit eigenvector of the smallest, as the
/// largest cross product of two rows of A − λ3·I. `None` when that vector is ill-conditioned
/// (repeated smallest eigenvalue): the caller falls back to an iterative solver.
pub(crate) fn eigen3(a: &Matrix3<f64>) -> Option<(f64, f64, f64, Vector3<f64>)> {
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 0.0 {
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let l1 = q + 2.0 * p * phi.cos();
    let l3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = 3.0 * q - l1 - l3;
    let m = a - Matrix3::identity() * l3;
    let (r0, r1, r2) = (m.row(0).transpose(), m.row(1).transpose(), m.row(2).transpose());
    let cands = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = cands.iter().max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    // Well conditioned when the cross product is not tiny against the rows' scale.
    let scale = (r0.norm_squared() + r1.norm_squared() + r2.norm_squared()).max(f64::MIN_POSITIVE);
    if best.norm_squared() <= 1e-12 * scale * scale {
        return None;
    }
    Some((l1, l2, l3, *best))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_clouds::survey_block;

    #[test]
    fn the_grid_route_gives_the_kd_routes_features_to_the_bit() {
        // A roof and ground at UTM coordinates with a wall, duplicated points, a dense heap
        // (over the grid's budget) and far outliers (both answered by the KD-tree).
        let (pts, parts) = survey_block(14, 6000, 200, 2500);
        for k in [3, 8, 16, 32, 40] {
            let (g, kd) = (local_features(&pts, k), local_features_kd(&pts, k));
            assert_eq!(g.k, kd.k);
            assert_eq!(g.radius, kd.radius, "k = {k}");
            assert_eq!(g.normal, kd.normal, "k = {k}");
            assert_eq!(g.linearity, kd.linearity, "k = {k}");
            assert_eq!(g.planarity, kd.planarity, "k = {k}");
            assert_eq!(g.scattering, kd.scattering, "k = {k}");
            // the same neighbours, ids too: coincident points (the duplicates, the heap) come
            // by id whichever search found them
            assert_eq!(g.neighbours, kd.neighbours, "k = {k}");
            let (heap, first) = (parts.heap + 1000, parts.heap as u32);
            assert_eq!(g.neighbours[heap * g.k..heap * g.k + 3], [first, first + 1, first + 2], "k = {k}");
            // a point with no duplicate (on the wall) is its own nearest
            let wall = parts.wall + 100;
            assert_eq!(g.neighbours[wall * g.k], wall as u32, "k = {k}");
            // a duplicated point and its copy: the lower id first, then the copy
            let copy = parts.duplicates + 3;
            assert_eq!(pts[copy], pts[21]);
            assert_eq!(g.neighbours[21 * g.k..21 * g.k + 2], [21, copy as u32], "k = {k}");
            assert_eq!(g.neighbours[copy * g.k..copy * g.k + 2], [21, copy as u32], "k = {k}");
            // a far outlier's neighbourhood reaches kilometres
            assert!(g.radius[parts.outliers] > 2900.0, "k = {k}");
        }
    }

    #[test]
    fn a_wall_a_floor_and_a_line_have_their_shapes() {
        // A horizontal grid (z = 0), a vertical wall (x = 10) and a line (along y at x = 20).
        let mut pts: Vec<[f64; 3]> = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                pts.push([f64::from(i) * 0.1, f64::from(j) * 0.1, 0.0]);
                pts.push([10.0, f64::from(i) * 0.1, f64::from(j) * 0.1]);
            }
            pts.push([20.0, f64::from(i) * 0.1, 1.0]);
        }
        let f = local_features(&pts, 8);
        assert_eq!(f.k, 8);
        assert_eq!(f.neighbours.len(), pts.len() * 8);
        let floor = 15 * 61 + 30;
        let wall = floor + 1;
        let line = 15 * 61 + 60;
        assert_eq!(pts[line], [20.0, 1.5, 1.0]);
        assert!(f.normal[floor][2] > 0.9999, "{:?}", f.normal[floor]);
        assert!(f.normal[wall][0].abs() > 0.9999 && f.normal[wall][2].abs() < 1e-4);
        assert!(f.planarity[floor] > 0.3 && f.scattering[floor] < 1e-9);
        assert!(f.linearity[line] > 0.999);
        assert_eq!(f.neighbours[floor * 8], floor as u32);
        // The closed form agrees with nalgebra's solver on a random covariance.
        let m = Matrix3::new(2.0, 0.3, -0.1, 0.3, 1.0, 0.2, -0.1, 0.2, 0.05);
        let (l1, l2, l3, v) = eigen3(&m).unwrap();
        let mut ev: Vec<f64> = SymmetricEigen::new(m).eigenvalues.iter().copied().collect();
        ev.sort_by(|a, b| b.total_cmp(a));
        assert!((l1 - ev[0]).abs() < 1e-9 && (l2 - ev[1]).abs() < 1e-9 && (l3 - ev[2]).abs() < 1e-9);
        assert!((m * v - v * l3).norm() < 1e-9 * v.norm());
        assert!((f.radius[floor] - 0.2).abs() < 1e-6 || (f.radius[floor] - 0.1 * 2f32.sqrt()).abs() < 1e-6);
    }
}
