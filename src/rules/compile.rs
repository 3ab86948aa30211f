//! From the AST to a program of SPARQL updates, with every semantic check (unknown labels,
//! parameters and values, attribute types, forward references and cycles through negation,
//! SPARQL syntax and unbound variables), all reported at once.

use super::ast::*;
use super::diagnostic::{Diagnostic, Span};
use crate::places::RoomSpec;
use crate::vocab::{PREFIXES, SM};
use std::collections::{BTreeMap, BTreeSet};

/// The cogency values of Paper C, and its connectivity values.
pub const COGENCY_VALUES: [&str; 3] = ["cogent", "storage_access", "invalid"];
pub const CONNECTIVITY_VALUES: [&str; 3] = ["disconnected", "storage_access", "connected"];

/// One compiled rule: a SPARQL update writing into its own named graph.
#[derive(Debug, Clone)]
pub struct CompiledRule {
    /// What the rule does, for people (`corridor when open`).
    pub title: String,
    /// The named graph its conclusions go to.
    pub graph: String,
    pub sparql: String,
    /// Where it comes from; `None` for rules derived from the label table.
    pub origin: Option<Span>,
    /// Whether it reads what it writes, so that it must run to a fixpoint.
    pub recursive: bool,
}

/// A label of the table, resolved.
#[derive(Debug, Clone)]
pub struct LabelInfo {
    pub name: String,
    pub iri: String,
    pub code: String,
    pub colour: [u8; 3],
    /// The roles of its functionalities.
    pub roles: BTreeSet<Role>,
    /// What its faces make when rooms are segmented (`room`, `hallway`).
    pub room: Option<RoomKind>,
}

/// A rule set ready to run: the label table as facts and the rules in strata order.
#[derive(Debug, Clone)]
pub struct Program {
    pub namespace: String,
    pub labels: Vec<LabelInfo>,
    /// The label table, the rules' provenance: a SPARQL `INSERT DATA` run first.
    pub table_update: String,
    pub table_graph: String,
    pub rules: Vec<CompiledRule>,
    pub files: Vec<String>,
    /// `categories N`: how many place categories the rules expect k-means to find.
    pub categories: Option<usize>,
    /// Every `param` of the file: the pipeline reads a few by name (`cell_pitch_min`, say).
    pub params: BTreeMap<String, f64>,
    /// How the site's rooms and doors measure, where a label makes rooms.
    pub rooms: Option<RoomSpec>,
}

fn prologue(ns: &str, extra: &[(String, String)]) -> String {
    let mut s = format!("{PREFIXES}PREFIX rules: <{ns}>\n");
    for (p, i) in extra {
        s.push_str(&format!("PREFIX {p}: <{i}>\n"));
    }
    s
}

fn num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

fn parse_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 {
        return None;
    }
    let v = u32::from_str_radix(h, 16).ok()?;
    Some([(v >> 16) as u8, (v >> 8) as u8, v as u8])
}

/// A default palette for labels without a colour.
const PALETTE: [[u8; 3]; 8] = [
    [44, 160, 44],
    [31, 119, 180],
    [255, 127, 14],
    [148, 103, 189],
    [127, 127, 127],
    [214, 39, 40],
    [23, 190, 207],
    [188, 189, 34],
];

struct Compiler<'a> {
    f: &'a RuleFile,
    ns: String,
    diags: Vec<Diagnostic>,
    labels: BTreeMap<String, usize>,
    params: BTreeMap<String, f64>,
    fresh: usize,
}

impl Compiler<'_> {
    fn label_iri(&self, name: &str) -> String {
        format!("<{}{name}>", self.ns)
    }

    fn check_label(&mut self, n: &Name) -> bool {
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

    /// The pattern of `at_least` distinct neighbours of ?f (open, across a non-cogent edge,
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

    /// The pattern of one neighbour of ?f, and its variable.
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
        let mut p = step("?f", &n, connected, &e);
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

    /// ?f's category has the highest (lowest) value of a statistic among the categories.
    fn extreme(&mut self, highest: bool, stat: usize) -> String {
        let prop = crate::facts::CATEGORY_STATISTICS[stat].1;
        let (c, x, c2, y) = (self.var("c"), self.var("x"), self.var("c"), self.var("x"));
        let beats = if highest { ">" } else { "<" };
        format!(
            "?f sm:hasCategory {c} . {c} sm:{prop} {x} . \
             FILTER NOT EXISTS {{ {c2} a sm:PlaceCategory ; sm:{prop} {y} . FILTER({y} {beats} {x}) }}"
        )
    }

    /// The condition as a SPARQL expression on ?f; `uses` collects (label, positive?, span).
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
            Expr::Open => "EXISTS { ?f sm:isOpen true }".into(),
            Expr::CategoryExtreme { highest, stat, .. } => format!("EXISTS {{ {} }}", self.extreme(*highest, *stat)),
            Expr::Has { property } => {
                let x = self.var("h");
                format!("EXISTS {{ ?f {} {x} }}", self.property(property))
            }
            Expr::Neighbour { any, at_least, open, connected, label, .. } => {
                let p = self.neighbours(*at_least, *open, *connected, label.as_ref(), positive == *any, uses);
                format!("{}EXISTS {{ {p} }}", if *any { "" } else { "NOT " })
            }
            Expr::Cmp { attr, op, value, span } => {
                let Some(v) = self.value(value, *attr, span) else { return "false".into() };
                let o = op_str(*op);
                let x = self.var("v");
                match attr {
                    Attr::Template if *op == CmpOp::Ne => format!("NOT EXISTS {{ ?f sm:templateMatch {v} }}"),
                    Attr::Template => format!("EXISTS {{ ?f sm:templateMatch {x} FILTER({x} {o} {v}) }}"),
                    Attr::Blocked => {
                        let u = self.var("u");
                        format!("EXISTS {{ ?f sm:occupancy {x} ; sm:unknownFraction {u} FILTER(({x} * (1 - {u}) + {u}) {o} {v}) }}")
                    }
                    a => format!("EXISTS {{ ?f {} {x} FILTER({x} {o} {v}) }}", attr_path(*a)),
                }
            }
        }
    }
}

impl Compiler<'_> {
    /// The condition as a graph pattern on ?f where it is positive (conjunctions, unions,
    /// comparisons, neighbours that exist), so that oxigraph joins on the bound face instead
    /// of re-evaluating an `EXISTS` per face (25 times slower on a two-hop neighbour test);
    /// what cannot be a pattern becomes a `FILTER` expression.
    fn pattern(&mut self, e: &Expr, uses: &mut Vec<(String, bool, Span)>) -> String {
        match e {
            Expr::And(v) => v.iter().map(|x| self.pattern(x, uses)).collect::<Vec<_>>().join(" "),
            Expr::Or(v) if v.iter().all(positive) => {
                let parts: Vec<String> = v.iter().map(|x| format!("{{ {} }}", self.pattern(x, uses))).collect();
                parts.join(" UNION ")
            }
            Expr::Open => "?f sm:isOpen true .".into(),
            Expr::CategoryExtreme { highest, stat, .. } => self.extreme(*highest, *stat),
            Expr::Has { property } => {
                let x = self.var("h");
                format!("?f {} {x} .", self.property(property))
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
                let x = self.var("v");
                match attr {
                    Attr::Template => format!("?f sm:templateMatch {v} ."),
                    Attr::Blocked => {
                        let u = self.var("u");
                        format!(
                            "?f sm:occupancy {x} ; sm:unknownFraction {u} . FILTER(({x} * (1 - {u}) + {u}) {o} {v})"
                        )
                    }
                    a => format!("?f {} {x} . FILTER({x} {o} {v})", attr_path(*a)),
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

/// The parameters rooms need, once a label makes rooms: each a positive number of metres (m²
/// for the area), the narrowest door no wider than the widest.
fn room_spec(f: &RuleFile, params: &BTreeMap<String, f64>, diags: &mut Vec<Diagnostic>) -> Option<RoomSpec> {
    let (_, at) = f.labels.iter().find_map(|l| l.room.clone())?;
    let mut get = |name: &str, what: &str| -> f64 {
        match params.get(name) {
            Some(&v) if v > 0.0 => v,
            Some(_) => {
                let span = f.params.iter().find(|(n, _)| n.text == name).map_or(at.clone(), |(n, _)| n.span.clone());
                diags.push(Diagnostic::new(&span, format!("`{name}` must be a positive number: {what}")));
                f64::NAN
            }
            None => {
                diags.push(Diagnostic::new(
                    &at,
                    format!("a label makes rooms, so the file needs `param {name}`: {what}"),
                ));
                f64::NAN
            }
        }
    };
    let spec = RoomSpec {
        door_width_min: get("door_width_min", "gaps in a wall at least this wide (m) are doors"),
        door_width_max: get("door_width_max", "gaps in a wall wider than this (m) are openings within a room"),
        door_jamb_min: get("door_jamb_min", "the wall beside a door runs along it at least this far (m)"),
        wall_thickness_max: get("wall_thickness_max", "walls are at most this thick (m)"),
        room_min_area: get("room_min_area", "free space smaller than this (m²) is a speck, not a room"),
        hallway_doors_min: doors(f, params, "hallway_doors_min", diags),
        hallway_doors: doors(f, params, "hallway_doors", diags),
    };
    if let (Some(min), Some(many)) = (spec.hallway_doors_min, spec.hallway_doors) {
        if min > many {
            let span = f
                .params
                .iter()
                .find(|(n, _)| n.text == "hallway_doors_min")
                .map_or(at.clone(), |(n, _)| n.span.clone());
            diags.push(Diagnostic::new(&span, "`hallway_doors_min` is more than `hallway_doors`"));
        }
    }
    if spec.door_width_min > spec.door_width_max {
        let span = f.params.iter().find(|(n, _)| n.text == "door_width_min").map_or(at, |(n, _)| n.span.clone());
        diags.push(Diagnostic::new(&span, "`door_width_min` is wider than `door_width_max`"));
    }
    Some(spec)
}

/// An optional count of doors: a positive whole number.
fn doors(f: &RuleFile, params: &BTreeMap<String, f64>, name: &str, diags: &mut Vec<Diagnostic>) -> Option<usize> {
    let v = *params.get(name)?;
    if v >= 1.0 && v.fract() == 0.0 {
        return Some(v as usize);
    }
    if let Some((n, _)) = f.params.iter().find(|(n, _)| n.text == name) {
        diags.push(Diagnostic::new(&n.span, format!("`{name}` must be a whole number of doors, at least 1")));
    }
    None
}

/// The parameters the pipeline reads itself rather than through a clause, all lengths in
/// metres, and whether 0 is one (a least passage, opening or depth of none): a negative one,
/// or 0 where it is not, would be ignored or make nonsense, so it is refused.
const SITE_MEASURES: [(&str, bool); 9] = [
    ("cell_pitch_min", false),
    ("cell_pitch_max", false),
    ("cell_width", false),
    ("load_gap_max", false),
    ("rack_depth_max", false),
    ("pillar_size_max", false),
    ("passage_min", true),
    ("opening_min", true),
    ("cell_depth_min", true),
];

/// Compiles a parsed rule set; every error found is returned.
pub fn compile(f: &RuleFile, default_namespace: &str) -> Result<Program, Vec<Diagnostic>> {
    let ns = f.namespace.as_ref().map_or(default_namespace.to_string(), |n| n.0.clone());
    let mut c =
        Compiler { f, ns: ns.clone(), diags: Vec::new(), labels: BTreeMap::new(), params: BTreeMap::new(), fresh: 0 };
    if let Some((iri, span)) = &f.namespace {
        if oxigraph::model::NamedNode::new(iri.as_str()).is_err() || !(iri.ends_with('#') || iri.ends_with('/')) {
            c.diags.push(Diagnostic::new(span, "the namespace must be an absolute IRI ending with '#' or '/'"));
        }
    }
    for (n, v) in &f.params {
        if c.params.insert(n.text.clone(), *v).is_some() {
            c.diags.push(Diagnostic::new(&n.span, format!("parameter `{}` is declared twice", n.text)));
        }
        if !v.is_finite() {
            c.diags.push(Diagnostic::new(&n.span, "the parameter's value is not a finite number"));
        }
        if let Some(&(_, zero)) = SITE_MEASURES.iter().find(|(name, _)| *name == n.text) {
            if *v < 0.0 || (*v == 0.0 && !zero) {
                let bound = if zero { "must not be negative" } else { "must be a positive number" };
                c.diags.push(Diagnostic::new(&n.span, format!("`{}` {bound} (metres)", n.text)));
            }
        }
    }
    if let (Some(lo), Some(hi)) = (c.params.get("cell_pitch_min"), c.params.get("cell_pitch_max")) {
        if hi <= lo {
            let span = &f.params.iter().rev().find(|(n, _)| n.text == "cell_pitch_max").expect("declared").0.span;
            c.diags.push(Diagnostic::new(
                span,
                format!("`cell_pitch_max` ({hi}) must be more than `cell_pitch_min` ({lo})"),
            ));
        }
    }
    let mut labels = Vec::new();
    for (i, l) in f.labels.iter().enumerate() {
        if c.labels.insert(l.name.text.clone(), i).is_some() {
            c.diags.push(Diagnostic::new(&l.name.span, format!("label `{}` is declared twice", l.name.text)));
        }
        let colour = match &l.colour {
            Some((s, span)) => parse_colour(s).unwrap_or_else(|| {
                c.diags.push(Diagnostic::new(span, format!("colour {s:?} is not of the form \"#rrggbb\"")));
                PALETTE[i % PALETTE.len()]
            }),
            None => PALETTE[i % PALETTE.len()],
        };
        let code = l.code.as_ref().map_or_else(|| l.name.text.chars().take(2).collect(), |n| n.text.clone());
        let (name, iri, roles) = (l.name.text.clone(), format!("{ns}{}", l.name.text), BTreeSet::new());
        labels.push(LabelInfo { name, iri, code, colour, roles, room: l.room.as_ref().map(|r| r.0) });
    }
    if f.labels.is_empty() {
        let span = f.classify.first().map(|c| c.span.clone());
        if let Some(s) = span {
            c.diags.push(Diagnostic::new(&s, "the rule file declares no label"));
        }
    }
    for l in &f.labels {
        for n in &l.connects {
            c.check_label(n);
        }
    }

    // the roles of the functionalities: declared, or by name
    let used: BTreeSet<&str> = f.labels.iter().flat_map(|l| l.functions.iter().map(|n| n.text.as_str())).collect();
    let mut roles: BTreeMap<String, Role> = BTreeMap::new();
    for d in &f.functions {
        if roles.insert(d.name.text.clone(), d.role).is_some() {
            c.diags.push(Diagnostic::new(&d.name.span, format!("function `{}` is declared twice", d.name.text)));
        }
        if !used.contains(d.name.text.as_str()) {
            c.diags.push(Diagnostic::new(
                &d.name.span,
                format!("no label has the functionality `{}` (`functions` of a label declaration)", d.name.text),
            ));
        }
    }
    for name in &used {
        if let Some(r) = Role::ALL.into_iter().find(|r| r.name() == *name) {
            roles.entry(name.to_string()).or_insert(r);
        }
    }

    for (info, l) in labels.iter_mut().zip(&f.labels) {
        info.roles = l.functions.iter().filter_map(|n| roles.get(&n.text).copied()).collect();
    }

    // the label table as facts
    let table_graph = format!("{ns}table");
    let mut table = format!("{}INSERT DATA {{ GRAPH <{table_graph}> {{\n", prologue(&ns, &f.prefixes));
    let mut functions = BTreeSet::new();
    for (l, info) in f.labels.iter().zip(&labels) {
        table.push_str(&format!(
            "  <{}> a sm:Label ; rdfs:label \"{}\" ; sm:shortCode \"{}\" ; sm:colour \"#{:02x}{:02x}{:02x}\" .\n",
            info.iri, info.name, info.code, info.colour[0], info.colour[1], info.colour[2]
        ));
        for func in &l.functions {
            functions.insert(func.text.clone());
            table.push_str(&format!("  <{}> sm:hasFunctionality <{ns}{}> .\n", info.iri, func.text));
        }
        for other in &l.connects {
            table.push_str(&format!("  <{}> sm:connectableWith <{ns}{}> .\n", info.iri, other.text));
        }
        if let Some(kind) = info.room {
            table.push_str(&format!("  <{}> sm:makesRoom sm:{} .\n", info.iri, kind.term()));
        }
    }
    for func in &functions {
        table.push_str(&format!("  <{ns}{func}> a sm:Functionality ; rdfs:label \"{func}\" .\n"));
        if let Some(r) = roles.get(func) {
            table.push_str(&format!("  <{ns}{func}> sm:hasRole sm:{} .\n", r.term()));
        }
    }
    for v in COGENCY_VALUES {
        table.push_str(&format!("  <{ns}{v}> a sm:CogencyValue ; rdfs:label \"{v}\" .\n"));
    }
    for v in CONNECTIVITY_VALUES {
        table.push_str(&format!("  <{ns}{v}> a sm:ConnectivityValue ; rdfs:label \"{v}\" .\n"));
    }
    table.push_str("} }\n");

    let pro = prologue(&ns, &f.prefixes);
    let mut rules: Vec<CompiledRule> = Vec::new();
    let graph = |k: usize| format!("{ns}rule-{k}");

    // classification: first match wins, each clause its own stratum
    let mut producers: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, cl) in f.classify.iter().enumerate() {
        producers.entry(cl.label.text.clone()).or_default().push(i);
    }
    let last = f.classify.len();
    if let Some(o) = &f.otherwise {
        producers.entry(o.text.clone()).or_default().push(last);
    }
    for (i, cl) in f.classify.iter().enumerate() {
        c.check_label(&cl.label);
        let mut uses = Vec::new();
        let cond = c.pattern(&cl.condition, &mut uses);
        let mut recursive = false;
        for (l, positive, span) in uses {
            let prod = producers.get(&l).cloned().unwrap_or_default();
            let later: Vec<usize> = prod.iter().copied().filter(|&j| j > i).collect();
            let here = prod.contains(&i);
            if !positive && (here || !later.is_empty()) {
                c.diags.push(Diagnostic::new(
                    &span,
                    format!("cycle through negation: this clause negates label `{l}`, which this clause or a later one assigns; move the clause after every clause assigning `{l}`"),
                ));
            } else if positive && !later.is_empty() {
                c.diags.push(Diagnostic::new(
                    &span,
                    format!("cycle through negation: label `{l}` is assigned by a later clause, which applies only where this one does not (first match wins); move this clause after it"),
                ));
            } else if positive && here {
                recursive = true;
            } else if positive && prod.is_empty() {
                c.diags.push(Diagnostic::new(&span, format!("no clause assigns label `{l}`, so this never holds")));
            }
        }
        let g = graph(rules.len());
        let lbl = c.label_iri(&cl.label.text);
        let unlabelled = |v: &str| format!("FILTER NOT EXISTS {{ GRAPH ?assigned {{ {v} sm:hasLabel ?any }} }}");
        // A clause that spreads its own label to neighbours (`L when LOCAL and any neighbour is
        // L`) runs in one pass instead of one round per step: the unlabelled faces that satisfy
        // LOCAL are joined into a temporary graph of steps; the label goes to every face a
        // property path reaches from one that touches a face labelled L (the path starts bound,
        // so oxigraph walks it once per seed), then to those touching faces themselves.
        let spread = if recursive { self_spreading(&cl.condition, &cl.label.text) } else { None };
        let one_pass = spread.is_some();
        let update = match spread {
            Some((local, open, connected)) => {
                let tmp = format!("{g}-steps");
                let mut local_for = |v: &str| {
                    let mut ignored = Vec::new();
                    let p = if local.is_empty() { String::new() } else { c.pattern(&Expr::And(local.clone()), &mut ignored) };
                    p.replace("?f ", &format!("{v} "))
                };
                let (la, lb, lc, lc2) = (local_for("?a"), local_for("?b"), local_for("?c"), local_for("?c"));
                let open_s = if open { " ?s sm:isOpen true ." } else { "" };
                let open_b = if open { " ?b sm:isOpen true ." } else { "" };
                format!(
                    "{pro}# {loc}, spreading in one pass\nINSERT {{ GRAPH <{tmp}> {{ ?a rules:step ?b }} }}\nWHERE {{\n  ?a a sm:Face .\n  {la}\n  {ua}\n  {ab}{open_b}\n  {lb}\n  {ub}\n}} ;\nINSERT {{ GRAPH <{g}> {{ ?f sm:hasLabel {lbl} }} }}\nWHERE {{\n  GRAPH ?gs {{ ?s sm:hasLabel {lbl} }}{open_s} {sc}\n  ?c a sm:Face .\n  {lc}\n  {uc}\n  GRAPH <{tmp}> {{ ?c rules:step+ ?f }}\n}} ;\nINSERT {{ GRAPH <{g}> {{ ?c sm:hasLabel {lbl} }} }}\nWHERE {{\n  GRAPH ?gs {{ ?s sm:hasLabel {lbl} }}{open_s} {sc2}\n  ?c a sm:Face .\n  {lc2}\n  {uc}\n}} ;\nDROP SILENT GRAPH <{tmp}>\n",
                    loc = cl.span.location(),
                    ua = unlabelled("?a"),
                    ub = unlabelled("?b"),
                    uc = unlabelled("?c"),
                    ab = step("?a", "?b", connected, "?ea"),
                    sc = step("?s", "?c", connected, "?es"),
                    sc2 = step("?s", "?c", connected, "?es"),
                )
            }
            None => format!(
                "{pro}# {}\nINSERT {{ GRAPH <{g}> {{ ?f sm:hasLabel {lbl} }} }}\nWHERE {{\n  ?f a sm:Face .\n  {cond}\n  {}\n}}\n",
                cl.span.location(),
                unlabelled("?f"),
            ),
        };
        rules.push(CompiledRule {
            title: one_line(cl.span.text()),
            graph: g,
            sparql: update,
            origin: Some(cl.span.clone()),
            recursive: recursive && !one_pass,
        });
    }
    if let Some(o) = &f.otherwise {
        if c.check_label(o) {
            let update = format!(
                "{pro}# {}\nINSERT {{ GRAPH <{g}> {{ ?f sm:hasLabel {} }} }}\nWHERE {{\n  ?f a sm:Face .\n  FILTER NOT EXISTS {{ GRAPH ?assigned {{ ?f sm:hasLabel ?any }} }}\n}}\n",
                o.span.location(),
                c.label_iri(&o.text),
                g = graph(rules.len()),
            );
            rules.push(CompiledRule {
                title: format!("otherwise {}", o.text),
                graph: graph(rules.len()),
                sparql: update,
                origin: Some(o.span.clone()),
                recursive: false,
            });
        }
    }

    // cogency C(e): the map's boundary, the file's clauses, then the table's defaults. The
    // clauses about the two sides' labels share one temporary graph of (edge, label, label):
    // the first clause fills it, the last drops it, so the edges are paired with their sides'
    // labels once rather than once per clause.
    let sides = format!("{ns}cogency-sides");
    let edge_head = |g: &str, v: &str| {
        format!(
            "INSERT {{ GRAPH <{g}> {{ ?e sm:hasCogency <{ns}{v}> }} }}\nWHERE {{\n  GRAPH <{sides}> {{ ?e rules:sideLabel ?la ; rules:otherSideLabel ?lb }}\n  FILTER NOT EXISTS {{ GRAPH ?gc {{ ?e sm:hasCogency ?c }} }}\n"
        )
    };
    let fill_sides = format!(
        "INSERT {{ GRAPH <{sides}> {{ ?e rules:sideLabel ?la ; rules:otherSideLabel ?lb }} }}\nWHERE {{\n  ?e a sm:Edge ; sm:separates ?a , ?b . FILTER(STR(?a) < STR(?b))\n  GRAPH ?ga {{ ?a sm:hasLabel ?la }} GRAPH ?gb {{ ?b sm:hasLabel ?lb }}\n  FILTER NOT EXISTS {{ GRAPH ?gc {{ ?e sm:hasCogency ?c }} }}\n}} ;\n"
    );
    let boundary = format!(
        "{pro}# the map's boundary is cogent\nINSERT {{ GRAPH <{g}> {{ ?e sm:hasCogency <{ns}cogent> }} }}\nWHERE {{\n  ?e a sm:Edge .\n  FILTER(EXISTS {{ ?e sm:onBoundary true }} || NOT EXISTS {{ ?e sm:separates ?a , ?b FILTER(?a != ?b) }})\n  FILTER NOT EXISTS {{ GRAPH ?gc {{ ?e sm:hasCogency ?c }} }}\n}}\n",
        g = graph(rules.len())
    );
    rules.push(CompiledRule {
        title: "cogent on the map's boundary".into(),
        graph: graph(rules.len()),
        sparql: boundary,
        origin: None,
        recursive: false,
    });
    let check_value = |c: &mut Compiler, n: &Name, allowed: &[&str]| {
        if !allowed.contains(&n.text.as_str()) {
            c.diags
                .push(Diagnostic::new(&n.span, format!("unknown value `{}` (one of: {})", n.text, allowed.join(", "))));
        }
    };
    // (title, value, condition on ?la and ?lb, origin)
    let mut pairs: Vec<(String, String, String, Option<Span>)> = Vec::new();
    for cl in &f.cogency {
        check_value(&mut c, &cl.value, &COGENCY_VALUES);
        let cond = match &cl.condition {
            PairCond::SidesAre(a, b) => {
                let (ok_a, ok_b) = (c.check_label(a), c.check_label(b));
                if !(ok_a && ok_b) {
                    continue;
                }
                let (a, b) = (c.label_iri(&a.text), c.label_iri(&b.text));
                format!("  FILTER((?la = {a} && ?lb = {b}) || (?la = {b} && ?lb = {a}))\n")
            }
            PairCond::AnySideIs(a) => {
                if !c.check_label(a) {
                    continue;
                }
                let a = c.label_iri(&a.text);
                format!("  FILTER(?la = {a} || ?lb = {a})\n")
            }
            PairCond::NotConnectable => not_connectable(),
        };
        pairs.push((one_line(cl.span.text()), cl.value.text.clone(), cond, Some(cl.span.clone())));
    }
    let mut defaults: Vec<(String, &str, String)> = vec![
        (
            "cogent when a side's label connects to nothing (unidentified)".into(),
            "cogent",
            "  FILTER(NOT EXISTS { GRAPH ?t1 { ?la sm:connectableWith ?x } } || NOT EXISTS { GRAPH ?t2 { ?lb sm:connectableWith ?y } })\n".into(),
        ),
        ("cogent when the two sides' labels are not connectable".into(), "cogent", not_connectable()),
        (
            "storage_access when one side is for storage and the other gives storage access".into(),
            "storage_access",
            "  FILTER((EXISTS { GRAPH ?t3 { ?la sm:hasFunctionality ?f3 . ?f3 sm:hasRole sm:StorageRole } } && EXISTS { GRAPH ?t4 { ?lb sm:hasFunctionality ?f4 . ?f4 sm:hasRole sm:StorageAccessRole } }) || (EXISTS { GRAPH ?t5 { ?lb sm:hasFunctionality ?f5 . ?f5 sm:hasRole sm:StorageRole } } && EXISTS { GRAPH ?t6 { ?la sm:hasFunctionality ?f6 . ?f6 sm:hasRole sm:StorageAccessRole } }))\n".into(),
        ),
    ];
    let fallback = f.cogency_otherwise.as_ref().map_or("invalid".to_string(), |n| {
        check_value(&mut c, n, &COGENCY_VALUES);
        n.text.clone()
    });
    if f.cogency_otherwise.is_none() {
        defaults.push(("invalid otherwise (open between the two faces)".into(), "invalid", String::new()));
    } else {
        defaults.clear();
        defaults.push((format!("{fallback} otherwise"), "", String::new()));
    }
    for (title, v, cond) in defaults {
        let v = if v.is_empty() { fallback.clone() } else { v.to_string() };
        let origin = f
            .cogency_otherwise
            .as_ref()
            .filter(|_| title.ends_with("otherwise") && !title.starts_with("invalid otherwise"))
            .map(|n| n.span.clone());
        pairs.push((title, v, cond, origin));
    }
    let last = pairs.len() - 1;
    for (k, (title, v, cond, origin)) in pairs.into_iter().enumerate() {
        let g = graph(rules.len());
        let fill = if k == 0 { fill_sides.as_str() } else { "" };
        let drop = if k == last { format!(" ;\nDROP SILENT GRAPH <{sides}>") } else { String::new() };
        let comment = origin.as_ref().filter(|_| !title.ends_with("otherwise")).map_or(title.clone(), Span::location);
        let sparql = format!("{pro}# {comment}\n{fill}{}{cond}}}{drop}\n", edge_head(&g, &v));
        rules.push(CompiledRule { title, graph: g, sparql, origin, recursive: false });
    }

    // connectivity C(l) from the dual edge's cogency
    let mut conn: Vec<(String, String, String, Option<Span>)> = Vec::new();
    for cl in &f.connectivity {
        check_value(&mut c, &cl.value, &CONNECTIVITY_VALUES);
        check_value(&mut c, &cl.cogency, &COGENCY_VALUES);
        conn.push((one_line(cl.span.text()), cl.value.text.clone(), cl.cogency.text.clone(), Some(cl.span.clone())));
    }
    match &f.connectivity_otherwise {
        Some(o) => {
            check_value(&mut c, o, &CONNECTIVITY_VALUES);
            conn.push((format!("otherwise {}", o.text), o.text.clone(), String::new(), Some(o.span.clone())));
        }
        None => {
            for (v, cg) in [("disconnected", "cogent"), ("storage_access", "storage_access"), ("connected", "invalid")]
            {
                conn.push((format!("{v} when {cg} (Paper C)"), v.into(), cg.into(), None));
            }
        }
    }
    for (title, v, cg, origin) in conn {
        let g = graph(rules.len());
        let cond =
            if cg.is_empty() { String::new() } else { format!("  GRAPH ?gc {{ ?e sm:hasCogency <{ns}{cg}> }}\n") };
        let sparql = format!(
            "{pro}# {title}\nINSERT {{ GRAPH <{g}> {{ ?l sm:hasConnectivity <{ns}{v}> }} }}\nWHERE {{\n  ?l a sm:Link ; sm:dualEdge ?e .\n{cond}  FILTER NOT EXISTS {{ GRAPH ?gx {{ ?l sm:hasConnectivity ?x }} }}\n}}\n"
        );
        rules.push(CompiledRule { title, graph: g, sparql, origin, recursive: false });
    }

    // raw SPARQL rules, in file order, each to a fixpoint, their default-graph conclusions
    // moved into their own graph
    for r in &f.sparql {
        let g = graph(rules.len());
        match raw_rule(&pro, &r.text, &g) {
            Ok(sparql) => rules.push(CompiledRule {
                title: format!("sparql {}", r.name.text),
                graph: g,
                sparql,
                origin: Some(r.span.clone()),
                recursive: true,
            }),
            Err((offset, msg)) => {
                let start = (r.span.start + offset).min(r.span.end);
                c.diags.push(Diagnostic::new(
                    &Span::new(&r.span.source, start, (start + 1).min(r.span.end.max(start + 1))),
                    msg,
                ));
            }
        }
    }
    let rooms = room_spec(f, &c.params, &mut c.diags);
    let _ = c.f;
    if c.diags.is_empty() {
        Ok(Program {
            namespace: ns,
            labels,
            table_update: table,
            table_graph,
            rules,
            files: f.files.clone(),
            categories: f.categories.as_ref().map(|c| c.0),
            params: c.params.clone(),
            rooms,
        })
    } else {
        Err(c.diags)
    }
}

/// For a condition `LOCAL and any [open] [connected] neighbour is LABEL` whose only use of
/// `label` is that one conjunct: the other conjuncts, and whether the neighbour must be open
/// and connected.
fn self_spreading(e: &Expr, label: &str) -> Option<(Vec<Expr>, bool, bool)> {
    fn mentions(e: &Expr, label: &str) -> bool {
        match e {
            Expr::And(v) | Expr::Or(v) => v.iter().any(|x| mentions(x, label)),
            Expr::Not(x) => mentions(x, label),
            Expr::Neighbour { label: Some(l), .. } => l.text == label,
            _ => false,
        }
    }
    let parts: Vec<Expr> = match e {
        Expr::And(v) => v.clone(),
        other => vec![other.clone()],
    };
    let is_self =
        |x: &Expr| matches!(x, Expr::Neighbour { any: true, at_least: 1, label: Some(l), .. } if l.text == label);
    let selves: Vec<&Expr> = parts.iter().filter(|x| is_self(x)).collect();
    let [Expr::Neighbour { open, connected, .. }] = selves.as_slice() else { return None };
    let local: Vec<Expr> = parts.iter().filter(|x| !is_self(x)).cloned().collect();
    if local.iter().any(|x| mentions(x, label)) {
        return None;
    }
    Some((local, *open, *connected))
}

/// The pattern joining face `a` to a neighbour `b`: a shared edge, or with `connected` a
/// shared edge that the geometric baseline does not find cogent.
fn step(a: &str, b: &str, connected: bool, e: &str) -> String {
    if connected {
        format!("{a} sm:boundedBy {e} . {e} sm:occupancyCogent false ; sm:separates {b} . FILTER({b} != {a})")
    } else {
        format!("{a} sm:adjacentTo {b} .")
    }
}

fn not_connectable() -> String {
    "  FILTER(NOT EXISTS { GRAPH ?t7 { ?la sm:connectableWith ?lb } } && NOT EXISTS { GRAPH ?t8 { ?lb sm:connectableWith ?la } })\n".into()
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ").trim_end_matches(';').to_string()
}

/// Parses a raw SPARQL update (with the file's prefixes), checks that every variable of its
/// templates is bound by its WHERE clause, moves default-graph conclusions into `graph`, and
/// returns the rewritten update. Errors carry a byte offset into `text`.
fn raw_rule(prologue: &str, text: &str, graph: &str) -> Result<String, (usize, String)> {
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
