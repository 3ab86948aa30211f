//! `semmap explain`: for a face, edge or link of a semantic map, each inferred triple about
//! it, the rule that made it (its title and file:line, from the provenance graph) and the
//! facts that rule could match: the element's own attributes and, for cogency and
//! connectivity, the labels or cogency on the other side of the duality.

use crate::facts::{select, Row, StoreError};
use crate::vocab::SM;
use oxigraph::model::vocab::rdfs::LABEL as RDFS_LABEL;
use oxigraph::store::Store;
use std::fmt::Write as _;

/// Expands `face/17`, `face:17` or a full IRI against `base`.
pub fn resolve(term: &str, base: &str) -> String {
    if term.contains("://") {
        return term.trim_matches(['<', '>']).to_string();
    }
    format!("{base}{}", term.replacen(':', "/", 1))
}

/// Why a term cannot be explained.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExplainError {
    /// No fact has it as subject.
    #[error("<{0}> is not in the semantic map")]
    NotInMap(String),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// An inferred triple about the term explained, and the rule that made it.
struct Conclusion {
    property: String,
    object: String,
    /// The graph it is in, one per rule.
    graph: String,
    title: String,
    /// `file:line` of the rule, `None` for what the label table derives.
    source: Option<String>,
}

/// A readable explanation of everything inferred about `iri`; IRIs under `base` are shown
/// relative to it, vocabulary terms with `sm:`, rule-file terms by their local name.
pub fn explain(store: &Store, iri: &str, base: &str) -> Result<String, ExplainError> {
    let mut out = String::new();
    let pair = |a: &'static str, b: &'static str| move |r: &Row| Ok((r.string(a), r.string(b)));
    let facts = select(
        store,
        &format!("SELECT ?p ?o WHERE {{ <{iri}> ?p ?o FILTER(?p NOT IN (<http://www.opengis.net/ont/geosparql#hasGeometry>, <{SM}inMap>, <{SM}boundedBy>, <{SM}hasVertex>)) }} ORDER BY ?p ?o"),
        pair("p", "o"),
    )?;
    if facts.is_empty() {
        return Err(ExplainError::NotInMap(iri.to_string()));
    }
    let short = |s: &str| {
        let t = s.trim_matches(['<', '>']);
        if t == "http://www.w3.org/1999/02/22-rdf-syntax-ns#type" {
            "a".to_string()
        } else if let Some(l) = t.strip_prefix(SM) {
            format!("sm:{l}")
        } else if let Some(l) = t.strip_prefix(base).filter(|_| !base.is_empty()) {
            l.to_string()
        } else if t.contains("/semmap/rules/") || t.starts_with(base) {
            t.rsplit(['#', '/']).next().unwrap_or(t).to_string()
        } else {
            t.to_string()
        }
    };
    writeln!(out, "<{iri}>").ok();
    writeln!(out, "  facts:").ok();
    for (p, o) in &facts {
        writeln!(out, "    {} {}", short(p), short(o)).ok();
    }
    let inferred = select(
        store,
        &format!(
            "SELECT ?p ?o ?g ?title ?file ?line WHERE {{ GRAPH ?g {{ <{iri}> ?p ?o }} OPTIONAL {{ GRAPH ?r {{ ?g {RDFS_LABEL} ?title OPTIONAL {{ ?g <{SM}sourceFile> ?file ; <{SM}sourceLine> ?line }} }} }} }} ORDER BY ?p ?o"
        ),
        |r| {
            Ok(Conclusion {
                property: r.string("p"),
                object: r.string("o"),
                graph: r.string("g"),
                title: r.string("title"),
                source: r.some_string("file").map(|file| format!("{file}:{}", r.string("line"))),
            })
        },
    )?;
    writeln!(out, "  inferred:").ok();
    if inferred.is_empty() {
        writeln!(out, "    nothing").ok();
    }
    for c in &inferred {
        let origin = c.source.as_deref().unwrap_or("derived from the label table");
        writeln!(out, "    {} {}", short(&c.property), short(&c.object)).ok();
        writeln!(out, "      by rule \"{}\" ({origin}), graph <{}>", c.title, c.graph.trim_matches(['<', '>'])).ok();
        let why = match c.property.trim_matches(['<', '>']).strip_prefix(SM) {
            Some("hasLabel") => select(
                store,
                &format!("SELECT ?n ?l WHERE {{ <{iri}> <{SM}adjacentTo> ?n . OPTIONAL {{ GRAPH ?g {{ ?n <{SM}hasLabel> ?l }} }} }} ORDER BY ?n"),
                pair("n", "l"),
            )?
            .into_iter()
            .map(|(x, y)| format!("neighbour {} is {}", short(&x), if y.is_empty() { "unlabelled".into() } else { short(&y) }))
            .collect::<Vec<_>>(),
            Some("hasCogency") => select(
                store,
                &format!("SELECT ?f ?l WHERE {{ <{iri}> <{SM}separates> ?f . OPTIONAL {{ GRAPH ?g {{ ?f <{SM}hasLabel> ?l }} }} }} ORDER BY ?f"),
                pair("f", "l"),
            )?
            .into_iter()
            .map(|(x, y)| format!("side {} is {}", short(&x), if y.is_empty() { "unlabelled".into() } else { short(&y) }))
            .collect(),
            Some("hasConnectivity") => select(
                store,
                &format!("SELECT ?e ?c WHERE {{ <{iri}> <{SM}dualEdge> ?e . OPTIONAL {{ GRAPH ?g {{ ?e <{SM}hasCogency> ?c }} }} }}"),
                pair("e", "c"),
            )?
            .into_iter()
            .map(|(x, y)| format!("dual edge {} has cogency {}", short(&x), short(&y)))
            .collect(),
            _ => Vec::new(),
        };
        for w in why {
            writeln!(out, "      matched: {w}").ok();
        }
    }
    Ok(out)
}
