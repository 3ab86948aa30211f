//! Raw SPARQL rules: parsed, checked for unbound template variables, their default-graph
//! conclusions moved into the rule's own graph.

use super::*;

/// Parses a raw SPARQL update (with the file's prefixes), checks that every variable of its
/// templates is bound by its WHERE clause, moves default-graph conclusions into `graph`, and
/// returns the rewritten update. Errors carry a byte offset into `text`.
pub(super) fn raw_rule(prologue: &str, text: &str, graph: &str) -> Result<String, (usize, String)> {
    use spargebra::term::{GraphNamePattern, NamedNodePattern, TermPattern};
    use spargebra::GraphUpdateOperation;
    let full = format!("{prologue}{text}");
    let skip = prologue.lines().count();
    let mut update = spargebra::SparqlParser::new().parse_update(&full).map_err(|e| {
        let msg = e.to_string();
        let offset = sparql_error_offset(&msg, text, skip);
        (offset, format!("SPARQL syntax error: {}", strip_position(&msg)))
    })?;
    for op in &mut update.operations {
        match op {
            GraphUpdateOperation::DeleteInsert { insert, delete, pattern, .. } => {
                let mut bound = BTreeSet::new();
                pattern.on_in_scope_variable(|v| {
                    bound.insert(v.as_str().to_string());
                });
                let mut vars = Vec::new();
                for q in insert.iter() {
                    for t in [&q.subject, &q.object] {
                        if let TermPattern::Variable(v) = t {
                            vars.push(v.as_str().to_string());
                        }
                    }
                    if let NamedNodePattern::Variable(v) = &q.predicate {
                        vars.push(v.as_str().to_string());
                    }
                }
                if !delete.is_empty() {
                    return Err((0, "a rule may only add triples: DELETE is not allowed in a SPARQL rule".into()));
                }
                if let Some(v) = vars.iter().find(|v| !bound.contains(*v)) {
                    let offset = text.find(&format!("?{v}")).or_else(|| text.find(&format!("${v}"))).unwrap_or(0);
                    return Err((
                        offset,
                        format!("variable ?{v} of the INSERT template is not bound by the WHERE clause"),
                    ));
                }
                for q in insert.iter_mut() {
                    if q.graph_name == GraphNamePattern::DefaultGraph {
                        q.graph_name = GraphNamePattern::NamedNode(oxigraph::model::NamedNode::new_unchecked(graph));
                    }
                }
            }
            _ => return Err((0, "a SPARQL rule must be INSERT … WHERE …".into())),
        }
    }
    let printed = update.to_string();
    let known = crate::vocab::vocabulary_terms();
    let needle = format!("<{SM}");
    for piece in printed.split(&needle).skip(1) {
        let local: String = piece.chars().take_while(|c| *c != '>').collect();
        if !known.contains(&local) {
            let offset = text.find(&format!("sm:{local}")).or_else(|| text.find(&format!("{SM}{local}"))).unwrap_or(0);
            return Err((
                offset,
                format!(
                    "unknown property or class sm:{local}: the vocabulary (ontologies/semmap.ttl) does not declare it"
                ),
            ));
        }
    }
    Ok(format!("{printed}\n"))
}

/// The offset in `text` of the "line:col" position in a SPARQL parser message, given the
/// number of prologue lines that were prepended.
fn sparql_error_offset(msg: &str, text: &str, skip: usize) -> usize {
    let pos = msg.split_whitespace().find_map(|w| {
        let w = w.trim_end_matches(':');
        let (l, c) = w.split_once(':')?;
        Some((l.parse::<usize>().ok()?, c.parse::<usize>().ok()?))
    });
    let Some((line, col)) = pos else { return 0 };
    let line = line.saturating_sub(skip + 1);
    let mut offset = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i == line {
            return offset + l.char_indices().nth(col.saturating_sub(1)).map_or(l.len(), |(b, _)| b);
        }
        offset += l.len();
    }
    text.len().saturating_sub(1)
}

fn strip_position(msg: &str) -> String {
    match msg.find(": expected") {
        Some(i) => msg[i + 2..].to_string(),
        None => msg.to_string(),
    }
}
