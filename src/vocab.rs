//! The vocabulary and how its terms are written and read back: the namespaces, the one
//! prefix table (for serialised RDF and for the SPARQL the crate writes), the instance IRIs'
//! kinds, the rule file's measures that become properties of the map, and the numbers and
//! WKT points that readers of the store take out of terms.

use oxigraph::io::RdfFormat;
use oxigraph::model::NamedNode;
use std::fmt;

/// The vocabulary's namespace.
pub const SM: &str = "https://w3id.org/semmap#";
/// GeoSPARQL's namespace.
pub const GEO: &str = "http://www.opengis.net/ont/geosparql#";
/// The namespace under which maps get their base IRI by default.
pub const MAP_NAMESPACE: &str = "https://w3id.org/semmap/map/";

/// A term of the semmap vocabulary.
pub fn sm(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{SM}{local}"))
}

/// A term of GeoSPARQL.
pub(crate) fn geo(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{GEO}{local}"))
}

/// The vocabulary, `ontologies/semmap.ttl`, built in.
pub const VOCABULARY: &str = include_str!("../ontologies/semmap.ttl");

/// The local names of every term the vocabulary declares (`Face`, `hasLabel`, …).
pub fn vocabulary_terms() -> &'static std::collections::BTreeSet<String> {
    static TERMS: std::sync::OnceLock<std::collections::BTreeSet<String>> = std::sync::OnceLock::new();
    TERMS.get_or_init(|| {
        oxigraph::io::RdfParser::from_format(RdfFormat::Turtle)
            .for_slice(VOCABULARY.as_bytes())
            .filter_map(Result::ok)
            .filter_map(|q| match q.subject {
                oxigraph::model::NamedOrBlankNode::NamedNode(n) => n.as_str().strip_prefix(SM).map(str::to_string),
                _ => None,
            })
            .filter(|l| !l.is_empty())
            .collect()
    })
}

/// The kinds of instance IRIs under a map's base, each written with its own prefix.
const KINDS: [&str; 11] =
    ["line", "vertex", "face", "node", "edge", "link", "geometry", "category", "vote", "region", "model"];

/// The vocabularies' prefixes.
pub const STANDARD_PREFIXES: [(&str, &str); 5] = [
    ("sm", SM),
    ("geo", GEO),
    ("rdf", "http://www.w3.org/1999/02/22-rdf-syntax-ns#"),
    ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
    ("xsd", "http://www.w3.org/2001/XMLSchema#"),
];

/// The vocabularies' prefixes, the map's base as `map:` and one prefix per kind of element
/// (`face:`).
pub fn prefixes(base: &str) -> Vec<(String, String)> {
    let mut prefixes: Vec<(String, String)> =
        STANDARD_PREFIXES.iter().chain(&[("map", base)]).map(|(p, i)| (p.to_string(), i.to_string())).collect();
    prefixes.extend(KINDS.iter().map(|k| (k.to_string(), format!("{base}{k}/"))));
    prefixes
}

/// The rule file's parameters that the route graph reads from the map (it is made from the
/// store alone, by `semmap export` as by `semmap run`), and the property of the map each
/// becomes: a cell width for a site whose racks the map draws as solid blocks, which shows no
/// cells to measure; the narrowest way a vehicle passes; the narrowest front that holds a
/// cell; the least depth of a cell.
pub const DECLARED: [(&str, &str); 4] = [
    ("cell_width", "declaredCellWidth"),
    ("passage_min", "declaredPassageMin"),
    ("opening_min", "declaredOpeningMin"),
    ("cell_depth_min", "declaredCellDepthMin"),
];

/// The [`STANDARD_PREFIXES`] as a SPARQL prologue (`PREFIX sm: <…>` lines), for the queries and
/// updates the crate writes: `format!("{PREFIXES}SELECT …")`.
pub const PREFIXES: Prologue = Prologue;

/// See [`PREFIXES`].
#[derive(Debug, Clone, Copy)]
pub struct Prologue;

impl fmt::Display for Prologue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        STANDARD_PREFIXES.iter().try_for_each(|(p, iri)| writeln!(f, "PREFIX {p}: <{iri}>"))
    }
}

/// The number at the end of an IRI (`…/face/17` → 17), for ordering and ids.
pub fn local_number(iri: &str) -> usize {
    iri.rsplit(['/', '#']).next().and_then(|s| s.parse().ok()).unwrap_or(usize::MAX)
}

/// The points of a WKT literal (`<crs> POINT(1 2)`, `LINESTRING(…)`, `POLYGON((…))`, one ring).
pub fn wkt_points(wkt: &str) -> Vec<[f64; 2]> {
    let body = match wkt.trim_start().strip_prefix('<') {
        Some(rest) => rest.split_once('>').map_or("", |(_, b)| b),
        None => wkt,
    };
    let inner = body.trim_start_matches(|c: char| c.is_ascii_alphabetic() || c.is_whitespace());
    inner
        .split(',')
        .filter_map(|p| {
            let mut xy = p.trim_matches(|c: char| c == '(' || c == ')' || c.is_whitespace()).split_whitespace();
            Some([xy.next()?.parse().ok()?, xy.next()?.parse().ok()?])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wkt_points_read_points_lines_and_polygons() {
        assert_eq!(wkt_points("<https://x/crs> POINT(1.5 -2)"), vec![[1.5, -2.0]]);
        assert_eq!(wkt_points("LINESTRING(0 0, 3 4)"), vec![[0.0, 0.0], [3.0, 4.0]]);
        assert_eq!(wkt_points("<c> POLYGON((0 0, 1 0, 1 1, 0 0))").len(), 4);
        assert!(wkt_points("<c> POINT EMPTY").is_empty());
    }

    #[test]
    fn local_numbers_order_faces_by_number() {
        assert_eq!(local_number("https://w3id.org/semmap/map/w/face/17"), 17);
        assert!(local_number("https://x/face/9") < local_number("https://x/face/10"));
    }

    #[test]
    fn the_prologue_declares_every_standard_prefix() {
        let prologue = PREFIXES.to_string();
        assert_eq!(prologue.lines().count(), STANDARD_PREFIXES.len());
        assert!(prologue.starts_with("PREFIX sm: <https://w3id.org/semmap#>\n"), "{prologue}");
        // a query written with it parses
        let q = format!("{PREFIXES}SELECT ?f WHERE {{ ?f a sm:Face ; geo:hasGeometry ?g ; rdfs:label ?l }}");
        assert!(spargebra::SparqlParser::new().parse_query(&q).is_ok());
    }
}
