//! Triangle-mesh scene for ray casting (parry's BVH), used by the `ray` fusion method and the
//! survey renderer.

use nalgebra::{Point3, Vector3};
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::{FeatureId, TriMesh};

use crate::error::{FusionError, Result};

/// The first surface a ray meets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub toi: f64,
    /// Index of the triangle hit.
    pub face: u32,
    /// Unit geometric normal of that triangle, facing the ray's origin.
    pub normal: Vector3<f64>,
}

/// A triangle mesh with its bounding-volume hierarchy.
pub struct MeshScene {
    mesh: TriMesh,
    n_faces: u32,
}

impl MeshScene {
    /// Build the scene; vertices must be finite and indices in range.
    pub fn new(vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        if triangles.is_empty() {
            return Err(FusionError::InvalidMesh("the mesh has no triangles".into()));
        }
        if !vertices.iter().flatten().all(|v| v.is_finite()) {
            return Err(FusionError::InvalidMesh("a vertex coordinate is not finite".into()));
        }
        let n = vertices.len() as u32;
        if triangles.iter().flatten().any(|&i| i >= n) {
            return Err(FusionError::InvalidMesh("a triangle names a missing vertex".into()));
        }
        let n_faces = triangles.len() as u32;
        let pts = vertices.into_iter().map(Point3::from).collect();
        let mesh = TriMesh::new(pts, triangles).map_err(|e| FusionError::InvalidMesh(e.to_string()))?;
        Ok(Self { mesh, n_faces })
    }

    /// Number of triangles.
    pub fn n_faces(&self) -> usize {
        self.n_faces as usize
    }

    /// First hit of the ray `origin + s·dir` (`dir` unit) with `0 < s ≤ max_toi`.
    #[inline]
    pub fn cast(&self, origin: &Point3<f64>, dir: &Vector3<f64>, max_toi: f64) -> Option<Hit> {
        let ray = Ray::new(*origin, *dir);
        let hit = self.mesh.cast_local_ray_and_get_normal(&ray, max_toi, false)?;
        let face = match hit.feature {
            FeatureId::Face(f) => f % self.n_faces,
            _ => return None,
        };
        let mut normal = hit.normal;
        if normal.dot(dir) > 0.0 {
            normal = -normal;
        }
        Some(Hit { toi: hit.time_of_impact, face, normal })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_hits_the_nearer_of_two_planes() {
        // Two unit squares at z = 0 and z = 2, a ray down from z = 10.
        let v = vec![
            [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0],
            [0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [1.0, 1.0, 2.0], [0.0, 1.0, 2.0],
        ];
        let t = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let s = MeshScene::new(v, t).unwrap();
        let h = s.cast(&Point3::new(0.25, 0.75, 10.0), &Vector3::new(0.0, 0.0, -1.0), 100.0).unwrap();
        assert!((h.toi - 8.0).abs() < 1e-12);
        assert_eq!(h.face, 3);
        assert!((h.normal - Vector3::z()).norm() < 1e-12);
        assert!(s.cast(&Point3::new(5.0, 5.0, 10.0), &Vector3::new(0.0, 0.0, -1.0), 100.0).is_none());
    }

    #[test]
    fn rejects_bad_indices() {
        assert!(MeshScene::new(vec![[0.0; 3]], vec![[0, 1, 2]]).is_err());
    }
}
