//! Cogency of edges C(e) and connectivity of links C(l) (Paper C): the file's clauses, then
//! those the label table derives.

use super::*;

impl Compiler<'_> {
    /// Cogency C(e): the map's boundary, the file's clauses, then the table's defaults (or
    /// the file's `otherwise`).
    pub(super) fn cogency(&mut self, pro: &str, rules: &mut Vec<CompiledRule>) {
        let f = self.f;
        let boundary = format!(
            "{pro}# the map's boundary is cogent\nINSERT {{ GRAPH <{g}> {{ ?e sm:hasCogency <{ns}cogent> }} }}\nWHERE {{\n  ?e a sm:Edge .\n  FILTER(EXISTS {{ ?e sm:onBoundary true }} || NOT EXISTS {{ ?e sm:separates ?a , ?b FILTER(?a != ?b) }})\n  FILTER NOT EXISTS {{ GRAPH ?gc {{ ?e sm:hasCogency ?c }} }}\n}}\n",
            g = self.graph(rules.len()),
            ns = self.ns,
        );
        rules.push(CompiledRule {
            title: "cogent on the map's boundary".into(),
            graph: self.graph(rules.len()),
            sparql: boundary,
            origin: None,
            recursive: false,
        });
        // (title, value, condition on ?la and ?lb, origin)
        let mut pairs: Vec<(String, String, String, Option<Span>)> = Vec::new();
        for cl in &f.cogency {
            check_value(&mut self.diags, &cl.value, &COGENCY_VALUES);
            let cond = match &cl.condition {
                PairCond::SidesAre(a, b) => {
                    let (ok_a, ok_b) = (self.check_label(a), self.check_label(b));
                    if !(ok_a && ok_b) {
                        continue;
                    }
                    let (a, b) = (self.label_iri(&a.text), self.label_iri(&b.text));
                    format!("  FILTER((?la = {a} && ?lb = {b}) || (?la = {b} && ?lb = {a}))\n")
                }
                PairCond::AnySideIs(a) => {
                    if !self.check_label(a) {
                        continue;
                    }
                    let a = self.label_iri(&a.text);
                    format!("  FILTER(?la = {a} || ?lb = {a})\n")
                }
                PairCond::NotConnectable => not_connectable(),
            };
            pairs.push((one_line(cl.span.text()), cl.value.text.clone(), cond, Some(cl.span.clone())));
        }
        pairs.extend(self.cogency_defaults());
        self.cogency_updates(pro, pairs, rules);
    }

    /// The cogency the table gives edges no clause of the file decides, or the file's
    /// `otherwise`: (title, value, condition, origin).
    fn cogency_defaults(&mut self) -> Vec<(String, String, String, Option<Span>)> {
        let f = self.f;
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
            check_value(&mut self.diags, n, &COGENCY_VALUES);
            n.text.clone()
        });
        if f.cogency_otherwise.is_none() {
            defaults.push(("invalid otherwise (open between the two faces)".into(), "invalid", String::new()));
        } else {
            defaults.clear();
            defaults.push((format!("{fallback} otherwise"), "", String::new()));
        }
        defaults
            .into_iter()
            .map(|(title, v, cond)| {
                let v = if v.is_empty() { fallback.clone() } else { v.to_string() };
                let origin = f
                    .cogency_otherwise
                    .as_ref()
                    .filter(|_| title.ends_with("otherwise") && !title.starts_with("invalid otherwise"))
                    .map(|n| n.span.clone());
                (title, v, cond, origin)
            })
            .collect()
    }

    /// The updates of the cogency clauses `pairs`. They share one temporary graph of (edge,
    /// label, label): the first clause fills it, the last drops it, so the edges are paired
    /// with their sides' labels once rather than once per clause.
    fn cogency_updates(
        &self,
        pro: &str,
        pairs: Vec<(String, String, String, Option<Span>)>,
        rules: &mut Vec<CompiledRule>,
    ) {
        let ns = &self.ns;
        let sides = format!("{ns}cogency-sides");
        let fill_sides = format!(
            "INSERT {{ GRAPH <{sides}> {{ ?e rules:sideLabel ?la ; rules:otherSideLabel ?lb }} }}\nWHERE {{\n  ?e a sm:Edge ; sm:separates ?a , ?b . FILTER(STR(?a) < STR(?b))\n  GRAPH ?ga {{ ?a sm:hasLabel ?la }} GRAPH ?gb {{ ?b sm:hasLabel ?lb }}\n  FILTER NOT EXISTS {{ GRAPH ?gc {{ ?e sm:hasCogency ?c }} }}\n}} ;\n"
        );
        let last = pairs.len() - 1;
        for (k, (title, v, cond, origin)) in pairs.into_iter().enumerate() {
            let g = self.graph(rules.len());
            let fill = if k == 0 { fill_sides.as_str() } else { "" };
            let drop = if k == last { format!(" ;\nDROP SILENT GRAPH <{sides}>") } else { String::new() };
            let comment =
                origin.as_ref().filter(|_| !title.ends_with("otherwise")).map_or(title.clone(), Span::location);
            let head = format!(
                "INSERT {{ GRAPH <{g}> {{ ?e sm:hasCogency <{ns}{v}> }} }}\nWHERE {{\n  GRAPH <{sides}> {{ ?e rules:sideLabel ?la ; rules:otherSideLabel ?lb }}\n  FILTER NOT EXISTS {{ GRAPH ?gc {{ ?e sm:hasCogency ?c }} }}\n"
            );
            let sparql = format!("{pro}# {comment}\n{fill}{head}{cond}}}{drop}\n");
            rules.push(CompiledRule { title, graph: g, sparql, origin, recursive: false });
        }
    }

    /// Connectivity C(l) from the dual edge's cogency: the file's clauses, then its
    /// `otherwise` or Paper C's table.
    pub(super) fn connectivity(&mut self, pro: &str, rules: &mut Vec<CompiledRule>) {
        let f = self.f;
        let mut conn: Vec<(String, String, String, Option<Span>)> = Vec::new();
        for cl in &f.connectivity {
            check_value(&mut self.diags, &cl.value, &CONNECTIVITY_VALUES);
            check_value(&mut self.diags, &cl.cogency, &COGENCY_VALUES);
            conn.push((
                one_line(cl.span.text()),
                cl.value.text.clone(),
                cl.cogency.text.clone(),
                Some(cl.span.clone()),
            ));
        }
        match &f.connectivity_otherwise {
            Some(o) => {
                check_value(&mut self.diags, o, &CONNECTIVITY_VALUES);
                conn.push((format!("otherwise {}", o.text), o.text.clone(), String::new(), Some(o.span.clone())));
            }
            None => {
                for (v, cg) in
                    [("disconnected", "cogent"), ("storage_access", "storage_access"), ("connected", "invalid")]
                {
                    conn.push((format!("{v} when {cg} (Paper C)"), v.into(), cg.into(), None));
                }
            }
        }
        let ns = &self.ns;
        for (title, v, cg, origin) in conn {
            let g = self.graph(rules.len());
            let cond =
                if cg.is_empty() { String::new() } else { format!("  GRAPH ?gc {{ ?e sm:hasCogency <{ns}{cg}> }}\n") };
            let sparql = format!(
                "{pro}# {title}\nINSERT {{ GRAPH <{g}> {{ ?l sm:hasConnectivity <{ns}{v}> }} }}\nWHERE {{\n  ?l a sm:Link ; sm:dualEdge ?e .\n{cond}  FILTER NOT EXISTS {{ GRAPH ?gx {{ ?l sm:hasConnectivity ?x }} }}\n}}\n"
            );
            rules.push(CompiledRule { title, graph: g, sparql, origin, recursive: false });
        }
    }
}
