//! Per-image depth buffer from splatted points: the visible surface of the cloud.
//!
//! Each point covers the pixels whose centres lie in a square of side `splat_scale · spacing`
//! (in pixels at the point's depth) around its projection: `x ∈ (u − h, u + h]`,
//! `y ∈ (v − h, v + h]` with `h = max(side / 2, ½)` (at most [`MAX_HALF`]), so that a point
//! always covers at least its own pixel. A splat of one pixel takes the point's depth; a larger
//! one is oriented — each pixel takes the depth at which its ray meets the point's tangent plane
//! (see [`crate::surfel`]). Depth along a pixel ray through a plane has an inverse that is
//! affine in the pixel coordinates, so the buffer is filled with inverse depths (no division per
//! pixel) and turned into depths once at the end.
//!
//! The buffer decides visibility only (sampled values keep f64 pixel coordinates), so splats
//! are computed in f32 — 16 points per AVX-512 vector — from each point's offset to its tile's
//! centre ([`SplatPoints`]; the camera is moved to the centre in f64), which keeps projected
//! positions within about 1e-4 px of the f64 ones. Splats of half-width under one pixel
//! (every point of a cloud denser than the image) cover at most 2×2 pixels: a vectorised pass
//! computes, per point of a tile, the four cells and the inverse depth each gets (0 where the
//! splat does not reach), and a scalar pass writes them without a branch. Larger splats are
//! written pixel by pixel.

use std::ops::Range;

use crate::camera::Camera;
use crate::image::nearest_pixel;
use crate::projection::{FlatCamera, Lens, PointsSoA};
use crate::simd::{fmax, fmin, multiversion};
use crate::surfel::InverseSurfel;
use crate::tiles::Tile;

/// Largest splat half-width in pixels (bounds the cost of very near or very sparse points).
pub const MAX_HALF: f32 = 6.5;

/// How far (in splat half-widths) an oriented splat's depth may depart from its point's depth:
/// a plane seen up to atan(4) ≈ 76° from its normal keeps its exact depth across the splat.
pub const SURFEL_REACH: f32 = 4.0;

/// Camera-z depth of the nearest splatted point per pixel (∞ where none).
pub struct DepthMap {
    pub width: usize,
    pub height: usize,
    pub z: Vec<f32>,
}

/// The cloud prepared for splatting: per point (sorted order) its offset from its tile's
/// centre in f32 and its spacing; per tile the centre.
#[derive(Clone, Debug, Default)]
pub struct SplatPoints {
    pub dx: Vec<f32>,
    pub dy: Vec<f32>,
    pub dz: Vec<f32>,
    pub spacing: Vec<f32>,
    pub centres: Vec<[f64; 3]>,
}

impl SplatPoints {
    /// From the sorted points, their tiles and their spacing.
    pub fn new(points: &PointsSoA, tiles: &[Tile], spacing: &[f32]) -> Self {
        let n = points.x.len();
        let mut out = Self {
            dx: vec![0.0; n],
            dy: vec![0.0; n],
            dz: vec![0.0; n],
            spacing: spacing.to_vec(),
            centres: Vec::with_capacity(tiles.len()),
        };
        for t in tiles {
            let c = [0, 1, 2].map(|k| 0.5 * (t.lo[k] + t.hi[k]));
            for i in t.start..t.end {
                out.dx[i] = (points.x[i] - c[0]) as f32;
                out.dy[i] = (points.y[i] - c[1]) as f32;
                out.dz[i] = (points.z[i] - c[2]) as f32;
            }
            out.centres.push(c);
        }
        out
    }
}

/// The larger of two inverse depths (neither is NaN), branch-free.
#[inline(always)]
fn keep_nearer(cell: f32, q: f32) -> f32 {
    fmax(q, cell)
}

/// A camera's numbers for splatting, in f32.
#[derive(Clone, Copy)]
struct SplatCamera {
    /// The camera as given (f64), for moving the f32 lens to each tile's centre.
    flat: FlatCamera,
    /// The lens in f32, its translation that of the current tile's centre.
    lens: Lens<f32>,
    /// `splat_scale · f / 2`: the half-width in pixels is `scale · spacing / depth`.
    scale: f32,
    /// `SURFEL_REACH / f`: the relative reach of a splat per pixel of half-width.
    reach_per_px: f32,
    /// Inverse focal lengths.
    ifx: f32,
    ify: f32,
}

impl SplatCamera {
    fn new(cam: &Camera, splat_scale: f64) -> Self {
        let flat = FlatCamera::new(cam);
        let f = flat.lens.fx.max(flat.lens.fy);
        Self {
            flat,
            lens: flat.lens.to_f32(),
            scale: (splat_scale * f * 0.5) as f32,
            reach_per_px: (f64::from(SURFEL_REACH) / f) as f32,
            ifx: (1.0 / flat.lens.fx) as f32,
            ify: (1.0 / flat.lens.fy) as f32,
        }
    }

    /// Move the camera's origin to tile centre `c` (in f64).
    fn at_tile(&mut self, c: [f64; 3]) {
        self.lens.t = self.flat.lens.at_origin(c).map(|x| x as f32);
    }

    /// `(front, u, v, depth, 1 / depth)` of a point at offset `(x, y, z)` from the tile's centre;
    /// `front` is false at or behind the camera plane or beyond the lens model's fold.
    #[inline(always)]
    fn project<const DISTORT: bool>(&self, x: f32, y: f32, z: f32) -> (bool, f32, f32, f32, f32) {
        let (u, v, qz, iz, unfolded) = self.lens.project::<DISTORT>(x, y, z);
        (qz > 1e-9 && unfolded, u, v, qz, iz)
    }

    /// Half-width in pixels of the splat of a point of `spacing` at inverse depth `iz`.
    #[inline(always)]
    fn half(&self, spacing: f32, iz: f32) -> f32 {
        fmin(fmax(self.scale * spacing * iz, 0.5), MAX_HALF)
    }

    /// The splat of a point with unit normal `n` (at `(u, v)`, depth `z`, inverse depth `iz`,
    /// half-width `half`) as an oriented surfel.
    #[inline(always)]
    fn surfel(&self, n: [f32; 3], (u, v): (f32, f32), z: f32, iz: f32, half: f32) -> InverseSurfel {
        let r = &self.lens.r;
        let n_cam = [
            r[0] * n[0] + r[1] * n[1] + r[2] * n[2],
            r[3] * n[0] + r[4] * n[1] + r[5] * n[2],
            r[6] * n[0] + r[7] * n[1] + r[8] * n[2],
        ];
        let reach = fmin(half * self.reach_per_px, 0.5);
        let xy = [(u - self.lens.cx) * self.ifx, (v - self.lens.cy) * self.ify];
        InverseSurfel::new(n_cam, xy, [self.ifx, self.ify], z, iz, reach)
    }
}

/// Per point of a tile: where the two rows of its splat start in the padded buffer (see
/// [`DepthMap::splat`]) and the inverse depth each of the four cells gets (top-left, top-right,
/// bottom-left, bottom-right; 0 = none), and whether the splat is larger than 2×2 pixels (then
/// written by [`splat_large`] instead).
#[derive(Default)]
struct Quads {
    rows: [Vec<u32>; 2],
    val: [Vec<f32>; 4],
    large: Vec<bool>,
}

impl Quads {
    fn resize(&mut self, n: usize) {
        for v in &mut self.rows {
            v.resize(n, 0);
        }
        for v in &mut self.val {
            v.resize(n, 0.0);
        }
        self.large.resize(n, false);
    }
}

/// Project the points `idx` (of the tile `cam` is moved to) and fill `out` (see [`Quads`]);
/// returns whether any splat is larger than 2×2 pixels.
fn quads(cam: &SplatCamera, pts: &SplatPoints, normals: &PointsSoA, idx: Range<usize>, out: &mut Quads) -> bool {
    out.resize(idx.len());
    quads_simd(cam, pts, normals, idx, out)
}

multiversion! {
    fn quads_simd(cam: &SplatCamera, pts: &SplatPoints, normals: &PointsSoA, idx: Range<usize>, out: &mut Quads) -> bool = quads_any;
}

#[inline(always)]
fn quads_any(cam: &SplatCamera, pts: &SplatPoints, normals: &PointsSoA, idx: Range<usize>, out: &mut Quads) -> bool {
    if cam.flat.pinhole {
        quads_body::<false>(cam, pts, normals, idx, out)
    } else {
        quads_body::<true>(cam, pts, normals, idx, out)
    }
}

/// Branch-free (so that it vectorises): every case is computed and the right one selected.
#[inline(always)]
fn quads_body<const DISTORT: bool>(cam: &SplatCamera, pts: &SplatPoints, normals: &PointsSoA, idx: Range<usize>, out: &mut Quads) -> bool {
    let n = idx.len();
    let (nx, ny, nz) = (&normals.nx[idx.clone()], &normals.ny[idx.clone()], &normals.nz[idx.clone()]);
    let (px, py, pz) = (&pts.dx[idx.clone()], &pts.dy[idx.clone()], &pts.dz[idx.clone()]);
    let sp = &pts.spacing[idx];
    let [ra, rb] = &mut out.rows;
    let (ra, rb) = (&mut ra[..n], &mut rb[..n]);
    let [v0, v1, v2, v3] = &mut out.val;
    let (v0, v1, v2, v3) = (&mut v0[..n], &mut v1[..n], &mut v2[..n], &mut v3[..n]);
    let large = &mut out.large[..n];
    let (wf, hf) = (cam.flat.width as f32, cam.flat.height as f32);
    let w = cam.flat.width as u32;
    let mut any_large = false;
    for k in 0..n {
        let (front, u, v, z, iz) = cam.project::<DISTORT>(px[k], py[k], pz[k]);
        // off-image stand-ins keep the arithmetic finite behind the camera
        let (u, v) = if front { (u, v) } else { (-1e3, -1e3) };
        let half = cam.half(sp[k], iz);
        let big = front && half >= 1.0;
        // footprint (u − h, u + h]: first pixel and whether a second one follows
        let (xa, ya) = ((u - half).floor() + 1.0, (v - half).floor() + 1.0);
        let (two_x, two_y) = ((u + half).floor() > xa, (v + half).floor() > ya);
        let single = !two_x && !two_y;
        let small = front && !big;
        let xb_ok = two_x && xa + 1.0 >= 0.0 && xa + 1.0 < wf;
        let yb_ok = two_y && ya + 1.0 >= 0.0 && ya + 1.0 < hf;
        let (xa_ok, ya_ok) = (xa >= 0.0 && xa < wf, ya >= 0.0 && ya < hf);
        let s = cam.surfel([nx[k], ny[k], nz[k]], (u, v), z, iz, half);
        let (row_a, row_b) = (s.row(ya - v), s.row(ya + 1.0 - v));
        let (dxa, dxb) = (xa - u, xa + 1.0 - u);
        v0[k] = if small && xa_ok && ya_ok { if single { iz } else { s.at(row_a, dxa) } } else { 0.0 };
        v1[k] = if small && xb_ok && ya_ok { s.at(row_a, dxb) } else { 0.0 };
        v2[k] = if small && xa_ok && yb_ok { s.at(row_b, dxa) } else { 0.0 };
        v3[k] = if small && xb_ok && yb_ok { s.at(row_b, dxb) } else { 0.0 };
        // Pixel (x, y) is cell 1 + y·w + x of the padded buffer; clamping x to [−1, w − 1] and
        // y to the image keeps both cells of a row inside it (a cell written with 0 is
        // unchanged, even where a row's pair runs into the next row).
        // SAFETY: the values are finite and within [0, w] and [0, h − 1] after the clamps.
        let (xc, yc0, yc1) = unsafe {
            (
                fmin(fmax(xa + 1.0, 0.0), wf).to_int_unchecked::<u32>(),
                fmin(fmax(ya, 0.0), hf - 1.0).to_int_unchecked::<u32>(),
                fmin(fmax(ya + 1.0, 0.0), hf - 1.0).to_int_unchecked::<u32>(),
            )
        };
        (ra[k], rb[k]) = (yc0 * w + xc, yc1 * w + xc);
        large[k] = big;
        any_large |= big;
    }
    any_large
}

/// Write a splat of half-width ≥ 1 pixel, pixel by pixel, clipped to the image.
#[inline(never)]
fn splat_large(q: &mut [f32], cam: &SplatCamera, s: &InverseSurfel, (u, v): (f32, f32), half: f32) {
    let w = cam.flat.width;
    let (wf, hf) = (w as f32, cam.flat.height as f32);
    let (x0, x1) = (fmax((u - half).floor() + 1.0, 0.0), fmin((u + half).floor(), wf - 1.0));
    let (y0, y1) = (fmax((v - half).floor() + 1.0, 0.0), fmin((v + half).floor(), hf - 1.0));
    if x0 > x1 || y0 > y1 {
        return; // off the image
    }
    let (x0, x1, y0, y1) = (x0 as usize, x1 as usize, y0 as usize, y1 as usize);
    for y in y0..=y1 {
        let row_q = s.row(y as f32 - v);
        let row = &mut q[1 + y * w + x0..=1 + y * w + x1];
        for (x, cell) in (x0..=x1).zip(row.iter_mut()) {
            *cell = keep_nearer(*cell, s.at(row_q, x as f32 - u));
        }
    }
}

impl DepthMap {
    /// Splat every point of the visible tiles (see the module documentation); `normals` holds
    /// the points' unit normals (sorted order, like `points` and `tiles`).
    pub fn splat(
        cam: &Camera,
        points: &SplatPoints,
        normals: &PointsSoA,
        tiles: &[Tile],
        visible: &[bool],
        splat_scale: f64,
    ) -> Self {
        let mut sc = SplatCamera::new(cam, splat_scale);
        let (w, h) = (sc.flat.width, sc.flat.height);
        // inverse depth; 0 = nothing splatted. Pixel (x, y) is cell 1 + y·w + x: one cell of
        // padding either side lets a splat's row of two cells start one cell off the image.
        let mut q = vec![0f32; w * h + 2];
        let mut qd = Quads::default();
        for ((tile, _), &centre) in tiles.iter().zip(visible).zip(&points.centres).filter(|((_, &v), _)| v) {
            let n = tile.end - tile.start;
            sc.at_tile(centre);
            let any_large = quads(&sc, points, normals, tile.start..tile.end, &mut qd);
            for k in 0..n {
                let [a, b] = [qd.rows[0][k] as usize, qd.rows[1][k] as usize];
                q[a] = keep_nearer(q[a], qd.val[0][k]);
                q[a + 1] = keep_nearer(q[a + 1], qd.val[1][k]);
                q[b] = keep_nearer(q[b], qd.val[2][k]);
                q[b + 1] = keep_nearer(q[b + 1], qd.val[3][k]);
            }
            if !any_large {
                continue;
            }
            for i in (tile.start..tile.end).filter(|&i| qd.large[i - tile.start]) {
                let (_, u, v, z, iz) = if sc.flat.pinhole {
                    sc.project::<false>(points.dx[i], points.dy[i], points.dz[i])
                } else {
                    sc.project::<true>(points.dx[i], points.dy[i], points.dz[i])
                };
                let half = sc.half(points.spacing[i], iz);
                let s = sc.surfel([normals.nx[i], normals.ny[i], normals.nz[i]], (u, v), z, iz, half);
                splat_large(&mut q, &sc, &s, (u, v), half);
            }
        }
        // 1 / 0 = ∞ where nothing was splatted
        let z = q[1..=w * h].iter().map(|&q| 1.0 / q).collect();
        Self { width: w, height: h, z }
    }

    /// Depth at the pixel containing (u, v); ∞ outside or where nothing was splatted.
    #[inline]
    pub fn at(&self, u: f64, v: f64) -> f32 {
        let (x, y) = (nearest_pixel(u), nearest_pixel(v));
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return f32::INFINITY;
        }
        self.z[y as usize * self.width + x as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;
    use crate::tiles::make_tiles;
    use nalgebra::{Matrix3, Vector3};

    /// A pinhole camera at the origin looking down +z (f = 100 px, 64×48, centre (31.5, 23.5)).
    fn camera() -> Camera {
        Camera::new(Intrinsics::pinhole(64, 48, 100.0), Matrix3::identity(), Vector3::zeros()).unwrap()
    }

    fn splat(points: &[[f64; 3]], normals: &[Vector3<f64>], spacing: f32, scale: f64) -> DepthMap {
        let soa = PointsSoA::new(points, normals);
        let tiles = make_tiles(points);
        let sp = SplatPoints::new(&soa, &tiles, &vec![spacing; points.len()]);
        DepthMap::splat(&camera(), &sp, &soa, &tiles, &vec![true; tiles.len()], scale)
    }

    fn covered(d: &DepthMap) -> Vec<(usize, usize)> {
        (0..d.z.len()).filter(|&i| d.z[i].is_finite()).map(|i| (i % d.width, i / d.width)).collect()
    }

    #[test]
    fn a_small_splat_covers_the_pixel_centres_of_its_footprint() {
        // At depth 10 a spacing of 0.1 m is 1 px; scale 1.5 gives h = 0.75 px. The point
        // projects to u = 31.5 + 100 · 0.073 / 10 = 32.23, v = 23.5 + 100 · (−0.021) / 10 = 23.29:
        // columns in (31.48, 32.98] = {32}, rows in (22.54, 24.04] = {23, 24}.
        let d = splat(&[[0.073, -0.021, 10.0]], &[Vector3::new(0.0, 0.0, -1.0)], 0.1, 1.5);
        assert_eq!(covered(&d), vec![(32, 23), (32, 24)]);
        // a fronto-parallel plane: the depth of the point in both pixels
        assert!((d.z[23 * 64 + 32] - 10.0).abs() < 1e-5 && (d.z[24 * 64 + 32] - 10.0).abs() < 1e-5);
        // Below half a pixel, only the pixel containing the point (at its own depth).
        let d = splat(&[[0.073, -0.021, 10.0]], &[Vector3::new(0.3, 0.0, -1.0).normalize()], 0.1, 0.5);
        assert_eq!(covered(&d), vec![(32, 23)]);
        assert!((d.z[23 * 64 + 32] - 10.0).abs() < 1e-5);
    }

    #[test]
    fn oriented_splats_follow_the_tangent_plane() {
        // The point (0, 0, 10) on the plane z = x + 10 (normal (1, 0, −1)/√2), at u = 31.5,
        // v = 23.5: each covered pixel's depth must be where its ray meets that plane,
        // z = 10 / (1 − (x − cx) / f). Scale 1.8 gives h = 0.9 px (2×2 cells), 5 gives 2.5 px
        // (columns and rows in (c − 2.5, c + 2.5]: 5×5).
        let p = [0.0, 0.0, 10.0];
        let n = Vector3::new(1.0, 0.0, -1.0).normalize();
        for (scale, want_cells) in [(1.8, 4), (5.0, 25)] {
            let d = splat(&[p], &[n], 0.1, scale);
            let cells = covered(&d);
            assert_eq!(cells.len(), want_cells, "scale {scale}: {cells:?}");
            for (x, y) in cells {
                let ray_x = (x as f64 - 31.5) / 100.0;
                let want = 10.0 / (1.0 - ray_x);
                let got = f64::from(d.z[y * 64 + x]);
                assert!((got - want).abs() < 2e-4 * want, "({x}, {y}): {got} vs {want}");
            }
        }
    }

    #[test]
    fn the_nearer_surface_wins_and_the_far_bound_limits_grazing_planes() {
        // Two points on one ray: the nearer one's depth is kept.
        let pts = [[0.0, 0.0, 20.0], [0.0, 0.0, 10.0]];
        let d = splat(&pts, &[Vector3::new(0.0, 0.0, -1.0); 2], 0.05, 2.0);
        assert!((d.at(31.5, 23.5) - 10.0).abs() < 1e-5);
        // A plane seen almost edge-on: depths stay within z · (1 ± 4 h / f).
        let n = Vector3::new(1.0, 0.0, -0.01).normalize();
        let d = splat(&[[0.0, 0.0, 10.0]], &[n], 0.3, 2.0);
        let h = 2.0 * 100.0 * 0.5 * 0.3 / 10.0; // 3 px
        let reach = 4.0 * h / 100.0;
        for z in d.z.iter().filter(|z| z.is_finite()) {
            let z = f64::from(*z);
            assert!(z >= 10.0 / (1.0 + reach) - 1e-4 && z <= 10.0 / (1.0 - reach) + 1e-4, "{z}");
        }
    }

    #[test]
    fn points_beyond_the_lens_fold_splat_nothing() {
        // k1 = −0.25 folds at x/z = 1.1547; by the polynomial x/z = 2.05 lands 5 px left of
        // the principal point. Small (2×2) and large splats of such points must stay off the
        // buffer, while a point inside the fold still splats.
        let intr = Intrinsics { k1: -0.25, ..Intrinsics::pinhole(64, 48, 50.0) };
        let cam = Camera::new(intr, Matrix3::identity(), Vector3::zeros()).unwrap();
        let (u, _) = cam.intr.to_pixel(2.05, 0.0);
        assert!((u - 26.3).abs() < 0.1, "{u}");
        let run = |pts: &[[f64; 3]], spacing: f32| {
            let normals = vec![Vector3::new(0.0, 0.0, -1.0); pts.len()];
            let soa = PointsSoA::new(pts, &normals);
            let tiles = make_tiles(pts);
            let sp = SplatPoints::new(&soa, &tiles, &vec![spacing; pts.len()]);
            DepthMap::splat(&cam, &sp, &soa, &tiles, &vec![true; tiles.len()], 2.0)
        };
        for spacing in [0.1, 2.0] {
            assert!(covered(&run(&[[20.5, 0.3, 10.0], [-20.5, -0.4, 10.0]], spacing)).is_empty(), "{spacing}");
            assert!(!covered(&run(&[[5.0, 0.3, 10.0]], spacing)).is_empty());
        }
    }

    #[test]
    fn tile_offsets_keep_far_coordinates_precise() {
        // Points 5 km from the frame origin (a UTM-sized local frame) seen from 60 m: the f32
        // splat lands in the pixel the f64 projection gives.
        let c = Vector3::new(5000.0123, -3000.0456, 260.0);
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0); // looking down
        let cam = Camera::new(Intrinsics::pinhole(640, 512, 1000.0), r, -(r * c)).unwrap();
        let pts: Vec<[f64; 3]> = (0..3000)
            .map(|i| {
                let f = f64::from(i);
                [5000.0 + (f * 0.37).sin() * 15.0, -3000.0 + (f * 0.11).cos() * 12.0, 200.0]
            })
            .collect();
        let normals = vec![Vector3::z(); pts.len()];
        let soa = PointsSoA::new(&pts, &normals);
        let tiles = make_tiles(&pts);
        let sp = SplatPoints::new(&soa, &tiles, &vec![0.001; pts.len()]);
        let d = DepthMap::splat(&cam, &sp, &soa, &tiles, &vec![true; tiles.len()], 1.0);
        for p in &pts {
            let pr = cam.project(&nalgebra::Point3::from(*p)).unwrap();
            assert!((f64::from(d.at(pr.u, pr.v)) - pr.depth).abs() < 1e-4, "{:?}", (pr.u, pr.v));
        }
    }
}
