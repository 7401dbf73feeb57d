//! Thermal fusion: every point collects the thermal values of the images that see it.
//!
//! Two methods (DESIGN.md §3 "Fusion"):
//! * [`Method::ZBuffer`]: each point is projected into each image; a depth buffer of splatted
//!   points decides occlusion; the value is sampled bilinearly.
//! * [`Method::Ray`] (the seed's): each thermal pixel's ray meets the surface the camera sees
//!   (the mesh when given, else the cloud's splatted depth buffer) at a hit point; the pixel's
//!   value goes to the point nearest to the hit, among the [`RAY_CANDIDATES`] nearest, that
//!   lies on the image and whose splat footprint ([`ray_footprint`]: the depth buffer's square
//!   of `splat_scale` spacings, uncapped) covers the pixel; none such, no observation.
//!
//! `max_distance` is, in both, the largest distance allowed between a point and the surface the
//! pixel actually sees, measured as the z-buffer test does: how far the point lies behind that
//! surface's depth buffer at the point's own pixel, along its line of sight
//! (`max(z − z_buffer, 0) · range / z`); the ray method's buffer is the cloud's splats or the
//! mesh's per-pixel depth. A point on the seen surface is at distance ≈ 0 however far it is
//! from the pixel's ray, so the kept fraction does not depend on the point spacing. `None`
//! keeps every observation. A threshold sweep
//! ([`Fuser::with_thresholds`]) keeps statistics for several such limits in one pass: each
//! observation's distance is compared with every limit, and it counts for each limit ≥ it.
//!
//! Points are held in Morton order, cut into tiles; images arrive in batches
//! ([`Fuser::add_frames`]) so that memory stays O(points + batch). The z-buffer kernel first
//! splats each frame of the batch into its depth buffer ([`crate::depthmap`], in parallel over
//! the frames), then runs tile by tile over the frames that may see the tile: a vectorised
//! projection pass ([`crate::projection`]), the depth test and bilinear sample
//! ([`crate::sampling`]) and the accumulation into the tile's column statistics
//! ([`crate::accumulate::Columns`]), each a branch-free loop compiled for AVX-512 or AVX2 where
//! the CPU has them; the next frame's pixels are prefetched while one frame is sampled.
//!
//! Optionally ([`Fuser::add_frames_observed`]) a batch also returns its single observations
//! (point, image, pixel, value, distance to the visible surface, incidence angle, range) as
//! [`Observations`], for corrections, studies and for carrying any per-pixel data of the
//! views (class probabilities) to the points with the fusion's own visibility; the plain [`Fuser::add_frames`] keeps none.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use crate::accumulate::{Columns, FusedArrays, Observations, Stats};
use crate::camera::Camera;
use crate::depthmap::{DepthMap, SplatPoints};
use crate::error::{FusionError, Result};
use crate::image::{prefetch_region, ImageView};
use crate::mesh::MeshScene;
use crate::neighbours::{spacing_and_normals, Neighbours};
use crate::projection::{project, FlatCamera, PointsSoA, Projected};
use crate::sampling::{sample_tile, SampleLimits};
use crate::tiles::{make_tiles, morton_order, Tile, TILE};

/// Largest pixel box of a tile that is prefetched before sampling (larger ones are oblique views
/// of a deep tile, where the points cover the box sparsely).
const PREFETCH_PIXELS: usize = 8192;

/// How thermal pixels reach the points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    ZBuffer,
    Ray,
}

/// Parameters of a fusion.
#[derive(Clone, Copy, Debug)]
pub struct FusionOptions {
    pub method: Method,
    /// Largest point-to-visible-surface distance in metres; `None` = no threshold.
    pub max_distance: Option<f64>,
    /// Splat size in units of the local point spacing (z-buffer and cloud ray casting).
    pub splat_scale: f64,
    /// Drop observations seen at a larger incidence angle (degrees) than this.
    pub max_incidence: Option<f64>,
    /// Drop observations farther from the camera than this (metres).
    pub max_range: Option<f64>,
    /// Neighbours used for PCA normals.
    pub normal_neighbours: usize,
}

impl Default for FusionOptions {
    fn default() -> Self {
        Self {
            method: Method::ZBuffer,
            max_distance: Some(0.3),
            splat_scale: 2.0,
            max_incidence: None,
            max_range: None,
            normal_neighbours: 12,
        }
    }
}

/// `acos(x)` in degrees for 0 ≤ x ≤ 1, by Abramowitz & Stegun 4.4.46 (|error| ≤ 2e-8 rad);
/// inlined into the vectorised projection.
#[inline(always)]
pub fn acos_deg(x: f64) -> f64 {
    const A: [f64; 8] = [
        1.570_796_305_0, -0.214_598_801_3, 0.088_978_987_4, -0.050_174_304_3,
        0.030_891_881_0, -0.017_088_125_6, 0.006_670_090_1, -0.001_262_491_1,
    ];
    let p = A.iter().rev().fold(0.0, |acc, &a| acc * x + a);
    ((1.0 - x).max(0.0).sqrt() * p).to_degrees()
}

/// How many of the points nearest to a pixel's hit the ray method considers.
pub const RAY_CANDIDATES: usize = 8;

/// Half-width in pixels of the square a point of `spacing` at camera depth `depth` takes
/// pixels from in the ray method: the depth buffer's splat (`splat_scale` spacings across,
/// at least the point's own pixel) without the cap on its size, which only bounds the cost of
/// filling the buffer.
#[inline]
pub fn ray_footprint(splat_scale: f64, cam: &Camera, spacing: f32, depth: f64) -> f64 {
    (splat_scale * cam.intr.fx.max(cam.intr.fy) * 0.5 * f64::from(spacing) / depth).max(0.5)
}

/// The mesh's depth buffer seen by `cam`: per pixel the camera-z depth at which its ray first
/// meets the mesh (∞ where it meets nothing or has no ray).
fn mesh_depth_map(mesh: &MeshScene, cam: &Camera) -> DepthMap {
    let (w, h) = (cam.intr.width as usize, cam.intr.height as usize);
    let c = cam.center();
    let rt = cam.r.transpose();
    let z = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).map(move |x| {
                let Some((nx, ny)) = cam.intr.from_pixel(x as f64, y as f64) else { return f32::INFINITY };
                let stretch = (1.0 + nx * nx + ny * ny).sqrt();
                let dir = rt * Vector3::new(nx, ny, 1.0) / stretch;
                mesh.cast(&c, &dir, f64::MAX).map_or(f32::INFINITY, |hit| (hit.toi / stretch) as f32)
            })
        })
        .collect();
    DepthMap { width: w, height: h, z }
}

/// One thermal image with the pose of the camera that took it.
#[derive(Clone, Copy)]
pub struct Frame<'a> {
    pub camera: Camera,
    pub image: ImageView<'a>,
}

/// Accumulates observations over batches of frames.
pub struct Fuser {
    opts: FusionOptions,
    /// Distance limits of the sweep (`f64::INFINITY` = no threshold), at least one.
    limits: Vec<f64>,
    order: Vec<u32>,
    /// The points in Morton order (and their normals in f32) as structure-of-arrays: the
    /// z-buffer kernel's input and the only copy of the coordinates kept.
    soa: PointsSoA,
    /// The same points in f32 relative to their tiles' centres, for the depth buffers.
    splat_points: SplatPoints,
    normals: Vec<Vector3<f64>>,
    tiles: Vec<Tile>,
    /// The KD-tree of the ray method, built on its first use.
    neighbours: OnceLock<Neighbours>,
    mesh: Option<MeshScene>,
    /// Per tile, per limit: the statistics of the tile's points.
    stats: Vec<Vec<Columns>>,
}

/// Scratch of the z-buffer sampling: per point of a tile, the distance behind the visible
/// surface (NaN = no observation) and the sampled value.
#[derive(Default)]
struct Observed {
    dist: Vec<f32>,
    value: Vec<f32>,
}

struct Obs {
    point: u32,
    /// Row-major index of the pixel.
    pixel: u32,
    value: f32,
    angle: f32,
    range: f32,
    /// How far the point lies behind the surface the camera sees, along its line of sight (m).
    dist: f64,
}

impl Fuser {
    /// Prepare a fusion over `points` (local coordinates). Normals are estimated by PCA when
    /// not given. `mesh` is used by the ray method only.
    pub fn new(
        points: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        mesh: Option<MeshScene>,
        opts: FusionOptions,
    ) -> Result<Self> {
        Self::with_thresholds(points, normals, mesh, opts, &[opts.max_distance])
    }

    /// Prepare a threshold sweep: statistics for every `max_distance` in `thresholds` at once
    /// (`opts.max_distance` is not used). Result `j` equals a separate fusion with
    /// `max_distance = thresholds[j]`. Memory: one set of statistics (48 B) per point per
    /// threshold.
    pub fn with_thresholds(
        points: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        mesh: Option<MeshScene>,
        opts: FusionOptions,
        thresholds: &[Option<f64>],
    ) -> Result<Self> {
        Self::with_context(points, normals, None, mesh, opts, thresholds)
    }

    /// [`Fuser::with_thresholds`] with each point's local spacing given (input order) instead
    /// of estimated from its neighbours: a part of a larger cloud fused with the spacing (and
    /// normals) computed over the whole cloud, so that its splats equal those of the whole
    /// cloud's fusion (thermogis.tiling: tiled, out-of-core fusion).
    pub fn with_context(
        points: &[[f64; 3]],
        normals: Option<&[[f64; 3]]>,
        spacing: Option<&[f32]>,
        mesh: Option<MeshScene>,
        opts: FusionOptions,
        thresholds: &[Option<f64>],
    ) -> Result<Self> {
        if thresholds.is_empty() {
            return Err(FusionError::InvalidInput("give at least one threshold".into()));
        }
        if points.is_empty() {
            return Err(FusionError::InvalidInput("the cloud has no points".into()));
        }
        if !points.iter().flatten().all(|v| v.is_finite()) {
            return Err(FusionError::InvalidInput("the cloud has NaN or infinite coordinates".into()));
        }
        if points.len() > u32::MAX as usize {
            return Err(FusionError::InvalidInput("more than 4 294 967 295 points".into()));
        }
        if let Some(n) = normals {
            if n.len() != points.len() {
                return Err(FusionError::InvalidInput("normals and points differ in number".into()));
            }
        }
        if let Some(s) = spacing {
            if s.len() != points.len() {
                return Err(FusionError::InvalidInput("spacing and points differ in number".into()));
            }
            if !s.iter().all(|v| v.is_finite() && *v >= 0.0) {
                return Err(FusionError::InvalidInput("spacing must be finite and ≥ 0".into()));
            }
        }
        if thresholds.iter().flatten().any(|&m| m.is_nan() || m < 0.0) {
            return Err(FusionError::InvalidInput("max_distance must be ≥ 0".into()));
        }
        let limits: Vec<f64> = thresholds.iter().map(|m| m.unwrap_or(f64::INFINITY)).collect();
        let order = morton_order(points);
        let sorted: Vec<[f64; 3]> = order.iter().map(|&i| points[i as usize]).collect();
        let (spacing, pca) = match spacing {
            Some(s) if normals.is_some() => (order.iter().map(|&i| s[i as usize]).collect(), None),
            Some(s) => {
                let (_, pca) = spacing_and_normals(&sorted, opts.normal_neighbours, true);
                (order.iter().map(|&i| s[i as usize]).collect(), pca)
            }
            None => spacing_and_normals(&sorted, opts.normal_neighbours, normals.is_none()),
        };
        let normals = match normals {
            Some(n) => order
                .iter()
                .map(|&i| {
                    let v = Vector3::from(n[i as usize]);
                    let l = v.norm();
                    if l > 0.0 && l.is_finite() { v / l } else { Vector3::z() }
                })
                .collect(),
            None => pca.unwrap_or_default(),
        };
        let tiles = make_tiles(&sorted);
        let soa = PointsSoA::new(&sorted, &normals);
        drop(sorted);
        let splat_points = SplatPoints::new(&soa, &tiles, &spacing);
        Ok(Self {
            opts,
            stats: tiles.iter().map(|t| vec![Columns::new(t.end - t.start); limits.len()]).collect(),
            limits,
            order,
            soa,
            splat_points,
            normals,
            tiles,
            neighbours: OnceLock::new(),
            mesh,
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.soa.len()
    }

    /// True when there are no points (never: construction refuses an empty cloud).
    pub fn is_empty(&self) -> bool {
        self.soa.is_empty()
    }

    /// Local point spacing per point, in input order.
    pub fn spacing(&self) -> Vec<f32> {
        self.unsort(&self.splat_points.spacing)
    }

    /// Unit normals per point (given or estimated), in input order.
    pub fn normals(&self) -> Vec<[f64; 3]> {
        let n: Vec<[f64; 3]> = self.normals.iter().map(|v| [v.x, v.y, v.z]).collect();
        self.unsort(&n)
    }

    fn unsort<T: Copy + Default>(&self, v: &[T]) -> Vec<T> {
        let mut out = vec![T::default(); v.len()];
        for (k, &i) in self.order.iter().enumerate() {
            out[i as usize] = v[k];
        }
        out
    }

    /// Number of thresholds (1 unless built by [`Fuser::with_thresholds`]).
    pub fn n_thresholds(&self) -> usize {
        self.limits.len()
    }

    /// Fuse a batch of frames; returns the number of observations each frame gave, per
    /// threshold: `counts[j][f]` for threshold `j` and frame `f`.
    pub fn add_frames(&mut self, frames: &[Frame]) -> Result<Vec<Vec<u64>>> {
        self.add_frames_kept(frames, false).map(|(counts, _)| counts)
    }

    /// [`Fuser::add_frames`], and also return the batch's single observations: every one that
    /// counted for the widest threshold (and passed the incidence and range limits), with its
    /// unthresholded distance to the visible surface so that a tighter threshold is a mask.
    /// Image indices are positions in `frames`; point indices are in input order; each record
    /// names the pixel it came from ([`Observations::pixel`]). Memory: 28 bytes per
    /// observation of the batch. The order is deterministic (z-buffer: tile by
    /// tile, frame by frame; ray: frame by frame, pixel row by row).
    pub fn add_frames_observed(&mut self, frames: &[Frame]) -> Result<(Vec<Vec<u64>>, Observations)> {
        self.add_frames_kept(frames, true)
    }

    fn add_frames_kept(&mut self, frames: &[Frame], keep: bool) -> Result<(Vec<Vec<u64>>, Observations)> {
        for f in frames {
            let (w, h) = (f.camera.intr.width as usize, f.camera.intr.height as usize);
            if f.image.width != w || f.image.height != h || f.image.data.len() != w * h {
                return Err(FusionError::InvalidInput(format!(
                    "an image is {}×{} but its sensor is {}×{}",
                    f.image.width, f.image.height, w, h
                )));
            }
        }
        let (flat, kept) = match self.opts.method {
            // one copy of the kernel without the records, one with them
            Method::ZBuffer if keep => self.add_zbuffer::<true>(frames),
            Method::ZBuffer => self.add_zbuffer::<false>(frames),
            Method::Ray => self.add_ray(frames, keep),
        };
        // flat is frame-major: flat[f · k + j]
        let k = self.limits.len();
        Ok(((0..k).map(|j| (0..frames.len()).map(|f| flat[f * k + j]).collect()).collect(), kept))
    }

    /// The largest limit: observations beyond it count for no threshold.
    fn widest(&self) -> f64 {
        self.limits.iter().copied().fold(0.0, f64::max)
    }

    fn visibility(&self, frames: &[Frame]) -> Vec<Vec<bool>> {
        frames
            .par_iter()
            .map(|f| {
                let margin = 0.25 * f64::from(f.camera.intr.width.max(f.camera.intr.height));
                self.tiles.iter().map(|t| t.may_be_seen(&f.camera, margin)).collect()
            })
            .collect()
    }

    fn depth_maps(&self, frames: &[Frame], vis: &[Vec<bool>]) -> Vec<DepthMap> {
        frames
            .par_iter()
            .zip(vis)
            .map(|(f, v)| {
                DepthMap::splat(&f.camera, &self.splat_points, &self.soa, &self.tiles, v, self.opts.splat_scale)
            })
            .collect()
    }

    /// Viewing geometry of point `i` from camera centre `c`: (incidence angle °, range m), or
    /// `None` when a filter rejects it.
    #[inline]
    fn geometry(&self, i: usize, c: &Point3<f64>) -> Option<(f32, f32)> {
        let ray = c - Point3::from(self.soa.point(i));
        let range = ray.norm();
        let cos = (self.normals[i].dot(&ray) / range).abs().min(1.0);
        let angle = acos_deg(cos);
        if self.opts.max_incidence.is_some_and(|m| angle > m) || self.opts.max_range.is_some_and(|m| range > m) {
            return None;
        }
        Some((angle as f32, range as f32))
    }

    fn add_zbuffer<const KEEP: bool>(&mut self, frames: &[Frame]) -> (Vec<u64>, Observations) {
        let vis = self.visibility(frames);
        let depth = self.depth_maps(frames, &vis);
        let nl = self.limits.len();
        let counts: Vec<AtomicU64> = (0..frames.len() * nl).map(|_| AtomicU64::new(0)).collect();
        let mut stats = std::mem::take(&mut self.stats);
        let limits = SampleLimits::new(
            self.widest(),
            self.opts.max_incidence.unwrap_or(f64::INFINITY),
            self.opts.max_range.unwrap_or(f64::INFINITY),
        );
        let widest = self.widest();
        let tile_pass = |(ti, (st, tile)): (usize, (&mut Vec<Columns>, &Tile))| -> Observations {
            let seen: Vec<usize> = (0..frames.len()).filter(|&fi| vis[fi][ti]).collect();
            // Project (and prefetch the pixels of) the next frame while sampling this one.
            let (mut cur, mut next) = (Projected::default(), Projected::default());
            let mut obs = Observed::default();
            let mut records = Observations::default();
            let order = &self.order[tile.start..tile.end];
            if let Some(&first) = seen.first() {
                self.prepare(tile, &frames[first], &depth[first], &mut cur);
            }
            for (s, &fi) in seen.iter().enumerate() {
                if let Some(&after) = seen.get(s + 1) {
                    self.prepare(tile, &frames[after], &depth[after], &mut next);
                }
                sample_tile(&frames[fi].image, &depth[fi].z, &cur, limits, &mut obs.dist, &mut obs.value);
                for (j, (cols, &limit)) in st.iter_mut().zip(&self.limits).enumerate() {
                    let added = cols.add_within(limit, &obs.dist, &obs.value, &cur.angle, &cur.range);
                    counts[fi * nl + j].fetch_add(added, Ordering::Relaxed);
                }
                if KEEP {
                    records.extend_within(widest, fi as u32, order, &obs.dist, &obs.value, &cur.angle, &cur.range, &cur.pix);
                }
                std::mem::swap(&mut cur, &mut next);
            }
            records
        };
        let tiles = stats.par_iter_mut().zip(self.tiles.par_iter()).enumerate();
        let kept: Vec<Observations> = if KEEP {
            tiles.map(tile_pass).collect()
        } else {
            tiles.for_each(|t| {
                tile_pass(t);
            });
            Vec::new()
        };
        self.stats = stats;
        (counts.into_iter().map(AtomicU64::into_inner).collect(), concat(kept))
    }

    /// Project a tile into frame `f` and prefetch the depth and image pixels it falls on.
    fn prepare(&self, tile: &Tile, f: &Frame, depth: &DepthMap, pr: &mut Projected) {
        project(&FlatCamera::new(&f.camera), &self.soa, tile.start..tile.end, pr, true);
        if let Some(b) = pr.pixel_box(f.image.width, f.image.height, PREFETCH_PIXELS) {
            prefetch_region(&depth.z, depth.width, b);
            prefetch_region(f.image.data, f.image.width, b);
        }
    }

    /// The KD-tree over the (sorted) points, built on the first call.
    fn neighbours(&self) -> &Neighbours {
        self.neighbours.get_or_init(|| {
            let points: Vec<[f64; 3]> = (0..self.soa.len()).map(|i| self.soa.point(i)).collect();
            Neighbours::new(&points)
        })
    }

    fn add_ray(&mut self, frames: &[Frame], keep: bool) -> (Vec<u64>, Observations) {
        // built here, before the frames' threads need it
        self.neighbours();
        let depth = if self.mesh.is_none() {
            let vis = self.visibility(frames);
            Some(self.depth_maps(frames, &vis))
        } else {
            None
        };
        let obs: Vec<Vec<Obs>> = frames
            .par_iter()
            .enumerate()
            .map(|(fi, f)| self.ray_frame(f, depth.as_ref().map(|d| &d[fi])))
            .collect();
        let nl = self.limits.len();
        let mut counts = vec![0u64; frames.len() * nl];
        let mut kept = Observations::default();
        for (fi, frame_obs) in obs.iter().enumerate() {
            let n = &mut counts[fi * nl..(fi + 1) * nl];
            for o in frame_obs {
                if keep {
                    let p = self.order[o.point as usize];
                    kept.push(p, fi as u32, o.value, o.dist as f32, o.angle, o.range, o.pixel);
                }
                let (t, k) = (o.point as usize / TILE, o.point as usize % TILE);
                for ((cols, &limit), c) in self.stats[t].iter_mut().zip(&self.limits).zip(n.iter_mut()) {
                    if o.dist <= limit {
                        cols.push(k, o.value, o.angle, o.range);
                        *c += 1;
                    }
                }
            }
        }
        (counts, kept)
    }

    /// The observations of one frame by the ray method (see the module documentation):
    /// every pixel's ray meets the seen surface — the cloud's splats (`depth`) or the mesh —
    /// and the pixel goes to [`Fuser::pixel_point`].
    fn ray_frame(&self, f: &Frame, depth: Option<&DepthMap>) -> Vec<Obs> {
        let cam = &f.camera;
        let c = cam.center();
        let rt = cam.r.transpose();
        let (w, h) = (f.image.width, f.image.height);
        let mesh_depth;
        let seen = match (&self.mesh, depth) {
            (Some(mesh), _) => {
                mesh_depth = mesh_depth_map(mesh, cam);
                &mesh_depth
            }
            (None, Some(d)) => d,
            (None, None) => return Vec::new(),
        };
        let widest = self.widest();
        (0..h)
            .into_par_iter()
            .flat_map_iter(|y| {
                let mut row = Vec::new();
                for x in 0..w {
                    let value = f.image.at(x, y);
                    let z = seen.z[y * w + x];
                    if !value.is_finite() || !z.is_finite() {
                        continue;
                    }
                    let Some((nx, ny)) = cam.intr.from_pixel(x as f64, y as f64) else { continue };
                    // the ray (its direction scaled to unit camera depth) meets the surface at depth z
                    let dir = rt * Vector3::new(nx, ny, 1.0);
                    let hit = c + dir * f64::from(z);
                    let Some((i, dist)) = self.pixel_point(cam, &hit, (x, y), seen) else { continue };
                    if dist > widest {
                        continue;
                    }
                    let Some((angle, range)) = self.geometry(i as usize, &c) else { continue };
                    row.push(Obs { point: i, pixel: (y * w + x) as u32, value, angle, range, dist });
                }
                row
            })
            .collect()
    }

    /// The point pixel `(x, y)` goes to, its ray meeting the seen surface (`seen`) at `hit`:
    /// the nearest to `hit` of the [`RAY_CANDIDATES`] nearest points that lies on the image
    /// and whose splat footprint covers the pixel; with how far it lies behind the seen surface
    /// along its own line of sight (as the z-buffer method measures it).
    fn pixel_point(&self, cam: &Camera, hit: &Point3<f64>, (x, y): (usize, usize), seen: &DepthMap) -> Option<(u32, f64)> {
        let q = [hit.x, hit.y, hit.z];
        let neighbours = self.neighbours();
        let (first, _) = neighbours.nearest(&q);
        let covering = |i: u32| {
            let p = Point3::from(self.soa.point(i as usize));
            let pr = cam.project(&p).filter(|pr| cam.intr.contains(pr.u, pr.v))?;
            let half = ray_footprint(self.opts.splat_scale, cam, self.splat_points.spacing[i as usize], pr.depth);
            let (px, py) = (x as f64, y as f64);
            let covers = pr.u - half < px && px <= pr.u + half && pr.v - half < py && py <= pr.v + half;
            covers.then(|| {
                let behind = (pr.depth - f64::from(seen.at(pr.u, pr.v))).max(0.0);
                (i, behind * (p - cam.center()).norm() / pr.depth)
            })
        };
        if first == u32::MAX {
            return None;
        }
        covering(first).or_else(|| {
            neighbours.knn(&q, RAY_CANDIDATES).into_iter().skip(1).find_map(|(i, _)| covering(i))
        })
    }
    /// The per-point statistics of the first threshold, in input order.
    pub fn result(&self) -> FusedArrays {
        self.result_at(0)
    }

    /// The per-point statistics of threshold `j` (panics when `j ≥ n_thresholds()`), in input
    /// order.
    pub fn result_at(&self, j: usize) -> FusedArrays {
        let nl = self.limits.len();
        assert!(j < nl, "threshold {j} of {nl}");
        let mut stats = vec![Stats::default(); self.order.len()];
        for (s, &i) in self.order.iter().enumerate() {
            stats[i as usize] = self.stats[s / TILE][j].get(s % TILE);
        }
        FusedArrays::from_stats(stats.iter())
    }
}

/// The observations of several runs, one after the other.
fn concat(parts: Vec<Observations>) -> Observations {
    let mut out = Observations::default();
    let n: usize = parts.iter().map(Observations::len).sum();
    if n == 0 {
        return out;
    }
    for v in [&mut out.point, &mut out.image, &mut out.pixel] {
        v.reserve_exact(n);
    }
    for v in [&mut out.value, &mut out.gap, &mut out.angle, &mut out.range] {
        v.reserve_exact(n);
    }
    for mut p in parts {
        out.append(&mut p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Intrinsics;
    use nalgebra::{Matrix3, Vector3};

    /// A camera at height `h` above (x0, y0) looking straight down (x_cam = x, y_cam = −y).
    fn nadir(x0: f64, y0: f64, h: f64) -> Camera {
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        let c = Vector3::new(x0, y0, h);
        Camera::new(Intrinsics::pinhole(64, 48, 60.0), r, -(r * c)).unwrap()
    }

    fn plane(n: usize, s: f64) -> Vec<[f64; 3]> {
        (0..n * n).map(|i| [(i % n) as f64 * s - 2.0, (i / n) as f64 * s - 2.0, 0.0]).collect()
    }

    #[test]
    fn a_uniform_image_gives_its_value_with_zero_spread() {
        let pts = plane(41, 0.1);
        for method in [Method::ZBuffer, Method::Ray] {
            let opts = FusionOptions { method, ..Default::default() };
            let mut fu = Fuser::new(&pts, None, None, opts).unwrap();
            let data = vec![12.5f32; 64 * 48];
            let frames: Vec<Frame> = [(0.0, 0.0), (0.3, -0.2)]
                .iter()
                .map(|&(x, y)| Frame { camera: nadir(x, y, 10.0), image: ImageView { width: 64, height: 48, data: &data } })
                .collect();
            let counts = fu.add_frames(&frames).unwrap();
            assert!(counts[0].iter().all(|&c| c > 0));
            let r = fu.result();
            let seen: Vec<usize> = (0..pts.len()).filter(|&i| r.count[i] > 0).collect();
            assert!(seen.len() > 500, "{method:?}: {} points seen", seen.len());
            for &i in &seen {
                assert_eq!(r.mean[i], 12.5);
                assert_eq!(r.sd[i], 0.0);
            }
        }
    }

    #[test]
    fn the_image_gradient_reaches_the_points_under_each_pixel() {
        // Image value = 100 + u; the point under pixel column u must get ≈ that value.
        let pts = plane(41, 0.1);
        let mut fu = Fuser::new(&pts, None, None, FusionOptions::default()).unwrap();
        let data: Vec<f32> = (0..64 * 48).map(|i| 100.0 + (i % 64) as f32).collect();
        let cam = nadir(0.0, 0.0, 10.0);
        fu.add_frames(&[Frame { camera: cam, image: ImageView { width: 64, height: 48, data: &data } }]).unwrap();
        let r = fu.result();
        for (i, p) in pts.iter().enumerate() {
            if r.count[i] == 0 {
                continue;
            }
            let u = cam.project(&Point3::from(*p)).unwrap().u;
            assert!((f64::from(r.mean[i]) - (100.0 + u.clamp(0.0, 63.0))).abs() < 1e-4);
            // Horizontal plane seen from (0, 0, 10): range = |c − p|, incidence = acos(10 / range).
            let range = (p[0] * p[0] + p[1] * p[1] + 100.0).sqrt();
            assert!((f64::from(r.range[i]) - range).abs() < 1e-4);
            assert!((f64::from(r.angle[i]) - (10.0 / range).acos().to_degrees()).abs() < 1e-3);
        }
    }

    /// A step (a 1 m high plateau over half the plane) seen by oblique cameras: occlusion gives
    /// observations at many distances behind the visible surface.
    fn step_scene() -> (Vec<[f64; 3]>, Vec<Camera>, Vec<Vec<f32>>) {
        let mut pts = plane(41, 0.1);
        for p in pts.iter_mut().filter(|p| p[0] > 0.0) {
            p[2] = 1.0;
        }
        let cams: Vec<Camera> = [(-3.0, 0.5), (3.0, -0.5), (0.2, 2.5)]
            .iter()
            .map(|&(x, y)| {
                let c = Vector3::new(x, y, 6.0);
                // look at the origin
                let z = (-c).normalize();
                let xa = Vector3::z().cross(&z).normalize();
                let ya = z.cross(&xa);
                let r = Matrix3::from_rows(&[xa.transpose(), ya.transpose(), z.transpose()]);
                Camera::new(Intrinsics::pinhole(64, 48, 50.0), r, -(r * c)).unwrap()
            })
            .collect();
        let images = (0..3)
            .map(|k| (0..64 * 48).map(|i| (i % 64) as f32 * 0.1 + (i / 64) as f32 * 0.05 + k as f32).collect())
            .collect();
        (pts, cams, images)
    }

    #[test]
    fn a_threshold_sweep_equals_separate_fusions() {
        let (pts, cams, images) = step_scene();
        let thresholds = [Some(0.05), Some(0.3), None, Some(0.0), Some(1.0)];
        let frames: Vec<Frame> = cams
            .iter()
            .zip(&images)
            .map(|(c, d)| Frame { camera: *c, image: ImageView { width: 64, height: 48, data: d } })
            .collect();
        for method in [Method::ZBuffer, Method::Ray] {
            let opts = FusionOptions { method, ..Default::default() };
            let mut sweep = Fuser::with_thresholds(&pts, None, None, opts, &thresholds).unwrap();
            assert_eq!(sweep.n_thresholds(), 5);
            let sweep_counts = sweep.add_frames(&frames[..2]).unwrap();
            let more = sweep.add_frames(&frames[2..]).unwrap();
            let mut totals = Vec::new();
            for (j, &t) in thresholds.iter().enumerate() {
                let one = FusionOptions { max_distance: t, ..opts };
                let mut fu = Fuser::new(&pts, None, None, one).unwrap();
                let c = fu.add_frames(&frames[..2]).unwrap();
                let c2 = fu.add_frames(&frames[2..]).unwrap();
                assert_eq!((&c[0], &c2[0]), (&sweep_counts[j], &more[j]), "{method:?} {t:?}");
                let (a, b) = (sweep.result_at(j), fu.result());
                assert_eq!(a.count, b.count);
                for (x, y) in [(&a.mean, &b.mean), (&a.sd, &b.sd), (&a.min, &b.min), (&a.max, &b.max),
                               (&a.angle, &b.angle), (&a.range, &b.range)] {
                    let bits = |v: &Vec<f32>| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(x), bits(y), "{method:?} {t:?}");
                }
                totals.push(a.count.iter().map(|&c| u64::from(c)).sum::<u64>());
            }
            // Tighter limits keep fewer observations, and the sweep does cut some.
            assert!(totals[3] <= totals[0] && totals[0] <= totals[1] && totals[1] <= totals[4]);
            assert!(totals[4] <= totals[2] && totals[3] < totals[2], "{method:?} {totals:?}");
        }
    }

    #[test]
    fn kept_observations_are_the_ones_the_statistics_count() {
        // Per method: the records of a sweep fuser, masked by their gap, give each threshold's
        // counts, means, min and max; they carry input-order point and in-batch image indices.
        let (mut pts, cams, images) = step_scene();
        pts.reverse(); // input order ≠ Morton order
        let frames: Vec<Frame> = cams
            .iter()
            .zip(&images)
            .map(|(c, d)| Frame { camera: *c, image: ImageView { width: 64, height: 48, data: d } })
            .collect();
        for method in [Method::ZBuffer, Method::Ray] {
            let opts = FusionOptions { method, max_incidence: Some(70.0), ..Default::default() };
            let thresholds = [Some(0.05), None];
            let mut fu = Fuser::with_thresholds(&pts, None, None, opts, &thresholds).unwrap();
            let (c1, mut obs) = fu.add_frames_observed(&frames[..2]).unwrap();
            let (c2, mut more) = fu.add_frames_observed(&frames[2..]).unwrap();
            assert!(more.image.iter().all(|&i| i == 0), "{method:?}: in-batch image index");
            more.image.iter_mut().for_each(|i| *i += 2);
            obs.append(&mut more);
            assert!(obs.angle.iter().all(|&a| (0.0..=70.0).contains(&a)));
            for (j, t) in thresholds.iter().enumerate() {
                let lim = t.unwrap_or(f64::INFINITY);
                let mut per_image = [0u64; 3];
                let mut stats = vec![Stats::default(); pts.len()];
                for k in 0..obs.len() {
                    if f64::from(obs.gap[k]) <= lim {
                        per_image[obs.image[k] as usize] += 1;
                        stats[obs.point[k] as usize].push(obs.value[k], obs.angle[k], obs.range[k]);
                    }
                }
                assert_eq!(per_image.to_vec(), [&c1[j][..], &c2[j][..]].concat(), "{method:?} {t:?}");
                let r = fu.result_at(j);
                let mine = FusedArrays::from_stats(stats.iter());
                assert_eq!(mine.count, r.count, "{method:?} {t:?}");
                for i in (0..pts.len()).filter(|&i| r.count[i] > 0) {
                    assert!((mine.mean[i] - r.mean[i]).abs() < 1e-4, "{method:?} {t:?} {i}");
                    assert_eq!((mine.min[i], mine.max[i]), (r.min[i], r.max[i]));
                    assert!((mine.range[i] - r.range[i]).abs() < 1e-3);
                }
            }
            // The tighter threshold is a real cut, and each record's range is its point's.
            assert!(obs.gap.iter().any(|&g| g > 0.05), "{method:?}");
            for k in (0..obs.len()).step_by(53) {
                let c = cams[obs.image[k] as usize].center();
                let d = (c - Point3::from(pts[obs.point[k] as usize])).norm();
                assert!((f64::from(obs.range[k]) - d).abs() < 1e-4, "{method:?}");
            }
        }
    }

    #[test]
    fn records_name_the_pixel_they_came_from() {
        // An image whose value is its own pixel index (exact in f32): the ray method's record
        // carries the value of its pixel; the z-buffer's pixel is the one containing the point's
        // projection. Both for a distorted lens too.
        let (pts, cams, _) = step_scene();
        let index: Vec<f32> = (0..64 * 48).map(|i| i as f32).collect();
        let lens = Intrinsics { k1: -0.1, p2: 4e-4, ..cams[1].intr };
        let cams = [cams[0], Camera::new(lens, cams[1].r, cams[1].t).unwrap()];
        let frames: Vec<Frame> = cams
            .iter()
            .map(|c| Frame { camera: *c, image: ImageView { width: 64, height: 48, data: &index } })
            .collect();
        for method in [Method::ZBuffer, Method::Ray] {
            let opts = FusionOptions { method, ..Default::default() };
            let mut fu = Fuser::new(&pts, None, None, opts).unwrap();
            let (_, obs) = fu.add_frames_observed(&frames).unwrap();
            assert!(obs.len() > 1000 && obs.pixel.len() == obs.len(), "{method:?}");
            for k in 0..obs.len() {
                let pix = obs.pixel[k];
                assert!(pix < 64 * 48);
                if method == Method::Ray {
                    assert_eq!(obs.value[k], pix as f32);
                } else {
                    let cam = &cams[obs.image[k] as usize];
                    let pr = cam.project(&Point3::from(pts[obs.point[k] as usize])).unwrap();
                    let (x, y) = (crate::image::nearest_pixel(pr.u), crate::image::nearest_pixel(pr.v));
                    assert_eq!(i64::from(pix), y * 64 + x, "{k}");
                }
            }
        }
    }

    #[test]
    fn max_distance_keeps_the_visible_points_of_a_sparse_cloud() {
        // A 1 m grid on the ground seen obliquely (about 45°) from 11 m: every pixel sees the
        // ground, and the point it goes to lies on it, however far from the pixel's ray. So a
        // 0.3 m threshold keeps (nearly) every observation in both methods, with and without a
        // mesh; the ray method used to measure the 3-D distance from the hit to the nearest
        // point, which is up to 0.7 m here.
        let pts: Vec<[f64; 3]> = (0..41 * 41).map(|i| [f64::from(i % 41) - 20.0, f64::from(i / 41) - 20.0, 0.0]).collect();
        let c = Vector3::new(0.0, -8.0, 8.0);
        let z = (-c).normalize();
        let xa = Vector3::z().cross(&z).normalize();
        let r = Matrix3::from_rows(&[xa.transpose(), z.cross(&xa).transpose(), z.transpose()]);
        let cam = Camera::new(Intrinsics::pinhole(64, 48, 50.0), r, -(r * c)).unwrap();
        let data: Vec<f32> = (0..64 * 48).map(|i| (i % 64) as f32).collect();
        let frames = [Frame { camera: cam, image: ImageView { width: 64, height: 48, data: &data } }];
        let ground = || {
            let v = vec![[-30.0, -30.0, 0.0], [30.0, -30.0, 0.0], [30.0, 30.0, 0.0], [-30.0, 30.0, 0.0]];
            MeshScene::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
        };
        for (method, mesh) in [(Method::ZBuffer, None), (Method::Ray, None), (Method::Ray, Some(ground()))] {
            let with_mesh = mesh.is_some();
            let opts = FusionOptions { method, ..Default::default() };
            let mut fu = Fuser::with_thresholds(&pts, None, mesh, opts, &[Some(0.3), None]).unwrap();
            let counts = fu.add_frames(&frames).unwrap();
            let (kept, all) = (counts[0][0], counts[1][0]);
            eprintln!("{method:?} mesh {with_mesh}: {kept} of {all} observations within 0.3 m");
            let want = if method == Method::ZBuffer { 60 } else { 64 * 48 / 2 };
            assert!(all > want && kept as f64 >= 0.99 * all as f64, "{method:?} {with_mesh}: {kept} of {all}");
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        // Small, 2×2 and large splats (scales 0.8, 2, 6), lens distortion (a fourth camera
        // 1.2 m over the plane with a strong barrel lens, whose fold the plane crosses),
        // no-data pixels and an incidence limit: the AVX-512, AVX2 and baseline copies of the
        // kernels must agree bit for bit. Levels this CPU lacks cannot run; the test says which.
        let (pts, cams, mut images) = step_scene();
        for (k, img) in images.iter_mut().enumerate() {
            for i in (k * 7..img.len()).step_by(97) {
                img[i] = f32::NAN;
            }
        }
        let mut cams: Vec<Camera> = cams
            .iter()
            .map(|c| Camera::new(Intrinsics { k1: -0.12, k2: 0.03, p1: 1e-3, p2: -5e-4, ..c.intr }, c.r, c.t).unwrap())
            .collect();
        let low = nadir(-1.0, 0.2, 1.2);
        cams.push(Camera::new(Intrinsics { k1: -0.25, p1: 2e-4, ..low.intr }, low.r, low.t).unwrap());
        images.push((0..64 * 48).map(|i| (i % 64) as f32 * 0.07 - (i / 64) as f32 * 0.03).collect());
        let beyond = pts.iter().filter(|p| {
            let q = cams[3].r * Vector3::from(**p) + cams[3].t;
            q.z > 0.0 && (q.x * q.x + q.y * q.y) / (q.z * q.z) >= cams[3].fold_r2()
        });
        assert!(beyond.count() > 100);
        let frames: Vec<Frame> = cams
            .iter()
            .zip(&images)
            .map(|(c, d)| Frame { camera: *c, image: ImageView { width: 64, height: 48, data: d } })
            .collect();
        let run = |method, splat_scale, level| {
            crate::simd::limit(Some(level));
            let opts = FusionOptions { method, splat_scale, max_incidence: Some(60.0), ..Default::default() };
            let mut fu = Fuser::new(&pts, None, None, opts).unwrap();
            fu.add_frames(&frames).unwrap();
            crate::simd::limit(None);
            let r = fu.result();
            let bits = |v: &Vec<f32>| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            (r.count.clone(), [&r.mean, &r.sd, &r.min, &r.max, &r.angle, &r.range].map(bits))
        };
        use crate::simd::Level;
        let best = crate::simd::detected();
        let (ran, missing): (Vec<Level>, Vec<Level>) =
            [Level::Avx2, Level::Avx512].into_iter().partition(|&l| l <= best);
        eprintln!("instruction sets compared with the baseline: {ran:?}; not on this CPU, not run: {missing:?}");
        for method in [Method::ZBuffer, Method::Ray] {
            for scale in [0.8, 2.0, 6.0] {
                let base = run(method, scale, Level::Baseline);
                assert!(base.0.iter().filter(|&&c| c > 0).count() > 1000, "{method:?} {scale}");
                for &level in &ran {
                    assert!(run(method, scale, level) == base, "{method:?} {scale} {level:?}");
                }
            }
        }
    }

    #[test]
    fn fast_acos_is_accurate() {
        for i in 0..=1000 {
            let x = f64::from(i) / 1000.0;
            assert!((acos_deg(x) - x.acos().to_degrees()).abs() < 2e-6, "{x}");
        }
    }

    #[test]
    fn given_spacing_and_normals_reproduce_the_estimated_ones() {
        let pts = plane(41, 0.1);
        let data: Vec<f32> = (0..64 * 48).map(|i| (i % 64) as f32 * 0.1).collect();
        let frame = Frame { camera: nadir(0.2, 0.1, 10.0), image: ImageView { width: 64, height: 48, data: &data } };
        let opts = FusionOptions::default();
        let mut own = Fuser::new(&pts, None, None, opts).unwrap();
        let (spacing, normals) = (own.spacing(), own.normals());
        let mut given =
            Fuser::with_context(&pts, Some(&normals), Some(&spacing), None, opts, &[opts.max_distance]).unwrap();
        assert_eq!(given.spacing(), spacing);
        own.add_frames(&[frame]).unwrap();
        given.add_frames(&[frame]).unwrap();
        let (a, b) = (own.result(), given.result());
        assert!(a.count.iter().sum::<u32>() > 500);
        assert_eq!(a.count, b.count);
        assert!(a.mean.iter().zip(&b.mean).all(|(x, y)| x == y || (x.is_nan() && y.is_nan())));
        assert!(Fuser::with_context(&pts, None, Some(&spacing[1..]), None, opts, &[None]).is_err());
    }

    #[test]
    fn refuses_bad_input() {
        assert!(Fuser::new(&[], None, None, FusionOptions::default()).is_err());
        assert!(Fuser::new(&[[f64::NAN, 0.0, 0.0]], None, None, FusionOptions::default()).is_err());
        let mut fu = Fuser::new(&plane(5, 0.1), None, None, FusionOptions::default()).unwrap();
        let data = vec![0.0f32; 10];
        let bad = Frame { camera: nadir(0.0, 0.0, 10.0), image: ImageView { width: 5, height: 2, data: &data } };
        assert!(fu.add_frames(&[bad]).is_err());
    }
}
