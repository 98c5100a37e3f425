//! Cloud downsampling: voxel-grid averaging, then seeded farthest-point sampling to a cap.

use nalgebra::{Point3, Vector3};

use super::Cloud;
use crate::spec::seed::SeedRng;

/// One point per occupied voxel of edge `voxel` metres (keys `floor(p / voxel)`): the mean
/// position and colour of its points, and the most frequent label (ties → the smallest id).
///
/// The output is sorted by voxel key (x, then y, then z), so it does not depend on hashing.
/// Points with a non-finite coordinate are dropped. A non-positive or non-finite `voxel`
/// disables the step and returns the cloud unchanged.
///
/// Sorted (key, index) pairs put each voxel's points together in input order, so the sums are
/// those of accumulating point by point (a test checks it against a map-per-voxel reference).
pub fn voxel_downsample(cloud: &Cloud, voxel: f64) -> Cloud {
    if !(voxel.is_finite() && voxel > 0.0) {
        return cloud.clone();
    }
    let keyed: Vec<((i64, i64, i64), usize)> = cloud
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.x.is_finite() && p.y.is_finite() && p.z.is_finite())
        .map(|(i, p)| (((p.x / voxel).floor() as i64, (p.y / voxel).floor() as i64, (p.z / voxel).floor() as i64), i))
        .collect();
    match sorted_packed(&keyed) {
        Some(packed) => average_runs(cloud, &packed),
        None => {
            let mut keyed = keyed;
            keyed.sort_unstable();
            average_runs(cloud, &keyed)
        }
    }
}

/// Bits a packed voxel key gives each axis.
const AXIS_BITS: u32 = 21;

/// The (key, index) pairs sorted, each key packed into one `u64` (21 bits an axis, offset by the
/// axis's smallest key), or `None` when an axis spans 2^21 voxels or more. A scan's cloud spans a
/// few hundred voxels an axis, and the packed pairs sort as `u128`s several times faster than
/// tuples of three `i64`s and an index. The packing keeps the order (x, then y, then z, then the
/// index), so the runs are the tuple sort's.
fn sorted_packed(keyed: &[((i64, i64, i64), usize)]) -> Option<Vec<(u64, usize)>> {
    let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
    for ((x, y, z), _) in keyed {
        for (a, v) in [*x, *y, *z].into_iter().enumerate() {
            lo[a] = lo[a].min(v);
            hi[a] = hi[a].max(v);
        }
    }
    if keyed.is_empty() {
        return Some(Vec::new());
    }
    if !(0..3).all(|a| hi[a].checked_sub(lo[a]).is_some_and(|span| span < 1 << AXIS_BITS)) {
        return None;
    }
    let mut packed: Vec<u128> = keyed
        .iter()
        .map(|&((x, y, z), i)| {
            let [dx, dy, dz] = [x - lo[0], y - lo[1], z - lo[2]].map(|d| d as u64);
            (u128::from((dx << (2 * AXIS_BITS)) | (dy << AXIS_BITS) | dz) << 64) | i as u128
        })
        .collect();
    packed.sort_unstable();
    Some(packed.into_iter().map(|p| ((p >> 64) as u64, p as u64 as usize)).collect())
}

/// One point per run of equal keys in `keyed` (sorted, each run's indices ascending): the mean
/// position and colour, and the most frequent label (ties → the smallest id).
fn average_runs<K: PartialEq>(cloud: &Cloud, keyed: &[(K, usize)]) -> Cloud {
    let mut out = Cloud::default();
    let mut labels: Vec<(i32, usize)> = Vec::new();
    for run in keyed.chunk_by(|a, b| a.0 == b.0) {
        let mut sum = Vector3::zeros();
        let mut color = [0.0f64; 3];
        labels.clear();
        for &(_, i) in run {
            sum += cloud.points[i].coords;
            for (sum, &c) in color.iter_mut().zip(&cloud.colors[i]) {
                *sum += f64::from(c);
            }
            let l = cloud.labels[i];
            match labels.iter_mut().find(|(x, _)| *x == l) {
                Some(e) => e.1 += 1,
                None => labels.push((l, 1)),
            }
        }
        let n = run.len() as f64;
        out.points.push(Point3::from(sum / n));
        out.colors.push([(color[0] / n) as f32, (color[1] / n) as f32, (color[2] / n) as f32]);
        // Ascending ids; a strictly larger count is needed to replace, so ties keep the smallest.
        labels.sort_unstable();
        let mut best = (i32::MIN, 0usize);
        for &(label, count) in &labels {
            if count > best.1 {
                best = (label, count);
            }
        }
        out.labels.push(best.0);
    }
    out
}

/// Seeded farthest-point sampling down to `cap` points, in selection order.
///
/// A cloud of at most `cap` points comes back unchanged. Otherwise the first point is
/// `rng.index(len)`, and each next one is the point farthest (squared Euclidean distance) from
/// all chosen so far, ties going to the smallest index; no index is chosen twice.
///
/// Exact, and fast: the points are grouped in coarse cells, and a cell whose box is farther from
/// the new point than its farthest point's distance (with a margin far above rounding) cannot
/// change, so it is skipped, and so is a block of such cells at once. The distances are computed
/// exactly as `(p - c).norm_squared()`, so
/// the picks are the plain O(len · cap) loop's, bit for bit (a test compares the two).
pub fn farthest_point_sample(cloud: &Cloud, cap: usize, rng: &mut SeedRng) -> Cloud {
    let n = cloud.len();
    if n <= cap {
        return cloud.clone();
    }
    if cap == 0 {
        return Cloud::default();
    }
    let first = rng.index(n);
    let finite = cloud.points.iter().all(|p| p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
    let chosen = if finite { CellFps::new(&cloud.points).run(first, cap) } else { plain_fps(&cloud.points, first, cap) };
    cloud.select(&chosen)
}

/// The plain loop, for clouds with non-finite points (which the cells cannot bound).
fn plain_fps(points: &[Point3<f64>], first: usize, cap: usize) -> Vec<usize> {
    let mut chosen = Vec::with_capacity(cap);
    let mut dist = vec![f64::INFINITY; points.len()];
    let mut current = first;
    loop {
        chosen.push(current);
        // Never picked again, even among duplicate points.
        dist[current] = f64::NEG_INFINITY;
        if chosen.len() == cap {
            return chosen;
        }
        let c = points[current];
        let (mut next, mut far) = (0, f64::NEG_INFINITY);
        for (i, (d, p)) in dist.iter_mut().zip(points).enumerate() {
            let d2 = (p - c).norm_squared();
            if d2 < *d {
                *d = d2;
            }
            if *d > far {
                far = *d;
                next = i;
            }
        }
        current = next;
    }
}

/// Points per cell, roughly; cells are cubes over the cloud's bounding box.
const FPS_CELL_POINTS: f64 = 48.0;
/// Cells per block: consecutive cells (neighbours along z, then y) are skipped together when
/// none of them can change, so most of a pick's work is a few dozen blocks, not every cell.
const FPS_BLOCK_CELLS: usize = 8;

/// Consecutive cells, their slots, the box around them and their farthest point.
struct Block {
    cells: std::ops::Range<usize>,
    slots: std::ops::Range<usize>,
    lo: [f64; 3],
    hi: [f64; 3],
    far: f64,
    arg: usize,
}

struct Cell {
    /// Range into the sorted arrays.
    start: usize,
    end: usize,
    lo: [f64; 3],
    hi: [f64; 3],
    /// The largest distance in the cell and the smallest original index that has it.
    far: f64,
    arg: usize,
}

struct CellFps {
    /// Coordinates and original indices, sorted by (cell, index).
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    index: Vec<usize>,
    /// Where each original index sits in the sorted arrays.
    slot: Vec<usize>,
    dist: Vec<f64>,
    cells: Vec<Cell>,
    blocks: Vec<Block>,
}

impl CellFps {
    fn new(points: &[Point3<f64>]) -> Self {
        let n = points.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let volume: f64 = (0..3).map(|a| (hi[a] - lo[a]).max(1e-6)).product();
        let edge = (volume * FPS_CELL_POINTS / n as f64).cbrt().max(1e-9);
        let key = |p: &Point3<f64>| -> [i64; 3] { [0, 1, 2].map(|a| ((p[a] - lo[a]) / edge).floor() as i64) };
        let mut order: Vec<([i64; 3], usize)> = points.iter().enumerate().map(|(i, p)| (key(p), i)).collect();
        order.sort_unstable();
        let index: Vec<usize> = order.iter().map(|&(_, i)| i).collect();
        let mut slot = vec![0; n];
        for (s, &i) in index.iter().enumerate() {
            slot[i] = s;
        }
        let x: Vec<f64> = index.iter().map(|&i| points[i].x).collect();
        let y: Vec<f64> = index.iter().map(|&i| points[i].y).collect();
        let z: Vec<f64> = index.iter().map(|&i| points[i].z).collect();
        let mut cells = Vec::new();
        let mut start = 0;
        for run in order.chunk_by(|a, b| a.0 == b.0) {
            let end = start + run.len();
            let (mut clo, mut chi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for s in start..end {
                for (a, v) in [x[s], y[s], z[s]].into_iter().enumerate() {
                    clo[a] = clo[a].min(v);
                    chi[a] = chi[a].max(v);
                }
            }
            cells.push(Cell { start, end, lo: clo, hi: chi, far: f64::INFINITY, arg: index[start] });
            start = end;
        }
        let blocks = blocks_of(&cells);
        Self { x, y, z, index, slot, dist: vec![f64::INFINITY; n], cells, blocks }
    }

    fn run(mut self, first: usize, cap: usize) -> Vec<usize> {
        let mut chosen = Vec::with_capacity(cap);
        let mut current = first;
        let Self { x, y, z, index, slot, dist, cells, blocks } = &mut self;
        let points = Points { x, y, z, index };
        loop {
            chosen.push(current);
            let s = slot[current];
            // Never picked again, even among duplicate points.
            dist[s] = f64::NEG_INFINITY;
            let c = [x[s], y[s], z[s]];
            let mut best = Best::NONE;
            for block in blocks.iter_mut() {
                // A block none of whose cells can change is skipped whole: each cell's box lies
                // in the block's, so its bound is at least the block's, which (rounding being
                // monotonic) holds for the computed bounds too, and is above every cell's `far`.
                if !block.slots.contains(&s) && block.far < f64::INFINITY && box_bound(&c, &block.lo, &block.hi) > block.far {
                    best.offer(block.far, block.arg);
                    continue;
                }
                let mut in_block = Best::NONE;
                for cell in &mut cells[block.cells.clone()] {
                    let (far, arg) = visit_cell(cell, s, &c, &points, dist);
                    in_block.offer(far, arg);
                }
                (block.far, block.arg) = (in_block.far, in_block.arg);
                best.offer(in_block.far, in_block.arg);
            }
            if chosen.len() == cap {
                return chosen;
            }
            current = best.arg;
        }
    }
}

/// The cells in blocks of `FPS_BLOCK_CELLS`, in order, each with the box around its cells'.
fn blocks_of(cells: &[Cell]) -> Vec<Block> {
    let mut blocks = Vec::new();
    for (b, group) in cells.chunks(FPS_BLOCK_CELLS).enumerate() {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for cell in group {
            for a in 0..3 {
                lo[a] = lo[a].min(cell.lo[a]);
                hi[a] = hi[a].max(cell.hi[a]);
            }
        }
        let first = b * FPS_BLOCK_CELLS;
        let slots = group[0].start..group[group.len() - 1].end;
        blocks.push(Block { cells: first..first + group.len(), slots, lo, hi, far: f64::INFINITY, arg: group[0].arg });
    }
    blocks
}

/// The farthest candidate so far: the largest distance, ties to the smallest index. The order
/// candidates are offered in does not matter.
struct Best {
    far: f64,
    arg: usize,
}

impl Best {
    const NONE: Best = Best { far: f64::NEG_INFINITY, arg: usize::MAX };

    fn offer(&mut self, far: f64, arg: usize) {
        if far > self.far || (far == self.far && arg < self.arg) {
            (self.far, self.arg) = (far, arg);
        }
    }
}

/// The coordinates of the points in slot order, and each slot's index in the cloud.
struct Points<'a> {
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
    index: &'a [usize],
}

/// The squared distance from `c` to the box `[lo, hi]`, shrunk by a margin far above rounding: a
/// lower bound for every point in the box, whose computed distances are within a few ulps of
/// the exact ones.
fn box_bound(c: &[f64; 3], lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
    let gap = |a: usize| {
        if c[a] < lo[a] {
            lo[a] - c[a]
        } else if c[a] > hi[a] {
            c[a] - hi[a]
        } else {
            0.0
        }
    };
    let (gx, gy, gz) = (gap(0), gap(1), gap(2));
    (gx * gx + gy * gy + gz * gz) * (1.0 - 1e-9)
}

/// A cell after the point in slot `s` (at `c`) was chosen: its points' distances lowered to `c`
/// where nearer, unless its box is too far from `c` to lower any; its farthest point.
fn visit_cell(cell: &mut Cell, s: usize, c: &[f64; 3], p: &Points<'_>, dist: &mut [f64]) -> (f64, usize) {
    let contains = (cell.start..cell.end).contains(&s);
    if !contains && cell.far < f64::INFINITY && box_bound(c, &cell.lo, &cell.hi) > cell.far {
        return (cell.far, cell.arg);
    }
    let (mut far, mut arg) = (f64::NEG_INFINITY, usize::MAX);
    for (t, d) in (cell.start..cell.end).zip(&mut dist[cell.start..cell.end]) {
        // The same operations, in the same order, as nalgebra's `(p - c).norm_squared()`.
        let (dx, dy, dz) = (p.x[t] - c[0], p.y[t] - c[1], p.z[t] - c[2]);
        let d2 = dx * dx + dy * dy + dz * dz;
        if d2 < *d {
            *d = d2;
        }
        // Sorted by index within the cell: the first strictly larger wins.
        if *d > far {
            far = *d;
            arg = p.index[t];
        }
    }
    (cell.far, cell.arg) = (far, arg);
    (far, arg)
}
#[cfg(test)]
mod tests {
    use super::*;

    fn cloud_of(points: &[[f64; 3]], labels: &[i32]) -> Cloud {
        Cloud {
            points: points.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
            colors: (0..points.len()).map(|i| [i as f32 / 10.0; 3]).collect(),
            labels: labels.to_vec(),
        }
    }

    fn random_cloud(n: usize, seed: u64) -> Cloud {
        let mut rng = SeedRng::new(seed);
        let pts: Vec<[f64; 3]> = (0..n).map(|_| [rng.uniform(), rng.uniform(), rng.uniform()]).collect();
        cloud_of(&pts, &vec![0; n])
    }

    #[test]
    fn points_in_one_voxel_merge_into_their_mean() {
        let c = cloud_of(&[[0.001, 0.002, 0.003], [0.009, 0.004, 0.005]], &[1, 1]);
        let out = voxel_downsample(&c, 0.01);
        assert_eq!(out.len(), 1);
        assert!((out.points[0] - Point3::new(0.005, 0.003, 0.004)).norm() < 1e-12);
        assert!((out.colors[0][0] - 0.05).abs() < 1e-6);
        assert_eq!(out.labels, vec![1]);
    }

    #[test]
    fn separate_voxels_stay_separate_and_sorted_by_key() {
        // Across 0 too: floor keys put -0.001 and 0.001 in different voxels.
        let c = cloud_of(&[[0.015, 0.0, 0.0], [0.001, 0.0, 0.0], [-0.001, 0.0, 0.0]], &[0, 1, 2]);
        let out = voxel_downsample(&c, 0.01);
        assert_eq!(out.len(), 3);
        let xs: Vec<f64> = out.points.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![-0.001, 0.001, 0.015]);
        assert_eq!(out.labels, vec![2, 1, 0]);
    }

    #[test]
    fn voxel_label_is_the_majority_with_ties_to_the_smallest_id() {
        let p = [0.001, 0.001, 0.001];
        let c = cloud_of(&[p, p, p, p], &[7, 3, 7, 5]);
        assert_eq!(voxel_downsample(&c, 0.01).labels, vec![7]);
        let c = cloud_of(&[p, p, p, p], &[7, 3, 7, 3]);
        assert_eq!(voxel_downsample(&c, 0.01).labels, vec![3]);
    }

    #[test]
    fn voxel_output_does_not_depend_on_input_order() {
        let c = random_cloud(500, 3);
        let mut rev = c.clone();
        rev.points.reverse();
        rev.colors.reverse();
        rev.labels.reverse();
        let (a, b) = (voxel_downsample(&c, 0.2), voxel_downsample(&rev, 0.2));
        assert_eq!(a.len(), b.len());
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!((p - q).norm() < 1e-12);
        }
    }

    #[test]
    fn fps_returns_cap_distinct_points_reproducibly() {
        let c = random_cloud(500, 1);
        let a = farthest_point_sample(&c, 64, &mut SeedRng::new(5));
        let b = farthest_point_sample(&c, 64, &mut SeedRng::new(5));
        assert_eq!(a.len(), 64);
        assert_eq!(a, b);
        let mut xs: Vec<u64> = a.points.iter().map(|p| p.x.to_bits()).collect();
        xs.sort();
        xs.dedup();
        assert_eq!(xs.len(), 64);
    }

    #[test]
    fn fps_differs_for_other_seeds() {
        let c = random_cloud(500, 1);
        let a = farthest_point_sample(&c, 64, &mut SeedRng::new(5));
        let b = farthest_point_sample(&c, 64, &mut SeedRng::new(6));
        assert_ne!(a, b);
    }

    #[test]
    fn fps_spreads_over_far_clusters() {
        // 100 points near the origin, 3 points 10 m away: any start reaches the far cluster.
        let mut rng = SeedRng::new(9);
        let mut pts: Vec<[f64; 3]> = (0..100).map(|_| [rng.range(0.0, 0.1), rng.range(0.0, 0.1), 0.0]).collect();
        pts.extend([[10.0, 0.0, 0.0], [10.05, 0.0, 0.0], [10.0, 0.05, 0.0]]);
        let mut labels = vec![0; 100];
        labels.extend([1, 1, 1]);
        let c = cloud_of(&pts, &labels);
        for seed in 0..10 {
            let out = farthest_point_sample(&c, 2, &mut SeedRng::new(seed));
            let mut l = out.labels.clone();
            l.sort();
            assert_eq!(l, vec![0, 1], "seed {seed}");
        }
    }

    /// The straightforward versions: a map per voxel, and FPS on the points themselves.
    fn reference_voxel(cloud: &Cloud, voxel: f64) -> Cloud {
        use std::collections::BTreeMap;
        // A voxel's sums: positions, colours, points, and points by label.
        type Voxel = (Vector3<f64>, [f64; 3], usize, BTreeMap<i32, usize>);
        let mut grid: BTreeMap<(i64, i64, i64), Voxel> = BTreeMap::new();
        for ((p, c), &l) in cloud.points.iter().zip(&cloud.colors).zip(&cloud.labels) {
            let key = ((p.x / voxel).floor() as i64, (p.y / voxel).floor() as i64, (p.z / voxel).floor() as i64);
            let v = grid.entry(key).or_insert_with(|| (Vector3::zeros(), [0.0; 3], 0, BTreeMap::new()));
            v.0 += p.coords;
            for (sum, &ck) in v.1.iter_mut().zip(c) {
                *sum += f64::from(ck);
            }
            v.2 += 1;
            *v.3.entry(l).or_insert(0) += 1;
        }
        let mut out = Cloud::default();
        for (sum, color, count, labels) in grid.into_values() {
            let n = count as f64;
            out.points.push(Point3::from(sum / n));
            out.colors.push([(color[0] / n) as f32, (color[1] / n) as f32, (color[2] / n) as f32]);
            let mut best = (i32::MIN, 0usize);
            for (&label, &count) in &labels {
                if count > best.1 {
                    best = (label, count);
                }
            }
            out.labels.push(best.0);
        }
        out
    }

    fn reference_fps(cloud: &Cloud, cap: usize, rng: &mut SeedRng) -> Cloud {
        let first = rng.index(cloud.len());
        cloud.select(&plain_fps(&cloud.points, first, cap))
    }

    // Regression: the sort-based voxel grid and the array-based FPS (made for speed) must give
    // the map-based originals' clouds bit for bit, or every episode would change.
    /// Both ways of sorting the keys: packed (a scan's span, here across zero) and, for a cloud
    /// wider than a packed key holds on one axis, the tuples.
    #[test]
    fn voxel_keys_sort_as_the_reference_packed_or_not() {
        let mut c = random_cloud(3000, 7);
        for p in c.points.iter_mut() {
            p.coords -= Vector3::new(0.5, 0.25, 0.75);
        }
        c.labels = (0..c.len()).map(|i| (i % 3) as i32).collect();
        assert_eq!(voxel_downsample(&c, 0.01), reference_voxel(&c, 0.01), "packed, negative keys");
        let packed = sorted_packed(&[((-3, 0, 5), 1), ((-3, 0, 5), 0), ((-4, 9, 0), 2)]).expect("narrow");
        assert_eq!(packed.iter().map(|&(_, i)| i).collect::<Vec<_>>(), vec![2, 0, 1]);
        c.points[17] = Point3::new(3.0e4, -1.0, 0.0);
        assert!(sorted_packed(&[((0, 0, 0), 0), ((3_000_000, 0, 0), 1)]).is_none(), "2^21 voxels wide");
        assert_eq!(voxel_downsample(&c, 0.01), reference_voxel(&c, 0.01), "tuples, a far outlier");
    }

    #[test]
    fn fast_downsampling_equals_the_reference_bit_for_bit() {
        for seed in 0..4 {
            let mut c = random_cloud(4000, seed);
            let mut rng = SeedRng::new(seed + 100);
            for l in c.labels.iter_mut() {
                *l = (rng.index(5) as i32) - 1;
            }
            for voxel in [0.01, 0.05, 0.2] {
                assert_eq!(voxel_downsample(&c, voxel), reference_voxel(&c, voxel), "seed {seed}, voxel {voxel}");
            }
            let v = voxel_downsample(&c, 0.02);
            assert!(v.len() > 300);
            assert_eq!(farthest_point_sample(&v, 256, &mut SeedRng::new(seed)), reference_fps(&v, 256, &mut SeedRng::new(seed)));
        }
        // A surface with duplicates and exact ties (a grid), as rendered scenes are: up to every point.
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..30 {
                pts.push([i as f64 * 0.01, j as f64 * 0.01, 0.5 + 0.002 * ((i * j) % 7) as f64]);
            }
        }
        pts.extend_from_within(..50);
        let grid = cloud_of(&pts, &vec![0; pts.len()]);
        for cap in [1, 2, 100, 1000, grid.len() - 1] {
            assert_eq!(
                farthest_point_sample(&grid, cap, &mut SeedRng::new(1)),
                reference_fps(&grid, cap, &mut SeedRng::new(1)),
                "cap {cap}"
            );
        }
    }

    /// A scan's size (a table top and a box on it, about 250 cells in 30 blocks) and cap, where
    /// most picks skip whole blocks: the same picks as the plain loop.
    #[test]
    fn fps_by_blocks_equals_the_reference_on_a_scan_sized_cloud() {
        let mut rng = SeedRng::new(5);
        let mut pts: Vec<[f64; 3]> = (0..9000).map(|_| [rng.uniform() * 1.1, rng.uniform() * 1.2 - 0.6, 0.0]).collect();
        pts.extend((0..3000).map(|_| [0.4 + rng.uniform() * 0.2, rng.uniform() * 0.2, rng.uniform() * 0.3]));
        let c = cloud_of(&pts, &vec![0; pts.len()]);
        assert!(CellFps::new(&c.points).blocks.len() > 10);
        assert_eq!(farthest_point_sample(&c, 2048, &mut SeedRng::new(9)), reference_fps(&c, 2048, &mut SeedRng::new(9)));
    }

    #[test]
    fn fps_is_identity_when_the_cloud_fits() {
        let c = random_cloud(20, 2);
        assert_eq!(farthest_point_sample(&c, 20, &mut SeedRng::new(0)), c);
        assert_eq!(farthest_point_sample(&c, 100, &mut SeedRng::new(0)), c);
        assert!(farthest_point_sample(&c, 0, &mut SeedRng::new(0)).is_empty());
    }
}
