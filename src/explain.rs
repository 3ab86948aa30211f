//! `semmap explain`: for a face, edge or link of a semantic map, each inferred triple about
//! it, the rule that made it (its title and file:line, from the provenance graph) and the
//! facts that rule could match: the element's own attributes and, for cogency and
//! connectivity, the labels or cogency on the other side of the duality.

use crate::facts::{select_rows as rows, StoreError};
use crate::vocab::SM;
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

/// A readable explanation of everything inferred about `iri`; IRIs under `base` are shown
/// relative to it, vocabulary terms with `sm:`, rule-file terms by their local name.
pub fn explain(store: &Store, iri: &str, base: &str) -> Result<String, ExplainError> {
    let mut out = String::new();
    let facts = rows(
        store,
        &format!("SELECT ?p ?o WHERE {{ <{iri}> ?p ?o FILTER(?p NOT IN (<http://www.opengis.net/ont/geosparql#hasGeometry>, <{SM}inMap>, <{SM}boundedBy>, <{SM}hasVertex>)) }} ORDER BY ?p ?o"),
        &["p", "o"],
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
    for f in &facts {
        writeln!(out, "    {} {}", short(&f[0]), short(&f[1])).ok();
    }
    let inferred = rows(
        store,
        &format!(
            "SELECT ?p ?o ?g ?title ?file ?line WHERE {{ GRAPH ?g {{ <{iri}> ?p ?o }} OPTIONAL {{ GRAPH ?r {{ ?g rdfs:label ?title OPTIONAL {{ ?g <{SM}sourceFile> ?file ; <{SM}sourceLine> ?line }} }} }} }} ORDER BY ?p ?o"
        )
        .replace("rdfs:label", "<http://www.w3.org/2000/01/rdf-schema#label>"),
        &["p", "o", "g", "title", "file", "line"],
    )?;
    writeln!(out, "  inferred:").ok();
    if inferred.is_empty() {
        writeln!(out, "    nothing").ok();
    }
    for r in &inferred {
        let origin =
            if r[4].is_empty() { "derived from the label table".to_string() } else { format!("{}:{}", r[4], r[5]) };
        writeln!(out, "    {} {}", short(&r[0]), short(&r[1])).ok();
        writeln!(out, "      by rule \"{}\" ({origin}), graph <{}>", r[3], r[2].trim_matches(['<', '>'])).ok();
        let why = match r[0].trim_matches(['<', '>']).strip_prefix(SM) {
            Some("hasLabel") => rows(
                store,
                &format!("SELECT ?n ?l WHERE {{ <{iri}> <{SM}adjacentTo> ?n . OPTIONAL {{ GRAPH ?g {{ ?n <{SM}hasLabel> ?l }} }} }} ORDER BY ?n"),
                &["n", "l"],
            )?
            .into_iter()
            .map(|v| format!("neighbour {} is {}", short(&v[0]), if v[1].is_empty() { "unlabelled".into() } else { short(&v[1]) }))
            .collect::<Vec<_>>(),
            Some("hasCogency") => rows(
                store,
                &format!("SELECT ?f ?l WHERE {{ <{iri}> <{SM}separates> ?f . OPTIONAL {{ GRAPH ?g {{ ?f <{SM}hasLabel> ?l }} }} }} ORDER BY ?f"),
                &["f", "l"],
            )?
            .into_iter()
            .map(|v| format!("side {} is {}", short(&v[0]), if v[1].is_empty() { "unlabelled".into() } else { short(&v[1]) }))
            .collect(),
            Some("hasConnectivity") => rows(
                store,
                &format!("SELECT ?e ?c WHERE {{ <{iri}> <{SM}dualEdge> ?e . OPTIONAL {{ GRAPH ?g {{ ?e <{SM}hasCogency> ?c }} }} }}"),
                &["e", "c"],
            )?
            .into_iter()
            .map(|v| format!("dual edge {} has cogency {}", short(&v[0]), short(&v[1])))
            .collect(),
            _ => Vec::new(),
        };
        for w in why {
            writeln!(out, "      matched: {w}").ok();
        }
    }
    Ok(out)
}
