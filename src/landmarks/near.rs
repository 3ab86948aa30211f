//! Landmarks bucketed in square cells, so that the neighbours of a landmark are found among
//! the few cells around it instead of among all n landmarks: what keeps the Hough stage's pairs
//! and the corridor votes linear in the size of the map.

use super::Landmark;

/// Landmarks by cell, in compressed rows: the landmarks of cell c are
/// `items[start[c]..start[c + 1]]`, in increasing order.
pub(super) struct Buckets {
    cell: f64,
    x0: f64,
    y0: f64,
    cols: usize,
    rows: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Buckets {
    /// Cells sized for about two landmarks each over the map's bounding box, and never more
    /// cells than twice the landmarks (a map of one straight line has a box of no area).
    pub fn new(lms: &[Landmark]) -> Self {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for l in lms {
            (x0, y0, x1, y1) = (x0.min(l.x), y0.min(l.y), x1.max(l.x), y1.max(l.y));
        }
        let n = lms.len().max(1) as f64;
        let (w, h) = ((x1 - x0).max(0.0), (y1 - y0).max(0.0));
        let cell = (2.0 * w * h / n).sqrt().max(w.max(h) / n).max(1e-9);
        let cols = (w / cell) as usize + 1;
        let rows = (h / cell) as usize + 1;
        let at = |l: &Landmark| Self::index(((l.x - x0) / cell) as usize, ((l.y - y0) / cell) as usize, cols, rows);
        let mut start = vec![0u32; cols * rows + 1];
        for l in lms {
            start[at(l) + 1] += 1;
        }
        for c in 0..cols * rows {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; lms.len()];
        for (i, l) in lms.iter().enumerate() {
            let c = at(l);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Self { cell, x0, y0, cols, rows, start, items }
    }

    fn index(col: usize, row: usize, cols: usize, rows: usize) -> usize {
        row.min(rows - 1) * cols + col.min(cols - 1)
    }

    /// The landmarks of the cells at Chebyshev ring `ring` around the cell of (x, y).
    fn ring(&self, x: f64, y: f64, ring: usize) -> impl Iterator<Item = usize> + '_ {
        let col = (((x - self.x0) / self.cell).max(0.0) as usize).min(self.cols - 1) as isize;
        let row = (((y - self.y0) / self.cell).max(0.0) as usize).min(self.rows - 1) as isize;
        let r = ring as isize;
        let (cols, rows) = (self.cols as isize, self.rows as isize);
        (row - r..=row + r)
            .flat_map(move |j| (col - r..=col + r).map(move |i| (i, j)))
            .filter(move |&(i, j)| {
                (i - col).abs().max((j - row).abs()) == r && (0..cols).contains(&i) && (0..rows).contains(&j)
            })
            .flat_map(move |(i, j)| {
                let c = (j * cols + i) as usize;
                self.items[self.start[c] as usize..self.start[c + 1] as usize].iter().map(|&k| k as usize)
            })
    }

    /// Every landmark other than `i` within `radius` of landmark `i`, in increasing order.
    pub fn within(&self, lms: &[Landmark], i: usize, radius: f64) -> Vec<usize> {
        let a = &lms[i];
        // saturating: a map at coordinates near f64::MAX has an infinite radius
        let rings = ((radius / self.cell).ceil() as usize).saturating_add(1);
        let mut out: Vec<usize> = (0..=rings.min(self.cols.max(self.rows)))
            .flat_map(|r| self.ring(a.x, a.y, r))
            .filter(|&j| j != i && (lms[j].x - a.x).hypot(lms[j].y - a.y) <= radius)
            .collect();
        out.sort_unstable();
        out
    }

    /// The `k` landmarks nearest to landmark `i` (fewer when the map has fewer), as
    /// (distance, index), nearest first, ties by index.
    pub fn nearest(&self, lms: &[Landmark], i: usize, k: usize) -> Vec<(f64, usize)> {
        let a = &lms[i];
        let mut found: Vec<(f64, usize)> = Vec::new();
        let order = |x: &(f64, usize), y: &(f64, usize)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
        for r in 0..=self.cols.max(self.rows) {
            found.extend(
                self.ring(a.x, a.y, r).filter(|&j| j != i).map(|j| ((lms[j].x - a.x).hypot(lms[j].y - a.y), j)),
            );
            // every landmark closer than r cells has been seen once ring r is done
            if found.len() >= k {
                found.sort_by(order);
                if found[k - 1].0 <= r as f64 * self.cell {
                    found.truncate(k);
                    return found;
                }
            }
        }
        found.sort_by(order);
        found.truncate(k);
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_agree_with_brute_force() {
        // a grid, a line and a far cluster: cells of very different fill
        let mut lms: Vec<Landmark> =
            (0..15).flat_map(|i| (0..9).map(move |j| Landmark::at(i as f64 * 2.6, j as f64 * 1.7))).collect();
        lms.extend((0..40).map(|k| Landmark::at(100.0 + k as f64 * 0.37, -20.0)));
        lms.extend((0..7).map(|k| Landmark::at(-50.0 + (k % 3) as f64 * 0.01, 60.0 + (k / 3) as f64 * 0.01)));
        let b = Buckets::new(&lms);
        for i in 0..lms.len() {
            let mut all: Vec<(f64, usize)> = (0..lms.len())
                .filter(|&j| j != i)
                .map(|j| ((lms[j].x - lms[i].x).hypot(lms[j].y - lms[i].y), j))
                .collect();
            all.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            assert_eq!(b.nearest(&lms, i, 8), all[..8].to_vec(), "landmark {i}");
            let mut near: Vec<usize> = all.iter().filter(|t| t.0 <= 6.0).map(|t| t.1).collect();
            near.sort_unstable();
            assert_eq!(b.within(&lms, i, 6.0), near, "landmark {i}");
        }
    }
}
