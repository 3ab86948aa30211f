//! The adaptive cell decomposition (Paper B II-C to II-E): the planar subdivision of the map
//! by its lines, the dual adjacency graph, face and edge statistics, cogency of edges,
//! connectivity of links and the template labels of the occupancy-only baseline.

mod abstraction;
mod arrangement;
mod stats;

pub use abstraction::{cogency, corridor_chains, effective_occupancy, match_templates, AbstractionParams, Place};
pub use arrangement::{
    build as build_subdivision, build_regions, chord, polygon_area, Carrier, Edge, Face, Subdivision,
};
pub use stats::{edge_stats, face_raster, face_spans, face_stats, rectangle_sides, EdgeStats, FaceStats, Span};

use crate::grid::{MapFrame, OccupancyGrid, UNKNOWN};
use crate::structure::{Line, Partition};
use serde::{Deserialize, Serialize};

/// The adjacency graph A = (N, L): node i is face i, each link carries its edge's index.
pub type AdjacencyGraph = petgraph::graph::UnGraph<usize, usize>;

/// Parameters of the decomposition stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecompositionParams {
    /// Subdivide only the bounding box of the explored (known) cells, grown by
    /// `clip_margin_px`, instead of the whole image: unexplored margins then add no faces.
    pub clip_to_known: bool,
    /// Pixels added around the explored cells' bounding box.
    pub clip_margin_px: usize,
    pub abstraction: AbstractionParams,
}

impl Default for DecompositionParams {
    fn default() -> Self {
        Self { clip_to_known: true, clip_margin_px: 2, abstraction: AbstractionParams::default() }
    }
}

/// The rectangle to subdivide, in the grid frame: the whole map, or the bounding box of its
/// known cells grown by `margin` pixels.
pub fn clip_bounds(grid: &OccupancyGrid, to_known: bool, margin: usize) -> [f64; 4] {
    let (w, h) = (grid.width(), grid.height());
    let full = [0.0, 0.0, w as f64, h as f64];
    if !to_known {
        return full;
    }
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for (i, row) in grid.cells().chunks(w).enumerate() {
        if let (Some(a), Some(b)) = (row.iter().position(|&v| v != UNKNOWN), row.iter().rposition(|&v| v != UNKNOWN)) {
            r0 = r0.min(i);
            r1 = r1.max(i);
            c0 = c0.min(a);
            c1 = c1.max(b);
        }
    }
    if r0 == usize::MAX {
        return full;
    }
    let (c0, c1) = (c0.saturating_sub(margin), (c1 + 1 + margin).min(w));
    let (r0, r1) = (r0.saturating_sub(margin), (r1 + 1 + margin).min(h));
    // image rows grow downwards; the grid frame's y grows upwards
    [c0 as f64, (h - r1) as f64, c1 as f64, (h - r0) as f64]
}

/// The decomposition of a map and everything measured on it.
#[derive(Debug, Clone)]
pub struct Decomposition {
    pub frame: MapFrame,
    /// The lines the subdivision was built from (grid frame).
    pub lines: Vec<Line>,
    pub subdivision: Subdivision,
    pub spans: Vec<Vec<Span>>,
    pub face_stats: Vec<FaceStats>,
    pub edge_stats: Vec<EdgeStats>,
    pub graph: AdjacencyGraph,
    /// D(e): the link of each edge, `None` on the map's boundary.
    pub edge_link: Vec<Option<usize>>,
    /// D(l): the edge of each link.
    pub link_edge: Vec<usize>,
    /// C(e) for every edge.
    pub cogent: Vec<bool>,
    /// C(l) = ¬C(D(l)) for every link.
    pub connected: Vec<bool>,
    /// Open space (low occupancy) per face.
    pub open: Vec<bool>,
    /// Template labels per face.
    pub places: Vec<Place>,
    /// Corridor chains (faces).
    pub corridors: Vec<Vec<usize>>,
    /// The regions' rectangles (grid frame), each decomposed by its own lines.
    pub regions: Vec<[f64; 4]>,
    /// The region of each face.
    pub face_region: Vec<usize>,
    /// The region of each line of `lines`.
    pub line_region: Vec<usize>,
}

/// Decomposes a grid by a set of lines: subdivision, adjacency graph, statistics, cogency,
/// connectivity and templates.
///
/// Complexity O(L² + V log V) for the arrangement and O(W·H) for the statistics.
pub fn decompose(grid: &OccupancyGrid, lines: &[Line], p: &DecompositionParams) -> Decomposition {
    let whole = Partition::Leaf(clip_bounds(grid, p.clip_to_known, p.clip_margin_px));
    decompose_regions(grid, lines, &vec![0; lines.len()], &whole, p)
}

/// Decomposes a grid tiled by regions: line `i` cuts only leaf `region[i]` of `partition`
/// (whose rectangle is the area subdivided).
pub fn decompose_regions(
    grid: &OccupancyGrid,
    lines: &[Line],
    region: &[usize],
    partition: &Partition,
    p: &DecompositionParams,
) -> Decomposition {
    let (w, h) = (grid.width(), grid.height());
    let regions = partition.leaves();
    let subdivision = build_regions(lines, region, &regions, &partition.cuts(), partition.rect());
    let spans = face_spans(&subdivision, h, w);
    let face_stats = face_stats(&subdivision, &spans, grid);
    let edge_stats = edge_stats(&subdivision, grid, p.abstraction.unknown_as);

    let mut graph = AdjacencyGraph::with_capacity(subdivision.faces.len(), subdivision.edges.len());
    for f in 0..subdivision.faces.len() {
        graph.add_node(f);
    }
    let mut edge_link = vec![None; subdivision.edges.len()];
    let mut link_edge = Vec::new();
    for (e, edge) in subdivision.edges.iter().enumerate() {
        if let [Some(a), Some(b)] = edge.faces {
            edge_link[e] = Some(link_edge.len());
            link_edge.push(e);
            graph.add_edge(petgraph::graph::NodeIndex::new(a), petgraph::graph::NodeIndex::new(b), e);
        }
    }
    let cogent: Vec<bool> = subdivision
        .edges
        .iter()
        .zip(&edge_stats)
        .map(|(e, st)| cogency(&e.faces, &face_stats, st, &p.abstraction))
        .collect();
    let connected: Vec<bool> = link_edge.iter().map(|&e| !cogent[e]).collect();
    let open: Vec<bool> = face_stats
        .iter()
        .map(|f| f.pixels > 0 && effective_occupancy(f, p.abstraction.unknown_as) <= p.abstraction.open_max_occupancy)
        .collect();
    let places = match_templates(&graph, &connected, &open);
    let corridors = corridor_chains(&graph, &connected, &places);
    let line_region = subdivision.used_lines.iter().map(|&i| region[i]).collect();
    let face_region = face_stats
        .iter()
        .map(|st| {
            let [x, y] = st.centroid;
            regions.iter().position(|r| x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]).unwrap_or(0)
        })
        .collect();
    Decomposition {
        frame: *grid.frame(),
        lines: subdivision.used_lines.iter().map(|&i| lines[i]).collect(),
        subdivision,
        spans,
        face_stats,
        edge_stats,
        graph,
        edge_link,
        link_edge,
        cogent,
        connected,
        open,
        places,
        corridors,
        line_region,
        regions,
        face_region,
    }
}

impl Decomposition {
    /// N(n): the faces linked to face `f` by a connected link.
    pub fn connected_neighbours(&self, f: usize) -> Vec<usize> {
        use petgraph::visit::EdgeRef;
        let mut v: Vec<usize> = self
            .graph
            .edges(petgraph::graph::NodeIndex::new(f))
            .filter(|e| self.connected[e.id().index()])
            .map(|e| if e.source().index() == f { e.target().index() } else { e.source().index() })
            .collect();
        v.sort_unstable();
        v
    }

    /// The stretch of line `k` inside its region.
    pub fn line_chord(&self, k: usize) -> [[f64; 2]; 2] {
        chord(&self.lines[k], self.regions[self.line_region[k]]).expect("used lines cross their region")
    }

    /// The face of every pixel (row-major), `u32::MAX` where none.
    pub fn face_raster(&self) -> Vec<u32> {
        face_raster(&self.spans, self.frame.height, self.frame.width)
    }
}
