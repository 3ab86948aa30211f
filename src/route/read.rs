//! What the route graph reads of a semantic map: the labelled faces with their roles, the
//! links with their inferred connectivity, the regions' cell pitches, the measures the rule
//! file declares (cell width, least passage, opening and cell depth), the parameters the map
//! was built with for placing stations, and the rack models' openings.

use crate::facts::{select, StoreError};
use crate::params::RouteParams;
use crate::rules::ast::Role;
use crate::vocab::{local_number, DECLARED, PREFIXES, SM};
use oxigraph::store::Store;
use std::collections::btree_map::Entry;
use std::collections::{BTreeMap, BTreeSet};

/// A labelled face as the route graph sees it.
#[derive(Debug, Clone)]
pub(super) struct FaceInfo {
    pub(super) label: String,
    /// The roles of its label's functionalities (drivable, storage, storage access).
    pub(super) roles: BTreeSet<Role>,
    pub(super) centroid: [f64; 2],
    pub(super) region: Option<usize>,
    /// m²; 0 where the facts do not say.
    pub(super) area: f64,
}

/// Every labelled face with the roles of its label's functionalities, centroid, region and area.
pub(super) fn faces(store: &Store) -> Result<Faces, StoreError> {
    let rows = select(
        store,
        &format!(
            "{PREFIXES}SELECT ?f ?name ?wkt ?region ?fn ?area WHERE {{
  GRAPH ?g {{ ?f sm:hasLabel ?l }}
  GRAPH ?t {{ ?l rdfs:label ?name }}
  ?f sm:dualNode ?n . ?n geo:hasGeometry ?gm . ?gm geo:asWKT ?wkt .
  OPTIONAL {{ ?f sm:inRegion ?r . ?r sm:regionIndex ?region }}
  OPTIONAL {{ GRAPH ?t2 {{ ?l sm:hasFunctionality ?x . ?x sm:hasRole ?fn }} }}
  OPTIONAL {{ ?f sm:area ?area }}
}}"
        ),
        |r| {
            let iri = r.string("f");
            let centroid =
                *r.points("wkt").first().ok_or_else(|| StoreError::Shape(format!("{iri}: a node without a point")))?;
            let role =
                r.text("fn").and_then(|t| Role::ALL.into_iter().find(|role| t.strip_prefix(SM) == Some(role.term())));
            let info = FaceInfo {
                label: r.string("name"),
                roles: role.into_iter().collect(),
                centroid,
                region: r.number("region"),
                area: r.number("area").unwrap_or(0.0),
            };
            Ok((iri, info))
        },
    )?;
    // a row per functionality of a face's label: the first gives the face, each its role
    let mut out: Faces = BTreeMap::new();
    for (iri, info) in rows {
        match out.entry(local_number(&iri)) {
            Entry::Vacant(v) => {
                v.insert((iri, info));
            }
            Entry::Occupied(mut o) => o.get_mut().1.roles.extend(info.roles),
        }
    }
    Ok(out)
}

/// A link with its inferred connectivity.
pub(super) struct LinkRow {
    pub(super) iri: String,
    pub(super) faces: [usize; 2],
    pub(super) connectivity: String,
    /// The end points of its dual edge.
    pub(super) edge: Vec<[f64; 2]>,
    /// The face it may be driven from, when the rules made it one-way.
    pub(super) one_way_from: Option<usize>,
}

pub(super) fn links(store: &Store) -> Result<Vec<LinkRow>, StoreError> {
    let mut out = select(
        store,
        &format!(
            "{PREFIXES}SELECT ?l ?a ?b ?conn ?wkt ?from WHERE {{
  ?l a sm:Link ; sm:dualEdge ?e ; sm:linksNode ?na , ?nb . FILTER(STR(?na) < STR(?nb))
  ?na sm:dualFace ?a . ?nb sm:dualFace ?b .
  GRAPH ?g {{ ?l sm:hasConnectivity ?c }} GRAPH ?t {{ ?c rdfs:label ?conn }}
  ?e geo:hasGeometry ?gm . ?gm geo:asWKT ?wkt .
  OPTIONAL {{ GRAPH ?g2 {{ ?l sm:oneWayFrom ?from0 }} ?from0 sm:dualFace ?from }}
}}"
        ),
        |r| {
            Ok(LinkRow {
                iri: r.string("l"),
                faces: [r.id("a").unwrap_or(usize::MAX), r.id("b").unwrap_or(usize::MAX)],
                connectivity: r.string("conn"),
                edge: r.points("wkt"),
                one_way_from: r.id("from"),
            })
        },
    )?;
    out.sort_by_key(|l| (local_number(&l.iri), l.iri.clone()));
    Ok(out)
}

/// A region's cell pitch (`sm:cellPitch`, metres) and the unit direction of the racks it
/// repeats along (`sm:cellPitchAxis`), by region index.
pub(super) fn pitches(store: &Store) -> Result<BTreeMap<usize, (f64, [f64; 2])>, StoreError> {
    let rows = select(
        store,
        &format!(
            "{PREFIXES}SELECT ?k ?p ?a WHERE {{ GRAPH ?g {{ ?r sm:cellPitch ?p ; sm:cellPitchAxis ?a }} ?r sm:regionIndex ?k }}"
        ),
        |r| Ok((r.number::<usize>("k"), r.number::<f64>("p"), r.number::<f64>("a"))),
    )?;
    Ok(rows
        .into_iter()
        .filter_map(|(k, p, a)| {
            let (k, p, a) = (k?, p?, a?);
            let (s, c) = a.to_radians().sin_cos();
            (p > 0.0).then_some((k, (p, [c, s])))
        })
        .collect())
}

/// The measures the rule file declares for the route graph ([`DECLARED`]): a cell width, if
/// any; a least passage, opening and cell depth, none (0) where it states none; and the
/// map's parameters for placing stations (`[route]`, the defaults where its facts give none).
#[derive(Debug, Clone, Default)]
pub(super) struct Declared {
    pub(super) cell_width: Option<f64>,
    pub(super) passage_min: f64,
    pub(super) opening_min: f64,
    pub(super) cell_depth_min: f64,
    /// How stations are placed, as the map's facts say (the defaults where they say nothing).
    pub(super) route: RouteParams,
}

pub(super) fn declared(store: &Store) -> Result<Declared, StoreError> {
    let mut properties: Vec<String> = DECLARED.iter().map(|(_, p)| format!("sm:{p}")).collect();
    properties.extend(RouteParams::default().facts().map(|(_, p, _)| format!("sm:{p}")));
    // the rule file's measures are in a named graph, the route's parameters in the facts
    let rows = select(
        store,
        &format!(
            "{PREFIXES}SELECT ?p ?v WHERE {{ VALUES ?p {{ {} }} {{ GRAPH ?g {{ ?m ?p ?v }} }} UNION {{ ?m a sm:Map ; ?p ?v }} }}",
            properties.join(" ")
        ),
        |r| Ok((r.string("p"), r.number::<f64>("v"))),
    )?;
    // of several values (several maps in one store), the least; a route parameter out of its
    // range (a map edited by hand) is refused
    let value = |property: &str| {
        let iri = format!("{SM}{property}");
        rows.iter().filter(|(p, _)| *p == iri).filter_map(|&(_, v)| v).min_by(f64::total_cmp)
    };
    // by the parameter's name
    let get = |param: &str| DECLARED.iter().find(|(p, _)| *p == param).and_then(|(_, property)| value(property));
    Ok(Declared {
        cell_width: get("cell_width").filter(|&w| w > 0.0),
        passage_min: get("passage_min").unwrap_or(0.0),
        opening_min: get("opening_min").unwrap_or(0.0),
        cell_depth_min: get("cell_depth_min").unwrap_or(0.0),
        route: RouteParams::from_facts(value)
            .map_err(|e| StoreError::Shape(format!("the map's route parameters: {e}")))?,
    })
}

/// The faces between the front and back pillars of a rack model (`sm:insideRack`).
pub(super) fn inside_racks(store: &Store) -> Result<BTreeSet<usize>, StoreError> {
    let rows = select(store, &format!("{PREFIXES}SELECT ?f WHERE {{ ?f sm:insideRack true }}"), |r| Ok(r.id("f")))?;
    Ok(rows.into_iter().flatten().collect())
}

/// A rack model's cell opening (`semmap run --landmarks`) and the faces beside it.
pub(super) struct Opening {
    /// `m3-7` for `model/3/opening/7`.
    pub(super) id: String,
    pub(super) ends: [[f64; 2]; 2],
    /// Faces beside it, and those of them that front it (reach half a metre out).
    pub(super) faces: Vec<usize>,
    pub(super) fronts: Vec<usize>,
}

/// A row of [`openings`]: an opening of a rack model and one face beside it.
struct OpeningRow {
    model: usize,
    opening: usize,
    ends: [[f64; 2]; 2],
    face: usize,
    fronts: bool,
}

pub(super) fn openings(store: &Store) -> Result<Vec<Opening>, StoreError> {
    let rows = select(
        store,
        &format!(
            "{PREFIXES}SELECT ?o ?wkt ?f ?front WHERE {{
  ?o a sm:RackOpening ; geo:hasGeometry ?gm . ?gm geo:asWKT ?wkt . ?f sm:besideOpening ?o .
  BIND(EXISTS {{ ?f sm:frontsOpening ?o }} AS ?front)
}}"
        ),
        |r| {
            let iri = r.string("o");
            // model/<k>/opening/<j>
            let parts: Vec<&str> = iri.rsplit('/').collect();
            let (Some(j), Some(k)) =
                (parts.first().and_then(|s| s.parse().ok()), parts.get(2).and_then(|s| s.parse().ok()))
            else {
                return Err(StoreError::Shape(format!("{iri}: not an opening of a rack model")));
            };
            let [a, b] = match r.points("wkt")[..] {
                [a, b, ..] => [a, b],
                _ => return Err(StoreError::Shape(format!("{iri}: an opening without two points"))),
            };
            Ok(OpeningRow {
                model: k,
                opening: j,
                ends: [a, b],
                face: r.id("f").unwrap_or(usize::MAX),
                fronts: r.flag("front"),
            })
        },
    )?;
    let mut out: BTreeMap<(usize, usize), Opening> = BTreeMap::new();
    for r in rows {
        let o = out.entry((r.model, r.opening)).or_insert_with(|| Opening {
            id: format!("m{}-{}", r.model, r.opening),
            ends: r.ends,
            faces: Vec::new(),
            fronts: Vec::new(),
        });
        o.faces.push(r.face);
        if r.fronts {
            o.fronts.push(r.face);
        }
    }
    Ok(out
        .into_values()
        .map(|mut o| {
            for faces in [&mut o.faces, &mut o.fronts] {
                faces.sort_unstable();
                faces.dedup();
            }
            o
        })
        .collect())
}

/// Faces by number, as [`faces`] reads them.
pub(super) type Faces = BTreeMap<usize, (String, FaceInfo)>;

/// Whether face `f`'s label has a functionality of `role`.
pub(super) fn has(faces: &Faces, f: usize, role: Role) -> bool {
    faces.get(&f).is_some_and(|(_, i)| i.roles.contains(&role))
}
