//! `semmap test`: the project's own regression suites (tests/regression/) pass; a suite with
//! wrong expectations fails with a diff and exit status 1; `--bless` writes goldens; a bad
//! suite file is exit status 2 with its position.

use std::path::Path;
use std::process::{Command, Output};

const EXE: &str = env!("CARGO_BIN_EXE_semmap");

fn semmap(args: &[&str]) -> Output {
    Command::new(EXE).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn the_projects_suites_pass() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regression");
    let (w, o) = (dir.join("warehouse.toml"), dir.join("office.toml"));
    let out = semmap(&["test", w.to_str().unwrap(), o.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out));
    let t = text(&out);
    assert!(t.contains("case small warehouse, goods height ... ok"), "{t}");
    assert!(t.contains("case hand-made corridor between two cells ... ok"), "{t}");
    assert!(t.contains("test result: ok. 3 passed; 0 failed"), "{t}");
}

#[test]
fn wrong_expectations_fail_with_a_diff_and_bless_writes_goldens() {
    let t = tempfile::tempdir().unwrap();
    let map = t.path().join("w");
    assert!(semmap(&[
        "synth",
        "warehouse",
        "--preset",
        "classic",
        "--seed",
        "3",
        "--width",
        "30",
        "--length",
        "24",
        "--out",
        map.to_str().unwrap()
    ])
    .status
    .success());
    let facts = t.path().join("facts.trig");
    let o = semmap(&["facts", map.join("map.yaml").to_str().unwrap(), "--out", facts.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let rules = Path::new(env!("CARGO_MANIFEST_DIR")).join("rules/warehouse.rules");
    let suite = t.path().join("suite.toml");
    let write = |body: &str| {
        std::fs::write(
            &suite,
            format!(
                "[[case]]\nname = \"from facts\"\nfacts = \"facts.trig\"\nrules = {:?}\ngolden = \"g.trig\"\n{body}",
                rules
            ),
        )
        .unwrap()
    };
    // the same facts as the project's suite, from a facts file: the same junction
    write("must = \"face:135 sm:hasLabel rules:junction .\"\n");
    let o = semmap(&["test", suite.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "no golden yet: {}", text(&o));
    assert!(text(&o).contains("--bless"));
    let o = semmap(&["test", suite.to_str().unwrap(), "--bless"]);
    assert!(o.status.success() && text(&o).contains("golden written"), "{}", text(&o));
    let o = semmap(&["test", suite.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // now wrong: a missing triple, an unexpected one, a count, a golden with a line removed
    write(
        "must = \"face:135 sm:hasLabel rules:corridor .\"\nmust_not = \"face:135 sm:hasLabel rules:junction .\"\n\
         counts = { junction = 99 }\n",
    );
    let golden = std::fs::read_to_string(t.path().join("g.trig")).unwrap();
    let removed = golden.lines().find(|l| l.contains("face:135 sm:hasLabel")).unwrap().to_string();
    std::fs::write(t.path().join("g.trig"), golden.replace(&format!("{removed}\n"), "")).unwrap();
    let o = semmap(&["test", suite.to_str().unwrap()]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains("case from facts ... FAILED"), "{out}");
    assert!(out.contains("missing triples (must):\n  - face:135 sm:hasLabel rules:corridor"), "{out}");
    assert!(out.contains("unexpected triples (must_not):\n  + face:135 sm:hasLabel rules:junction"), "{out}");
    assert!(out.contains("faces labelled junction: expected 99, got 4"), "{out}");
    assert!(out.contains("+ face:135 sm:hasLabel rules:junction"), "the golden diff: {out}");
    assert!(out.contains("test result: FAILED. 0 passed; 1 failed"), "{out}");
}

#[test]
fn bad_suite_files_are_bad_input() {
    let t = tempfile::tempdir().unwrap();
    let suite = t.path().join("bad.toml");
    let rules = Path::new(env!("CARGO_MANIFEST_DIR")).join("rules/warehouse.rules");
    std::fs::write(t.path().join("d.json"), "{\"map\": {\"width\": 10,\n  \"height\": ]}}").unwrap();
    let with_decomposition = format!("[[case]]\nname = \"x\"\nrules = {rules:?}\ndecomposition = \"d.json\"\n");
    for (body, wanted) in [
        ("[[case]]\nname = \"x\"\nrules = \n", "3:"),
        ("[[case]]\nname = \"x\"\nrules = \"r.rules\"\nmaps = \"m.yaml\"\n", "unknown field"),
        ("[[case]]\nname = \"x\"\nrules = \"missing.rules\"\nmap = \"m.yaml\"\n", "missing.rules"),
        ("[[case]]\nname = \"x\"\nrules = \"../r.rules\"\n", "exactly one of"),
        (&with_decomposition, "d.json:2:13: expected value"),
    ] {
        std::fs::write(&suite, body).unwrap();
        let o = semmap(&["test", suite.to_str().unwrap()]);
        let out = text(&o);
        assert_eq!(o.status.code(), Some(2), "{body}: {out}");
        assert!(out.contains("bad.toml") && out.contains(wanted), "{body}: {out}");
        assert!(!out.contains("panicked"));
    }
}
