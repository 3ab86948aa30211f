//! Rule-language errors with their position: `file:line:column`, the source line and a caret
//! under the offending text (habit 6 of DESIGN.md).

use crate::files::{floor_char_boundary, line_col};
use std::fmt;
use std::sync::Arc;

/// A source file of a rule set (the main file or an include).
#[derive(Debug)]
pub struct Source {
    pub path: String,
    pub text: String,
}

/// A region of a source file.
#[derive(Debug, Clone)]
pub struct Span {
    pub source: Arc<Source>,
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(source: &Arc<Source>, start: usize, end: usize) -> Self {
        Self { source: Arc::clone(source), start, end }
    }

    /// 1-based line and column (in characters) of the start.
    pub fn line_col(&self) -> (usize, usize) {
        line_col(&self.source.text, self.start)
    }

    /// `path:line:col`.
    pub fn location(&self) -> String {
        let (l, c) = self.line_col();
        format!("{}:{l}:{c}", self.source.path)
    }

    /// The source text of the span (shrunk to whole characters, so a span whose ends fall
    /// inside a multi-byte character still yields text).
    pub fn text(&self) -> &str {
        let t = &self.source.text;
        let start = floor_char_boundary(t, self.start);
        t.get(start..floor_char_boundary(t, self.end).max(start)).unwrap_or("")
    }
}

/// The most characters of a source line a diagnostic shows.
const WINDOW: usize = 120;

/// One error in a rule file.
#[derive(Debug, Clone)]
pub struct Diagnostic {
    pub span: Span,
    pub message: String,
}

impl Diagnostic {
    pub fn new(span: &Span, message: impl Into<String>) -> Self {
        Self { span: span.clone(), message: message.into() }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (line, col) = self.span.line_col();
        let text = &self.span.source.text;
        let full: Vec<char> = text.lines().nth(line - 1).unwrap_or("").chars().collect();
        // a long line is shown as a window around the error, so a generated rule file of a
        // megabyte on one line still gives a readable message
        let from = (col - 1).saturating_sub(WINDOW / 2).min(full.len().saturating_sub(WINDOW));
        let to = (from + WINDOW).min(full.len());
        let mut src_line: String = full[from..to].iter().collect();
        let mut caret_col = col - from;
        if from > 0 {
            src_line.insert(0, '…');
            caret_col += 1;
        }
        if to < full.len() {
            src_line.push('…');
        }
        let col = caret_col;
        let width = self.span.text().lines().next().map_or(1, |t| t.chars().count().max(1));
        let width = width.min(src_line.chars().count().saturating_sub(col - 1).max(1));
        let gutter = line.to_string().len();
        writeln!(f, "error: {}", self.message)?;
        writeln!(f, "{:gutter$}--> {}", "", self.span.location())?;
        writeln!(f, "{:gutter$} |", "")?;
        writeln!(f, "{line} | {src_line}")?;
        write!(f, "{:gutter$} | {}{}", "", " ".repeat(col - 1), "^".repeat(width))
    }
}

/// Every error found in a rule set.
#[derive(Debug, Clone)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        let n = self.0.len();
        write!(f, "\n\n{n} error{} in the rule file", if n == 1 { "" } else { "s" })
    }
}

impl std::error::Error for Diagnostics {}
