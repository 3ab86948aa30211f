//! Invariants of the planar subdivision and its dual graph (Paper B II-C) on random and
//! degenerate line sets: Euler's formula, two faces per interior edge, inverse dual maps,
//! areas that sum to the map, pixels that belong to exactly one face, exact vertices where
//! several lines meet.

use rand::{Rng, SeedableRng};
use semmap::decomposition::{build_subdivision, face_spans, polygon_area, Subdivision};
use semmap::grid::{MapFrame, OccupancyGrid};
use semmap::{decompose, DecompositionParams, Line};

fn line(theta_deg: f64, rho: f64, orientation: usize) -> Line {
    Line { theta: theta_deg.to_radians(), rho, importance: 1.0, width: 1.0, orientation }
}

/// A line of direction θ through point p.
fn through(theta_deg: f64, p: [f64; 2], orientation: usize) -> Line {
    let t = theta_deg.to_radians();
    line(theta_deg, -t.sin() * p[0] + t.cos() * p[1], orientation)
}

fn random_lines(rng: &mut impl Rng, w: f64, h: f64) -> Vec<Line> {
    let k = rng.gen_range(1..5);
    let angles: Vec<f64> = (0..k).map(|_| rng.gen_range(-90.0..90.0)).collect();
    let mut lines = Vec::new();
    for (o, &a) in angles.iter().enumerate() {
        for _ in 0..rng.gen_range(1..12) {
            let p = [rng.gen_range(0.0..w), rng.gen_range(0.0..h)];
            lines.push(through(a, p, o));
        }
    }
    // three or more lines through one point
    let c = [rng.gen_range(0.0..w), rng.gen_range(0.0..h)];
    for (o, a) in [10.0, 55.0, -35.0, 80.0].iter().enumerate() {
        lines.push(through(*a, c, angles.len() + o));
    }
    // nearly parallel to the first orientation, and one through a corner
    lines.push(through(angles[0] + 1e-6, [w / 2.0, h / 2.0], angles.len() + 4));
    lines.push(through(37.0, [0.0, 0.0], angles.len() + 5));
    lines
}

fn check(s: &Subdivision, w: usize, h: usize) {
    let (v, e, f) = (s.vertices.len() as i64, s.edges.len() as i64, s.faces.len() as i64);
    assert_eq!(v - e + f, 1, "Euler: V − E + F(bounded) = 1 for one component (V {v}, E {e}, F {f})");
    for (ei, edge) in s.edges.iter().enumerate() {
        let faces = s.neighbours(ei);
        let on_boundary = matches!(edge.carrier, semmap::decomposition::Carrier::Boundary(_));
        assert_eq!(faces.len(), if on_boundary { 1 } else { 2 }, "edge {ei} {edge:?}");
        for fi in faces {
            assert!(s.faces[fi].edges.contains(&ei));
        }
    }
    let mut area = 0.0;
    for fi in 0..s.faces.len() {
        let poly = s.polygon(fi);
        let a = polygon_area(&poly);
        assert!(a > 0.0, "face {fi} is counter-clockwise");
        for i in 0..poly.len() {
            let (p, q, r) = (poly[i], poly[(i + 1) % poly.len()], poly[(i + 2) % poly.len()]);
            let cross = (q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0]);
            assert!(cross > -1e-9, "face {fi} is convex");
        }
        area += a;
    }
    let total = (w * h) as f64;
    assert!((area - total).abs() < 1e-6 * total, "areas {area} vs {total}");
    let mut hits = vec![0u8; w * h];
    for spans in face_spans(s, h, w) {
        for sp in spans {
            for c in sp.cols.0..sp.cols.1 {
                hits[sp.row * w + c] += 1;
            }
        }
    }
    assert!(hits.iter().all(|&n| n == 1), "every pixel in exactly one face");
}

#[test]
fn random_arrangements_keep_their_invariants() {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2024);
    for _ in 0..60 {
        let (w, h) = (rng.gen_range(20..300), rng.gen_range(20..300));
        let lines = random_lines(&mut rng, w as f64, h as f64);
        let s = build_subdivision(&lines, [0.0, 0.0, w as f64, h as f64]);
        check(&s, w, h);
    }
}

#[test]
fn lines_through_one_point_make_one_vertex() {
    let c = [40.0, 30.0];
    let lines: Vec<Line> =
        [0.0, 30.0, 60.0, 90.0 - 1e-9, -45.0].iter().enumerate().map(|(o, &a)| through(a, c, o)).collect();
    let s = build_subdivision(&lines, [0.0, 0.0, 100.0, 70.0]);
    let near: Vec<_> = s.vertices.iter().filter(|v| (v[0] - c[0]).hypot(v[1] - c[1]) < 1e-3).collect();
    assert_eq!(near.len(), 1, "{near:?}");
    let vi = s.vertices.iter().position(|v| (v[0] - c[0]).hypot(v[1] - c[1]) < 1e-3).unwrap();
    let degree = s.edges.iter().filter(|e| e.vertices.contains(&vi)).count();
    assert_eq!(degree, 10);
    check(&s, 100, 70);
}

#[test]
fn axis_grid_has_the_expected_cells() {
    // 3 vertical and 2 horizontal lines cut a 100 × 60 map into 4 × 3 cells
    let mut lines: Vec<Line> = [20.0, 50.0, 75.0].iter().map(|&x| through(90.0, [x, 0.0], 0)).collect();
    lines.extend([15.0, 40.0].iter().map(|&y| through(0.0, [0.0, y], 1)));
    let s = build_subdivision(&lines, [0.0, 0.0, 100.0, 60.0]);
    assert_eq!(s.faces.len(), 12);
    assert_eq!(s.vertices.len(), 4 * 5);
    check(&s, 100, 60);
}

#[test]
fn an_offset_rectangle_is_covered_exactly() {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(99);
    let lines = random_lines(&mut rng, 200.0, 150.0);
    let s = build_subdivision(&lines, [30.0, 20.0, 170.0, 140.0]);
    let area: f64 = (0..s.faces.len()).map(|f| s.area(f)).sum();
    assert!((area - 140.0 * 120.0).abs() < 1e-6);
    let (v, e, f) = (s.vertices.len() as i64, s.edges.len() as i64, s.faces.len() as i64);
    assert_eq!(v - e + f, 1);
    let covered: usize = face_spans(&s, 150, 200).iter().flatten().map(|sp| sp.cols.1 - sp.cols.0).sum();
    assert_eq!(covered, 140 * 120);
}

#[test]
fn dual_graph_is_the_inverse_of_the_subdivision() {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
    let (w, h) = (120usize, 90usize);
    let frame = MapFrame { resolution: 0.05, origin: [0.0, 0.0, 0.0], width: w, height: h };
    let cells: Vec<u8> = (0..w * h).map(|_| if rng.gen_bool(0.3) { 100 } else { 0 }).collect();
    let grid = OccupancyGrid::new(frame, cells);
    let lines = random_lines(&mut rng, w as f64, h as f64);
    let d = decompose(&grid, &lines, &DecompositionParams::default());
    assert_eq!(d.graph.node_count(), d.subdivision.faces.len());
    assert_eq!(d.graph.edge_count(), d.link_edge.len());
    for (l, &e) in d.link_edge.iter().enumerate() {
        assert_eq!(d.edge_link[e], Some(l));
        let g = d.graph.edge_endpoints(petgraph::graph::EdgeIndex::new(l)).unwrap();
        let mut nodes = [g.0.index(), g.1.index()];
        nodes.sort();
        let mut faces = d.subdivision.neighbours(e);
        faces.sort();
        assert_eq!(faces, nodes.to_vec());
        assert_eq!(d.connected[l], !d.cogent[e]);
    }
    for (e, link) in d.edge_link.iter().enumerate() {
        assert_eq!(link.is_some(), d.subdivision.neighbours(e).len() == 2);
    }
    let pixels: usize = d.face_stats.iter().map(|f| f.pixels).sum();
    assert_eq!(pixels, w * h);
}
