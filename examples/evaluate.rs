//! Scores `rules/warehouse.rules` and `rules/office.rules` on synthetic maps with ground
//! truth: pallet-cell detection, drivable and junction IoU and the faces taken for pallet
//! cells on the truth's aisles on warehouses (goods and foot height, rotated, two halls), the
//! share of rooms labelled office on offices, and the stations of the route graph
//! (`semmap export lif`): how many, how many lie in no true cell, and the detected cells with
//! 0 / 1 / more of them.
//!
//! `cargo run --release --example evaluate [SEED ...]`: the classic layouts (default seeds 1 2)
//! `cargo run --release --example evaluate family [DRAWS] [FIRST] [GOODS_RULES] [FOOT_RULES]`:
//! DRAWS layouts of the warehouse family (default 40, seeds FIRST.., default 1) at each scanner
//! height, one line a draw and the distribution (minimum, 10th percentile, median) of each
//! score, with GOODS_RULES at goods height (default rules/warehouse.rules) and FOOT_RULES at
//! pallet-foot height (default rules/warehouse-floor.rules); a draw with solid racks is run as
//! its site would run it, with its cell width stated in the rule file
//! `cargo run --release --example evaluate public [MAPS] [RULES]`: the public maps in MAPS
//! (default ../shared/data/maps) against the racks and floor marked by hand in
//! tests/public_maps, with RULES (default rules/warehouse.rules)
//! `cargo run --release --example evaluate rooms [DIR] [RULES] [PARAMS.toml]`: the room
//! segmentation of every map in DIR (default ../shared/data/rooms) with a ground truth beside
//! it (`NAME_gt_segmentation.png`, 0.05 m/px), as scanned and furnished
//! (`NAME_furnitures.png`), with RULES (default rules/office.rules) and the parameters of
//! PARAMS.toml (default: the built-in ones): recall, precision
//! (macro and micro), mean best IoU and the time of the semantic map, and the means

use semmap::evaluation::{distribution, Score};
use semmap::synth::{self, OfficeParams, ScannerHeight, SynthMap, WarehouseParams};
use semmap::Params;

/// The score, and the worst error of a hall's orientations in the region holding it.
fn labelled(map: &SynthMap, program: &semmap::rules::Program) -> anyhow::Result<(Score, f64)> {
    let (score, errors) = semmap::evaluation::evaluate(map, program, &Params::default())?;
    Ok((score, errors.into_iter().map(|e| e.unwrap_or(f64::INFINITY)).fold(0.0, f64::max)))
}

fn load(rules: &str) -> anyhow::Result<semmap::rules::Program> {
    semmap::rules::load(std::path::Path::new(rules)).map_err(|e| anyhow::anyhow!("{e}"))
}

fn family(draws: u64, first: u64, goods: &str, floor: &str) -> anyhow::Result<()> {
    // a site whose robot scans at pallet-foot height runs the rule file for such maps
    let (goods, floor) = (load(goods)?, load(floor)?);
    println!("scanner\tseed\tcell w×d\taisle\tflue\tdeg\twall racks\tuprights\tsolid\texplored\tcells\tdetected\tdrivable IoU\tjunction IoU\tone station (cells with 0 / 1 / more)\tstations outside cells");
    for scanner in [ScannerHeight::Goods, ScannerHeight::Foot] {
        let program = if scanner == ScannerHeight::Foot { &floor } else { &goods };
        let mut columns: [Vec<f64>; 5] = Default::default();
        for seed in first..first + draws {
            let p = WarehouseParams { scanner, ..WarehouseParams::family(seed) };
            // a site whose map draws solid racks states their cell width
            let (s, _) = labelled(&synth::warehouse(&p, seed), &semmap::evaluation::site_program(program, &p))?;
            let uprights = if p.uprights_in_scan { format!("{:.2}", p.upright) } else { "unseen".into() };
            let outside = s.stations.outside_cells as f64 / s.stations.stations.max(1) as f64;
            println!(
                "{scanner:?}\t{seed}\t{:.2}×{:.2}\t{:.2}\t{:.2}\t{:.1}\t{}\t{uprights}\t{}\t{:.2}\t{}\t{:.3}\t{:.3}\t{:.3}\t{:.3} ({} / {} / {})\t{} of {}",
                p.cell_width,
                p.rack_depth,
                p.aisle_width,
                p.flue,
                p.rotation_deg,
                p.wall_racks,
                p.solid_racks,
                p.explored,
                s.pallet_cells,
                s.pallet_detection,
                s.drivable_iou,
                s.junction_iou,
                s.stations.one_per_cell(),
                s.stations.detected_without,
                s.stations.detected_with_one,
                s.stations.detected_with_more,
                s.stations.outside_cells,
                s.stations.stations,
            );
            for (c, v) in columns.iter_mut().zip([
                s.pallet_detection,
                s.drivable_iou,
                s.junction_iou,
                s.stations.one_per_cell(),
                outside,
            ]) {
                c.push(v);
            }
        }
        let names = [
            "pallet cells detected",
            "drivable IoU",
            "junction IoU",
            "cells with one station",
            "stations outside cells",
        ];
        for (name, c) in names.iter().zip(&columns) {
            let [min, p10, median] = distribution(c);
            println!("# {scanner:?}, {draws} draws: {name}: min {min:.3}, p10 {p10:.3}, median {median:.3}");
        }
    }
    Ok(())
}

fn public(maps: &str, rules: &str) -> anyhow::Result<()> {
    let program = load(rules)?;
    let mut fixtures: Vec<_> = std::fs::read_dir("tests/public_maps")?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    fixtures.sort();
    println!("map\track m²\track area storage\tdrivable m²\tdrivable labelled drivable\tstorage on floor m²\tstorage faces < 0.6 m wide\tstorage faces outside the hall");
    for f in fixtures {
        let marked: semmap::evaluation::MarkedMap = serde_json::from_slice(&std::fs::read(&f)?)?;
        let grid = semmap::grid::load_map(&std::path::Path::new(maps).join(&marked.map), None)?;
        let s = semmap::evaluation::evaluate_marked(&grid, &marked, &program, &Params::default())?;
        println!(
            "{}\t{:.1}\t{:.3}\t{:.1}\t{:.3}\t{:.2}\t{}\t{}",
            marked.map,
            s.rack_area_m2,
            s.rack_storage,
            s.drivable_area_m2,
            s.drivable_recall,
            s.storage_on_floor_m2,
            s.thin_storage_faces,
            s.exterior_storage_faces
        );
    }
    Ok(())
}

fn rooms(dir: &str, rules: &str, params: Option<&str>) -> anyhow::Result<()> {
    let program = load(rules)?;
    let params = match params {
        Some(file) => Params::from_toml_file(std::path::Path::new(file))?,
        None => Params::default(),
    };
    let mut names: Vec<String> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok()?.file_name().to_str()?.strip_suffix("_gt_segmentation.png").map(str::to_string))
        .collect();
    names.sort();
    let opts = semmap::LoadOptions { resolution: 0.05, ..Default::default() };
    // hallways marked by hand: a pixel inside each true hallway
    let marked: serde_json::Value = std::fs::read("tests/room_maps/hallways.json")
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    println!("map\tvariant\ttrue rooms\tfound rooms\trecall\trecall (micro)\tprecision\tprecision (micro)\tmean best IoU\troom/hallway balanced accuracy\tseconds");
    for variant in ["", "_furnitures"] {
        let mut all = Vec::new();
        for name in &names {
            let path = std::path::Path::new(dir).join(format!("{name}{variant}.png"));
            if !path.exists() {
                continue;
            }
            let grid = semmap::grid::load_map(&path, Some(&opts))?;
            let t = std::time::Instant::now();
            let map = semmap::pipeline::semantic_map(&grid, &params, &program, "https://example.org/map/")?;
            let seconds = t.elapsed().as_secs_f64();
            let found = map.rooms.ok_or_else(|| anyhow::anyhow!("{rules} makes no rooms"))?;
            let gt = image::open(std::path::Path::new(dir).join(format!("{name}_gt_segmentation.png")))?.to_luma8();
            let truth =
                semmap::evaluation::truth_rooms(gt.as_raw(), gt.width() as usize, (1.0 / (0.05f64 * 0.05)) as usize);
            let s = semmap::evaluation::room_score(&truth, &found.raster);
            let halls = semmap::evaluation::marked_hallways(&marked, name, &truth, gt.width() as usize);
            let found_hallway: Vec<bool> =
                found.rooms.iter().map(|r| r.kind == semmap::rules::ast::RoomKind::Hallway).collect();
            let balanced = semmap::evaluation::hallway_accuracy(&truth, &halls, &found.raster, &found_hallway);
            println!(
                "{name}\t{}\t{}\t{}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{balanced:.3}\t{seconds:.2}",
                if variant.is_empty() { "plain" } else { "furnished" },
                s.true_rooms,
                s.found_rooms,
                s.recall,
                s.recall_micro,
                s.precision,
                s.precision_micro,
                s.iou
            );
            all.push((s, seconds, balanced));
        }
        let n = all.len().max(1) as f64;
        let m = |f: fn(&semmap::evaluation::RoomScore) -> f64| all.iter().map(|(s, _, _)| f(s)).sum::<f64>() / n;
        println!(
            "mean\t{}\t\t\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.2}",
            if variant.is_empty() { "plain" } else { "furnished" },
            m(|s| s.recall),
            m(|s| s.recall_micro),
            m(|s| s.precision),
            m(|s| s.precision_micro),
            m(|s| s.iou),
            all.iter().map(|x| x.2).sum::<f64>() / n,
            all.iter().map(|x| x.1).sum::<f64>() / n
        );
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("rooms") {
        let dir = args.get(1).map_or("../shared/data/rooms", String::as_str);
        return rooms(dir, args.get(2).map_or("rules/office.rules", String::as_str), args.get(3).map(String::as_str));
    }
    if args.first().map(String::as_str) == Some("public") {
        let maps = args.get(1).map_or("../shared/data/maps", String::as_str);
        return public(maps, args.get(2).map_or("rules/warehouse.rules", String::as_str));
    }
    if args.first().map(String::as_str) == Some("family") {
        let draws = args.get(1).map_or(Ok(40), |a| a.parse())?;
        let first = args.get(2).map_or(Ok(1), |a| a.parse())?;
        let rules = |k: usize, default: &'static str| args.get(k).map_or(default, String::as_str);
        return family(draws, first, rules(3, "rules/warehouse.rules"), rules(4, "rules/warehouse-floor.rules"));
    }
    let seeds: Vec<u64> = args.iter().map(|a| a.parse()).collect::<Result<_, _>>()?;
    let seeds = if seeds.is_empty() { vec![1, 2] } else { seeds };
    let (warehouse, office) = (load("rules/warehouse.rules")?, load("rules/office.rules")?);
    println!("case\tpallet cells\tdetected\tdrivable IoU\tjunction IoU\tpallet faces on aisles\thall orientations (worst, deg)\trooms as office\tstations (outside cells)\tdetected cells with 0 / 1 / more stations");
    let cases: Vec<(String, WarehouseParams)> = vec![
        ("warehouse goods 0deg".into(), WarehouseParams::default()),
        ("warehouse goods 17deg".into(), WarehouseParams { rotation_deg: 17.0, ..Default::default() }),
        ("warehouse foot 0deg".into(), WarehouseParams { scanner: ScannerHeight::Foot, ..Default::default() }),
        (
            "warehouse foot 17deg".into(),
            WarehouseParams { scanner: ScannerHeight::Foot, rotation_deg: 17.0, ..Default::default() },
        ),
        (
            "warehouse goods two halls 0/30".into(),
            WarehouseParams { second_hall_deg: Some(30.0), ..Default::default() },
        ),
        (
            "warehouse foot two halls 0/30".into(),
            WarehouseParams { scanner: ScannerHeight::Foot, second_hall_deg: Some(30.0), ..Default::default() },
        ),
    ];
    for (name, p) in cases {
        for &seed in &seeds {
            let (s, err) = labelled(&synth::warehouse(&p, seed), &warehouse)?;
            let t = &s.stations;
            println!(
                "{name} seed {seed}\t{}\t{:.3}\t{:.3}\t{:.3}\t{}\t{err:.2}\t-\t{} ({})\t{} / {} / {}",
                s.pallet_cells,
                s.pallet_detection,
                s.drivable_iou,
                s.junction_iou,
                s.pallet_faces_on_drivable,
                t.stations,
                t.outside_cells,
                t.detected_without,
                t.detected_with_one,
                t.detected_with_more
            );
        }
    }
    for seed in [1, 2, 3] {
        let (s, _) = labelled(&synth::office(&OfficeParams::default(), seed), &office)?;
        println!(
            "office seed {seed}\t-\t-\t{:.3}\t-\t-\t-\t{:.3} ({} of {})\t-\t-",
            s.drivable_iou, s.office_rate, s.rooms_as_office, s.rooms
        );
    }
    Ok(())
}
