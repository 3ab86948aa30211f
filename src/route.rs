//! The route graph a fleet drives on, read from a semantic map's inferred triples by SPARQL
//! (issue #7): the rule file decides which labels are drivable and which links connect, so a
//! new rule file changes the exports without a change here.
//!
//! Names are those of the label table (`rdfs:label` of its terms), as Paper C writes them:
//! faces whose label has the functionality `drivable` get a node at their centroid; links
//! whose connectivity is `connected` between two such faces become edges both ways (one way
//! where the rules infer `sm:oneWayFrom`), where the way between them is wide enough for a
//! vehicle; a face whose label has the functionality `storage` gets a station, served from
//! one `storage_access` link to a face whose label gives `storage_access` (two, from opposite
//! sides, where one face holds the cells of both rows of a rack, and k along a front k cells
//! long, where one face holds cells side by side): its interaction node lies inside that
//! face, a little way from the middle of the edge they share. Where `run` measured a
//! region's cell pitch on the grid (`sm:cellPitch`, pallet-foot height), the fronts along a
//! rack are joined into runs and a run gets a station per pitch, however many faces the
//! rows of feet cut its cells into. Where the map has rack models
//! (`semmap run --landmarks`), a cell is what opens between two pillars instead: a station
//! per opening with a storage face beside it and a storage-access face fronting it
//! (`sm:frontsOpening`), however many faces the decomposition cut the cell into, and one
//! station of the openings before and behind a cell.
//! Each region keeps its main network only: fragments it does not reach (floor the rules
//! call corridor inside a rack, say) are left out, and so are the stations they would serve.

mod read;
mod search;
mod stations;

use crate::disjoint::Disjoint;
use crate::facts::StoreError;
use crate::rules::ast::Role;
use crate::vocab::local_number;
use oxigraph::store::Store;
use read::{declared, faces, has, inside_racks, links, openings, pitches, Declared, Faces, LinkRow};
pub use search::{Cancelled, Router};
use stations::{face_stations, opening_stations, StationAt};
use std::collections::{BTreeMap, BTreeSet};

/// A node: a drivable face's centroid, or where a storage cell is served from.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteNode {
    /// `face-17`, or `access-42` for the node serving a cell across link 42.
    pub id: String,
    /// Map-frame metres.
    pub position: [f64; 2],
    /// The face the node lies in (IRI).
    pub face: String,
    /// That face's label.
    pub label: String,
    pub region: Option<usize>,
}

/// A directed edge between two nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteEdge {
    pub from: usize,
    pub to: usize,
    /// Metres.
    pub length: f64,
    /// The labels of the faces at its two ends (`corridor`, or `corridor/junction`).
    pub class: String,
    /// The link it follows (IRI), or the serving face for the edges to a station's node.
    pub via: String,
}

/// A storage face and the node it is served from.
#[derive(Debug, Clone, PartialEq)]
pub struct Station {
    /// `station-17` for face 17, or `station-m3-7` for opening 7 of rack model 3.
    pub id: String,
    /// The storage face (IRI) and its label.
    pub cell: String,
    pub label: String,
    /// The face's centroid, or a point just inside the cell behind a rack opening; map-frame
    /// metres.
    pub position: [f64; 2],
    /// Heading from the interaction node towards the cell, radians in [−π, π].
    pub theta: f64,
    /// Index of the interaction node.
    pub node: usize,
}

/// Nodes, directed edges and stations, each in a deterministic order (faces by number).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RouteGraph {
    pub nodes: Vec<RouteNode>,
    pub edges: Vec<RouteEdge>,
    pub stations: Vec<Station>,
    /// Drivable faces left out: fragments the main network of their region does not reach.
    pub dropped: usize,
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl RouteGraph {
    /// Reads the route graph from a store holding a semantic map (facts in the default graph,
    /// the rules' conclusions in named graphs).
    pub fn from_store(store: &Store) -> Result<Self, StoreError> {
        let faces = faces(store)?;
        let links = links(store)?;
        let declared = declared(store)?;
        let mut g = Self::network_of(&faces, &links, &declared);
        // cells are served only from the main networks
        let node_of: BTreeMap<usize, usize> =
            g.nodes.iter().enumerate().map(|(k, n)| (local_number(&n.face), k)).collect();
        // the rack models' openings serve the cells beside them and the faces inside their
        // racks; the fronts of the faces serve the rest, so that a model found on one rack
        // leaves the others their stations
        let openings = openings(store)?;
        let mut modelled = inside_racks(store)?;
        modelled.extend(openings.iter().flat_map(|o| o.faces.iter().copied()));
        let mut unmodelled = faces.clone();
        for f in &modelled {
            if let Some((_, info)) = unmodelled.get_mut(f) {
                info.roles.remove(&Role::Storage);
            }
        }
        let mut placed = opening_stations(&faces, openings, &node_of, declared.route.access_depth_m);
        placed.extend(face_stations(&unmodelled, &links, &node_of, &pitches(store)?, &declared));
        for (serve, cell, at) in placed {
            let (cell_iri, info) = &faces[&cell];
            g.add_station(node_of[&serve], at, cell_iri, &info.label, declared.route.access_depth_m);
        }
        Ok(g)
    }

    /// The drivable network alone, without stations: the nodes and edges of the main
    /// networks, as [`RouteGraph::from_store`] gives them to the exports. What `sm:route`
    /// searches, so that the endpoint and the exports agree on which routes exist.
    pub fn network(store: &Store) -> Result<Self, StoreError> {
        Ok(Self::network_of(&faces(store)?, &links(store)?, &declared(store)?))
    }

    /// Nodes at the drivable faces, edges along their connected links where the way is as wide
    /// as the rule file's least passage (a rack's flue, 0.2 m wide, joins its pieces to each
    /// other and to the aisles at the rack's ends through edges no vehicle fits through), one
    /// way where the rules say; each region's main network kept.
    fn network_of(faces: &Faces, links: &[LinkRow], declared: &Declared) -> Self {
        let has = |f: usize, role: Role| has(faces, f, role);
        let mut g = RouteGraph::default();
        let mut node_of: BTreeMap<usize, usize> = BTreeMap::new();
        for (&f, (iri, info)) in faces {
            if info.roles.contains(&Role::Drivable) {
                node_of.insert(f, g.nodes.len());
                g.nodes.push(RouteNode {
                    id: format!("face-{f}"),
                    position: info.centroid,
                    face: iri.clone(),
                    label: info.label.clone(),
                    region: info.region,
                });
            }
        }
        let class = |a: &str, b: &str| if a == b { a.to_string() } else { format!("{}/{}", a.min(b), a.max(b)) };
        let drivable_link = |l: &LinkRow| {
            let [a, b] = l.faces;
            l.connectivity == "connected" && has(a, Role::Drivable) && has(b, Role::Drivable)
        };
        // how wide the way between two faces is: their shared edges may be several
        let mut passage: BTreeMap<[usize; 2], f64> = BTreeMap::new();
        for l in links.iter().filter(|l| drivable_link(l)) {
            if let [p, q, ..] = l.edge[..] {
                *passage.entry(l.faces).or_default() += distance(p, q);
            }
        }
        for l in links {
            let [a, b] = l.faces;
            if drivable_link(l) && passage.get(&l.faces).is_some_and(|&w| w >= declared.passage_min) {
                let (na, nb) = (node_of[&a], node_of[&b]);
                let length = distance(g.nodes[na].position, g.nodes[nb].position);
                let c = class(&g.nodes[na].label, &g.nodes[nb].label);
                for (s, t, sf) in [(na, nb, a), (nb, na, b)] {
                    if l.one_way_from.is_none_or(|x| x == sf) {
                        g.edges.push(RouteEdge { from: s, to: t, length, class: c.clone(), via: l.iri.clone() });
                    }
                }
            }
        }
        g.dropped = g.keep_main_networks();
        g
    }

    /// A station at `s.position`, served from node `serve` through an interaction node `depth`
    /// metres into its face from `s.mid` (towards the face's centroid, half way at most).
    fn add_station(&mut self, serve: usize, s: StationAt, cell_iri: &str, label: &str, depth: f64) {
        let centre = self.nodes[serve].position;
        let reach = distance(s.mid, centre);
        let t = if reach > 0.0 { (depth / reach).min(0.5) } else { 0.0 };
        let position = [s.mid[0] + t * (centre[0] - s.mid[0]), s.mid[1] + t * (centre[1] - s.mid[1])];
        let access = self.nodes.len();
        let from = &self.nodes[serve];
        let node = RouteNode {
            id: format!("access-{}", s.access),
            position,
            face: from.face.clone(),
            label: from.label.clone(),
            region: from.region,
        };
        let (class, via) = (from.label.clone(), from.face.clone());
        self.nodes.push(node);
        let length = distance(position, centre);
        self.edges.push(RouteEdge { from: serve, to: access, length, class: class.clone(), via: via.clone() });
        self.edges.push(RouteEdge { from: access, to: serve, length, class, via });
        let heading = [s.position[0] - position[0], s.position[1] - position[1]];
        self.stations.push(Station {
            id: format!("station-{}", s.id),
            cell: cell_iri.to_string(),
            label: label.to_string(),
            position: s.position,
            theta: heading[1].atan2(heading[0]),
            node: access,
        });
    }

    /// The component of each node when edges within a region join nodes (weakly: either
    /// direction), named by its smallest node.
    fn region_components(&self) -> Vec<usize> {
        let mut sets = Disjoint::new(self.nodes.len());
        for e in &self.edges {
            if self.nodes[e.from].region == self.nodes[e.to].region {
                sets.join(e.from, e.to);
            }
        }
        (0..self.nodes.len()).map(|i| sets.root(i)).collect()
    }

    /// How many parts that do not reach each other the graph of each region has (region
    /// `None`: nodes of faces in no region).
    pub fn components_per_region(&self) -> BTreeMap<Option<usize>, usize> {
        let mut parts: BTreeMap<Option<usize>, BTreeSet<usize>> = BTreeMap::new();
        for (i, c) in self.region_components().into_iter().enumerate() {
            parts.entry(self.nodes[i].region).or_default().insert(c);
        }
        parts.into_iter().map(|(k, v)| (k, v.len())).collect()
    }

    /// Keeps each region's main network — its largest part, the first on a tie — and drops
    /// the fragments no vehicle on it can reach (a patch of floor the rules call corridor in
    /// the middle of a rack, say), with their stations. Returns the nodes dropped.
    fn keep_main_networks(&mut self) -> usize {
        let comp = self.region_components();
        let mut size: BTreeMap<usize, usize> = BTreeMap::new();
        for &c in &comp {
            *size.entry(c).or_default() += 1;
        }
        let mut main: BTreeMap<Option<usize>, usize> = BTreeMap::new();
        for (i, &c) in comp.iter().enumerate() {
            let best = main.entry(self.nodes[i].region).or_insert(c);
            if size[&c] > size[best] || (size[&c] == size[best] && c < *best) {
                *best = c;
            }
        }
        let keep: Vec<bool> = comp.iter().enumerate().map(|(i, c)| main[&self.nodes[i].region] == *c).collect();
        let mut index = vec![usize::MAX; self.nodes.len()];
        let mut k = 0;
        for (i, &kept) in keep.iter().enumerate() {
            if kept {
                index[i] = k;
                k += 1;
            }
        }
        let dropped = self.nodes.len() - k;
        let mut i = 0;
        self.nodes.retain(|_| {
            i += 1;
            keep[i - 1]
        });
        self.edges.retain(|e| keep[e.from] && keep[e.to]);
        for e in &mut self.edges {
            (e.from, e.to) = (index[e.from], index[e.to]);
        }
        self.stations.retain(|s| keep[s.node]);
        for s in &mut self.stations {
            s.node = index[s.node];
        }
        dropped
    }
}
