//! Scores `rules/warehouse.rules` and `rules/office.rules` on synthetic maps with ground
//! truth: pallet-cell detection and drivable IoU on warehouses (goods and foot height,
//! rotated, two halls), the share of rooms labelled office on offices.
//!
//! `cargo run --release --example evaluate`

use semmap::facts::{category_facts, decomposition_facts, region_facts, store_of};
use semmap::synth::{self, OfficeParams, ScannerHeight, SynthMap, WarehouseParams};
use semmap::{categorise_map, decompose_map, Params};

/// The score, and the worst error of a hall's orientations in the region holding it.
fn labelled(map: &SynthMap, rules: &str) -> anyhow::Result<(semmap::evaluation::Score, f64)> {
    let params = Params::default();
    let (s, d, mut t) = decompose_map(&map.grid, &params, &mut |_| {});
    let program = semmap::rules::load(std::path::Path::new(rules)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let places = categorise_map(&map.grid, &d, &params, program.categories, &mut |_| {}, &mut t)?;
    let base = "https://example.org/eval/";
    let mut quads = decomposition_facts(&d, &s.orientations, base);
    quads.extend(region_facts(&d, &s.regions, base));
    quads.extend(category_facts(&places.categories, &places.faces, base));
    let store = store_of(&quads)?;
    semmap::rules::run(&program, &store)?;
    let inf = semmap::products::read_inferred(&store, &d, &program, base).map_err(|e| anyhow::anyhow!(e))?;
    let raster = semmap::products::labels_raster(&d, &inf.face_label);
    let names: Vec<&str> = program.labels.iter().map(|l| l.name.as_str()).collect();
    let score = semmap::evaluation::score(
        map.grid.frame(),
        &map.truth,
        &map.labels,
        &raster,
        &names,
        &["corridor", "junction"],
    );
    let errors = semmap::evaluation::hall_orientation_errors(map.grid.frame(), &map.truth, &s.regions);
    Ok((score, errors.into_iter().map(|e| e.unwrap_or(f64::INFINITY)).fold(0.0, f64::max)))
}

fn main() -> anyhow::Result<()> {
    println!("case\tpallet cells\tdetected\tdrivable IoU\thall orientations (worst, deg)\trooms as office");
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
        for seed in [1, 2] {
            let (s, err) = labelled(&synth::warehouse(&p, seed), "rules/warehouse.rules")?;
            println!(
                "{name} seed {seed}\t{}\t{:.3}\t{:.3}\t{err:.2}\t-",
                s.pallet_cells, s.pallet_detection, s.drivable_iou
            );
        }
    }
    for seed in [1, 2, 3] {
        let (s, _) = labelled(&synth::office(&OfficeParams::default(), seed), "rules/office.rules")?;
        println!(
            "office seed {seed}\t-\t-\t{:.3}\t-\t{:.3} ({} of {})",
            s.drivable_iou, s.office_rate, s.rooms_as_office, s.rooms
        );
    }
    Ok(())
}
