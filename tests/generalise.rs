//! Warehouses the project did not draw (issue #19): a handful of draws of the synthetic family
//! at each scanner height, a rack drawn as one solid block, and the public maps against the
//! racks and floor marked by hand in tests/public_maps (skipped when ../shared/data/maps is
//! absent). The thresholds are regression guards just under what the pipeline scores today
//! over 40 draws (docs/benchmarks.md, "The warehouse family"), not the targets.

mod common;

use semmap::evaluation::{distribution, evaluate, evaluate_marked, MarkedMap};
use semmap::synth::{self, ScannerHeight, WarehouseParams};
use semmap::Params;

fn program() -> semmap::rules::Program {
    rules("warehouse.rules")
}

fn rules(file: &str) -> semmap::rules::Program {
    semmap::rules::load(&std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/rules")).join(file)).unwrap()
}

/// The medians of seeds 1-5 of the family at `scanner` are at least `floor` (detected,
/// drivable IoU, junction IoU, cells with one station), less 0.02: the 10th percentiles of
/// seeds 1-40 (docs/benchmarks.md).
fn family_draws_score_above(scanner: ScannerHeight, floor: [f64; 4]) {
    // a site whose robot scans at pallet-foot height runs the rule file for such maps
    let program = rules(if scanner == ScannerHeight::Foot { "warehouse-floor.rules" } else { "warehouse.rules" });
    let mut columns: [Vec<f64>; 4] = Default::default();
    for seed in 1..=5 {
        let p = WarehouseParams { scanner, ..WarehouseParams::family(seed) };
        let site = semmap::evaluation::site_program(&program, &p);
        let (s, _) = evaluate(&synth::warehouse(&p, seed), &site, &Params::default()).unwrap();
        for (c, v) in
            columns.iter_mut().zip([s.pallet_detection, s.drivable_iou, s.junction_iou, s.stations.one_per_cell()])
        {
            c.push(v);
        }
    }
    for ((c, f), name) in columns.iter().zip(floor).zip(["detected", "drivable IoU", "junction IoU", "one station"]) {
        let [_, _, median] = distribution(c);
        assert!(median >= f - 0.02, "{scanner:?} {name}: median of seeds 1-5 {median:.3} < {f} ({c:?})");
    }
}

#[test]
fn a_handful_of_family_draws_at_goods_height_score_above_the_tenth_percentile() {
    family_draws_score_above(ScannerHeight::Goods, [0.58, 0.73, 0.25, 0.31]);
}

/// At pallet-foot height (rules/warehouse-floor.rules) a tenth of the draws still find
/// almost no cell (issue #19 point 4): that floor is low.
#[test]
fn a_handful_of_family_draws_at_foot_height_score_above_the_tenth_percentile() {
    family_draws_score_above(ScannerHeight::Foot, [0.03, 0.79, 0.22, 0.47]);
}

#[test]
fn racks_drawn_as_solid_blocks_are_storage() {
    let program = program();
    for (seed, rotation) in [(3, 0.0), (4, 20.0)] {
        let p = WarehouseParams { solid_racks: true, rotation_deg: rotation, ..WarehouseParams::default() };
        let map = synth::warehouse(&p, seed);
        let (s, _) = evaluate(&map, &program, &Params::default()).unwrap();
        assert!(s.pallet_detection >= 0.95, "seed {seed}: {s:?}");
        assert!(s.drivable_iou >= 0.92, "seed {seed}: {s:?}");
        assert_eq!(s.pallet_faces_on_drivable, 0, "seed {seed}: {s:?}");
    }
}

#[test]
fn a_declared_cell_width_gives_solid_racks_a_station_per_cell() {
    let t = tempfile::tempdir().unwrap();
    let site = t.path().join("site.rules");
    let rules = concat!(env!("CARGO_MANIFEST_DIR"), "/rules/warehouse.rules");
    std::fs::write(&site, format!("include {rules:?}\nparam cell_width = 2.7\n")).unwrap();
    let declared = semmap::rules::load(&site).unwrap();
    let p = WarehouseParams { solid_racks: true, ..WarehouseParams::default() };
    let map = synth::warehouse(&p, 3);
    let (without, _) = evaluate(&map, &program(), &Params::default()).unwrap();
    let (with, _) = evaluate(&map, &declared, &Params::default()).unwrap();
    // one station a rack front without the width; one a cell with it
    eprintln!("cells with one station: {:?} without the width, {:?} with it", without.stations, with.stations);
    assert!(without.stations.one_per_cell() < 0.5, "{without:?}");
    assert!(with.stations.one_per_cell() >= 0.9, "{with:?}");
    assert_eq!(with.stations.outside_cells, 0, "{with:?}");
}

#[test]
fn public_maps_score_against_their_hand_marked_truth() {
    let Some(dir) = common::shared_maps() else {
        eprintln!("skipped: ../shared/data/maps is absent");
        return;
    };
    // least share of the marked rack area carrying storage, most marked floor (m²) labelled
    // storage, and most storage faces mostly outside the hall (the hull of the marked truth:
    // strips along a wall line), today. lgsvl draws its racks by their uprights alone: with
    // warehouse.rules the pipeline does not see them, with warehouse-uprights.rules it models
    // them as lines of pillars
    let floors = [
        ("aws_small_warehouse_005", "warehouse.rules", 0.08, 7.0, 5),
        ("isaac_iw_hub", "warehouse.rules", 0.95, 23.0, 1),
        ("lgsvl_warehouse_dt", "warehouse.rules", 0.0, 1.0, 0),
        ("lgsvl_warehouse_dt", "warehouse-uprights.rules", 0.8, 35.0, 0),
        ("nav2_depot", "warehouse.rules", 0.30, 26.0, 0),
        ("nav2_warehouse", "warehouse.rules", 0.75, 10.0, 0),
    ];
    let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/public_maps");
    for (name, file, rack_storage, on_floor, outside) in floors {
        let marked: MarkedMap =
            serde_json::from_slice(&std::fs::read(fixtures.join(format!("{name}.json"))).unwrap()).unwrap();
        let grid = semmap::load_map(&dir.join(&marked.map), None).unwrap();
        let s = evaluate_marked(&grid, &marked, &rules(file), &Params::default()).unwrap();
        assert!(s.rack_storage >= rack_storage, "{name}, {file}: {s:?}");
        assert!(s.storage_on_floor_m2 <= on_floor, "{name}, {file}: {s:?}");
        assert!(s.drivable_recall >= 0.88, "{name}, {file}: {s:?}");
        assert!(s.exterior_storage_faces <= outside, "{name}, {file}: storage outside the hall: {s:?}");
    }
}
