//! A small drawing surface over tiny-skia: the map as background, vector marks in the grid
//! frame, and a legend with 8×8 bitmap text (no font files needed).

use crate::grid::{OccupancyGrid, UNKNOWN};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

/// A colour with alpha, 8 bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgba(pub u8, pub u8, pub u8, pub u8);

impl Rgba {
    fn paint(self) -> Paint<'static> {
        let mut p = Paint::default();
        p.set_color(Color::from_rgba8(self.0, self.1, self.2, self.3));
        p.anti_alias = true;
        p
    }
}

/// Width of the legend panel, in picture pixels.
const LEGEND_WIDTH: u32 = 340;

/// A picture of a map at a chosen scale with a legend panel on its right.
pub struct Canvas {
    pixmap: Pixmap,
    scale: f64,
    map_height: f64,
    map_width_px: u32,
    legend_rows: u32,
}

impl Canvas {
    /// A canvas showing `grid` so that its longer side is about `target` picture pixels.
    pub fn with_map(grid: &OccupancyGrid, target: f64) -> Self {
        let (w, h) = (grid.width() as f64, grid.height() as f64);
        let scale = (target / w.max(h)).clamp(0.05, 4.0);
        let (pw, ph) = (((w * scale).round() as u32).max(1), ((h * scale).round() as u32).max(1));
        let mut pixmap = Pixmap::new(pw + LEGEND_WIDTH, ph.max(240)).expect("picture size is positive");
        pixmap.fill(Color::WHITE);
        let width = pixmap.width() as usize;
        let data = pixmap.data_mut();
        for y in 0..ph as usize {
            let r = ((y as f64 + 0.5) / scale) as usize;
            let r = r.min(grid.height() - 1);
            for x in 0..pw as usize {
                let c = (((x as f64 + 0.5) / scale) as usize).min(grid.width() - 1);
                let v = grid.get(r, c);
                let g = match v {
                    UNKNOWN => 205,
                    v => 255 - (f64::from(v.min(100)) * 2.1) as u8,
                };
                let i = (y * width + x) * 4;
                data[i..i + 4].copy_from_slice(&[g, g, g, 255]);
            }
        }
        Self { pixmap, scale, map_height: h, map_width_px: pw, legend_rows: 0 }
    }

    /// Blends a colour per map pixel (row, col) over the map area, where `colour_of` gives one.
    pub fn paint_cells(&mut self, colour_of: impl Fn(usize, usize) -> Option<Rgba>) {
        let width = self.pixmap.width() as usize;
        let (pw, ph) = (self.map_width_px as usize, (self.map_height * self.scale).round() as usize);
        let rows = self.map_height as usize;
        let data = self.pixmap.data_mut();
        for y in 0..ph {
            let r = (((y as f64 + 0.5) / self.scale) as usize).min(rows.saturating_sub(1));
            for x in 0..pw {
                let c = ((x as f64 + 0.5) / self.scale) as usize;
                if let Some(Rgba(cr, cg, cb, a)) = colour_of(r, c) {
                    let i = (y * width + x) * 4;
                    let blend = |bg: u8, fg: u8| {
                        ((u16::from(bg) * (255 - u16::from(a)) + u16::from(fg) * u16::from(a)) / 255) as u8
                    };
                    data[i] = blend(data[i], cr);
                    data[i + 1] = blend(data[i + 1], cg);
                    data[i + 2] = blend(data[i + 2], cb);
                }
            }
        }
    }

    /// Picture coordinates of a grid-frame point.
    fn at(&self, p: [f64; 2]) -> (f32, f32) {
        ((p[0] * self.scale) as f32, ((self.map_height - p[1]) * self.scale) as f32)
    }

    /// Picture pixels per map pixel.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    pub fn fill_polygon(&mut self, poly: &[[f64; 2]], colour: Rgba) {
        let mut pb = PathBuilder::new();
        for (i, &p) in poly.iter().enumerate() {
            let (x, y) = self.at(p);
            if i == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        pb.close();
        if let Some(path) = pb.finish() {
            self.pixmap.fill_path(&path, &colour.paint(), FillRule::Winding, Transform::identity(), None);
        }
    }

    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], colour: Rgba, width: f32) {
        let mut pb = PathBuilder::new();
        let (p, q) = (self.at(a), self.at(b));
        pb.move_to(p.0, p.1);
        pb.line_to(q.0, q.1);
        if let Some(path) = pb.finish() {
            let stroke = Stroke { width, ..Stroke::default() };
            self.pixmap.stroke_path(&path, &colour.paint(), &stroke, Transform::identity(), None);
        }
    }

    /// A circle of `radius` picture pixels, filled or outlined.
    pub fn circle(&mut self, c: [f64; 2], radius: f32, colour: Rgba, outline: Option<f32>) {
        let (x, y) = self.at(c);
        if let Some(path) = PathBuilder::from_circle(x, y, radius) {
            match outline {
                Some(w) => {
                    let stroke = Stroke { width: w, ..Stroke::default() };
                    self.pixmap.stroke_path(&path, &colour.paint(), &stroke, Transform::identity(), None);
                }
                None => self.pixmap.fill_path(&path, &colour.paint(), FillRule::Winding, Transform::identity(), None),
            }
        }
    }

    /// A square of side `side` picture pixels centred on a grid-frame point.
    pub fn square(&mut self, c: [f64; 2], side: f32, colour: Rgba) {
        let (x, y) = self.at(c);
        if let Some(r) = Rect::from_xywh(x - side / 2.0, y - side / 2.0, side, side) {
            self.pixmap.fill_rect(r, &colour.paint(), Transform::identity(), None);
        }
    }

    fn rect_px(&mut self, x: f32, y: f32, w: f32, h: f32, colour: Rgba) {
        if let Some(r) = Rect::from_xywh(x, y, w, h) {
            self.pixmap.fill_rect(r, &colour.paint(), Transform::identity(), None);
        }
    }

    /// Text in picture pixels with the 8×8 bitmap font at `size` times its size.
    pub fn text(&mut self, x: f32, y: f32, s: &str, size: f32, colour: Rgba) {
        for (i, ch) in s.chars().enumerate() {
            let glyph = if ch.is_ascii() { font8x8::legacy::BASIC_LEGACY[ch as usize] } else { [0; 8] };
            for (gy, row) in glyph.iter().enumerate() {
                for gx in 0..8 {
                    if row & (1 << gx) != 0 {
                        let px = x + (i as f32 * 8.0 + gx as f32) * size;
                        self.rect_px(px, y + gy as f32 * size, size, size, colour);
                    }
                }
            }
        }
    }

    /// The legend's title.
    pub fn legend_title(&mut self, title: &str) {
        let x = self.map_width_px as f32 + 16.0;
        self.text(x, 14.0, title, 2.0, Rgba(0, 0, 0, 255));
        self.legend_rows = 1;
    }

    /// One legend entry: a swatch drawn by `swatch` at (x, y, size) and a caption.
    pub fn legend_entry(&mut self, caption: &str, swatch: impl FnOnce(&mut Self, f32, f32, f32)) {
        let x = self.map_width_px as f32 + 16.0;
        let y = 14.0 + self.legend_rows as f32 * 28.0 + 8.0;
        self.rect_px(x - 2.0, y - 2.0, 24.0, 24.0, Rgba(255, 255, 255, 255));
        swatch(self, x, y, 20.0);
        self.text(x + 30.0, y + 3.0, caption, 1.75, Rgba(20, 20, 20, 255));
        self.legend_rows += 1;
    }

    /// A swatch filled with one colour.
    pub fn swatch_fill(&mut self, x: f32, y: f32, size: f32, colour: Rgba) {
        self.rect_px(x, y, size, size, Rgba(120, 120, 120, 255));
        self.rect_px(x + 1.0, y + 1.0, size - 2.0, size - 2.0, colour);
    }

    /// A swatch showing a line of the given colour and width.
    pub fn swatch_line(&mut self, x: f32, y: f32, size: f32, colour: Rgba, width: f32) {
        self.rect_px(x, y + size / 2.0 - width / 2.0, size, width, colour);
    }

    /// A swatch showing a ring of the given colour.
    pub fn swatch_ring(&mut self, x: f32, y: f32, size: f32, colour: Rgba) {
        if let Some(path) = PathBuilder::from_circle(x + size / 2.0, y + size / 2.0, size / 2.0 - 2.0) {
            let stroke = Stroke { width: 3.0, ..Stroke::default() };
            self.pixmap.stroke_path(&path, &colour.paint(), &stroke, Transform::identity(), None);
        }
    }

    /// Encodes the picture as PNG bytes.
    pub fn png(&self) -> Vec<u8> {
        self.pixmap.encode_png().expect("PNG encoding of an in-memory picture")
    }
}
