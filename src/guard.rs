//! Limits on SPARQL text from outside (a query, an update, a rule file's raw SPARQL rule),
//! checked before any recursive parser sees it. Below the rule language and the endpoint,
//! which both refuse what it refuses.

/// A query or update nested too deep or holding too many operators; the message names the
/// line and column.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct TooComplex(pub String);

/// Deepest bracket nesting (`{`, `(`, `[`) a query or update may have.
pub const MAX_NESTING: usize = 64;
/// Most operators and nesting keywords (`!`, `/`, `|`, `&&`, `OPTIONAL`, `UNION`, …) a query
/// or update may hold. Each one adds a level to the parsed algebra, which the parser, the
/// evaluator and the destructor walk recursively: a chain of 20 000 `!` or a 5 000-step
/// property path overflowed a thread's stack and aborted the whole server.
pub const MAX_OPERATORS: usize = 2_000;

/// Refuses, before any parser recurses, a query or update whose nesting or operator count
/// could exhaust the stack (see [`MAX_NESTING`], [`MAX_OPERATORS`]). A lexical scan: strings,
/// IRIs and comments are skipped, so what they hold does not count. O(length of the text).
pub fn check_complexity(text: &str) -> Result<(), TooComplex> {
    let b = text.as_bytes();
    let (mut i, mut depth, mut operators) = (0usize, 0usize, 0usize);
    let position = |at: usize| {
        let (line, col) = crate::files::line_col(text, at);
        format!("{line}:{col}")
    };
    while i < b.len() {
        match b[i] {
            b'#' => i = b[i..].iter().position(|&c| c == b'\n').map_or(b.len(), |n| i + n),
            q @ (b'"' | b'\'') => {
                let long = b[i..].starts_with(&[q, q, q]);
                i += if long { 3 } else { 1 };
                while i < b.len() {
                    if b[i] == b'\\' {
                        i += 2;
                    } else if long && b[i..].starts_with(&[q, q, q]) {
                        i += 3;
                        break;
                    } else if b[i] == q && !long {
                        i += 1;
                        break;
                    } else {
                        i += 1;
                    }
                }
            }
            b'<' => {
                // an IRI reference runs to `>` without white space or `<>"{}|^`\\`; otherwise `<` compares
                let end =
                    b[i + 1..].iter().position(|&c| c == b'>' || c.is_ascii_whitespace() || b"<\"{}|^`\\".contains(&c));
                match end.map(|n| i + 1 + n) {
                    Some(j) if b[j] == b'>' => i = j + 1,
                    _ => {
                        operators += 1;
                        i += 1;
                    }
                }
            }
            c @ (b'{' | b'(' | b'[') => {
                // a group is also a join with its neighbour: `{}{}{}…` nests without depth
                depth += 1;
                operators += usize::from(c == b'{');
                if depth > MAX_NESTING {
                    return Err(TooComplex(format!(
                        "{}: the query nests brackets deeper than {MAX_NESTING} levels",
                        position(i)
                    )));
                }
                i += 1;
            }
            b'}' | b')' | b']' => {
                depth = depth.saturating_sub(1);
                i += 1;
            }
            b'!' | b'/' | b'|' | b'^' | b'&' | b'+' | b'-' | b'*' | b'=' | b'>' => {
                operators += 1;
                i += 1;
            }
            c if c.is_ascii_alphabetic() => {
                let n = b[i..].iter().position(|c| !(c.is_ascii_alphanumeric() || *c == b'_')).unwrap_or(b.len() - i);
                let word = &text[i..i + n];
                const NESTING: [&str; 7] = ["OPTIONAL", "UNION", "MINUS", "FILTER", "BIND", "GRAPH", "SERVICE"];
                if NESTING.iter().any(|k| k.eq_ignore_ascii_case(word)) {
                    operators += 1;
                }
                // the rest of a prefixed name or a variable holds no operator (`sm:cell-pitch`)
                i += n;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b"_-.:%".contains(&b[i])) {
                    i += 1;
                }
            }
            _ => i += 1,
        }
        if operators > MAX_OPERATORS {
            return Err(TooComplex(format!(
                "{}: the query holds more than {MAX_OPERATORS} operators and nesting keywords",
                position(i.min(b.len()))
            )));
        }
    }
    Ok(())
}
