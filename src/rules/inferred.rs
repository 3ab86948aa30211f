//! What the rules concluded, read back from the store by SPARQL, so that a rule file alone
//! decides it: each face's label, each edge's cogency and each link's connectivity.

use super::Program;
use crate::decomposition::Decomposition;
use crate::facts::StoreError;
use oxigraph::store::Store;

/// Inferred facts read back from the store, per face, edge and link.
#[derive(Debug, Clone)]
pub struct Inferred {
    /// Index into the program's labels of each face's label.
    pub face_label: Vec<Option<usize>>,
    /// Cogency value name (`cogent`, `storage_access`, `invalid`) of each edge.
    pub edge_cogency: Vec<Option<String>>,
    /// Connectivity value name of each link.
    pub link_connectivity: Vec<Option<String>>,
}

fn select(store: &Store, q: &str) -> Result<Vec<(String, String)>, StoreError> {
    crate::facts::select(store, q, |r| Ok((r.string("x"), r.string("v"))))
}

/// The index `n` of an IRI `<base><kind>/<n>`.
fn index(iri: &str, base: &str, kind: &str) -> Option<usize> {
    iri.strip_prefix(base)?.strip_prefix(kind)?.strip_prefix('/')?.parse().ok()
}

/// Reads the inferred labels, cogency and connectivity of the map `base` from the store.
pub fn read_inferred(store: &Store, d: &Decomposition, program: &Program, base: &str) -> Result<Inferred, StoreError> {
    let sm = crate::vocab::SM;
    let mut face_label = vec![None; d.subdivision.faces.len()];
    for (f, l) in select(store, &format!("SELECT ?x ?v WHERE {{ GRAPH ?g {{ ?x <{sm}hasLabel> ?v }} }}"))? {
        if let (Some(i), Some(k)) = (index(&f, base, "face"), program.labels.iter().position(|x| x.iri == l)) {
            if i < face_label.len() {
                face_label[i] = Some(k);
            }
        }
    }
    let value = |iri: &str| iri.strip_prefix(&program.namespace).map(str::to_string);
    let mut edge_cogency = vec![None; d.subdivision.edges.len()];
    for (e, v) in select(store, &format!("SELECT ?x ?v WHERE {{ GRAPH ?g {{ ?x <{sm}hasCogency> ?v }} }}"))? {
        if let Some(i) = index(&e, base, "edge").filter(|&i| i < edge_cogency.len()) {
            edge_cogency[i] = value(&v);
        }
    }
    let mut link_connectivity = vec![None; d.link_edge.len()];
    for (l, v) in select(store, &format!("SELECT ?x ?v WHERE {{ GRAPH ?g {{ ?x <{sm}hasConnectivity> ?v }} }}"))? {
        if let Some(i) = index(&l, base, "link").filter(|&i| i < link_connectivity.len()) {
            link_connectivity[i] = value(&v);
        }
    }
    Ok(Inferred { face_label, edge_cogency, link_connectivity })
}
