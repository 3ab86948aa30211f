//! Conditions of the classification as SPARQL graph patterns on a face (`?f`, or the
//! variable [`Compiler::face`] names): attributes,
//! categories, neighbours and their labels, with every check of names, types and values.

use super::*;

impl Compiler<'_> {
    pub(super) fn label_iri(&self, name: &str) -> String {
        format!("<{}{name}>", self.ns)
    }

    pub(super) fn check_label(&mut self, n: &Name) -> bool {
        if self.labels.contains_key(&n.text) {
            return true;
        }
        let known: Vec<&str> = self.labels.keys().map(String::as_str).collect();
        self.diags.push(Diagnostic::new(
            &n.span,
            format!("unknown label `{}` (the table declares: {})", n.text, known.join(", ")),
        ));
        false
    }

    /// A `has` atom's property as SPARQL: its prefix must be one the rules' queries declare.
    fn property(&mut self, n: &Name) -> String {
        let prefix = n.text.split(':').next().unwrap_or_default();
        let declared = ["sm", "geo", "rdf", "rdfs", "xsd", "rules"];
        if !declared.contains(&prefix) && !self.f.prefixes.iter().any(|(p, _)| p == prefix) {
            self.diags.push(Diagnostic::new(
                &n.span,
                format!("unknown prefix `{prefix}:` (sm, geo, rdf, rdfs, xsd, rules, or one the file declares)"),
            ));
        }
        n.text.clone()
    }

    fn var(&mut self, stem: &str) -> String {
        self.fresh += 1;
        format!("?{stem}{}", self.fresh)
    }

    fn value(&mut self, v: &Value, attr: Attr, span: &Span) -> Option<String> {
        let numeric = attr != Attr::Template;
        match (v, numeric) {
            (Value::Number(x), true) => Some(num(*x)),
            (Value::Param(p), true) => match self.params.get(&p.text) {
                Some(x) => Some(num(*x)),
                None => {
                    let known: Vec<&str> = self.params.keys().map(String::as_str).collect();
                    self.diags.push(Diagnostic::new(
                        &p.span,
                        format!(
                            "unknown parameter `{}` (declared: {})",
                            p.text,
                            if known.is_empty() { "none".into() } else { known.join(", ") }
                        ),
                    ));
                    None
                }
            },
            (Value::Str(s), false) => Some(format!("\"{}\"", s.replace('"', "\\\""))),
            (_, true) => {
                self.diags
                    .push(Diagnostic::new(span, "this attribute is a number: compare it with a number or a parameter"));
                None
            }
            (_, false) => {
                self.diags
                    .push(Diagnostic::new(span, "`template` is text: compare it with a quoted string such as \"X\""));
                None
            }
        }
    }

    /// The pattern of `at_least` distinct neighbours of the face (open, across a non-cogent edge,
    /// labelled as asked); a label use is recorded with its polarity.
    fn neighbours(
        &mut self,
        at_least: usize,
        open: bool,
        connected: bool,
        label: Option<&Name>,
        positive: bool,
        uses: &mut Vec<(String, bool, Span)>,
    ) -> String {
        let mut vars = Vec::new();
        let mut parts = Vec::new();
        for _ in 0..at_least.max(1) {
            let (p, n) = self.neighbour(open, connected, label, positive, uses);
            parts.push(p);
            vars.push(n);
        }
        for i in 0..vars.len() {
            for j in i + 1..vars.len() {
                parts.push(format!("FILTER({} != {})", vars[i], vars[j]));
            }
        }
        parts.join(" ")
    }

    /// The pattern of one neighbour of the face, and its variable.
    fn neighbour(
        &mut self,
        open: bool,
        connected: bool,
        label: Option<&Name>,
        positive: bool,
        uses: &mut Vec<(String, bool, Span)>,
    ) -> (String, String) {
        let n = self.var("n");
        let e = self.var("e");
        let mut p = step(self.face, &n, connected, &e);
        if open {
            p.push_str(&format!(" {n} sm:isOpen true ."));
        }
        if let Some(l) = label {
            if self.check_label(l) {
                uses.push((l.text.clone(), positive, l.span.clone()));
            }
            let g = self.var("g");
            p.push_str(&format!(" GRAPH {g} {{ {n} sm:hasLabel {} }}", self.label_iri(&l.text)));
        }
        (p, n)
    }

    /// The face's category has the highest (lowest) value of a statistic among the categories.
    fn extreme(&mut self, highest: bool, stat: usize) -> String {
        let prop = crate::facts::CATEGORY_STATISTICS[stat].1;
        let (c, x, c2, y) = (self.var("c"), self.var("x"), self.var("c"), self.var("x"));
        let (f, beats) = (self.face, if highest { ">" } else { "<" });
        format!(
            "{f} sm:hasCategory {c} . {c} sm:{prop} {x} . \
             FILTER NOT EXISTS {{ {c2} a sm:PlaceCategory ; sm:{prop} {y} . FILTER({y} {beats} {x}) }}"
        )
    }

    /// The condition as a SPARQL expression on the face; `uses` collects (label, positive?, span).
    fn expr(&mut self, e: &Expr, positive: bool, uses: &mut Vec<(String, bool, Span)>) -> String {
        match e {
            Expr::Or(v) | Expr::And(v) => {
                let op = if matches!(e, Expr::Or(_)) { " || " } else { " && " };
                let parts: Vec<String> = v.iter().map(|x| self.expr(x, positive, uses)).collect();
                format!("({})", parts.join(op))
            }
            // a negation holding another one becomes NOT EXISTS over its pattern: oxigraph
            // evaluates nested `!(… && !(…))` expressions twice per level (15 levels took 1.7 s
            // on a 243-face office), a nested NOT EXISTS once
            Expr::Not(x) if has_negation(x) => {
                let mut inner = Vec::new();
                let p = self.pattern(x, &mut inner);
                uses.extend(inner.into_iter().map(|(l, pos, span)| (l, pos != positive, span)));
                format!("NOT EXISTS {{ {p} }}")
            }
            Expr::Not(x) => format!("!({})", self.expr(x, !positive, uses)),
            Expr::Open => format!("EXISTS {{ {} sm:isOpen true }}", self.face),
            Expr::CategoryExtreme { highest, stat, .. } => format!("EXISTS {{ {} }}", self.extreme(*highest, *stat)),
            Expr::Has { property } => {
                let x = self.var("h");
                let (f, p) = (self.face, self.property(property));
                format!("EXISTS {{ {f} {p} {x} }}")
            }
            Expr::Neighbour { any, at_least, open, connected, label, .. } => {
                let p = self.neighbours(*at_least, *open, *connected, label.as_ref(), positive == *any, uses);
                format!("{}EXISTS {{ {p} }}", if *any { "" } else { "NOT " })
            }
            Expr::Cmp { attr, op, value, span } => {
                let Some(v) = self.value(value, *attr, span) else { return "false".into() };
                let o = op_str(*op);
                let (f, x) = (self.face, self.var("v"));
                match attr {
                    Attr::Template if *op == CmpOp::Ne => format!("NOT EXISTS {{ {f} sm:templateMatch {v} }}"),
                    Attr::Template => format!("EXISTS {{ {f} sm:templateMatch {x} FILTER({x} {o} {v}) }}"),
                    Attr::Blocked => {
                        let u = self.var("u");
                        format!("EXISTS {{ {f} sm:occupancy {x} ; sm:unknownFraction {u} FILTER(({x} * (1 - {u}) + {u}) {o} {v}) }}")
                    }
                    a => format!("EXISTS {{ {f} {} {x} FILTER({x} {o} {v}) }}", attr_path(*a)),
                }
            }
        }
    }
}

impl Compiler<'_> {
    /// The condition as a graph pattern on the face where it is positive (conjunctions, unions,
    /// comparisons, neighbours that exist), so that oxigraph joins on the bound face instead
    /// of re-evaluating an `EXISTS` per face (25 times slower on a two-hop neighbour test);
    /// what cannot be a pattern becomes a `FILTER` expression.
    pub(super) fn pattern(&mut self, e: &Expr, uses: &mut Vec<(String, bool, Span)>) -> String {
        match e {
            Expr::And(v) => v.iter().map(|x| self.pattern(x, uses)).collect::<Vec<_>>().join(" "),
            Expr::Or(v) if v.iter().all(positive) => {
                let parts: Vec<String> = v.iter().map(|x| format!("{{ {} }}", self.pattern(x, uses))).collect();
                parts.join(" UNION ")
            }
            Expr::Open => format!("{} sm:isOpen true .", self.face),
            Expr::CategoryExtreme { highest, stat, .. } => self.extreme(*highest, *stat),
            Expr::Has { property } => {
                let x = self.var("h");
                let (f, p) = (self.face, self.property(property));
                format!("{f} {p} {x} .")
            }
            Expr::Neighbour { any: true, at_least, open, connected, label, .. } => {
                self.neighbours(*at_least, *open, *connected, label.as_ref(), true, uses)
            }
            // `no … neighbour`: MINUS evaluates the neighbours once and removes their faces,
            // where FILTER NOT EXISTS re-evaluated them per face (4.8 s against 0.1 s for the
            // junction clause of warehouse.rules on the 190 m × 270 m warehouse)
            Expr::Neighbour { any: false, at_least, open, connected, label, .. } => {
                format!("MINUS {{ {} }}", self.neighbours(*at_least, *open, *connected, label.as_ref(), false, uses))
            }
            Expr::Cmp { attr, op, value, span } if *attr != Attr::Template || *op == CmpOp::Eq => {
                let Some(v) = self.value(value, *attr, span) else { return "FILTER(false)".into() };
                let o = op_str(*op);
                let (f, x) = (self.face, self.var("v"));
                match attr {
                    Attr::Template => format!("{f} sm:templateMatch {v} ."),
                    Attr::Blocked => {
                        let u = self.var("u");
                        format!(
                            "{f} sm:occupancy {x} ; sm:unknownFraction {u} . FILTER(({x} * (1 - {u}) + {u}) {o} {v})"
                        )
                    }
                    a => format!("{f} {} {x} . FILTER({x} {o} {v})", attr_path(*a)),
                }
            }
            other => format!("FILTER({})", self.expr(other, true, uses)),
        }
    }
}

/// Whether a condition holds a `not` (or a `no … neighbour`, a negation too).
fn has_negation(e: &Expr) -> bool {
    match e {
        Expr::And(v) | Expr::Or(v) => v.iter().any(has_negation),
        Expr::Not(_) | Expr::Neighbour { any: false, .. } => true,
        _ => false,
    }
}

/// Whether a condition can be a graph pattern (no negation inside).
fn positive(e: &Expr) -> bool {
    match e {
        Expr::And(v) | Expr::Or(v) => v.iter().all(positive),
        Expr::Not(_) => false,
        Expr::Neighbour { any, .. } => *any,
        Expr::Cmp { attr, op, .. } => *attr != Attr::Template || *op == CmpOp::Eq,
        Expr::Open | Expr::CategoryExtreme { .. } | Expr::Has { .. } => true,
    }
}

fn op_str(op: CmpOp) -> &'static str {
    match op {
        CmpOp::Ge => ">=",
        CmpOp::Le => "<=",
        CmpOp::Ne => "!=",
        CmpOp::Eq => "=",
        CmpOp::Gt => ">",
        CmpOp::Lt => "<",
    }
}

/// The property path from a face to an attribute's value.
fn attr_path(a: Attr) -> String {
    match a {
        Attr::Occupancy => "sm:occupancy".into(),
        Attr::Unknown => "sm:unknownFraction".into(),
        Attr::Exterior => "sm:exteriorFraction".into(),
        Attr::Area => "sm:area".into(),
        Attr::Elongation => "sm:elongation".into(),
        Attr::Width => "sm:width".into(),
        Attr::Length => "sm:length".into(),
        Attr::Category => "sm:hasCategory/sm:categoryIndex".into(),
        Attr::CategoryShare => "sm:categoryShare".into(),
        Attr::CategoryStat(i) => format!("sm:hasCategory/sm:{}", crate::facts::CATEGORY_STATISTICS[i].1),
        Attr::Region => "sm:inRegion/sm:regionIndex".into(),
        Attr::Beam => "sm:meanBeamLength".into(),
        Attr::Pixels | Attr::Blocked | Attr::Template => "sm:pixelCount".into(),
    }
}
