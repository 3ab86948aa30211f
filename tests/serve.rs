//! `semmap serve` over real HTTP on loopback: the SPARQL 1.1 Protocol, the Graph Store reads,
//! every error path (malformed query, media types, oversize body, tokens, timeout), the page.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};

const EXE: &str = env!("CARGO_BIN_EXE_semmap");

struct Server {
    child: Child,
    addr: String,
}

impl Server {
    fn start(data: &Path, extra: &[&str]) -> Server {
        use std::io::BufRead;
        let mut child = Command::new(EXE)
            .args(["serve", data.to_str().unwrap(), "--addr", "127.0.0.1:0"])
            .args(extra)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
        let addr = loop {
            let line = lines.next().expect("the server says where it listens").unwrap();
            if let Some(rest) = line.split("listening on http://").nth(1) {
                break rest.split('/').next().unwrap().to_string();
            }
        };
        std::thread::spawn(move || for _ in lines {});
        Server { child, addr }
    }

    /// One request on a fresh connection: status, headers (lower-cased), body.
    fn send(&self, method: &str, target: &str, headers: &[(&str, &str)], body: &[u8]) -> (u16, String, String) {
        let mut s = TcpStream::connect(&self.addr).unwrap();
        let mut req = format!("{method} {target} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n", self.addr);
        for (k, v) in headers {
            req += &format!("{k}: {v}\r\n");
        }
        req += &format!("Content-Length: {}\r\n\r\n", body.len());
        s.write_all(req.as_bytes()).unwrap();
        let _ = s.write_all(body);
        let mut raw = Vec::new();
        let _ = s.read_to_end(&mut raw);
        let text = String::from_utf8_lossy(&raw).into_owned();
        let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
        let status = head.split(' ').nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
        (status, head.to_ascii_lowercase(), body.to_string())
    }

    fn get(&self, target: &str, accept: &str) -> (u16, String, String) {
        self.send("GET", target, &[("Accept", accept)], b"")
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn encode(q: &str) -> String {
    q.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// A small dataset: `n` faces in the default graph, a label for each in a named graph.
fn dataset(dir: &Path, n: usize) -> std::path::PathBuf {
    let mut t = String::from(
        "@prefix sm: <https://w3id.org/semmap#> .\n@prefix face: <https://example.org/m/face/> .\n\
         @prefix rules: <https://example.org/rules#> .\n",
    );
    for i in 0..n {
        t += &format!("face:{i} a sm:Face ; sm:area {}.5 .\n", i % 7);
    }
    t += "<https://example.org/rules#rule-0> {\n";
    for i in 0..n {
        t += &format!("  face:{i} sm:hasLabel rules:{} .\n", if i % 3 == 0 { "corridor" } else { "pallet_cell" });
    }
    t += "}\n";
    let p = dir.join("small.trig");
    std::fs::write(&p, t).unwrap();
    p
}

const COUNT_CORRIDORS: &str =
    "SELECT (COUNT(?f) AS ?n) WHERE { ?f <https://w3id.org/semmap#hasLabel> <https://example.org/rules#corridor> }";

#[test]
fn the_protocol_answers_by_get_post_and_form_in_every_format() {
    let t = tempfile::tempdir().unwrap();
    let server = Server::start(&dataset(t.path(), 30), &["--quiet"]);
    // the default graph is the union: labels in the rule's graph are found
    let (s, h, b) = server.get(&format!("/query?query={}", encode(COUNT_CORRIDORS)), "text/csv");
    assert_eq!((s, b.as_str()), (200, "n\r\n10\r\n"), "{h}");
    assert!(h.contains("content-type: text/csv"), "{h}");
    let (s, h, b) = server.send(
        "POST",
        "/query",
        &[("Content-Type", "application/sparql-query"), ("Accept", "application/sparql-results+json")],
        COUNT_CORRIDORS.as_bytes(),
    );
    assert_eq!(s, 200);
    assert!(h.contains("application/sparql-results+json"));
    let j: serde_json::Value = serde_json::from_str(&b).unwrap();
    assert_eq!(j["results"]["bindings"][0]["n"]["value"], "10");
    let form = format!("query={}", encode(COUNT_CORRIDORS));
    let (s, _, b) = server.send(
        "POST",
        "/query",
        &[("Content-Type", "application/x-www-form-urlencoded"), ("Accept", "text/tab-separated-values")],
        form.as_bytes(),
    );
    assert_eq!((s, b.as_str()), (200, "?n\n10\n"));
    let (s, _, b) = server.get(&format!("/query?query={}", encode(COUNT_CORRIDORS)), "application/sparql-results+xml");
    assert!(s == 200 && b.contains("<sparql") && b.contains(">10<"), "{b}");
    // default-graph-uri narrows the default graph: the facts alone have no labels
    let (_, _, b) = server.get(
        &format!(
            "/query?query={}&default-graph-uri={}",
            encode(COUNT_CORRIDORS),
            encode("https://example.org/nothing")
        ),
        "text/csv",
    );
    assert_eq!(b, "n\r\n0\r\n");
    let (_, _, b) = server.get(
        &format!(
            "/query?query={}&default-graph-uri={}",
            encode(COUNT_CORRIDORS),
            encode("https://example.org/rules#rule-0")
        ),
        "text/csv",
    );
    assert_eq!(b, "n\r\n10\r\n");
    // CONSTRUCT by Accept, with the file's prefixes
    let construct = "CONSTRUCT { ?f a sm:Corridor } WHERE { ?f sm:hasLabel rules:corridor } ";
    let (s, h, b) = server.get(&format!("/query?query={}", encode(construct)), "text/turtle");
    assert!(s == 200 && h.contains("text/turtle") && b.contains("face:0 a sm:Corridor"), "{s} {b}");
    let (s, _, b) = server.get(&format!("/query?query={}", encode(construct)), "application/n-triples");
    assert!(s == 200 && b.lines().count() == 10, "{b}");
    let ask = "ASK { face:3 sm:hasLabel rules:corridor }";
    let (_, _, b) = server.get(&format!("/query?query={}", encode(ask)), "application/sparql-results+json");
    assert!(b.contains("\"boolean\":true"), "{b}");
    // row limit
    let server2 = Server::start(&dataset(t.path(), 30), &["--quiet", "--max-rows", "4"]);
    let (s, h, b) = server2.get(&format!("/query?query={}", encode("SELECT ?f WHERE { ?f a sm:Face }")), "text/csv");
    assert_eq!((s, b.lines().count()), (200, 5));
    assert!(h.contains("semmap-truncated: 4"), "{h}");
}

#[test]
fn graph_store_health_and_the_page() {
    let t = tempfile::tempdir().unwrap();
    let server = Server::start(&dataset(t.path(), 12), &["--quiet"]);
    let (s, h, b) = server.get("/store?graph=https%3A%2F%2Fexample.org%2Frules%23rule-0", "application/n-triples");
    assert!(s == 200 && h.contains("application/n-triples") && b.lines().count() == 12, "{s} {b}");
    let (s, _, b) = server.get("/store?default", "text/turtle");
    assert!(s == 200 && b.contains("face:11 sm:area 4.5") && b.contains("sm:Face"), "{b}");
    let (s, _, b) = server.get("/store", "application/n-quads");
    assert!(s == 200 && b.lines().count() == 36, "{s}");
    let (s, _, b) = server.get("/store?graph=https%3A%2F%2Fexample.org%2Fnone", "text/turtle");
    assert!(s == 404 && b.contains("no graph"), "{s} {b}");
    let (s, _, b) = server.get("/health", "*/*");
    let j: serde_json::Value = serde_json::from_str(&b).unwrap();
    assert_eq!((s, j["status"].as_str(), j["quads"].as_u64()), (200, Some("ok"), Some(36)));
    // the page and the request its query box makes
    let (s, h, page) = server.get("/", "text/html");
    assert!(s == 200 && h.contains("text/html"));
    assert!(page.contains("<textarea id=\"query\"") && page.contains("fetch('query'"), "{page}");
    assert!(page.contains("'Content-Type': 'application/sparql-query'"));
    let (s, _, b) = server.send(
        "POST",
        "/query",
        &[
            ("Content-Type", "application/sparql-query"),
            ("Accept", "application/sparql-results+json, text/turtle;q=0.9"),
        ],
        COUNT_CORRIDORS.as_bytes(),
    );
    assert!(s == 200 && b.contains("\"value\":\"4\""), "{b}");
}

#[test]
fn errors_have_their_status_and_a_message() {
    let t = tempfile::tempdir().unwrap();
    let data = dataset(t.path(), 10);
    let server = Server::start(&data, &["--quiet", "--max-body", "2000"]);
    // malformed query: 400 with the parser's position
    let (s, h, b) = server.get(&format!("/query?query={}", encode("SELECT ?x WHERE { ?x ?y }")), "text/csv");
    assert_eq!(s, 400, "{b}");
    assert!(h.contains("text/plain") && b.contains("1:"), "{b}");
    let (s, _, b) = server.get("/query", "text/csv");
    assert!(s == 400 && b.contains("no `query`"), "{b}");
    // unsupported media type of the body, unacceptable result format
    let (s, _, b) = server.send("POST", "/query", &[("Content-Type", "text/plain")], COUNT_CORRIDORS.as_bytes());
    assert!(s == 415 && b.contains("application/sparql-query"), "{s} {b}");
    let (s, _, b) = server.get(&format!("/query?query={}", encode(COUNT_CORRIDORS)), "image/png");
    assert!(s == 406 && b.contains("offered"), "{s} {b}");
    // oversize body
    let big = format!("{COUNT_CORRIDORS} #{}", "x".repeat(5000));
    let (s, _, _) = server.send("POST", "/query", &[("Content-Type", "application/sparql-query")], big.as_bytes());
    assert_eq!(s, 413);
    // updates: refused when not enabled, then 401 without a token, 403 with a wrong one
    let insert = "INSERT DATA { <https://example.org/x> <https://example.org/p> 1 }";
    let update = |srv: &Server, auth: Option<&str>| {
        let mut h = vec![("Content-Type", "application/sparql-update")];
        if let Some(a) = auth {
            h.push(("Authorization", a));
        }
        srv.send("POST", "/update", &h, insert.as_bytes())
    };
    let (s, _, b) = update(&server, Some("Bearer whatever"));
    assert!(s == 403 && b.contains("--allow-update"), "{s} {b}");
    let token_file = t.path().join("token");
    std::fs::write(&token_file, "correct-horse-battery-staple\n").unwrap();
    let writable = Server::start(&data, &["--quiet", "--allow-update", "--token-file", token_file.to_str().unwrap()]);
    let (s, h, _) = update(&writable, None);
    assert!(s == 401 && h.contains("www-authenticate: bearer"), "{s} {h}");
    let (s, _, _) = update(&writable, Some("Bearer not-the-token"));
    assert_eq!(s, 403);
    let (s, _, _) = update(&writable, Some("Bearer correct-horse-battery-staple"));
    assert_eq!(s, 204);
    let (_, _, b) =
        writable.get(&format!("/query?query={}", encode("ASK { ?s <https://example.org/p> 1 }")), "text/csv");
    assert!(b.contains("true"), "{b}");
    // the read-only server did not change
    let (_, _, b) = server.get(&format!("/query?query={}", encode("ASK { ?s <https://example.org/p> 1 }")), "text/csv");
    assert!(b.contains("false"), "{b}");
}

#[test]
fn a_slow_query_times_out_and_others_are_answered_meanwhile() {
    let t = tempfile::tempdir().unwrap();
    let server = std::sync::Arc::new(Server::start(&dataset(t.path(), 3000), &["--quiet", "--timeout", "1"]));
    let slow = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }";
    let s2 = server.clone();
    let slow_request = std::thread::spawn(move || {
        let started = std::time::Instant::now();
        let r = s2.get(&format!("/query?query={}", encode(slow)), "text/csv");
        (r, started.elapsed())
    });
    std::thread::sleep(std::time::Duration::from_millis(200));
    let started = std::time::Instant::now();
    let (s, _, b) = server.get(&format!("/query?query={}", encode(COUNT_CORRIDORS)), "text/csv");
    assert_eq!((s, b.as_str()), (200, "n\r\n1000\r\n"));
    assert!(started.elapsed().as_secs_f64() < 0.9, "answered while the slow query runs");
    let ((s, _, b), took) = slow_request.join().unwrap();
    assert!(s == 503 && b.contains("cancelled"), "{s} {b}");
    assert!(took.as_secs_f64() < 5.0, "{took:?}");
    let (s, _, _) = server.get("/health", "*/*");
    assert_eq!(s, 200);
}

#[test]
fn bad_data_and_addresses_exit_with_status_2() {
    let t = tempfile::tempdir().unwrap();
    let bad = t.path().join("bad.ttl");
    std::fs::write(&bad, "@prefix sm: <https://w3id.org/semmap#> .\nsm:a sm:b .\n").unwrap();
    for args in [
        vec!["serve", bad.to_str().unwrap()],
        vec!["serve", "/nonexistent/file.trig"],
        vec!["query", bad.to_str().unwrap(), "ASK {}"],
        vec!["serve", t.path().to_str().unwrap()],
    ] {
        let o = Command::new(EXE).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("error:") && !err.contains("panicked"), "{err}");
    }
    let o = Command::new(EXE).args(["serve", bad.to_str().unwrap()]).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("line 2 column 11"), "the position of the error");
    let good = dataset(t.path(), 3);
    let o = Command::new(EXE).args(["query", good.to_str().unwrap(), "SELECT ?x WHERE { ?x ?y }"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = Command::new(EXE)
        .args(["query", good.to_str().unwrap(), "CONSTRUCT WHERE { ?s ?p ?o }", "--format", "csv"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
