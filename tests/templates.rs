//! Junction and corridor templates (Paper B Algorithm 1) on synthetic warehouses.

mod common;

use common::{foot_warehouse, inside, run, warehouse};
use semmap::synth::{LidarParams, Survey};
use semmap::Place;

#[test]
fn a_junction_at_every_aisle_cross_aisle_crossing() {
    let lidar = || Survey::Lidar(LidarParams::default());
    let maps = [
        warehouse(41, 0.0, Survey::Ideal),
        warehouse(42, 0.0, lidar()),
        warehouse(43, 27.0, lidar()),
        foot_warehouse(45, 12.0),
    ];
    for map in &maps {
        let seed = map.truth.seed;
        let (_, d) = run(map);
        let f = map.grid.frame();
        let crossings: Vec<_> = map.truth.junctions.iter().filter(|j| j.kind == "X").collect();
        assert!(crossings.len() >= 4, "the synthetic warehouse has crossings");
        let found: Vec<[f64; 2]> = (0..d.places.len())
            .filter(|&i| matches!(d.places[i], Place::XJunction | Place::TJunction))
            .map(|i| f.to_world(d.face_stats[i].centroid))
            .collect();
        let missed: Vec<_> = crossings.iter().filter(|j| !found.iter().any(|&c| inside(&j.polygon, c))).collect();
        assert!(missed.is_empty(), "seed {seed}: {} of {} crossings without a junction", missed.len(), crossings.len());
        // crossings are four-way
        let x = (0..d.places.len())
            .filter(|&i| d.places[i] == Place::XJunction)
            .map(|i| f.to_world(d.face_stats[i].centroid));
        let x_hits = x.filter(|&c| crossings.iter().any(|j| inside(&j.polygon, c))).count();
        assert_eq!(x_hits, crossings.len(), "seed {seed}: crossings should be X-type");
    }
}

#[test]
fn aisles_are_corridor_chains() {
    let map = warehouse(44, 0.0, Survey::Ideal);
    let (_, d) = run(&map);
    assert!(!d.corridors.is_empty());
    for chain in &d.corridors {
        for &f in chain {
            assert_eq!(d.places[f], Place::Corridor);
            assert!(d.connected_neighbours(f).iter().filter(|&&n| d.open[n]).count() <= 2);
        }
    }
}
