//! Nearest-neighbour queries on a uniform grid of points (mm).

/// A uniform bucket grid over a point set for nearest-point queries.
///
/// Cells are cubes sized so that a cell holds about two points on average; a query searches
/// shells of cells outwards until no unsearched cell can hold a closer point.
#[derive(Clone, Debug)]
pub struct PointGrid {
    points: Vec<[f64; 3]>,
    lo: [f64; 3],
    cell_mm: f64,
    dims: [usize; 3],
    /// Start offsets into `items` per cell (length n_cells + 1).
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl PointGrid {
    /// Builds the grid; `points` must be finite (non-finite points are never returned).
    pub fn new(points: &[[f64; 3]]) -> Self {
        let finite: Vec<usize> = (0..points.len()).filter(|&i| points[i].iter().all(|c| c.is_finite())).collect();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &i in &finite {
            for k in 0..3 {
                lo[k] = lo[k].min(points[i][k]);
                hi[k] = hi[k].max(points[i][k]);
            }
        }
        if finite.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let ext: Vec<f64> = (0..3).map(|k| (hi[k] - lo[k]).max(1e-9)).collect();
        let vol = ext[0] * ext[1] * ext[2];
        let n = finite.len().max(1) as f64;
        // Surfaces fill a bounding box sparsely; aim at ~2 points per cell of the box volume but
        // never fewer than one cell per axis or more than 128 per axis.
        let mut cell = (2.0 * vol / n).cbrt().max(1e-6);
        let max_ext = ext.iter().cloned().fold(0.0, f64::max);
        cell = cell.max(max_ext / 128.0);
        let dims = [0, 1, 2].map(|k| ((ext[k] / cell).floor() as usize + 1).max(1));
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0u32; n_cells + 1];
        let cell_of = |p: &[f64; 3]| -> usize {
            let c = [0, 1, 2].map(|k| (((p[k] - lo[k]) / cell) as usize).min(dims[k] - 1));
            c[0] + dims[0] * (c[1] + dims[1] * c[2])
        };
        for &i in &finite {
            counts[cell_of(&points[i]) + 1] += 1;
        }
        for c in 0..n_cells {
            counts[c + 1] += counts[c];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; finite.len()];
        for &i in &finite {
            let c = cell_of(&points[i]);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Self { points: points.to_vec(), lo, cell_mm: cell, dims, starts: counts, items }
    }

    /// Index and distance (mm) of the point nearest to `p` within `max_dist_mm`
    /// (use `f64::INFINITY` for no limit); `None` if there is none.
    pub fn nearest(&self, p: [f64; 3], max_dist_mm: f64) -> Option<(usize, f64)> {
        if self.items.is_empty() || p.iter().any(|c| !c.is_finite()) {
            return None;
        }
        let cf = [0, 1, 2].map(|k| ((p[k] - self.lo[k]) / self.cell_mm).floor());
        let ci = [0, 1, 2].map(|k| cf[k].clamp(0.0, (self.dims[k] - 1) as f64) as i64);
        // Distance from p to the clamped cell's box (p may lie outside the grid).
        let mut outside2 = 0.0;
        for k in 0..3 {
            let a = self.lo[k] + ci[k] as f64 * self.cell_mm;
            let b = a + self.cell_mm;
            let d = if p[k] < a {
                a - p[k]
            } else if p[k] > b {
                p[k] - b
            } else {
                0.0
            };
            outside2 += d * d;
        }
        let outside = outside2.sqrt();
        let max_r = *self.dims.iter().max().unwrap() as i64;
        let mut best: Option<(usize, f64)> = None;
        for r in 0..=max_r {
            // Points in shell r are at least (r − 1)·cell + outside away... conservatively
            // (r − 1)·cell from p when p is inside its cell.
            let shell_min = ((r - 1).max(0) as f64) * self.cell_mm;
            let bound = if r == 0 { 0.0 } else { shell_min.max(outside) };
            if let Some((_, d)) = best {
                if d <= bound {
                    break;
                }
            }
            if bound > max_dist_mm {
                break;
            }
            self.visit_shell(ci, r, |i| {
                let q = self.points[i];
                let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
                if d <= max_dist_mm && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            });
        }
        best
    }

    fn visit_shell(&self, c: [i64; 3], r: i64, mut f: impl FnMut(usize)) {
        let d = self.dims.map(|v| v as i64);
        for z in (c[2] - r).max(0)..=(c[2] + r).min(d[2] - 1) {
            for y in (c[1] - r).max(0)..=(c[1] + r).min(d[1] - 1) {
                let on_yz = (z - c[2]).abs() == r || (y - c[1]).abs() == r;
                let xs: Vec<i64> = if on_yz {
                    ((c[0] - r).max(0)..=(c[0] + r).min(d[0] - 1)).collect()
                } else {
                    [c[0] - r, c[0] + r]
                        .into_iter()
                        .take(if r == 0 { 1 } else { 2 })
                        .filter(|&x| x >= 0 && x < d[0])
                        .collect()
                };
                for x in xs {
                    let cell = (x + d[0] * (y + d[1] * z)) as usize;
                    for &i in &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize] {
                        f(i as usize);
                    }
                }
            }
        }
    }
}
