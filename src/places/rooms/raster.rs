//! Rasters of labels: neighbours, connected components, outlines traced and simplified.

/// The 4-neighbours of pixel `i` of a row-major `w` × `h` raster.
pub(super) fn neighbours4(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (r, c) = (i / w, i % w);
    [(r > 0).then(|| i - w), (r + 1 < h).then(|| i + w), (c > 0).then(|| i - 1), (c + 1 < w).then(|| i + 1)]
        .into_iter()
        .flatten()
}

/// The 8-neighbours of pixel `i` of a row-major `w` × `h` raster.
fn neighbours8(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (r, c) = ((i / w) as i64, (i % w) as i64);
    (-1..=1i64)
        .flat_map(move |dr| (-1..=1i64).map(move |dc| (r + dr, c + dc)))
        .filter(move |&(rr, cc)| rr >= 0 && cc >= 0 && rr < h as i64 && cc < w as i64 && (rr, cc) != (r, c))
        .map(move |(rr, cc)| rr as usize * w + cc as usize)
}

/// Labels the connected components of `mask` (row-major, `w` × `h`; 8-connected if
/// `diagonal`, else 4-connected) 1, 2, … in raster order of their first pixel, 0 outside the
/// mask; with each component's size.
pub(super) fn label_components(mask: &[bool], w: usize, h: usize, diagonal: bool) -> (Vec<u32>, Vec<usize>) {
    let mut label = vec![0u32; mask.len()];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || label[start] != 0 {
            continue;
        }
        let id = sizes.len() as u32 + 1;
        label[start] = id;
        stack.push(start);
        let mut n = 0;
        while let Some(i) = stack.pop() {
            n += 1;
            let mut visit = |j: usize| {
                if mask[j] && label[j] == 0 {
                    label[j] = id;
                    stack.push(j);
                }
            };
            if diagonal {
                neighbours8(i, w, h).for_each(&mut visit);
            } else {
                neighbours4(i, w, h).for_each(&mut visit);
            }
        }
        sizes.push(n);
    }
    (label, sizes)
}

/// Labels the 4-connected components of `mask` (row-major, `w` × `h`) 1, 2, … in raster
/// order of their first pixel, 0 outside the mask; with each component's size.
pub fn components(mask: &[bool], w: usize, h: usize) -> (Vec<u32>, Vec<usize>) {
    label_components(mask, w, h, false)
}

/// The outer outline of the 4-connected region `id` of `raster` whose first pixel in raster
/// order is `start`, by following the cracks between pixels with the region on the right;
/// image coordinates of pixel corners.
pub(super) fn outline(raster: &[u32], w: usize, h: usize, id: u32, start: usize) -> Vec<[i64; 2]> {
    let inside = |x: i64, y: i64| {
        x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && raster[y as usize * w + x as usize] == id
    };
    const DIRS: [[i64; 2]; 4] = [[1, 0], [0, 1], [-1, 0], [0, -1]]; // east, south, west, north
    let (x0, y0) = ((start % w) as i64, (start / w) as i64);
    let (mut x, mut y, mut d) = (x0, y0, 0usize);
    let mut ring = vec![[x0, y0]];
    loop {
        x += DIRS[d][0];
        y += DIRS[d][1];
        // the pixels ahead on the left and on the right of the vertex reached
        let (ahead_left, ahead_right) = match d {
            0 => ((x, y - 1), (x, y)),
            1 => ((x, y), (x - 1, y)),
            2 => ((x - 1, y), (x - 1, y - 1)),
            _ => ((x - 1, y - 1), (x, y - 1)),
        };
        let next = if !inside(ahead_right.0, ahead_right.1) {
            (d + 1) % 4
        } else if inside(ahead_left.0, ahead_left.1) {
            (d + 3) % 4
        } else {
            d
        };
        if x == x0 && y == y0 && next == 0 {
            break;
        }
        if next != d {
            ring.push([x, y]);
        }
        d = next;
    }
    ring
}

/// Douglas–Peucker simplification of a closed ring to within `tol`.
pub(super) fn simplify(ring: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
    fn dp(p: &[[f64; 2]], tol: f64, keep: &mut [bool], lo: usize, hi: usize) {
        let (a, b) = (p[lo], p[hi]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        let mut best = (0.0, lo);
        for (i, q) in p.iter().enumerate().take(hi).skip(lo + 1) {
            let d = if len == 0.0 {
                (q[0] - a[0]).hypot(q[1] - a[1])
            } else {
                ((q[0] - a[0]) * dy - (q[1] - a[1]) * dx).abs() / len
            };
            if d > best.0 {
                best = (d, i);
            }
        }
        if best.0 > tol {
            keep[best.1] = true;
            dp(p, tol, keep, lo, best.1);
            dp(p, tol, keep, best.1, hi);
        }
    }
    if ring.len() < 4 {
        return ring.to_vec();
    }
    // split the ring at its first vertex and the vertex farthest from it
    let far = (1..ring.len())
        .max_by(|&i, &j| {
            let d = |k: usize| (ring[k][0] - ring[0][0]).hypot(ring[k][1] - ring[0][1]);
            d(i).total_cmp(&d(j)).then(j.cmp(&i))
        })
        .unwrap_or(1);
    let mut closed = ring.to_vec();
    closed.push(ring[0]);
    let mut keep = vec![false; closed.len()];
    keep[0] = true;
    keep[far] = true;
    dp(&closed, tol, &mut keep, 0, far);
    dp(&closed, tol, &mut keep, far, closed.len() - 1);
    closed.pop();
    let kept: Vec<[f64; 2]> = closed.into_iter().zip(keep).filter_map(|(p, k)| k.then_some(p)).collect();
    // a polygon needs three corners, whatever the tolerance
    if kept.len() < 3 {
        ring.to_vec()
    } else {
        kept
    }
}
