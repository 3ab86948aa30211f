//! What a request asks for: its query-string or form parameters, its graphs, its body's
//! media type, and the answer's format by content negotiation.

use super::HttpError;
use crate::sparql::{Form, GraphSelection, Output, SparqlError};
use axum::http::{header, HeaderMap, StatusCode};
use oxigraph::io::RdfFormat;
use oxigraph::sparql::results::QueryResultsFormat;

/// The parameters of a query string or form body, in order (keys repeat).
pub(super) fn params(bytes: &[u8]) -> Vec<(String, String)> {
    form_urlencoded::parse(bytes).into_owned().collect()
}

pub(super) fn graphs_of(params: &[(String, String)]) -> GraphSelection {
    let all = |k: &str| params.iter().filter(|(n, _)| n == k).map(|(_, v)| v.clone()).collect();
    GraphSelection { default_graphs: all("default-graph-uri"), named_graphs: all("named-graph-uri") }
}

pub(super) fn one<'a>(params: &'a [(String, String)], key: &str) -> Result<Option<&'a str>, HttpError> {
    let mut it = params.iter().filter(|(n, _)| n == key);
    let first = it.next().map(|(_, v)| v.as_str());
    if it.next().is_some() {
        return Err(HttpError(StatusCode::BAD_REQUEST, format!("`{key}` is given more than once")));
    }
    Ok(first)
}

pub(super) fn media_type(headers: &HeaderMap) -> Option<String> {
    let v = headers.get(header::CONTENT_TYPE)?.to_str().ok()?;
    Some(v.split(';').next().unwrap_or("").trim().to_ascii_lowercase())
}

/// Media ranges of an Accept header, most preferred first (q-values, then order).
pub(super) fn accepted(headers: &HeaderMap) -> Vec<String> {
    let Some(v) = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()) else { return vec!["*/*".into()] };
    let mut ranges: Vec<(f64, usize, String)> = v
        .split(',')
        .enumerate()
        .filter_map(|(i, part)| {
            let mut bits = part.split(';');
            let range = bits.next()?.trim().to_ascii_lowercase();
            let q = bits
                .filter_map(|b| b.trim().strip_prefix("q=").and_then(|q| q.parse::<f64>().ok()))
                .next()
                .unwrap_or(1.0);
            (!range.is_empty() && q > 0.0).then_some((q, i, range))
        })
        .collect();
    ranges.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    ranges.into_iter().map(|(_, _, r)| r).collect()
}

/// The answer's format for a query form and the Accept ranges (SPARQL JSON and Turtle when
/// anything goes).
pub(super) fn negotiate(accept: &[String], form: Form) -> Result<Output, SparqlError> {
    for range in accept {
        let wildcard = range == "*/*" || range == "application/*" || range == "text/*";
        let found = match form {
            Form::Graph if wildcard => Some(Output::Graph(RdfFormat::Turtle)),
            Form::Graph => RdfFormat::from_media_type(range).map(Output::Graph),
            _ if wildcard => Some(Output::Results(QueryResultsFormat::Json)),
            _ => QueryResultsFormat::from_media_type(range).map(Output::Results),
        };
        if let Some(o) = found {
            return Ok(o);
        }
    }
    let offered = match form {
        Form::Graph => "text/turtle, application/n-triples, application/rdf+xml, application/n-quads, application/trig",
        _ => "application/sparql-results+json, application/sparql-results+xml, text/csv, text/tab-separated-values",
    };
    Err(SparqlError::Format(format!("none of the accepted media types can be served; offered: {offered}")))
}
