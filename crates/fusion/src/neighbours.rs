//! Neighbourhood work on the cloud: nearest points, local point spacing and PCA normals.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::kdtree::KdTree;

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
/// is true, unit normals from PCA over the `k` nearest neighbours (sign arbitrary).
pub fn spacing_and_normals(
    points: &[[f64; 3]],
    nb: &Neighbours,
    k: usize,
    normals: bool,
) -> (Vec<f32>, Option<Vec<Vector3<f64>>>) {
    let k = k.max(8).min(points.len().max(1));
    let per_point: Vec<(f32, Vector3<f64>)> = points
        .par_iter()
        .map(|p| {
            let nn = nb.knn(p, k);
            // Duplicates (distance 0) say nothing about the spacing: skip them.
            let others: Vec<f64> =
                nn.iter().map(|&(_, d)| d).filter(|&d| d > DUPLICATE).take(4).collect();
            let spacing = if others.is_empty() {
                0.0
            } else {
                (others.iter().sum::<f64>() / others.len() as f64) as f32
            };
            let normal = if normals { pca_normal(points, &nn) } else { Vector3::z() };
            (spacing, normal)
        })
        .collect();
    let spacing = per_point.iter().map(|&(s, _)| s).collect();
    let normals = normals.then(|| per_point.into_iter().map(|(_, n)| n).collect());
    (spacing, normals)
}

fn pca_normal(points: &[[f64; 3]], nn: &[(u32, f64)]) -> Vector3<f64> {
    if nn.len() < 3 {
        return Vector3::z();
    }
    let n = nn.len() as f64;
    let mut c = Vector3::zeros();
    for &(i, _) in nn {
        c += Vector3::from(points[i as usize]);
    }
    c /= n;
    let mut cov = Matrix3::zeros();
    for &(i, _) in nn {
        let d = Vector3::from(points[i as usize]) - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold((0, f64::INFINITY), |acc, (i, &v)| if v < acc.1 { (i, v) } else { acc });
    let v = eig.eigenvectors.column(imin).into_owned();
    let norm = v.norm();
    if norm > 0.0 && norm.is_finite() {
        v / norm
    } else {
        Vector3::z()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_has_its_spacing_and_a_vertical_normal() {
        let pts: Vec<[f64; 3]> = (0..400)
            .map(|i| [f64::from(i % 20) * 0.1, f64::from(i / 20) * 0.1, 5.0])
            .collect();
        let nb = Neighbours::new(&pts);
        let (sp, nr) = spacing_and_normals(&pts, &nb, 12, true);
        let mid = 10 * 20 + 10;
        assert!((f64::from(sp[mid]) - 0.1).abs() < 1e-6, "spacing {}", sp[mid]);
        assert!(nr.unwrap()[mid].z.abs() > 0.999_999);
        let (i, d) = nb.nearest(&[0.51, 0.49, 5.0]);
        assert_eq!(pts[i as usize], [0.5, 0.5, 5.0]);
        assert!((d - 0.02f64.hypot(0.0) / 2.0f64.sqrt() * 1.0).abs() < 0.01);
    }
}
