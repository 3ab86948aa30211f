//! What leaves the pipeline: the decomposition as JSON and pictures for people.

mod canvas;
mod decomposition_json;
mod decomposition_png;

pub use canvas::{Canvas, Rgba};
pub use decomposition_json::{decomposition_json, round6};
pub use decomposition_png::render_decomposition;
