//! Reading a semantic map back from its store: a SELECT whose solutions are read by
//! variable name into the struct of the query that asked, each term as what it is (an IRI,
//! a number, a flag, a WKT geometry), never by position in a row of strings.

use crate::vocab::{local_number, wkt_points};
use oxigraph::model::Term;
use oxigraph::sparql::{QueryResults, QuerySolution, SparqlEvaluator};
use oxigraph::store::Store;
use std::borrow::Cow;
use std::str::FromStr;

/// Reading a semantic map back from its store (or adding what is measured after the rules)
/// went wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// A query semmap wrote does not parse, or is not a SELECT: a bug.
    #[error("a query of semmap's own is wrong: {0}")]
    Query(String),
    #[error("evaluating a query: {0}")]
    Evaluation(#[from] oxigraph::sparql::QueryEvaluationError),
    #[error("the store: {0}")]
    Storage(#[from] oxigraph::store::StorageError),
    /// A term is not as the vocabulary says (a node without a point, say).
    #[error("{0}")]
    Shape(String),
}

/// One solution of a SELECT, its variables read by name.
pub struct Row(QuerySolution);

impl Row {
    /// The term bound to `var` as text: an IRI without angle brackets, a literal's lexical
    /// value; `None` when unbound.
    pub fn text(&self, var: &str) -> Option<Cow<'_, str>> {
        Some(match self.0.get(var)? {
            Term::NamedNode(n) => Cow::Borrowed(n.as_str()),
            Term::Literal(l) => Cow::Borrowed(l.value()),
            t => Cow::Owned(t.to_string()),
        })
    }

    /// The text of `var`, "" when unbound.
    pub fn string(&self, var: &str) -> String {
        self.text(var).map(Cow::into_owned).unwrap_or_default()
    }

    /// The text of `var`, `None` when unbound or empty.
    pub fn some_string(&self, var: &str) -> Option<String> {
        self.text(var).filter(|s| !s.is_empty()).map(Cow::into_owned)
    }

    /// The value of `var` read as a number (or any type that parses from its lexical form);
    /// `None` when unbound or not of that form.
    pub fn number<T: FromStr>(&self, var: &str) -> Option<T> {
        self.text(var)?.parse().ok()
    }

    /// Whether `var` is bound to `true`.
    pub fn flag(&self, var: &str) -> bool {
        self.text(var).is_some_and(|s| s == "true")
    }

    /// The number at the end of the IRI bound to `var` ([`local_number`]); `None` when unbound.
    pub fn id(&self, var: &str) -> Option<usize> {
        self.text(var).map(|s| local_number(&s))
    }

    /// The points of the WKT geometry bound to `var` ([`wkt_points`]); none when unbound.
    pub fn points(&self, var: &str) -> Vec<[f64; 2]> {
        self.text(var).map(|s| wkt_points(&s)).unwrap_or_default()
    }
}

/// Runs a SELECT on `store` and reads each solution with `read`, in the order the store
/// gives them. For the tools that read inferred triples back (the route graph, the exports,
/// `semmap explain`).
pub fn select<T>(
    store: &Store,
    query: &str,
    mut read: impl FnMut(&Row) -> Result<T, StoreError>,
) -> Result<Vec<T>, StoreError> {
    let res = SparqlEvaluator::new()
        .parse_query(query)
        .map_err(|e| StoreError::Query(format!("{e}: {query}")))?
        .on_store(store)
        .execute()?;
    let QueryResults::Solutions(solutions) = res else {
        return Err(StoreError::Query(format!("not a SELECT: {query}")));
    };
    solutions.map(|s| read(&Row(s?))).collect()
}
