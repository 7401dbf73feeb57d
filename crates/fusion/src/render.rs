//! Survey renderer (simulation): one ray per pixel through a posed camera into a mesh scene.
//!
//! For each pixel centre `(u, v)` (OpenCV convention, distortion included through
//! [`Camera::pixel_ray`]) the first triangle hit gives the per-pixel truth the simulator turns
//! into RGB and thermal images: the hit point, the face, the cosine of the incidence angle
//! (between the ray and the face normal) and the camera-frame depth `z`. Rows run in parallel.

use nalgebra::Point3;
use rayon::prelude::*;

use crate::camera::Camera;
use crate::mesh::MeshScene;

/// Face index of a pixel that sees no surface.
pub const NO_FACE: u32 = u32::MAX;

/// Per-pixel truth of one rendered image, row-major (`height × width`).
#[derive(Clone, Debug, Default)]
pub struct Rendering {
    pub width: usize,
    pub height: usize,
    /// Hit point in world coordinates (NaN where nothing is hit).
    pub point: Vec<[f64; 3]>,
    /// Triangle index, [`NO_FACE`] where nothing is hit.
    pub face: Vec<u32>,
    /// Cosine of the incidence angle, in (0, 1]; NaN where nothing is hit.
    pub cos_incidence: Vec<f32>,
    /// Camera-frame depth (z) of the hit point; NaN where nothing is hit.
    pub depth: Vec<f32>,
}

/// One pixel's truth: hit point, face, incidence cosine, depth.
type Sample = (Option<Point3<f64>>, u32, f32, f32);

/// Render the scene through `cam`; rays end after `max_range` metres (use `f64::INFINITY` for no
/// limit).
pub fn render(scene: &MeshScene, cam: &Camera, max_range: f64) -> Rendering {
    let (w, h) = (cam.intr.width as usize, cam.intr.height as usize);
    let axis = cam.axis();
    let rows: Vec<Vec<Sample>> = (0..h)
        .into_par_iter()
        .map(|row| {
            (0..w)
                .map(|col| {
                    let Some((o, d)) = cam.pixel_ray(col as f64, row as f64) else {
                        return (None, NO_FACE, f32::NAN, f32::NAN);
                    };
                    match scene.cast(&o, &d, max_range) {
                        Some(hit) => {
                            let p = o + d * hit.toi;
                            let cos = (-hit.normal.dot(&d)).clamp(0.0, 1.0) as f32;
                            let z = (hit.toi * d.dot(&axis)) as f32;
                            (Some(p), hit.face, cos, z)
                        }
                        None => (None, NO_FACE, f32::NAN, f32::NAN),
                    }
                })
                .collect()
        })
        .collect();
    let n = w * h;
    let mut out = Rendering {
        width: w,
        height: h,
        point: Vec::with_capacity(n),
        face: Vec::with_capacity(n),
        cos_incidence: Vec::with_capacity(n),
        depth: Vec::with_capacity(n),
    };
    for (p, f, c, z) in rows.into_iter().flatten() {
        out.point.push(p.map_or([f64::NAN; 3], |p| [p.x, p.y, p.z]));
        out.face.push(f);
        out.cos_incidence.push(c);
        out.depth.push(z);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;
    use nalgebra::{Matrix3, Vector3};

    fn nadir_camera(height: f64) -> Camera {
        // Looking straight down from (0, 0, height): x_cam = x, y_cam = −y, z_cam = height − z.
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        let t = -(r * Vector3::new(0.0, 0.0, height));
        Camera::new(Intrinsics::pinhole(64, 48, 50.0), r, t).unwrap()
    }

    fn ground(half: f64) -> MeshScene {
        let v = vec![[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]];
        MeshScene::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
    }

    #[test]
    fn a_plane_seen_from_above_matches_the_pinhole_model() {
        let cam = nadir_camera(10.0);
        let r = render(&ground(100.0), &cam, f64::INFINITY);
        assert_eq!(r.point.len(), 64 * 48);
        for (i, p) in r.point.iter().enumerate() {
            let (u, v) = ((i % 64) as f64, (i / 64) as f64);
            // Pinhole: x = (u − cx)/f · z with z = 10 (cx = 31.5, cy = 23.5).
            let x = (u - 31.5) / 50.0 * 10.0;
            let y = -(v - 23.5) / 50.0 * 10.0;
            assert!((p[0] - x).abs() < 1e-9 && (p[1] - y).abs() < 1e-9 && p[2].abs() < 1e-9);
            assert!((r.depth[i] - 10.0).abs() < 1e-4);
            let cos = 10.0 / (x * x + y * y + 100.0).sqrt();
            assert!((f64::from(r.cos_incidence[i]) - cos).abs() < 1e-6);
            assert!(r.face[i] < 2);
        }
    }

    #[test]
    fn pixels_beyond_the_mesh_or_range_see_nothing() {
        let cam = nadir_camera(10.0);
        let r = render(&ground(1.0), &cam, f64::INFINITY);
        assert_eq!(r.face[0], NO_FACE);
        assert!(r.point[0][0].is_nan() && r.depth[0].is_nan());
        let near = render(&ground(100.0), &cam, 5.0);
        assert!(near.face.iter().all(|&f| f == NO_FACE));
    }
}
