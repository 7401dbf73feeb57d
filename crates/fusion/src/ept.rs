//! Octree node assignment for Entwine Point Tiles (EPT).
//!
//! EPT stores a cloud as an *additive* octree: every point lives in exactly one node, node
//! `D-X-Y-Z` has the eight children `(D+1, 2X+i, 2Y+j, 2Z+k)`, and a node holds a spatially even
//! sample of the points below it so that a viewer can draw coarse levels first. Spec:
//! <https://github.com/connormanning/entwine/blob/master/doc/source/entwine-point-tile.md>.
//!
//! A node with more than `max_points` points keeps one point per cell of a `span`³ grid over its
//! cube (the point nearest the cell centre, as Entwine does) and hands the rest to its children.
//! When even the cell representatives exceed `max_points`, a deterministic pseudo-random subset
//! of them (ordered by a hash of the cell index) stays. Nodes at `max_depth` keep everything, so
//! duplicated points cannot recurse without end.

use rayon::prelude::*;

/// What can go wrong when building the octree.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EptError {
    /// The cube size is not a positive finite number.
    #[error("the cube size must be positive and finite, got {0}")]
    BadCube(f64),
    /// A coordinate is NaN or infinite.
    #[error("point {0} has a non-finite coordinate")]
    NonFinite(usize),
    /// Parameters out of range.
    #[error("{0}")]
    BadParameter(&'static str),
    /// Too many points for 32-bit indices.
    #[error("at most 4294967295 points are supported, got {0}")]
    TooManyPoints(usize),
}

/// Octree parameters.
#[derive(Debug, Clone, Copy)]
pub struct OctreeParams {
    /// Grid cells per axis of a node's sampling grid (EPT `span`); a power of two.
    pub span: u32,
    /// Largest number of points a node keeps unless it is at `max_depth`.
    pub max_points: usize,
    /// Deepest level; nodes there keep all their points.
    pub max_depth: u32,
}

impl Default for OctreeParams {
    fn default() -> Self {
        Self { span: 128, max_points: 100_000, max_depth: 24 }
    }
}

/// The octree: node keys `[D, X, Y, Z]` sorted by key, points per node, and the point order
/// (indices into the input) such that node `k` holds `order[start_k .. start_k + counts[k]]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Octree {
    /// Node keys `[depth, x, y, z]`, sorted.
    pub keys: Vec<[u32; 4]>,
    /// Points in each node (same order as `keys`).
    pub counts: Vec<usize>,
    /// Input indices, node by node.
    pub order: Vec<u32>,
}

#[derive(Clone, Copy)]
struct Cube {
    min: [f64; 3],
    size: f64,
}

impl Cube {
    fn child(&self, octant: usize) -> Cube {
        let h = self.size * 0.5;
        let mut min = self.min;
        for (a, m) in min.iter_mut().enumerate() {
            if octant >> a & 1 == 1 {
                *m += h;
            }
        }
        Cube { min, size: h }
    }
}

/// splitmix64 finaliser: a cheap, well-mixed hash for ordering grid cells.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Assign every point of `xyz` (x, y, z interleaved) to a node of the octree over the cube
/// `[cube_min, cube_min + cube_size]³`. Points outside the cube are clamped onto its faces.
pub fn build_octree(
    xyz: &[[f64; 3]],
    cube_min: [f64; 3],
    cube_size: f64,
    params: OctreeParams,
) -> Result<Octree, EptError> {
    if !(cube_size.is_finite() && cube_size > 0.0) || cube_min.iter().any(|v| !v.is_finite()) {
        return Err(EptError::BadCube(cube_size));
    }
    if params.span == 0 || !params.span.is_power_of_two() || params.span > 1 << 20 {
        return Err(EptError::BadParameter("span must be a power of two between 1 and 2^20"));
    }
    if params.max_points == 0 {
        return Err(EptError::BadParameter("max_points must be at least 1"));
    }
    if params.max_depth > 30 {
        return Err(EptError::BadParameter("max_depth must be at most 30"));
    }
    if xyz.len() > u32::MAX as usize {
        return Err(EptError::TooManyPoints(xyz.len()));
    }
    if let Some(i) = xyz.par_iter().position_first(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(EptError::NonFinite(i));
    }
    let all: Vec<u32> = (0..xyz.len() as u32).collect();
    let mut nodes = Vec::new();
    if !all.is_empty() {
        nodes = assign(xyz, all, [0, 0, 0, 0], Cube { min: cube_min, size: cube_size }, &params);
    }
    nodes.sort_unstable_by_key(|(k, _)| *k);
    let mut out = Octree {
        keys: Vec::with_capacity(nodes.len()),
        counts: Vec::with_capacity(nodes.len()),
        order: Vec::with_capacity(xyz.len()),
    };
    for (key, pts) in nodes {
        out.keys.push(key);
        out.counts.push(pts.len());
        out.order.extend_from_slice(&pts);
    }
    Ok(out)
}

/// Index of `v` in `n` equal bins over `[lo, lo + size)`, clamped to `0..n`.
fn bin(v: f64, lo: f64, size: f64, n: u32) -> u32 {
    let f = ((v - lo) / size * n as f64).floor();
    if f <= 0.0 {
        0
    } else if f >= (n - 1) as f64 {
        n - 1
    } else {
        f as u32
    }
}

fn assign(
    xyz: &[[f64; 3]],
    pts: Vec<u32>,
    key: [u32; 4],
    cube: Cube,
    params: &OctreeParams,
) -> Vec<([u32; 4], Vec<u32>)> {
    if pts.len() <= params.max_points || key[0] >= params.max_depth {
        return vec![(key, pts)];
    }
    let span = params.span;
    let cell_size = cube.size / span as f64;
    // (cell, squared distance to the cell centre, point) for every point; sorting groups cells
    // and puts each cell's nearest point first.
    let mut cells: Vec<(u64, f64, u32)> = pts
        .par_iter()
        .map(|&i| {
            let p = xyz[i as usize];
            let mut cell = 0u64;
            let mut d2 = 0.0;
            for (&v, &lo) in p.iter().zip(&cube.min) {
                let c = bin(v, lo, cube.size, span);
                cell = cell * span as u64 + c as u64;
                let centre = lo + (c as f64 + 0.5) * cell_size;
                d2 += (v - centre) * (v - centre);
            }
            (cell, d2, i)
        })
        .collect();
    drop(pts);
    cells.par_sort_unstable_by(|a, b| {
        a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2))
    });
    // First of each run = the cell's representative.
    let mut reps: Vec<(u64, u32)> = Vec::new();
    let mut rest: Vec<u32> = Vec::with_capacity(cells.len());
    let mut prev = u64::MAX;
    for &(cell, _, i) in &cells {
        if cell != prev {
            reps.push((mix(cell), i));
            prev = cell;
        } else {
            rest.push(i);
        }
    }
    drop(cells);
    if reps.len() > params.max_points {
        reps.par_sort_unstable();
        rest.extend(reps[params.max_points..].iter().map(|r| r.1));
        reps.truncate(params.max_points);
    }
    let mut kept: Vec<u32> = reps.into_iter().map(|r| r.1).collect();
    kept.sort_unstable();

    let half = [0usize, 1, 2].map(|a| cube.min[a] + cube.size * 0.5);
    let mut children: Vec<Vec<u32>> = vec![Vec::new(); 8];
    for i in rest {
        let p = xyz[i as usize];
        let octant = (0..3).fold(0usize, |o, a| o | (usize::from(p[a] >= half[a]) << a));
        children[octant].push(i);
    }
    let mut out: Vec<([u32; 4], Vec<u32>)> = children
        .into_par_iter()
        .enumerate()
        .filter(|(_, c)| !c.is_empty())
        .flat_map_iter(|(octant, c)| {
            let child_key = [
                key[0] + 1,
                2 * key[1] + (octant & 1) as u32,
                2 * key[2] + (octant >> 1 & 1) as u32,
                2 * key[3] + (octant >> 2 & 1) as u32,
            ];
            assign(xyz, c, child_key, cube.child(octant), params)
        })
        .collect();
    out.push((key, kept));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_points(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| [rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0), rng.gen_range(0.0..20.0)]).collect()
    }

    /// Node keys must bound their points: a point in node D-X-Y-Z lies in that node's cube.
    fn check_containment(xyz: &[[f64; 3]], tree: &Octree, min: [f64; 3], size: f64) {
        let mut start = 0;
        for (key, &n) in tree.keys.iter().zip(&tree.counts) {
            let s = size / f64::from(1u32 << key[0]);
            for &i in &tree.order[start..start + n] {
                let p = xyz[i as usize];
                for (a, &v) in p.iter().enumerate() {
                    let lo = min[a] + s * key[a + 1] as f64;
                    assert!(v >= lo - 1e-9 && v <= lo + s + 1e-9, "point {i} outside node {key:?}");
                }
            }
            start += n;
        }
    }

    #[test]
    fn small_cloud_is_one_node() {
        let xyz = random_points(500, 1);
        let t = build_octree(&xyz, [0.0; 3], 100.0, OctreeParams::default()).unwrap();
        assert_eq!(t.keys, vec![[0, 0, 0, 0]]);
        assert_eq!(t.counts, vec![500]);
        assert_eq!(t.order, (0..500).collect::<Vec<u32>>());
    }

    #[test]
    fn every_point_once_and_nodes_small() {
        let xyz = random_points(60_000, 2);
        let params = OctreeParams { span: 16, max_points: 2_000, max_depth: 24 };
        let t = build_octree(&xyz, [0.0; 3], 100.0, params).unwrap();
        let mut seen = t.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..60_000).collect::<Vec<u32>>());
        assert_eq!(t.counts.iter().sum::<usize>(), 60_000);
        assert!(t.counts.iter().all(|&c| c <= 2_000 && c > 0));
        assert!(t.keys.len() > 30);
        check_containment(&xyz, &t, [0.0; 3], 100.0);
        // The hierarchy is closed: every node's parent is a node.
        for k in &t.keys[1..] {
            let parent = [k[0] - 1, k[1] / 2, k[2] / 2, k[3] / 2];
            assert!(t.keys.binary_search(&parent).is_ok(), "{k:?} has no parent");
        }
    }

    #[test]
    fn root_holds_one_point_per_grid_cell() {
        // 4 points in each of the 8 cells of a 2x2x2 grid: the root keeps the one nearest each
        // cell centre, the others go to the child octant of their cell.
        let mut xyz = Vec::new();
        for cell in 0..8 {
            let c = [(cell & 1) as f64 * 5.0 + 2.5, (cell >> 1 & 1) as f64 * 5.0 + 2.5, (cell >> 2) as f64 * 5.0 + 2.5];
            for k in 0..4 {
                let off = 0.1 * (k + 1) as f64;
                xyz.push([c[0] + off, c[1] - off, c[2] + off]);
            }
        }
        let params = OctreeParams { span: 2, max_points: 10, max_depth: 24 };
        let t = build_octree(&xyz, [0.0; 3], 10.0, params).unwrap();
        assert_eq!(t.keys[0], [0, 0, 0, 0]);
        assert_eq!(t.counts[0], 8);
        let root: Vec<u32> = t.order[..8].to_vec();
        assert_eq!(root, (0..8).map(|c| c * 4).collect::<Vec<u32>>());
        assert_eq!(t.keys.len(), 9);
        assert!(t.counts[1..].iter().all(|&c| c == 3));
        check_containment(&xyz, &t, [0.0; 3], 10.0);
    }

    #[test]
    fn duplicates_stop_at_max_depth() {
        let xyz = vec![[1.0, 1.0, 1.0]; 50];
        let params = OctreeParams { span: 4, max_points: 10, max_depth: 3 };
        let t = build_octree(&xyz, [0.0; 3], 8.0, params).unwrap();
        assert_eq!(t.keys.len(), 4);
        assert_eq!(t.counts, vec![1, 1, 1, 47]);
        assert_eq!(t.keys[3][0], 3);
    }

    #[test]
    fn bad_input_is_an_error() {
        let xyz = vec![[0.0, f64::NAN, 0.0]];
        assert_eq!(build_octree(&xyz, [0.0; 3], 1.0, OctreeParams::default()), Err(EptError::NonFinite(0)));
        assert_eq!(build_octree(&[], [0.0; 3], 0.0, OctreeParams::default()), Err(EptError::BadCube(0.0)));
        let p = OctreeParams { span: 3, ..OctreeParams::default() };
        assert!(build_octree(&[], [0.0; 3], 1.0, p).is_err());
    }
}
