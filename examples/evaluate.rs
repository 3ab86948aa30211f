//! Scores `rules/warehouse.rules` and `rules/office.rules` on synthetic maps with ground
//! truth: pallet-cell detection, drivable IoU and the faces taken for pallet cells on the
//! truth's aisles on warehouses (goods and foot height, rotated, two halls), the share of rooms labelled office on offices, and the stations of the
//! route graph (`semmap export lif`): how many, how many lie in no true cell, and the detected
//! cells with 0 / 1 / more of them.
//!
//! `cargo run --release --example evaluate [SEED ...]` (default seeds: 1 2 for warehouses)

use semmap::synth::{self, OfficeParams, ScannerHeight, SynthMap, WarehouseParams};
use semmap::Params;

/// The score, and the worst error of a hall's orientations in the region holding it.
fn labelled(map: &SynthMap, rules: &str) -> anyhow::Result<(semmap::evaluation::Score, f64)> {
    let program = semmap::rules::load(std::path::Path::new(rules)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let (score, errors) = semmap::evaluation::evaluate(map, &program, &Params::default())?;
    Ok((score, errors.into_iter().map(|e| e.unwrap_or(f64::INFINITY)).fold(0.0, f64::max)))
}

fn main() -> anyhow::Result<()> {
    let seeds: Vec<u64> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let seeds = if seeds.is_empty() { vec![1, 2] } else { seeds };
    println!("case\tpallet cells\tdetected\tdrivable IoU\tpallet faces on aisles\thall orientations (worst, deg)\trooms as office\tstations (outside cells)\tdetected cells with 0 / 1 / more stations");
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
            let (s, err) = labelled(&synth::warehouse(&p, seed), "rules/warehouse.rules")?;
            let t = &s.stations;
            println!(
                "{name} seed {seed}\t{}\t{:.3}\t{:.3}\t{}\t{err:.2}\t-\t{} ({})\t{} / {} / {}",
                s.pallet_cells,
                s.pallet_detection,
                s.drivable_iou,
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
        let (s, _) = labelled(&synth::office(&OfficeParams::default(), seed), "rules/office.rules")?;
        println!(
            "office seed {seed}\t-\t-\t{:.3}\t-\t-\t{:.3} ({} of {})\t-\t-",
            s.drivable_iou, s.office_rate, s.rooms_as_office, s.rooms
        );
    }
    Ok(())
}
