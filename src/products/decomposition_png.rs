//! `decomposition.png`: the map, its lines, the subdivision, the adjacency graph, cogent
//! edges, junction and corridor marks, and a legend.

use super::canvas::{Canvas, Rgba};
use crate::decomposition::{Carrier, Decomposition, Place};
use crate::grid::OccupancyGrid;

const LINE: Rgba = Rgba(255, 140, 0, 70);
const EDGE: Rgba = Rgba(220, 40, 40, 110);
const COGENT: Rgba = Rgba(150, 0, 0, 255);
const LINK: Rgba = Rgba(30, 90, 230, 200);
const CORRIDOR: Rgba = Rgba(40, 170, 60, 90);
const T_JUNCTION: Rgba = Rgba(230, 30, 30, 255);
const X_JUNCTION: Rgba = Rgba(20, 60, 230, 255);
const REGION_CUT: Rgba = Rgba(150, 30, 200, 255);

/// Draws a decomposition over its map; the longer side of the map is about `target` pixels.
pub fn render_decomposition(grid: &OccupancyGrid, d: &Decomposition, target: f64) -> Vec<u8> {
    let mut c = Canvas::with_map(grid, target);
    let s = &d.subdivision;
    let k = c.scale() as f32;
    let thin = (0.6 * k).clamp(0.5, 1.5);
    for (f, place) in d.places.iter().enumerate() {
        if *place == Place::Corridor {
            c.fill_polygon(&s.polygon(f), CORRIDOR);
        }
    }
    for k in 0..d.lines.len() {
        // the whole line within its region, faintly, beneath the subdivision
        let [a, b] = d.line_chord(k);
        c.line(a, b, LINE, thin);
    }
    for (e, edge) in s.edges.iter().enumerate() {
        let (a, b) = (s.vertices[edge.vertices[0]], s.vertices[edge.vertices[1]]);
        if matches!(edge.carrier, Carrier::Cut(_)) {
            c.line(a, b, REGION_CUT, (2.4 * k).clamp(2.0, 4.0));
        } else if d.cogent[e] {
            c.line(a, b, COGENT, (1.6 * k).clamp(1.2, 3.0));
        } else {
            c.line(a, b, EDGE, thin);
        }
    }
    for (l, &e) in d.link_edge.iter().enumerate() {
        let [fa, fb] = s.edges[e].faces;
        if let (true, Some(a), Some(b)) = (d.connected[l], fa, fb) {
            if d.open[a] && d.open[b] {
                c.line(d.face_stats[a].centroid, d.face_stats[b].centroid, LINK, thin);
            }
        }
    }
    let node = (2.0 * k).clamp(2.0, 5.0);
    for (f, st) in d.face_stats.iter().enumerate() {
        if d.open[f] {
            c.square(st.centroid, node, LINK);
        }
        let ring = (6.0 * k).clamp(4.0, 12.0);
        match d.places[f] {
            Place::TJunction => c.circle(st.centroid, ring, T_JUNCTION, Some(2.0)),
            Place::XJunction => c.circle(st.centroid, ring, X_JUNCTION, Some(2.0)),
            _ => {}
        }
    }
    c.legend_title("decomposition");
    c.legend_entry("line", |c, x, y, z| c.swatch_line(x, y, z, Rgba(255, 140, 0, 255), 2.0));
    c.legend_entry("edge", |c, x, y, z| c.swatch_line(x, y, z, EDGE, 2.0));
    c.legend_entry("cogent edge (wall)", |c, x, y, z| c.swatch_line(x, y, z, COGENT, 4.0));
    if d.regions.len() > 1 {
        c.legend_entry(&format!("region cut ({} regions)", d.regions.len()), |c, x, y, z| {
            c.swatch_line(x, y, z, REGION_CUT, 4.0)
        });
    }
    c.legend_entry("connected link", |c, x, y, z| c.swatch_line(x, y, z, LINK, 2.0));
    c.legend_entry("corridor", |c, x, y, z| c.swatch_fill(x, y, z, Rgba(160, 220, 165, 255)));
    c.legend_entry("T junction", |c, x, y, z| c.swatch_ring(x, y, z, T_JUNCTION));
    c.legend_entry("X junction", |c, x, y, z| c.swatch_ring(x, y, z, X_JUNCTION));
    let counts = format!("{} lines {} faces", d.lines.len(), d.subdivision.faces.len());
    c.legend_entry(&counts, |_, _, _, _| {});
    c.png()
}
