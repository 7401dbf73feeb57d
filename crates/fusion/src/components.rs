//! Connected components of a point subset over a neighbour graph (union–find).
//!
//! Two selected points are linked when one is among the other's `k` nearest neighbours, they
//! lie closer than `max_distance` and, when normals are given, their normals differ by less
//! than a given angle (region growing of smooth surfaces). Labels are 1…C in decreasing
//! component size (ties: the component holding the lower point index first); 0 = not selected.

/// Union–find with path halving and union by size.
struct Forest {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl Forest {
    fn new(n: usize) -> Self {
        Self { parent: (0..n as u32).collect(), size: vec![1; n] }
    }

    fn find(&mut self, mut i: u32) -> u32 {
        while self.parent[i as usize] != i {
            let p = self.parent[i as usize];
            self.parent[i as usize] = self.parent[p as usize];
            i = p;
        }
        i
    }

    fn union(&mut self, a: u32, b: u32) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
    }
}

/// Normals and the smallest |cos| of the angle between linked normals (sign ignored).
pub struct SmoothLink<'a> {
    pub normals: &'a [[f32; 3]],
    pub min_cos: f32,
}

/// Label the connected components of the points with `selected[i]` (see the module docs).
/// `neighbours` holds `k` ids per point, as [`crate::features::LocalFeatures`] gives them.
pub fn connected_components(
    points: &[[f64; 3]],
    neighbours: &[u32],
    k: usize,
    selected: &[bool],
    max_distance: f64,
    smooth: Option<&SmoothLink<'_>>,
) -> Vec<u32> {
    let n = points.len();
    let mut forest = Forest::new(n);
    let d2max = max_distance * max_distance;
    for i in 0..n {
        if !selected[i] {
            continue;
        }
        let p = &points[i];
        for &j in &neighbours[i * k..(i + 1) * k] {
            let ju = j as usize;
            if ju == i || !selected[ju] {
                continue;
            }
            let q = &points[ju];
            let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
            if d2 >= d2max {
                continue;
            }
            if let Some(s) = smooth {
                let (a, b) = (&s.normals[i], &s.normals[ju]);
                if (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs() < s.min_cos {
                    continue;
                }
            }
            forest.union(i as u32, j);
        }
    }
    // Roots → labels by decreasing size, ties by first point index.
    let mut roots: Vec<(u32, u32)> = Vec::new(); // (size, root), first-seen order
    let mut root_of = vec![u32::MAX; n];
    let mut first = vec![u32::MAX; n];
    for i in 0..n {
        if selected[i] {
            let r = forest.find(i as u32);
            root_of[i] = r;
            let r = r as usize;
            if first[r] == u32::MAX {
                first[r] = i as u32;
                roots.push((forest.size[r], r as u32));
            }
        }
    }
    roots.sort_by(|a, b| b.0.cmp(&a.0).then(first[a.1 as usize].cmp(&first[b.1 as usize])));
    let mut label_of_root = vec![0u32; n];
    for (l, &(_, r)) in roots.iter().enumerate() {
        label_of_root[r as usize] = l as u32 + 1;
    }
    (0..n).map(|i| if selected[i] { label_of_root[root_of[i] as usize] } else { 0 }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::local_features;

    #[test]
    fn two_separate_patches_and_a_fold_make_the_expected_components() {
        // Patch A: 20×20 grid at 0.1 m; patch B: 10×10 grid 1 m away; a wall C standing on A's
        // edge (shares the edge line, normal 90° off).
        let mut pts = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                pts.push([f64::from(i) * 0.1, f64::from(j) * 0.1, 0.0]);
            }
        }
        for i in 0..10 {
            for j in 0..10 {
                pts.push([2.9 + f64::from(i) * 0.1, f64::from(j) * 0.1, 0.0]);
            }
        }
        for j in 0..20 {
            for h in 1..8 {
                pts.push([1.9, f64::from(j) * 0.1, f64::from(h) * 0.1]);
            }
        }
        let f = local_features(&pts, 8);
        let all = vec![true; pts.len()];
        let lab = connected_components(&pts, &f.neighbours, f.k, &all, 0.25, None);
        assert_eq!(lab[0], 1); // A + wall: the largest
        assert_eq!(lab[400], 2); // B
        assert_eq!(lab[500], 1);
        assert_eq!(*lab.iter().max().unwrap(), 2);
        // Not selected → 0; B alone.
        let only_b: Vec<bool> = (0..pts.len()).map(|i| (400..500).contains(&i)).collect();
        let lab = connected_components(&pts, &f.neighbours, f.k, &only_b, 0.25, None);
        assert_eq!((lab[0], lab[450]), (0, 1));
        // Smooth linking separates the interior of A from the wall (its fold rows differ).
        let smooth = SmoothLink { normals: &f.normal, min_cos: 0.9 };
        let lab = connected_components(&pts, &f.neighbours, f.k, &all, 0.25, Some(&smooth));
        assert_ne!(lab[5 * 20 + 5], lab[500 + 4 * 7 + 3]);
    }
}
