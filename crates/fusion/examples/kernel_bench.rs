//! Timing of the z-buffer kernel without Python: `cargo run --release --example kernel_bench`.
//!
//! A ground plane of about 1 M points (4.25 cm spacing, jittered) with a box on it, seen by 50
//! 640×512 cameras on a ring 20 m out and 60 m up looking at its centre (the scene of
//! `benchmarks/bench_fusion.py`, simplified). Prints the best of five runs of the whole kernel
//! (point–image pairs per second) and of the splatting pass alone on one thread (ns per point);
//! `KERNEL_ONLY=1` skips the latter (for profiling), `RAYON_NUM_THREADS` sets the threads,
//! `KEEP_OBSERVATIONS=1` times the kernel returning every single observation
//! (`Fuser::add_frames_observed`).

use std::time::Instant;

use fusion::depthmap::{DepthMap, SplatPoints};
use fusion::projection::PointsSoA;
use fusion::tiles::{make_tiles, morton_order};
use fusion::{Camera, Frame, Fuser, FusionOptions, ImageView, Intrinsics};
use nalgebra::{Matrix3, Vector3};

fn look_at(centre: Vector3<f64>, target: Vector3<f64>) -> Matrix3<f64> {
    let z = (target - centre).normalize();
    let x = z.cross(&Vector3::z()).normalize();
    let y = z.cross(&x);
    Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()])
}

fn main() {
    let sp = 0.0425;
    let n_side = 1000;
    let mut pts = Vec::with_capacity(n_side * n_side);
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = || {
        h ^= h << 13;
        h ^= h >> 7;
        h ^= h << 17;
        (h >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for i in 0..n_side {
        for j in 0..n_side {
            let (x, y) = ((i as f64 - 500.0) * sp + 0.3 * sp * rnd(), (j as f64 - 500.0) * sp + 0.3 * sp * rnd());
            let z = if x.abs() < 4.0 && y.abs() < 3.0 { 6.0 } else { 0.0 };
            pts.push([x, y, z]);
        }
    }
    let intr = Intrinsics {
        width: 640, height: 512, fx: 1090.0, fy: 1090.0, cx: 319.5, cy: 255.5,
        k1: -0.1, k2: 0.02, p1: 0.0, p2: 0.0, k3: 0.0,
    };
    let cams: Vec<Camera> = (0..50)
        .map(|k| {
            let a = k as f64 / 50.0 * std::f64::consts::TAU;
            let c = Vector3::new(20.0 * a.cos(), 20.0 * a.sin(), 60.0);
            let r = look_at(c, Vector3::zeros());
            Camera::new(intr, r, -(r * c)).unwrap()
        })
        .collect();
    let img: Vec<f32> = (0..640 * 512).map(|i| 10.0 + (i % 640) as f32 * 0.01 + (i / 640) as f32 * 0.02).collect();
    let opts = FusionOptions { max_incidence: Some(70.0), ..Default::default() };
    let t0 = Instant::now();
    let mut fuser = Fuser::new(&pts, None, None, opts).unwrap();
    println!("{} points; setup {:.2} s", pts.len(), t0.elapsed().as_secs_f64());
    let frames: Vec<Frame> =
        cams.iter().map(|&camera| Frame { camera, image: ImageView { width: 640, height: 512, data: &img } }).collect();
    let pairs = (pts.len() * frames.len()) as f64;
    let mut best = f64::INFINITY;
    let mut observed = 0;
    let keep = std::env::var("KEEP_OBSERVATIONS").is_ok();
    for _ in 0..5 {
        let t = Instant::now();
        observed = 0;
        for batch in frames.chunks(8) {
            observed += if keep {
                let (counts, obs) = fuser.add_frames_observed(batch).unwrap();
                assert_eq!(obs.len() as u64, counts[0].iter().sum::<u64>());
                obs.len() as u64
            } else {
                fuser.add_frames(batch).unwrap()[0].iter().sum::<u64>()
            };
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let what = if keep { "kernel keeping the observations" } else { "kernel" };
    println!("{what}: best {best:.3} s → {:.3e} pairs/s ({observed} observations per run)", pairs / best);

    if std::env::var("KERNEL_ONLY").is_ok() {
        return;
    }
    let order = morton_order(&pts);
    let sorted: Vec<[f64; 3]> = order.iter().map(|&i| pts[i as usize]).collect();
    let soa = PointsSoA::new(&sorted, &vec![Vector3::z(); sorted.len()]);
    let spacing = vec![sp as f32; sorted.len()];
    let tiles = make_tiles(&sorted);
    let splat_points = SplatPoints::new(&soa, &tiles, &spacing);
    let visible = vec![true; tiles.len()];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        for c in &cams {
            std::hint::black_box(DepthMap::splat(c, &splat_points, &soa, &tiles, &visible, 2.0));
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("splat alone (one thread): best {best:.3} s → {:.1} ns per point", best / pairs * 1e9);
}
