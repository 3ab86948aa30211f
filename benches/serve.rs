//! Load benchmark of `semmap serve` (issue #5): the store of the 190 m × 270 m synthetic
//! warehouse (3860 × 5460 px; facts and warehouse.rules' conclusions), served on loopback;
//! 16 keep-alive connections send point lookups (one face's label and area, a random face
//! each time) for 60 s. Prints queries per second, latency percentiles and errors.
//!
//! `cargo bench --bench serve` (`SEMMAP_BENCH_SECONDS`, default 60; `SEMMAP_BENCH_CONNECTIONS`,
//! default 16; `SEMMAP_BENCH_SIZE=WxL` as for the other benches).

use semmap::facts::{default_base, ordered_quads, serialize};
use semmap::server::{AppState, ServerConfig};
use semmap::synth::{self, WarehouseParams};
use semmap::{semantic_map, Params};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::{Duration, Instant};

mod support;

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    let (_, w, l) = support::settings(1);
    let seconds = env("SEMMAP_BENCH_SECONDS", 60);
    let connections = env("SEMMAP_BENCH_CONNECTIONS", 16) as usize;
    let tmp = tempfile::tempdir().expect("temporary folder");
    let trig = tmp.path().join("semantic-map.trig");
    let faces = {
        let map = synth::warehouse(&WarehouseParams { width_m: w, length_m: l, ..WarehouseParams::default() }, 1);
        let rules = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/rules/warehouse.rules"));
        let program = semmap::rules::load(rules).expect("warehouse.rules compiles");
        let base = default_base(&trig);
        let sm = semantic_map(&map.grid, &Params::default(), &program, &base).expect("the semantic map");
        let mut graphs = vec![program.table_graph.clone(), format!("{}rules", program.namespace)];
        graphs.extend(program.rules.iter().map(|r| r.graph.clone()));
        let all = ordered_quads(sm.facts, &sm.store, &graphs).expect("quads");
        std::fs::write(&trig, serialize(&all, oxigraph::io::RdfFormat::TriG, &base).expect("TriG")).expect("write");
        sm.decomposition.subdivision.faces.len()
    };
    let t = Instant::now();
    let dataset = semmap::sparql::load(&trig).expect("load");
    println!("store: {} quads, {faces} faces, loaded in {:.2} s", dataset.quads, t.elapsed().as_secs_f64());
    let config = ServerConfig { log: false, ..ServerConfig::default() };
    let state = Arc::new(AppState::new(dataset, None, config));
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().expect("runtime");
    let listener = runtime.block_on(tokio::net::TcpListener::bind("127.0.0.1:0")).expect("bind");
    let addr = listener.local_addr().expect("address");
    runtime.spawn(semmap::server::serve(listener, state));

    let deadline = Instant::now() + Duration::from_secs(seconds);
    let workers: Vec<_> = (0..connections)
        .map(|c| {
            std::thread::spawn(move || {
                let mut stream = TcpStream::connect(addr).expect("connect");
                stream.set_nodelay(true).expect("nodelay");
                let mut reader = BufReader::new(stream.try_clone().expect("clone"));
                let mut rng = 0x9E37_79B9_7F4A_7C15u64 ^ (c as u64 + 1);
                let (mut latencies, mut errors) = (Vec::new(), 0usize);
                while Instant::now() < deadline {
                    rng ^= rng << 13;
                    rng ^= rng >> 7;
                    rng ^= rng << 17;
                    let face = rng % faces as u64;
                    let query = format!("SELECT ?label ?area WHERE {{ face:{face} sm:hasLabel ?label ; sm:area ?area }}");
                    let target: String = form_urlencoded::Serializer::new(String::new()).append_pair("query", &query).finish();
                    let request = format!(
                        "GET /query?{target} HTTP/1.1\r\nHost: {addr}\r\nAccept: application/sparql-results+json\r\n\r\n"
                    );
                    let t = Instant::now();
                    stream.write_all(request.as_bytes()).expect("send");
                    let (status, body) = read_response(&mut reader);
                    latencies.push(t.elapsed().as_secs_f64() * 1000.0);
                    if status != 200 || !body.contains("\"label\"") {
                        errors += 1;
                    }
                }
                (latencies, errors)
            })
        })
        .collect();
    let (mut latencies, mut errors) = (Vec::new(), 0);
    for w in workers {
        let (l, e) = w.join().expect("worker");
        latencies.extend(l);
        errors += e;
    }
    let p50 = support::median(&mut latencies);
    let pct = |p: f64| latencies[((latencies.len() as f64 * p) as usize).min(latencies.len() - 1)];
    println!(
        "{} s, {connections} connections: {} queries, {:.0} queries/s, {errors} errors; latency ms: p50 {:.2}, p90 {:.2}, p99 {:.2}, max {:.2}",
        seconds,
        latencies.len(),
        latencies.len() as f64 / seconds as f64,
        p50,
        pct(0.9),
        pct(0.99),
        latencies.last().copied().unwrap_or(0.0)
    );
}

/// Reads one HTTP/1.1 response with a Content-Length body.
fn read_response(r: &mut BufReader<TcpStream>) -> (u16, String) {
    let mut line = String::new();
    r.read_line(&mut line).expect("status line");
    let status = line.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let mut length = 0;
    loop {
        line.clear();
        r.read_line(&mut line).expect("header");
        if line == "\r\n" || line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            if k.eq_ignore_ascii_case("content-length") {
                length = v.trim().parse().unwrap_or(0);
            }
        }
    }
    let mut body = vec![0; length];
    r.read_exact(&mut body).expect("body");
    (status, String::from_utf8_lossy(&body).into_owned())
}
