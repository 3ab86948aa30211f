//! Routes on the route graph: the shortest by length over its directed edges, as `sm:route`
//! answers them.

use super::RouteGraph;
use std::collections::{BinaryHeap, HashMap};

/// A route search stopped before it ended (a query's time ran out).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cancelled;

/// A route graph prepared for many searches: each node's edges out and the node of each face,
/// found once rather than at every search.
#[derive(Debug, Clone)]
pub struct Router {
    pub graph: RouteGraph,
    /// Indices into the graph's edges, by the node they leave.
    out: Vec<Vec<usize>>,
    /// The node at each drivable face's centroid, by the face's IRI.
    node_of: HashMap<String, usize>,
}

/// A node to settle and how far it lies, nearest first, then by index.
#[derive(Debug, PartialEq)]
struct Open(f64, usize);

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Router {
    pub fn new(graph: RouteGraph) -> Self {
        let mut out = vec![Vec::new(); graph.nodes.len()];
        for (k, e) in graph.edges.iter().enumerate() {
            out[e.from].push(k);
        }
        let node_of = graph
            .nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.id.starts_with("face-"))
            .map(|(k, n)| (n.face.clone(), k))
            .collect();
        Router { graph, out, node_of }
    }

    /// The shortest route by length over the directed edges from the node of face `from` to
    /// that of face `to` (IRIs): the faces it crosses, in order; empty where there is none (a
    /// face that is not a node of the main networks has none). Of routes equally long, the
    /// one settled first, nodes in index order. Stops with [`Cancelled`] once `cancelled`
    /// says so. O(E log V).
    pub fn route(&self, from: &str, to: &str, cancelled: impl Fn() -> bool) -> Result<Vec<&str>, Cancelled> {
        let (Some(&from), Some(&to)) = (self.node_of.get(from), self.node_of.get(to)) else { return Ok(Vec::new()) };
        let g = &self.graph;
        let mut dist = vec![f64::INFINITY; g.nodes.len()];
        let mut previous = vec![usize::MAX; g.nodes.len()];
        dist[from] = 0.0;
        let mut open = BinaryHeap::from([Open(0.0, from)]);
        while let Some(Open(d, n)) = open.pop() {
            if cancelled() {
                return Err(Cancelled);
            }
            if n == to {
                let mut path = vec![to];
                while let Some(&p) = path.last().map(|&n| &previous[n]).filter(|&&p| p != usize::MAX) {
                    path.push(p);
                }
                return Ok(path.into_iter().rev().map(|n| g.nodes[n].face.as_str()).collect());
            }
            if d > dist[n] {
                continue;
            }
            for e in self.out[n].iter().map(|&k| &g.edges[k]) {
                let next = d + e.length;
                if next < dist[e.to] {
                    (dist[e.to], previous[e.to]) = (next, n);
                    open.push(Open(next, e.to));
                }
            }
        }
        Ok(Vec::new())
    }
}
