//! Helpers shared by the integration tests.
#![allow(dead_code)]

use semmap::synth::{self, Survey, SynthMap, WarehouseParams};
use semmap::{decompose_map, Decomposition, Params, Structure};

pub fn warehouse(seed: u64, rotation: f64, survey: Survey) -> SynthMap {
    synth::warehouse(&WarehouseParams { rotation_deg: rotation, survey, ..WarehouseParams::default() }, seed)
}

pub fn foot_warehouse(seed: u64, rotation: f64) -> SynthMap {
    let p =
        WarehouseParams { rotation_deg: rotation, scanner: synth::ScannerHeight::Foot, ..WarehouseParams::default() };
    synth::warehouse(&p, seed)
}

pub fn run(map: &SynthMap) -> (Structure, Decomposition) {
    let (s, d, _) = decompose_map(&map.grid, &Params::default(), &());
    (s, d)
}

/// Smallest angular difference between two undirected orientations, degrees.
pub fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

/// Point-in-convex-polygon (either orientation).
pub fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    semmap::geometry::inside_convex(poly, p)
}

/// Whether `program` is on the PATH; if not, and this is a Debian machine where the tests run
/// as root (CI), the Debian `package` holding it is installed from the package registry first.
pub fn installed(program: &str, package: &str) -> bool {
    // looked for, not run: a server started without its configuration writes a database
    let on_path = || {
        std::env::var_os("PATH").is_some_and(|path| std::env::split_paths(&path).any(|dir| dir.join(program).is_file()))
    };
    if on_path() {
        return true;
    }
    let root = std::process::Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.starts_with(b"0\n"));
    if !root || std::process::Command::new("apt-get").arg("--version").output().is_err() {
        return false;
    }
    // another test may be installing too: wait for dpkg's lock rather than fail on it
    let apt = |args: &[&str]| {
        std::process::Command::new("apt-get")
            .args(["-q", "-y", "-o", "DPkg::Lock::Timeout=600"])
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .output()
            .is_ok_and(|o| o.status.success())
    };
    eprintln!("installing {package} (apt-get)");
    (apt(&["install", package]) || (apt(&["update"]) && apt(&["install", package]))) && on_path()
}

/// Headless Chromium (Debian's package, installed where [`installed`] can).
pub fn chromium() -> Option<&'static str> {
    let _ = installed("chromium", "chromium");
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"]
        .into_iter()
        .find(|p| std::path::Path::new(p).exists());
    if found.is_none() {
        eprintln!("no Chromium installed (Debian: chromium): skipped");
    }
    found
}

/// A headless Chromium command with a fresh profile under `dir`.
pub fn headless(chromium: &str, dir: &std::path::Path) -> std::process::Command {
    let mut c = std::process::Command::new(chromium);
    c.args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run"])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()));
    c
}

/// A screenshot of `file` (HTML or SVG) `size` pixels wide and high, taken by headless
/// Chromium with a fresh profile under `dir`.
pub fn screenshot(chromium: &str, dir: &std::path::Path, file: &std::path::Path, size: [u32; 2]) -> image::RgbImage {
    let shot = dir.join("screenshot.png");
    let o = headless(chromium, dir)
        .args([format!("--window-size={},{}", size[0], size[1]).as_str(), "--hide-scrollbars"])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", file.display()))
        .output()
        .unwrap();
    assert!(shot.is_file(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (size[0], size[1]));
    img
}

/// Path of the shared data folder's maps, when present.
pub fn shared_maps() -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/maps");
    p.is_dir().then_some(p)
}

/// `semmap serve` on a free loopback port (its stderr line `listening on http://ADDR/`
/// gives the port), killed on drop.
pub struct Server {
    child: std::process::Child,
    pub addr: String,
}

impl Server {
    pub fn start(data: &std::path::Path, extra: &[&str]) -> Server {
        use std::io::BufRead;
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_semmap"))
            .args(["serve", data.to_str().unwrap(), "--addr", "127.0.0.1:0"])
            .args(extra)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
        let addr = loop {
            let line = lines.next().expect("the server says where it listens").unwrap();
            if let Some(rest) = line.split("listening on http://").nth(1) {
                break rest.split('/').next().unwrap().to_string();
            }
        };
        // keep draining the access log so the server never blocks on a full pipe
        std::thread::spawn(move || for _ in lines {});
        Server { child, addr }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends SIGINT, as Ctrl-C does, and waits for the server to stop.
    pub fn interrupt(&mut self) -> std::process::ExitStatus {
        let pid = self.child.id().to_string();
        assert!(std::process::Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
        self.child.wait().unwrap()
    }

    /// One request on a fresh connection: status, headers (lower-cased), body.
    pub fn send(&self, method: &str, target: &str, headers: &[(&str, &str)], body: &[u8]) -> (u16, String, String) {
        send(&self.addr, method, target, headers, body)
    }

    pub fn get(&self, target: &str, accept: &str) -> (u16, String, String) {
        self.send("GET", target, &[("Accept", accept)], b"")
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One HTTP/1.1 request to `addr` on a fresh connection: status, headers (lower-cased), body
/// (a chunked body is not decoded).
pub fn send(addr: &str, method: &str, target: &str, headers: &[(&str, &str)], body: &[u8]) -> (u16, String, String) {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    let mut req = format!("{method} {target} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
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

/// `q` percent-encoded for a URL's query string.
pub fn encode(q: &str) -> String {
    q.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// The query asking `sm:route` from face `face` (its number) to every face of the map.
pub fn routes_from_query(face: &str) -> String {
    format!(
        "PREFIX sm: <https://w3id.org/semmap#>\nSELECT ?to ?route WHERE {{\n  ?from a sm:Face FILTER(STRENDS(STR(?from), \"/face/{face}\"))\n  ?to a sm:Face\n  BIND(sm:route(?from, ?to) AS ?route)\n}}\n"
    )
}

/// Rows of `query` on `store` as `semmap query --format csv` writes them.
pub fn csv_rows(store: &oxigraph::store::Store, query: &str) -> Vec<Vec<String>> {
    use semmap::sparql::{evaluate, parse, GraphSelection, Limits, Output};
    let q = parse(query, &[]).unwrap();
    let csv = oxigraph::sparql::results::QueryResultsFormat::Csv;
    let answer =
        evaluate(store, &q, &GraphSelection::default(), Output::Results(csv), &[], &Limits::default()).unwrap();
    rows_of_csv(&String::from_utf8(answer.body).unwrap())
}

/// The rows of a SPARQL CSV answer without its header (no value here holds a comma).
pub fn rows_of_csv(text: &str) -> Vec<Vec<String>> {
    text.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect()
}

/// `sm:route` and a LIF layout agree on which faces a vehicle reaches (issue #21): from three
/// faces of the layout, `query` (rows of [`routes_from_query`]) routes to every face of the
/// map; a route exists exactly where the layout's directed edges lead, and every route found
/// starts and ends where asked and walks the layout's edges. Returns the routes found.
pub fn routes_agree_with_lif(lif: &serde_json::Value, what: &str, query: impl Fn(&str) -> Vec<Vec<String>>) -> usize {
    use std::collections::{BTreeMap, BTreeSet};
    let layout = &lif["layouts"][0];
    let id = |v: &serde_json::Value| v.as_str().unwrap().to_string();
    let mut next: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for e in layout["edges"].as_array().unwrap() {
        next.entry(id(&e["startNodeId"])).or_default().insert(id(&e["endNodeId"]));
    }
    let faces: Vec<String> = layout["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| id(&n["nodeId"]))
        .filter(|n| n.starts_with("face-"))
        .collect();
    assert!(!faces.is_empty(), "{what}: a layout without nodes");
    let node = |iri: &str| format!("face-{}", iri.rsplit('/').next().unwrap());
    let mut found = 0;
    for from in [&faces[0], &faces[faces.len() / 2], &faces[faces.len() - 1]] {
        let mut reached = BTreeSet::from([from.clone()]);
        let mut todo = vec![from.clone()];
        while let Some(n) = todo.pop() {
            for m in next.get(&n).into_iter().flatten() {
                if reached.insert(m.clone()) {
                    todo.push(m.clone());
                }
            }
        }
        let rows = query(&from["face-".len()..]);
        assert!(rows.len() > faces.len(), "{what}: {} faces asked, {} in the layout", rows.len(), faces.len());
        for r in rows {
            let to = node(&r[0]);
            let route: Vec<String> = r[1].split_whitespace().map(node).collect();
            assert_eq!(!route.is_empty(), reached.contains(&to), "{what}: {from} to {to}: route {:?}", r[1]);
            if let (Some(first), Some(last)) = (route.first(), route.last()) {
                assert_eq!((first, last), (from, &to), "{what}");
                for w in route.windows(2) {
                    assert!(
                        next.get(&w[0]).is_some_and(|n| n.contains(&w[1])),
                        "{what}: {w:?} is no edge of the layout"
                    );
                }
                found += 1;
            }
        }
    }
    found
}

/// The nodes of a VDMA LIF layout (its first), by id, with their positions.
pub fn lif_nodes(v: &serde_json::Value) -> std::collections::BTreeMap<String, [f64; 2]> {
    v["layouts"][0]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            let p = &n["nodePosition"];
            (n["nodeId"].as_str().unwrap().to_string(), [p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap()])
        })
        .collect()
}
