//! The picture of a landmark map and its rack models (Paper A Fig. 6 and 8): landmarks
//! coloured by the model they were fitted to, outliers black, each model's line and points,
//! and the openings of its pallet-rack cells between consecutive points.

use crate::landmarks::{Landmark, RackModel};
use std::fmt::Write as _;

/// A colour per model, hues a golden angle apart so neighbouring models differ.
fn colour(k: usize) -> String {
    let h = (k as f64 * 137.507_764) % 360.0;
    format!("hsl({h:.1},70%,42%)")
}

/// The landmark map and its models as SVG, in map metres (y up), with a legend.
pub fn landmarks_svg(lms: &[Landmark], models: &[RackModel]) -> String {
    let r6 = crate::document::round6;
    let pts = lms.iter().map(|l| [l.x, l.y]).chain(models.iter().flat_map(RackModel::points));
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in pts {
        (x0, y0, x1, y1) = (x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1]));
    }
    let margin = 0.05 * (x1 - x0).max(y1 - y0).max(1.0);
    let (x0, y0, x1, y1) = (x0 - margin, y0 - margin, x1 + margin, y1 + margin);
    // sizes in metres that stay visible on a large map
    let dot = (0.004 * (x1 - x0).max(y1 - y0)).clamp(0.08, 1.0);
    let mut of_model = vec![None; lms.len()];
    for (k, m) in models.iter().enumerate() {
        for &i in &m.landmarks {
            of_model[i] = Some(k);
        }
    }
    let mut o = String::new();
    let legend_h = 12.0 * dot;
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}" width="1200">"#,
        r6(x0),
        r6(-y1),
        r6(x1 - x0),
        r6(y1 - y0 + legend_h)
    );
    let _ = writeln!(
        o,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#ffffff"/>"##,
        r6(x0),
        r6(-y1),
        r6(x1 - x0),
        r6(y1 - y0 + legend_h)
    );
    let _ = writeln!(o, r#"<g transform="scale(1,-1)" stroke-linecap="round">"#);
    for (k, m) in models.iter().enumerate() {
        let p = m.points();
        let [a, b] = m.ends();
        let _ = writeln!(
            o,
            r#"<line class="model" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="{}" stroke-opacity="0.35"/>"#,
            r6(a[0]),
            r6(a[1]),
            r6(b[0]),
            r6(b[1]),
            colour(k),
            r6(dot * 2.5)
        );
        // a cell opening between each two consecutive pillars, bounded by ticks across
        let (s, c) = m.theta_rad.sin_cos();
        for q in &p {
            let t = [-s * dot * 2.0, c * dot * 2.0];
            let _ = writeln!(
                o,
                r#"<line class="opening" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="{}"/>"#,
                r6(q[0] - t[0]),
                r6(q[1] - t[1]),
                r6(q[0] + t[0]),
                r6(q[1] + t[1]),
                colour(k),
                r6(dot * 0.5)
            );
        }
    }
    for (l, m) in lms.iter().zip(&of_model) {
        let (fill, class) = m.map_or(("black".to_string(), "outlier"), |k| (colour(k), "landmark"));
        let _ =
            writeln!(o, r#"<circle class="{class}" cx="{}" cy="{}" r="{}" fill="{fill}"/>"#, r6(l.x), r6(l.y), r6(dot));
    }
    let _ = writeln!(o, "</g>");
    let outliers = of_model.iter().filter(|m| m.is_none()).count();
    let text = format!(
        "{} landmarks, {} models, {} outliers (black); lines: models, ticks: cell openings",
        lms.len(),
        models.len(),
        outliers
    );
    let _ = writeln!(
        o,
        r#"<text x="{}" y="{}" font-family="sans-serif" font-size="{}">{}</text>"#,
        r6(x0 + margin / 2.0),
        r6(-y0 + legend_h * 0.6),
        r6(legend_h * 0.45),
        super::escape_html(&text)
    );
    o.push_str("</svg>\n");
    o
}
