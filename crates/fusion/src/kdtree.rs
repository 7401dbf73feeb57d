//! A static 3-D KD-tree for nearest-neighbour queries on point clouds.
//!
//! Median splits on the widest axis, leaf buckets, points stored in leaf order for cache
//! locality. Unlike trees that bucket by unique split values, it is indifferent to repeated
//! coordinates — common in LAS clouds, which are quantised to millimetres (a flat roof or a
//! ground plane shares one z for thousands of points).

const LEAF: usize = 12;
const LEAF_AXIS: u32 = 3;

#[derive(Clone, Copy, Debug)]
struct Node {
    split: f64,
    /// 0, 1, 2: split axis; 3: leaf.
    axis: u32,
    /// Internal: left child; leaf: first slot.
    a: u32,
    /// Internal: right child; leaf: one past the last slot.
    b: u32,
}

/// The tree. Item ids are the indices of the points given to [`KdTree::new`].
pub struct KdTree {
    nodes: Vec<Node>,
    pts: Vec<[f64; 3]>,
    ids: Vec<u32>,
}

#[inline]
pub(crate) fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    x * x + y * y + z * z
}

impl KdTree {
    /// Build the tree over `points` (at most 2³² − 1).
    pub fn new(points: &[[f64; 3]]) -> Self {
        let mut ids: Vec<u32> = (0..points.len() as u32).collect();
        let nodes = if points.is_empty() { Vec::new() } else { build_par(points, &mut ids, 0) };
        let pts = ids.iter().map(|&i| points[i as usize]).collect();
        Self { nodes, pts, ids }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.pts.len()
    }

    /// True when the tree holds no point.
    pub fn is_empty(&self) -> bool {
        self.pts.is_empty()
    }

    /// The nearest point to `q`: `(id, squared distance)`; `None` for an empty tree.
    pub fn nearest(&self, q: &[f64; 3]) -> Option<(u32, f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = (u32::MAX, f64::INFINITY);
        let mut stack: [(u32, f64); 64] = [(0, 0.0); 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (n, bound) = stack[top];
            if bound >= best.1 {
                continue;
            }
            let node = self.nodes[n as usize];
            if node.axis == LEAF_AXIS {
                for s in node.a..node.b {
                    let d = d2(&self.pts[s as usize], q);
                    if d < best.1 {
                        best = (s, d);
                    }
                }
                continue;
            }
            let diff = q[node.axis as usize] - node.split;
            let (near, far) = if diff < 0.0 { (node.a, node.b) } else { (node.b, node.a) };
            // Far side first on the stack, so the near side is searched first.
            stack[top] = (far, diff * diff);
            stack[top + 1] = (near, bound);
            top += 2;
        }
        Some((self.ids[best.0 as usize], best.1))
    }

    /// The `k` nearest points to `q`, nearest first: `(id, squared distance)`.
    pub fn knn(&self, q: &[f64; 3], k: usize) -> Vec<(u32, f64)> {
        let mut best = Vec::new();
        self.knn_into(q, k, &mut best);
        best
    }

    /// Item ids in the tree's storage order (leaf by leaf): neighbouring positions are close,
    /// so queries made in this order reuse the cache.
    pub fn order(&self) -> &[u32] {
        &self.ids
    }

    /// [`KdTree::knn`] into a reused buffer (cleared first): no allocation per query.
    pub fn knn_into(&self, q: &[f64; 3], k: usize, best: &mut Vec<(u32, f64)>) {
        self.knn_slots_into(q, k, best);
        for b in best.iter_mut() {
            b.0 = self.ids[b.0 as usize];
        }
    }

    /// The points in storage order (see [`KdTree::order`]).
    pub fn points(&self) -> &[[f64; 3]] {
        &self.pts
    }

    /// The point stored at `slot` (storage order, see [`KdTree::order`]).
    #[inline]
    pub fn point_at(&self, slot: u32) -> &[f64; 3] {
        &self.pts[slot as usize]
    }

    /// The item id stored at `slot`.
    #[inline]
    pub fn id_at(&self, slot: u32) -> u32 {
        self.ids[slot as usize]
    }

    /// [`KdTree::knn_into`] giving storage slots instead of ids: their points
    /// ([`KdTree::point_at`]) lie close in memory, which a caller reading them gains from.
    ///
    /// Equal distances are ordered by the points' coordinates (x, then y, then z), so the
    /// neighbours of a point and their order depend only on the points, not on how the tree
    /// was built: a part of a cloud holding all of a point's neighbours gives it the same
    /// ones as the whole cloud (gridded clouds are full of such ties; thermogis.tiling).
    pub fn knn_slots_into(&self, q: &[f64; 3], k: usize, best: &mut Vec<(u32, f64)>) {
        self.knn_slots_within(q, k, f64::INFINITY, best);
    }

    /// [`KdTree::knn_slots_into`] given `reach`, a squared distance within which `q` is known
    /// to have at least `k` points (e.g. the largest squared distance from `q` to the `k`
    /// neighbours of a point near it): the search prunes with it from the start, so it visits
    /// fewer leaves; the result is the same.
    pub fn knn_slots_within(&self, q: &[f64; 3], k: usize, reach: f64, best: &mut Vec<(u32, f64)>) {
        best.clear();
        let k = k.min(self.pts.len());
        if k == 0 {
            return;
        }
        // Sorted best list; insertion from the end (k is small). Placeholders just beyond
        // `reach`, so that points at exactly `reach` still enter (ties are kept).
        let worst0 = if reach.is_finite() { reach.next_up() } else { f64::INFINITY };
        best.resize(k, (u32::MAX, worst0));
        let mut worst = worst0;
        let mut stack: [(u32, f64); 64] = [(0, 0.0); 64];
        let mut top = 1;
        // (d, slot) comes before `b`: nearer, or as near with smaller (coordinates, id)
        let before = |d: f64, s: u32, b: (u32, f64)| {
            d < b.1
                || (d == b.1
                    && b.0 != u32::MAX
                    && key_less(&self.pts[s as usize], self.ids[s as usize], &self.pts[b.0 as usize], self.ids[b.0 as usize]))
        };
        while top > 0 {
            top -= 1;
            let (n, bound) = stack[top];
            if bound > worst {
                continue;
            }
            let node = self.nodes[n as usize];
            if node.axis == LEAF_AXIS {
                for s in node.a..node.b {
                    let d = d2(&self.pts[s as usize], q);
                    if before(d, s, best[k - 1]) {
                        let mut j = k - 1;
                        while j > 0 && before(d, s, best[j - 1]) {
                            best[j] = best[j - 1];
                            j -= 1;
                        }
                        best[j] = (s, d);
                        worst = best[k - 1].1;
                    }
                }
                continue;
            }
            let diff = q[node.axis as usize] - node.split;
            let (near, far) = if diff < 0.0 { (node.a, node.b) } else { (node.b, node.a) };
            stack[top] = (far, diff * diff);
            stack[top + 1] = (near, bound);
            top += 2;
        }
    }
}

/// Above this many points the two halves are built in parallel (each as its own node list,
/// joined after); below, [`build`] fills one list. Same splits, so the same tree either way.
/// The order of neighbours at the same distance: coordinates in lexicographic order (x, then
/// y, then z), then the item id (`ia`, `ib`), so that exactly coincident points come in the
/// same order whichever search found them.
#[inline]
pub(crate) fn key_less(a: &[f64; 3], ia: u32, b: &[f64; 3], ib: u32) -> bool {
    a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])).then(a[2].total_cmp(&b[2])).then(ia.cmp(&ib)).is_lt()
}

const PARALLEL: usize = 1 << 15;

fn build_par(points: &[[f64; 3]], ids: &mut [u32], offset: u32) -> Vec<Node> {
    let n = ids.len();
    let Some((axis, split, mid)) = (n > PARALLEL).then(|| split_at(points, ids)).flatten() else {
        let mut nodes = Vec::with_capacity(2 * n / LEAF + 1);
        build(points, ids, offset, &mut nodes);
        return nodes;
    };
    let (left, right) = ids.split_at_mut(mid);
    let (l, r) = rayon::join(|| build_par(points, left, offset),
                             || build_par(points, right, offset + mid as u32));
    let mut nodes = Vec::with_capacity(1 + l.len() + r.len());
    nodes.push(Node { split, axis, a: 1, b: 1 + l.len() as u32 });
    for (part, shift) in [(l, 1u32), (r, nodes[0].b)] {
        nodes.extend(part.into_iter().map(|mut node| {
            if node.axis != LEAF_AXIS {
                node.a += shift;
                node.b += shift;
            }
            node
        }));
    }
    nodes
}

/// The split of `ids` on its widest axis at the median (the ids reordered around it):
/// `(axis, split value, median index)`; `None` when all points coincide.
fn split_at(points: &[[f64; 3]], ids: &mut [u32]) -> Option<(u32, f64, usize)> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in ids.iter() {
        let p = &points[i as usize];
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
    if hi[axis] - lo[axis] <= 0.0 {
        return None;
    }
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| {
        points[a as usize][axis].total_cmp(&points[b as usize][axis])
    });
    Some((axis as u32, points[ids[mid] as usize][axis], mid))
}

fn build(points: &[[f64; 3]], ids: &mut [u32], offset: u32, nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len() as u32;
    let n = ids.len();
    if n <= LEAF {
        nodes.push(Node { split: 0.0, axis: LEAF_AXIS, a: offset, b: offset + n as u32 });
        return me;
    }
    let Some((axis, split, mid)) = split_at(points, ids) else {
        // All points coincide: one (large) leaf.
        nodes.push(Node { split: 0.0, axis: LEAF_AXIS, a: offset, b: offset + n as u32 });
        return me;
    };
    nodes.push(Node { split, axis, a: 0, b: 0 });
    let (left, right) = ids.split_at_mut(mid);
    let l = build(points, left, offset, nodes);
    let r = build(points, right, offset + mid as u32, nodes);
    nodes[me as usize].a = l;
    nodes[me as usize].b = r;
    me
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(pts: &[[f64; 3]], q: &[f64; 3], k: usize) -> Vec<f64> {
        let mut d: Vec<f64> = pts.iter().map(|p| d2(p, q)).collect();
        d.sort_by(f64::total_cmp);
        d.truncate(k);
        d
    }

    #[test]
    fn the_parallel_build_makes_the_sequential_tree() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<[f64; 3]> = (0..100_000)
            .map(|_| [rng.gen_range(0.0..50.0), rng.gen_range(0.0..50.0), rng.gen_range(0.0..1.0)])
            .collect();
        let par = KdTree::new(&pts);
        let mut ids: Vec<u32> = (0..pts.len() as u32).collect();
        let mut seq = Vec::new();
        build(&pts, &mut ids, 0, &mut seq);
        assert_eq!(par.ids, ids);
        assert_eq!(par.nodes.len(), seq.len());
        for (a, b) in par.nodes.iter().zip(&seq) {
            assert_eq!((a.split, a.axis, a.a, a.b), (b.split, b.axis, b.a, b.b));
        }
    }

    #[test]
    fn matches_brute_force_with_many_repeated_coordinates() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // A quantised plane plus a random blob: repeated z, repeated x/y, exact duplicates.
        let mut pts: Vec<[f64; 3]> = (0..3000)
            .map(|i| [f64::from(i % 50) * 0.1, f64::from(i / 50) * 0.1, 0.0])
            .collect();
        pts.extend((0..1000).map(|_| [rng.gen_range(0.0..5.0), rng.gen_range(0.0..5.0), rng.gen_range(0.0..2.0)]));
        pts.extend(std::iter::repeat_n([1.0, 1.0, 0.0], 100));
        let tree = KdTree::new(&pts);
        for _ in 0..300 {
            let q = [rng.gen_range(-1.0..6.0), rng.gen_range(-1.0..6.0), rng.gen_range(-0.5..2.5)];
            let (id, d) = tree.nearest(&q).unwrap();
            let want = brute(&pts, &q, 8);
            assert!((d - want[0]).abs() < 1e-12 && (d2(&pts[id as usize], &q) - d).abs() < 1e-12);
            let got: Vec<f64> = tree.knn(&q, 8).into_iter().map(|(_, d)| d).collect();
            assert_eq!(got.len(), 8);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-12);
            }
        }
        assert!(KdTree::new(&[]).nearest(&[0.0; 3]).is_none());
    }

    #[test]
    fn a_search_given_its_reach_finds_the_same_neighbours() {
        // A grid (ties at every distance) and a noisy blob; the reach is the exact k-th
        // squared distance (the tightest allowed: ties at it must still enter) or one from a
        // neighbouring point's neighbours.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut pts: Vec<[f64; 3]> =
            (0..2500).map(|i| [f64::from(i % 50) * 0.2, f64::from(i / 50) * 0.2, 0.0]).collect();
        pts.extend((0..2000).map(|_| [rng.gen_range(0.0..10.0), rng.gen_range(0.0..10.0), rng.gen_range(0.0..1.0)]));
        let tree = KdTree::new(&pts);
        let (mut want, mut got, mut prev) = (Vec::new(), Vec::new(), Vec::new());
        for slot in 0..pts.len() as u32 {
            let q = *tree.point_at(slot);
            tree.knn_slots_into(&q, 12, &mut want);
            tree.knn_slots_within(&q, 12, want[11].1, &mut got);
            assert_eq!(got, want, "exact reach, slot {slot}");
            if prev.len() == 12 {
                let reach = prev.iter().map(|&(s, _)| d2(tree.point_at(s), &q)).fold(0.0, f64::max);
                tree.knn_slots_within(&q, 12, reach, &mut got);
                assert_eq!(got, want, "reach from the previous point, slot {slot}");
            }
            prev.clone_from(&want);
        }
    }

    #[test]
    fn ties_are_broken_by_coordinates_whatever_the_tree() {
        // A grid (every distance tied many times) and a part of it shuffled: the 12 nearest of
        // an inner point are the same points in the same order in both trees.
        let pts: Vec<[f64; 3]> =
            (0..1600).map(|i| [f64::from(i % 40) * 0.25, f64::from(i / 40) * 0.25, 0.0]).collect();
        let mut part: Vec<[f64; 3]> =
            pts.iter().copied().filter(|p| p[0] > 2.0 && p[0] < 6.0 && p[1] > 2.0 && p[1] < 6.0).collect();
        part.reverse();
        let (whole, sub) = (KdTree::new(&pts), KdTree::new(&part));
        let q = [4.0, 4.0, 0.0];
        let pick = |t: &KdTree, v: &[[f64; 3]]| -> Vec<[f64; 3]> {
            t.knn(&q, 12).into_iter().map(|(i, _)| v[i as usize]).collect()
        };
        let a = pick(&whole, &pts);
        assert_eq!(a, pick(&sub, &part));
        // the last three are three of the four at 2 spacings, by x then y
        assert_eq!(a[9..], [[3.5, 4.0, 0.0], [4.0, 3.5, 0.0], [4.0, 4.5, 0.0]]);
    }

    /// Ids of the `k` nearest of `q` by brute force, ordered by (squared distance, x, y, z).
    fn brute_ids(pts: &[[f64; 3]], q: &[f64; 3], k: usize) -> Vec<(u32, f64)> {
        let mut all: Vec<(u32, f64)> = (0..pts.len() as u32).map(|i| (i, d2(&pts[i as usize], q))).collect();
        all.sort_by(|a, b| {
            a.1.total_cmp(&b.1).then_with(|| {
                let (p, r) = (&pts[a.0 as usize], &pts[b.0 as usize]);
                p[0].total_cmp(&r[0]).then(p[1].total_cmp(&r[1])).then(p[2].total_cmp(&r[2]))
            })
        });
        all.truncate(k);
        all
    }

    #[test]
    fn every_point_of_random_clouds_has_the_brute_force_neighbours() {
        // A cube, a 2.5-D surface with a wall (drone-like) and tight clusters with empty space
        // between: each point's k nearest (ids, squared distances, order) as a brute-force sort,
        // by one unbounded search and by the bounded search of the set-up, in storage order.
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let cube: Vec<[f64; 3]> = (0..1500).map(|_| [rng.gen(), rng.gen(), rng.gen()]).collect();
        let mut surface: Vec<[f64; 3]> = (0..1500)
            .map(|_| {
                let (x, y): (f64, f64) = (rng.gen_range(0.0..20.0), rng.gen_range(0.0..20.0));
                [x, y, 0.2 * (x * 0.3).sin() + rng.gen_range(-0.01..0.01)]
            })
            .collect();
        surface.extend((0..400).map(|_| [10.0, rng.gen_range(0.0..20.0), rng.gen_range(0.0..5.0)]));
        let clusters: Vec<[f64; 3]> = (0..1500)
            .map(|i| {
                let c = f64::from(i % 5) * 100.0;
                [c + rng.gen_range(0.0..0.5), c + rng.gen_range(0.0..0.5), rng.gen_range(0.0..0.5)]
            })
            .collect();
        for (name, pts) in [("cube", cube), ("surface", surface), ("clusters", clusters)] {
            let tree = KdTree::new(&pts);
            for k in [1, 8, 12, 30] {
                let mut prev: Vec<(u32, f64)> = Vec::new();
                let mut got = Vec::new();
                for slot in 0..pts.len() as u32 {
                    let q = *tree.point_at(slot);
                    let want = brute_ids(&pts, &q, k);
                    assert_eq!(tree.knn(&q, k), want, "{name}, k = {k}, slot {slot}");
                    let reach = prev.iter().map(|&(s, _)| d2(tree.point_at(s), &q)).fold(
                        if prev.len() == k { 0.0 } else { f64::INFINITY },
                        f64::max,
                    );
                    tree.knn_slots_within(&q, k, reach, &mut got);
                    let ids: Vec<(u32, f64)> = got.iter().map(|&(s, d)| (tree.id_at(s), d)).collect();
                    assert_eq!(ids, want, "{name}, k = {k}, bounded, slot {slot}");
                    prev.clone_from(&got);
                }
            }
        }
    }

    #[test]
    fn a_grid_point_has_its_known_neighbours() {
        // A unit grid: an inner point's 12 nearest are itself, the 4 at 1, the 4 at √2 and
        // three of the four at 2 (by x, then y); a corner's are known too.
        let pts: Vec<[f64; 3]> = (0..400).map(|i| [f64::from(i % 20), f64::from(i / 20), 3.0]).collect();
        let id = |x: i32, y: i32| (y * 20 + x) as u32;
        let tree = KdTree::new(&pts);
        for (x, y) in [(5, 5), (10, 7), (17, 2)] {
            let got = tree.knn(&pts[id(x, y) as usize], 12);
            let want = [
                (id(x, y), 0.0),
                (id(x - 1, y), 1.0),
                (id(x, y - 1), 1.0),
                (id(x, y + 1), 1.0),
                (id(x + 1, y), 1.0),
                (id(x - 1, y - 1), 2.0),
                (id(x - 1, y + 1), 2.0),
                (id(x + 1, y - 1), 2.0),
                (id(x + 1, y + 1), 2.0),
                (id(x - 2, y), 4.0),
                (id(x, y - 2), 4.0),
                (id(x, y + 2), 4.0),
            ];
            assert_eq!(got, want, "point ({x}, {y})");
        }
        let corner = tree.knn(&[0.0, 0.0, 3.0], 4);
        assert_eq!(corner, [(id(0, 0), 0.0), (id(0, 1), 1.0), (id(1, 0), 1.0), (id(1, 1), 2.0)]);
        let (i, d) = tree.nearest(&[4.4, 6.6, 3.2]).unwrap();
        assert!(i == id(4, 7) && (d - 0.36).abs() < 1e-12, "{i} {d}");
    }
}
