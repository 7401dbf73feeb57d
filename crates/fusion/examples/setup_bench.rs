//! Timing of the fusion's set-up without Python:
//! `cargo run --release --example setup_bench -- POINTS.f64 [repeats] [copies]`.
//!
//! `POINTS.f64` holds the points as raw little-endian f64 triples (NumPy's
//! `xyz.astype('<f8').tofile(path)`). Prints, best of the repeats, the time of each set-up stage
//! of [`Fuser::new`] (Morton order, the uniform grid's spacing and PCA normals, tiles and splat
//! points) and of the whole constructor, in seconds and million points per second; the same
//! spacing and normals by the KD-tree route (tree build included) and the spacing from a naive
//! k-NN (one unbounded search per point, a new list each) in the same run, each checked bitwise
//! equal, with the grid's ratio to both; and the spacing from `kiddo`'s immutable KD-tree
//! (`nearest_n`, its build included), with how many points' spacing differs; classify's local
//! shape features (k = 16) by the grid and by the KD-tree, checked bitwise equal (the
//! neighbours' ids too). `copies` > 1 tiles the cloud side by side along x that many times (a
//! district of campuses).

use std::num::NonZero;
use std::time::Instant;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use rayon::prelude::*;

use fusion::depthmap::SplatPoints;
use fusion::features::{local_features, local_features_kd};
use fusion::grid::Grid;
use fusion::neighbours::{spacing_and_normals, spacing_and_normals_kd, Neighbours, DUPLICATE};
use fusion::projection::PointsSoA;
use fusion::tiles::{make_tiles, morton_order};
use fusion::{Fuser, FusionOptions};

/// CPU seconds of this process so far (all threads; Linux `/proc/self/stat`, 100 ticks/s).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit_once(')').map_or("", |(_, r)| r).split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Best wall time of the repeats, the CPU time of that run, and the last result.
fn best<T>(repeats: usize, mut f: impl FnMut() -> T) -> ((f64, f64), T) {
    let mut out = None;
    let mut t_best = (f64::INFINITY, 0.0);
    for _ in 0..repeats {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let v = f();
        let t = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        if t.0 < t_best.0 {
            t_best = t;
        }
        out = Some(v);
    }
    (t_best, out.expect("at least one repeat"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: setup_bench POINTS.f64 [repeats]");
    let repeats: usize = args.get(2).map_or(3, |s| s.parse().expect("repeats: a whole number"));
    let copies: usize = args.get(3).map_or(1, |s| s.parse().expect("copies: a whole number"));
    let bytes = std::fs::read(path).expect("readable points file");
    let one: Vec<[f64; 3]> = bytes
        .chunks_exact(24)
        .map(|c| {
            let v = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"));
            [v(0), v(1), v(2)]
        })
        .collect();
    let (x0, x1) = one.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    let pts: Vec<[f64; 3]> = (0..copies)
        .flat_map(|c| one.iter().map(move |p| [p[0] + c as f64 * (x1 - x0 + 10.0), p[1], p[2]]))
        .collect();
    let n = pts.len() as f64;
    let show = |name: &str, (t, cpu): (f64, f64)| {
        println!("{name:<28} {t:7.3} s  {:7.2} M points/s  ({cpu:6.2} CPU-s, {:6.2} M points/CPU-s)",
                 n / t / 1e6, n / cpu.max(0.01) / 1e6);
    };
    println!("{} points, {} threads", pts.len(), rayon::current_num_threads());
    let (t, order) = best(repeats, || morton_order(&pts));
    show("morton order", t);
    let sorted: Vec<[f64; 3]> = order.iter().map(|&i| pts[i as usize]).collect();
    let (t_tree, nb) = best(repeats, || Neighbours::new(&sorted));
    show("kd-tree", t_tree);
    let (t_kd, spacing_kd) = best(repeats, || spacing_and_normals_kd(&sorted, &nb, 12, false).0);
    show("spacing, KD route (k-NN)", t_kd);
    // The naive baseline, same run: one unbounded search per point (input order, a new list
    // per query, ids looked up), the same spacing from it.
    let (t_naive, naive) = best(repeats, || {
        sorted
            .par_iter()
            .map(|q| {
                let near: Vec<f64> = nb.knn(q, 12).into_iter().map(|(_, d)| d).filter(|&d| d > DUPLICATE).take(4).collect();
                if near.is_empty() { 0.0 } else { (near.iter().sum::<f64>() / near.len() as f64) as f32 }
            })
            .collect::<Vec<f32>>()
    });
    show("spacing, naive k-NN", t_naive);
    assert_eq!(naive, spacing_kd, "the naive baseline's spacing differs");
    let (t, grid) = best(repeats, || Grid::new(&sorted, 12));
    let (dims, h) = grid.shape();
    show(&format!("grid ({}×{}×{}, {:.2}×{:.2} m)", dims[0], dims[1], dims[2], h[0], h[2]), t);
    let (t_grid, spacing_grid) = best(repeats, || spacing_and_normals(&sorted, 12, false).0);
    show("spacing, grid route", t_grid);
    assert_eq!(spacing_grid, spacing_kd, "the grid's spacing differs");
    let ratio = |name: &str, (a, b): (f64, f64)| {
        println!("{name:<28} {:7.2}× wall, {:5.2}× CPU (bitwise equal)", a / t_grid.0, b / t_grid.1.max(0.01));
    };
    ratio("  KD route (+ tree) / grid", (t_kd.0 + t_tree.0, t_kd.1 + t_tree.1));
    ratio("  naive (+ tree) / grid", (t_naive.0 + t_tree.0, t_naive.1 + t_tree.1));
    let (t_kdn, with_kd) = best(repeats, || spacing_and_normals_kd(&sorted, &nb, 12, true));
    show("spacing + normals, KD route", t_kdn);
    let (t_n, (spacing, normals)) = best(repeats, || spacing_and_normals(&sorted, 12, true));
    show("spacing + normals, grid", t_n);
    assert!(with_kd.0 == spacing && with_kd.1.as_ref() == normals.as_ref(), "the grid's normals differ");
    println!("{:<28} {:7.2}× wall, {:5.2}× CPU (bitwise equal)", "  KD route (+ tree) / grid",
             (t_kdn.0 + t_tree.0) / t_n.0, (t_kdn.1 + t_tree.1) / t_n.1.max(0.01));
    // kiddo (crates.io, MIT OR Apache-2.0): its immutable KD-tree, 12 nearest per point
    // (11 µs a query at 10 M points: only with `KIDDO=1` above 2 M points).
    if sorted.len() <= 2_000_000 || std::env::var_os("KIDDO").is_some() {
        kiddo_spacing(&sorted, repeats, &spacing_kd, t_grid, &show);
    }
    let normals = normals.expect("normals asked for");
    // classify's shape features (k = 16, neighbour lists kept): the KD-tree route (its build
    // included) against the grid's, same run
    let (t_fkd, f_kd) = best(repeats, || local_features_kd(&sorted, 16));
    show("local features k=16, KD", t_fkd);
    let (t_f, f) = best(repeats, || local_features(&sorted, 16));
    show("local features k=16, grid", t_f);
    let same = f.radius == f_kd.radius && f.normal == f_kd.normal && f.planarity == f_kd.planarity
        && f.linearity == f_kd.linearity && f.scattering == f_kd.scattering
        && f.neighbours == f_kd.neighbours;
    assert!(same, "the grid's local features differ");
    println!("{:<28} {:7.2}× wall, {:5.2}× CPU (bitwise equal)", "  KD route (+ tree) / grid",
             t_fkd.0 / t_f.0, t_fkd.1 / t_f.1.max(0.01));
    drop((f, f_kd));

    let (t, _) = best(repeats, || {
        let tiles = make_tiles(&sorted);
        let soa = PointsSoA::new(&sorted, &normals);
        SplatPoints::new(&soa, &tiles, &spacing)
    });
    show("tiles + splat points", t);
    let (t, _) = best(repeats, || Fuser::new(&pts, None, None, FusionOptions::default()));
    show("Fuser::new (all of set-up)", t);
}

/// The spacing from kiddo's immutable KD-tree (its build included), timed and compared.
fn kiddo_spacing(sorted: &[[f64; 3]], repeats: usize, spacing_kd: &[f32], t_grid: (f64, f64), show: &impl Fn(&str, (f64, f64))) {
    let (t_kiddo, spacing_kiddo) = best(repeats, || {
        let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(sorted);
        let twelve = NonZero::new(12).expect("12 > 0");
        sorted
            .par_iter()
            .map(|q| {
                let nn = tree.nearest_n::<SquaredEuclidean>(q, twelve);
                let near: Vec<f64> = nn.iter().map(|n| n.distance.sqrt()).filter(|&d| d > DUPLICATE).take(4).collect();
                if near.is_empty() { 0.0 } else { (near.iter().sum::<f64>() / near.len() as f64) as f32 }
            })
            .collect::<Vec<f32>>()
    });
    show("spacing, kiddo (+ its tree)", t_kiddo);
    let differ = spacing_kiddo.iter().zip(spacing_kd).filter(|(a, b)| a != b).count();
    println!("{:<28} {:7.2}× wall, {:5.2}× CPU ({differ} spacings differ)", "  kiddo / grid",
             t_kiddo.0 / t_grid.0, t_kiddo.1 / t_grid.1.max(0.01));
}
