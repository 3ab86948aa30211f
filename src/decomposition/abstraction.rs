//! Cogency, connectivity and template matching on the adjacency graph (Paper B II-D, II-E):
//! the occupancy-only baseline that a rule file later replaces.

use super::stats::{EdgeStats, FaceStats};
use super::AdjacencyGraph;
use petgraph::visit::EdgeRef;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// Thresholds of the occupancy-only abstraction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AbstractionParams {
    /// Occupancy counted for unknown pixels in cogency (1: unexplored space blocks).
    pub unknown_as: f64,
    /// t1: face disparity |O(f1) − O(f2)| above which an edge is cogent.
    pub disparity_threshold: f64,
    /// t2: edge occupancy O(e) above which an edge is cogent (a freestanding wall).
    pub edge_occupancy_threshold: f64,
    /// A face whose occupancy (unknown counted as `unknown_as`) is at most this is open space.
    pub open_max_occupancy: f64,
}

impl Default for AbstractionParams {
    fn default() -> Self {
        Self { unknown_as: 1.0, disparity_threshold: 0.4, edge_occupancy_threshold: 0.6, open_max_occupancy: 0.3 }
    }
}

/// What the templates of Algorithm 1 make of a face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Place {
    /// Occupied or unexplored: not open space.
    Blocked,
    /// Open space that no template matched.
    Open,
    /// A chain link: one or two open neighbours that do not see each other.
    Corridor,
    /// Three open neighbours, pairwise separated (T-type).
    TJunction,
    /// Four open neighbours, pairwise separated (X-type).
    XJunction,
}

/// Occupancy of a face with unknown pixels counted as `unknown_as`.
pub fn effective_occupancy(f: &FaceStats, unknown_as: f64) -> f64 {
    f.occupancy * (1.0 - f.unknown) + unknown_as * f.unknown
}

/// C(e) = (|O(f1) − O(f2)| > t1) ∨ (O(e) > t2); an edge on the map's boundary is cogent.
pub fn cogency(faces: &[Option<usize>; 2], stats: &[FaceStats], edge: &EdgeStats, p: &AbstractionParams) -> bool {
    match faces {
        [Some(a), Some(b)] => {
            let d =
                (effective_occupancy(&stats[*a], p.unknown_as) - effective_occupancy(&stats[*b], p.unknown_as)).abs();
            d > p.disparity_threshold || edge.occupancy > p.edge_occupancy_threshold
        }
        _ => true,
    }
}

/// Algorithm 1 (junction templates) and the corridor template over the open faces and
/// their connected links.
pub fn match_templates(graph: &AdjacencyGraph, connected: &[bool], open: &[bool]) -> Vec<Place> {
    let n = graph.node_count();
    let nbrs: Vec<BTreeSet<usize>> = (0..n)
        .map(|i| {
            if !open[i] {
                return BTreeSet::new();
            }
            graph
                .edges(petgraph::graph::NodeIndex::new(i))
                .filter(|e| connected[e.id().index()])
                .map(|e| {
                    let (a, b) = (e.source().index(), e.target().index());
                    if a == i {
                        b
                    } else {
                        a
                    }
                })
                .filter(|&m| open[m])
                .collect()
        })
        .collect();
    (0..n)
        .map(|i| {
            if !open[i] {
                return Place::Blocked;
            }
            let ns: Vec<usize> = nbrs[i].iter().copied().collect();
            // valid when no two neighbours share a neighbour other than n_i
            let separated = ns.iter().enumerate().all(|(x, &l)| {
                ns[x + 1..].iter().all(|&k| nbrs[l].intersection(&nbrs[k]).all(|&c| c == i) && !nbrs[l].contains(&k))
            });
            match (separated, ns.len()) {
                (true, 3) => Place::TJunction,
                (true, 4) => Place::XJunction,
                (true, 1 | 2) => Place::Corridor,
                _ => Place::Open,
            }
        })
        .collect()
}

/// Corridors as chains: the connected components of corridor faces, each sorted.
pub fn corridor_chains(graph: &AdjacencyGraph, connected: &[bool], places: &[Place]) -> Vec<Vec<usize>> {
    let n = places.len();
    let mut comp = vec![usize::MAX; n];
    let mut chains = Vec::new();
    for s in 0..n {
        if places[s] != Place::Corridor || comp[s] != usize::MAX {
            continue;
        }
        let id = chains.len();
        let mut stack = vec![s];
        let mut members = Vec::new();
        comp[s] = id;
        while let Some(u) = stack.pop() {
            members.push(u);
            for e in graph.edges(petgraph::graph::NodeIndex::new(u)) {
                if !connected[e.id().index()] {
                    continue;
                }
                let v = if e.source().index() == u { e.target().index() } else { e.source().index() };
                if places[v] == Place::Corridor && comp[v] == usize::MAX {
                    comp[v] = id;
                    stack.push(v);
                }
            }
        }
        members.sort_unstable();
        chains.push(members);
    }
    chains
}

#[cfg(test)]
mod tests {
    use super::*;
    use petgraph::graph::NodeIndex;

    fn face(occupancy: f64, unknown: f64) -> FaceStats {
        FaceStats {
            pixels: 100,
            occupancy,
            unknown,
            exterior: 0.0,
            area_m2: 1.0,
            centroid: [0.0, 0.0],
            elongation: 1.0,
        }
    }

    fn edge(occupancy: f64) -> EdgeStats {
        EdgeStats { occupancy, length_m: 1.0 }
    }

    #[test]
    fn cogency_by_disparity_edge_occupancy_and_boundary() {
        let p = AbstractionParams::default();
        let stats = [face(0.0, 0.0), face(1.0, 0.0), face(0.1, 0.0), face(0.0, 1.0)];
        assert!(cogency(&[Some(0), Some(1)], &stats, &edge(0.0), &p), "free beside occupied: a separating wall");
        assert!(!cogency(&[Some(0), Some(2)], &stats, &edge(0.1), &p), "open floor");
        assert!(cogency(&[Some(0), Some(2)], &stats, &edge(0.9), &p), "a freestanding wall");
        assert!(cogency(&[Some(0), None], &stats, &edge(0.0), &p), "the map's boundary");
        assert!(cogency(&[Some(0), Some(3)], &stats, &edge(0.0), &p), "unexplored space blocks");
        let lenient = AbstractionParams { unknown_as: 0.0, ..p };
        assert!(!cogency(&[Some(0), Some(3)], &stats, &edge(0.0), &lenient));
    }

    /// A graph from undirected pairs; all links connected, all nodes open.
    fn graph(n: usize, pairs: &[(usize, usize)]) -> AdjacencyGraph {
        let mut g = AdjacencyGraph::default();
        for i in 0..n {
            g.add_node(i);
        }
        for (k, &(a, b)) in pairs.iter().enumerate() {
            g.add_edge(NodeIndex::new(a), NodeIndex::new(b), k);
        }
        g
    }

    #[test]
    fn algorithm_1_finds_x_and_t_junctions_and_corridors() {
        // a plus: centre 0, arms 1..=4, each continued by 5..=8
        let g = graph(9, &[(0, 1), (0, 2), (0, 3), (0, 4), (1, 5), (2, 6), (3, 7), (4, 8)]);
        let places = match_templates(&g, &[true; 8], &[true; 9]);
        assert_eq!(places[0], Place::XJunction);
        assert!(places[1..].iter().all(|&p| p == Place::Corridor), "{places:?}");
        // cutting one arm's link leaves a T
        let mut connected = [true; 8];
        connected[3] = false;
        assert_eq!(match_templates(&g, &connected, &[true; 9])[0], Place::TJunction);
        // an occupied arm does not count either
        let mut open = [true; 9];
        open[4] = false;
        let places = match_templates(&g, &[true; 8], &open);
        assert_eq!((places[0], places[4]), (Place::TJunction, Place::Blocked));
        let chains = corridor_chains(&g, &[true; 8], &match_templates(&g, &[true; 8], &[true; 9]));
        assert_eq!(chains, vec![vec![1, 5], vec![2, 6], vec![3, 7], vec![4, 8]]);
    }

    #[test]
    fn open_areas_are_not_junctions() {
        // a 3 × 3 grid of open faces: the centre's neighbours see each other through corners
        let mut pairs = Vec::new();
        for r in 0..3 {
            for c in 0..3 {
                let i = r * 3 + c;
                if c < 2 {
                    pairs.push((i, i + 1));
                }
                if r < 2 {
                    pairs.push((i, i + 3));
                }
            }
        }
        let g = graph(9, &pairs);
        let places = match_templates(&g, &vec![true; pairs.len()], &[true; 9]);
        assert_eq!(places[4], Place::Open);
        // a triangle is no corridor
        let t = graph(3, &[(0, 1), (1, 2), (2, 0)]);
        assert!(match_templates(&t, &[true; 3], &[true; 3]).iter().all(|&p| p == Place::Open));
    }
}
