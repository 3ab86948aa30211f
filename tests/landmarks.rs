//! Landmark maps (Paper A): the synthesized test of §2 — three crossing lines of pillars with
//! uniform noise and 10% of the pillars missing — and the command line.

use rand::{Rng, SeedableRng};
use semmap::landmarks::{self, Landmark, LandmarkParams, RackModel};
use std::process::Command;

mod common;

/// Paper A's three models (n, d, x, y, θ).
const TRUTH: [(usize, f64, f64, f64, f64); 3] =
    [(20, 2.12, -0.1, 0.0, 0.78), (20, 1.50, 0.0, 23.0, 0.00), (15, 2.80, 0.0, 28.5, -0.78)];

/// The pillars of the three models with uniform noise of ±`noise` metres, a tenth of each
/// line's inner pillars removed.
fn synthesized(seed: u64, noise: f64) -> Vec<Landmark> {
    synthesized_lines(seed, noise).into_iter().map(|(l, _)| l).collect()
}

/// The same, each pillar with its line.
fn synthesized_lines(seed: u64, noise: f64) -> Vec<(Landmark, usize)> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out = Vec::new();
    for (line, (n, d, x, y, theta)) in TRUTH.into_iter().enumerate() {
        let model = RackModel { n, d, x, y, theta_rad: theta, landmarks: vec![] };
        let pts = model.points();
        let missing: Vec<usize> = {
            let mut inner: Vec<usize> = (1..n - 1).collect();
            for k in (1..inner.len()).rev() {
                inner.swap(k, rng.gen_range(0..=k));
            }
            inner.truncate(n / 10);
            inner
        };
        for (_, p) in pts.iter().enumerate().filter(|(j, _)| !missing.contains(j)) {
            let l = Landmark {
                x: p[0] + rng.gen_range(-noise..=noise),
                y: p[1] + rng.gen_range(-noise..=noise),
                cov_xx: noise * noise,
                cov_xy: 0.0,
                cov_yy: noise * noise,
            };
            out.push((l, line));
        }
    }
    out
}

#[test]
fn paper_a_synthesized_lines_are_recovered() {
    for seed in 1..=12 {
        let lines = synthesized_lines(seed, 0.05);
        let lms: Vec<Landmark> = lines.iter().map(|(l, _)| *l).collect();
        // the lines cross: Paper A's §2 test is without the global constraints of §3.1
        let models = landmarks::model(&lms, &LandmarkParams { global_constraints: false, ..Default::default() });
        assert_eq!(models.len(), 3, "seed {seed}: {models:?}");
        // each model holds one line's pillars, nearly all of them
        for m in &models {
            let line = lines[m.landmarks[0]].1;
            assert!(m.landmarks.iter().all(|&i| lines[i].1 == line), "seed {seed}: a mixed set {:?}", m.landmarks);
            let all = lines.iter().filter(|(_, l)| *l == line).count();
            assert!(m.landmarks.len() * 10 >= all * 9, "seed {seed}: {} of {all}", m.landmarks.len());
        }
        for (n, d, x, y, theta) in TRUTH {
            let m = models
                .iter()
                .min_by(|a, b| {
                    let e = |m: &RackModel| (m.theta_rad - theta).abs() + (m.x - x).abs() + (m.y - y).abs();
                    e(a).total_cmp(&e(b))
                })
                .unwrap();
            assert_eq!(m.n, n, "seed {seed}: {m:?}");
            assert!((m.d - d).abs() <= 0.02 * d, "seed {seed}: d {} for {d}", m.d);
            assert!((m.theta_rad - theta).abs().to_degrees() <= 1.0, "seed {seed}: θ {} for {theta}", m.theta_rad);
            assert!((m.x - x).abs() <= 0.1 && (m.y - y).abs() <= 0.1, "seed {seed}: ({}, {}) for ({x}, {y})", m.x, m.y);
        }
    }
}

#[test]
fn the_landmarks_command_writes_models() {
    let t = tempfile::tempdir().unwrap();
    let csv = t.path().join("pillars.csv");
    let mut text = String::from("x,y,cov_xx,cov_xy,cov_yy\n");
    for l in synthesized(4, 0.05) {
        text.push_str(&format!("{},{},{},{},{}\n", l.x, l.y, l.cov_xx, l.cov_xy, l.cov_yy));
    }
    std::fs::write(&csv, &text).unwrap();
    let out = t.path().join("out");
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_semmap")).args(args).output().unwrap();
    let params = t.path().join("params.toml");
    std::fs::write(&params, "[landmarks]\nglobal_constraints = false\n").unwrap();
    let o = run(&[
        "landmarks",
        csv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--params",
        params.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let models: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("models.json")).unwrap()).unwrap();
    let ns: Vec<u64> = models.as_array().unwrap().iter().map(|m| m["n"].as_u64().unwrap()).collect();
    assert_eq!(ns.len(), 3);
    assert!(models[0]["theta_rad"].is_f64() && models[0]["landmarks"].is_array());
    // the picture: a dot per landmark, coloured by model or black, and each model's line
    let svg = std::fs::read_to_string(out.join("models.svg")).unwrap();
    let dots = svg.matches("<circle").count();
    assert_eq!(
        dots,
        models.as_array().unwrap().iter().map(|m| m["landmarks"].as_array().unwrap().len()).sum::<usize>()
            + svg.matches(r#"class="outlier""#).count()
    );
    assert_eq!(svg.matches(r#"class="model""#).count(), 3);
    if let Some(chromium) = common::chromium() {
        let img = common::screenshot(chromium, t.path(), &out.join("models.svg"), [1200, 1000]);
        // the first model's colour, hsl(0, 70%, 42%), fills its landmarks' dots
        let near = |p: &image::Rgb<u8>, c: [i32; 3]| (0..3).all(|k| (i32::from(p.0[k]) - c[k]).abs() <= 3);
        let red = img.pixels().filter(|p| near(p, [182, 32, 32])).count();
        assert!(red >= 50, "model 0's dots: {red} pixels");
        let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(colours.len() > 20, "not blank: {} colours", colours.len());
    }
    let ttl = std::fs::read(out.join("models.ttl")).unwrap();
    let quads: Vec<_> = oxigraph::io::RdfParser::from_format(oxigraph::io::RdfFormat::Turtle)
        .for_slice(&ttl)
        .collect::<Result<_, _>>()
        .unwrap();
    assert!(quads.iter().filter(|q| q.object.to_string().ends_with("#RackModel>")).count() == 3);
    // the five parameters of each model
    for term in ["pillarCount", "spacing", "angle", "startX", "startY"] {
        let n = quads.iter().filter(|q| q.predicate.as_str() == format!("https://w3id.org/semmap#{term}")).count();
        assert_eq!(n, 3, "{term}");
    }
    // bad input: a malformed row names its line; a covariance that is not positive definite
    for (body, wanted) in [
        ("x,y,cov_xx,cov_xy,cov_yy\n1,2,0.1,0,0.1\n3,oops,0.1,0,0.1\n", "pillars.csv:3"),
        ("x,y,cov_xx,cov_xy,cov_yy\n1,2,0.1,0,0.1\n3,4,0.1,0.5,0.1\n5,6,1,0,1\n", "positive definite"),
        ("x,y\n1,2\n", "header"),
    ] {
        std::fs::write(&csv, body).unwrap();
        let o = run(&["landmarks", csv.to_str().unwrap(), "--out", t.path().join("bad").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(wanted), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(!t.path().join("bad").exists());
    }
}

/// Twelve lines of 15 pillars 2.7 m apart along y, in pairs (a rack's front and back 1.1 m
/// apart, 5.4 m to the next pair), their first pillars on a slanted line, with noise; lines 2,
/// 5 and 9 have lost their first pillar and every line a tenth of the rest.
fn racks(seed: u64) -> (Vec<Landmark>, Vec<[f64; 2]>) {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut lms, mut starts) = (Vec::new(), Vec::new());
    for line in 0..12 {
        let x = 6.5 * (line / 2) as f64 + 1.1 * (line % 2) as f64;
        let y0 = 2.0 + 0.05 * x;
        starts.push([x, y0]);
        for j in 0..15 {
            if (j == 0 && [2, 5, 9].contains(&line)) || (j > 0 && rng.gen_bool(0.1)) {
                continue;
            }
            let noise = |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| rng.gen_range(-0.03..=0.03);
            let (px, py) = (x + noise(&mut rng), y0 + 2.7 * j as f64 + noise(&mut rng));
            lms.push(Landmark { x: px, y: py, cov_xx: 0.0009, cov_xy: 0.0, cov_yy: 0.0009 });
        }
    }
    (lms, starts)
}

#[test]
fn global_constraints_restore_missing_first_pillars() {
    for seed in 1..=5 {
        let (lms, starts) = racks(seed);
        let models = landmarks::model(&lms, &LandmarkParams::default());
        assert_eq!(models.len(), 12, "seed {seed}: {models:?}");
        // one direction for all, the rows across the racks not taken for lines
        assert!(models.iter().all(|m| m.theta_rad == models[0].theta_rad));
        assert!((models[0].theta_rad.abs() - std::f64::consts::FRAC_PI_2).abs() < 0.01);
        for m in &models {
            assert_eq!(m.n, 15, "seed {seed}: {m:?}");
            assert!((m.d - 2.7).abs() < 0.02, "seed {seed}: {m:?}");
            // the model runs from one end of its line to the other, whichever end it names
            let end = m.points()[m.n - 1];
            let near = |p: [f64; 2]| starts.iter().any(|s| (s[0] - p[0]).hypot(s[1] - p[1]) < 0.1);
            assert!(near([m.x, m.y]) || near(end), "seed {seed}: {m:?}");
        }
        // without them, at least the lines that lost their first pillar come out short
        let free = landmarks::model(&lms, &LandmarkParams { global_constraints: false, ..Default::default() });
        assert!(free.iter().filter(|m| m.n < 15).count() >= 3, "seed {seed}: {free:?}");
    }
}

/// The sensor side end to end: a synthetic warehouse's pillars seen along the robot's path
/// with 0.5° of bearing noise, mapped by the bearing-only filter, then modelled.
#[test]
fn pillars_mapped_from_bearings_and_modelled() {
    let t = tempfile::tempdir().unwrap();
    let dir = t.path().join("w");
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_semmap")).args(args).output().unwrap();
    let path = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let o = run(&["synth", "warehouse", "--preset", "classic", "--seed", "3", "--pillars", "--out", &path(&dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let map = dir.join("map.csv");
    let o = run(&["bearings", &path(&dir.join("observations.csv")), "--out", &path(&map)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let truth: Vec<[f64; 2]> = std::fs::read_to_string(dir.join("pillars.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            [v[0], v[1]]
        })
        .collect();
    let lms = landmarks::read(&map).unwrap();
    let mut dist: Vec<f64> = truth
        .iter()
        .map(|p| lms.iter().map(|l| (l.x - p[0]).hypot(l.y - p[1])).fold(f64::INFINITY, f64::min))
        .collect();
    dist.sort_by(f64::total_cmp);
    assert!(dist[dist.len() / 2] < 0.1, "median {}", dist[dist.len() / 2]);
    assert_eq!(lms.len(), truth.len(), "a landmark per pillar");
    // every rack face of every block is a line of cells_per_block + 1 pillars
    let models = landmarks::model(&lms, &LandmarkParams::default());
    let lines = truth.len() / 6;
    assert_eq!(models.len(), lines, "{models:?}");
    assert!(models.iter().all(|m| m.n == 6 && (m.d - 2.7).abs() < 0.05), "{models:?}");
    // the models in the semantic map: their lines join the decomposition, their cell openings
    // the facts, and rules/rack-models.rules makes the faces beside them candidates
    let rules = concat!(env!("CARGO_MANIFEST_DIR"), "/rules/rack-models.rules");
    let out = t.path().join("run");
    let o =
        run(&["run", &path(&dir.join("map.yaml")), "--rules", rules, "--landmarks", &path(&map), "--out", &path(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let q = "PREFIX sm: <https://w3id.org/semmap#> SELECT ?f WHERE { GRAPH ?g { ?f sm:palletCellCandidate true } }";
    let o = run(&["query", &path(&out), q, "--format", "json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let answer: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let candidates: Vec<usize> = answer["results"]["bindings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["f"]["value"].as_str().unwrap().rsplit('/').next().unwrap().parse().unwrap())
        .collect();
    let doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("decomposition.json")).unwrap()).unwrap();
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
    let xy = |v: &serde_json::Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
    let cells: Vec<Vec<[f64; 2]>> = truth["pallet_cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_array().unwrap().iter().map(xy).collect())
        .collect();
    let centroid = |f: usize| xy(&doc["faces"][f]["centroid"]);
    let in_cell = |p: [f64; 2]| cells.iter().position(|c| common::inside(c, p));
    let hits: Vec<usize> = candidates.iter().filter_map(|&f| in_cell(centroid(f))).collect();
    // most candidates lie in a true cell (the rest in the flue between back-to-back racks),
    // and nearly every true cell holds one
    assert!(hits.len() * 10 >= candidates.len() * 6, "{} of {} candidates in cells", hits.len(), candidates.len());
    let covered: std::collections::BTreeSet<usize> = hits.into_iter().collect();
    assert!(covered.len() * 10 >= cells.len() * 9, "{} of {} cells", covered.len(), cells.len());
    // a malformed observation names its line, and nothing is written
    let bad = t.path().join("bad.csv");
    std::fs::write(&bad, "x,y,theta,bearing,track\n0,0,0,0.5,1\n0,0,0,half,1\n").unwrap();
    let out = t.path().join("bad-map.csv");
    let o = run(&["bearings", &path(&bad), "--out", &path(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bad.csv:3"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.exists());
}

/// Two halls whose racks run 30° apart: a corridor orientation, and constraints, per hall
/// (Paper A §3.2).
#[test]
fn two_halls_are_modelled_each_at_its_angle() {
    use semmap::synth::{self, PillarSurvey, Survey, WarehouseParams};
    let p = WarehouseParams { second_hall_deg: Some(30.0), survey: Survey::Ideal, ..WarehouseParams::default() };
    let map = synth::warehouse(&p, 5);
    let obs = synth::observe_pillars(&map, &PillarSurvey::default(), 5);
    let lms = landmarks::map_bearings(&obs, &Default::default());
    let models = landmarks::model(&lms, &LandmarkParams::default());
    assert_eq!(lms.len(), map.pillars.len(), "a landmark per pillar");
    assert_eq!(models.len(), map.pillars.len() / 6, "{models:?}");
    let angles: std::collections::BTreeSet<i64> =
        models.iter().map(|m| (m.theta_rad.to_degrees().round()) as i64).collect();
    assert_eq!(angles.into_iter().collect::<Vec<_>>(), vec![-90, -60]);
    assert!(models.iter().all(|m| m.n == 6 && m.landmarks.len() == 6), "{models:?}");
}

/// With rack models the route graph takes a cell to be what opens between two pillars (issue
/// #7). At pallet-foot height rows of feet cut a cell into several faces, and every detected
/// cell still gets exactly one station. At goods height a cell with an empty cell behind it,
/// seen through, opens onto floor from behind as well: it still gets one station, from its
/// aisle; and the empty cell, `sm:insideRack`, is a pallet cell, not a way across the rack
/// that would make a T-junction of the aisle before it. Where the landmark map holds the
/// pillars of only some racks, the others keep the stations of their faces.
#[test]
fn rack_models_give_one_station_per_cell() {
    use semmap::route::RouteGraph;
    use semmap::synth::{self, PillarSurvey, ScannerHeight, WarehouseParams};
    let t = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_semmap")).args(args).output().unwrap();
    let path = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let rules = concat!(env!("CARGO_MANIFEST_DIR"), "/rules/rack-models.rules");
    let program = semmap::rules::load(std::path::Path::new(rules)).unwrap();
    let names: Vec<&str> = program.labels.iter().map(|l| l.name.as_str()).collect();
    let two_halls = WarehouseParams { second_hall_deg: Some(30.0), rotation_deg: 8.0, ..WarehouseParams::default() };
    // the landmark map whole, or only the pillars west of the hall's middle
    let cases = [
        (82, WarehouseParams { scanner: ScannerHeight::Foot, ..WarehouseParams::default() }, false),
        (81, WarehouseParams::default(), false),
        (81, WarehouseParams::default(), true),
        (83, two_halls, false),
    ];
    for (seed, p, west) in cases {
        let map = synth::warehouse(&p, seed);
        let obs = synth::observe_pillars(&map, &PillarSurvey::default(), seed);
        let dir = synth::write(&map, &obs, &t.path().join(format!("w{seed}{west}"))).unwrap();
        let pillars = dir.join("map.csv");
        let o = run(&["bearings", &path(&dir.join("observations.csv")), "--out", &path(&pillars)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        if west {
            let all = landmarks::read(&pillars).unwrap();
            let mut xs: Vec<f64> = all.iter().map(|l| l.x).collect();
            xs.sort_by(f64::total_cmp);
            let middle = xs[xs.len() / 2];
            let kept: Vec<Landmark> = all.into_iter().filter(|l| l.x < middle).collect();
            std::fs::write(&pillars, landmarks::to_csv(&kept)).unwrap();
        }
        let out = t.path().join(format!("run{seed}{west}"));
        let (map_yaml, lm, out_s) = (path(&dir.join("map.yaml")), path(&pillars), path(&out));
        let o = run(&["run", &map_yaml, "--rules", rules, "--landmarks", &lm, "--out", &out_s]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let data = semmap::sparql::load(&out).unwrap();
        let g = RouteGraph::from_store(&data.store).unwrap();
        let options = semmap::products::LifOptions {
            project: "test".into(),
            layout_id: "test".into(),
            timestamp: "2026-12-20T12:00:00.00Z".into(),
            vehicle_types: vec!["forklift".into()],
        };
        let lif = semmap::products::lif(&g, &options);
        let routes = common::routes_agree_with_lif(&lif, &format!("seed {seed}"), |f| {
            common::csv_rows(&data.store, &common::routes_from_query(f))
        });
        assert!(routes >= 30, "seed {seed}: {routes} routes");
        let raster = image::open(out.join("labels.png")).unwrap().to_luma8().into_raw();
        let detected =
            semmap::evaluation::detected_cells(map.grid.frame(), &map.truth, &raster, &names, &["pallet_cell"]);
        let (mut cells, mut served) = (0, 0);
        for (cell, _) in map.truth.pallet_cells.iter().zip(&detected).filter(|(_, d)| **d) {
            cells += 1;
            let here = g.stations.iter().filter(|s| common::inside(cell, s.position)).count();
            assert!(here <= 1, "seed {seed}: {here} stations in {cell:?}");
            served += here;
        }
        assert_eq!(served, cells, "seed {seed}: {served} of {cells} detected cells have a station");
        // every station lies in a true cell
        assert_eq!(served, g.stations.len(), "seed {seed}");
        let all = map.truth.pallet_cells.len();
        assert!(cells * 100 >= all * 98, "seed {seed}: {cells} of {all} cells detected");
    }
}

/// Landmark maps and bearings as other tools write CSV: columns in any order and any case,
/// other columns beside them, a byte-order mark, quoted fields, comment and blank lines.
#[test]
fn csv_columns_are_found_by_their_names() {
    let t = tempfile::tempdir().unwrap();
    let (lms, _) = racks(1);
    let plain = t.path().join("plain.csv");
    std::fs::write(&plain, landmarks::to_csv(&lms)).unwrap();
    let mut shuffled = String::from("\u{feff}COV_YY, X ,note,cov_xy,Y,cov_xx\n# surveyed 2026-12-22\n\n");
    for l in &lms {
        shuffled.push_str(&format!(
            "{:e},\"{}\",\"pillar, rack A\",{:e},{},{:e}\n",
            l.cov_yy, l.x, l.cov_xy, l.y, l.cov_xx
        ));
    }
    let other = t.path().join("other.csv");
    std::fs::write(&other, shuffled).unwrap();
    assert_eq!(landmarks::read(&other).unwrap(), landmarks::read(&plain).unwrap());
    std::fs::write(&other, "x,cov_xx,cov_xy,y\n1,0.1,0,2\n").unwrap();
    let e = landmarks::read(&other).unwrap_err().to_string();
    assert!(e.contains("other.csv") && e.contains("no cov_yy"), "{e}");

    let read = |name: &str, text: &str| {
        std::fs::write(t.path().join(name), text).unwrap();
        landmarks::read_observations(&t.path().join(name)).unwrap()
    };
    let a = read("a.csv", "x,y,theta,bearing,track\n1,2,0.5,0.25,7\n1.5,2,0.5,0.5,7\n2,2,0.5,0.75,8\n");
    let b = read(
        "b.csv",
        "\u{feff}Track,Bearing,theta,y,X,seen_by\n7,0.25,0.5,2,\"1\",lidar\n7,0.5,0.5,2,\"1.5\",lidar\n8,0.75,0.5,2,2,lidar\n",
    );
    assert_eq!(a, b);
}
