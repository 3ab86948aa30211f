//! What leaves the pipeline: the decomposition as JSON, labels rasters and pictures.

mod canvas;
mod decomposition_json;
mod decomposition_png;
mod semantic;

pub use canvas::{Canvas, Rgba};
pub use decomposition_json::{
    rect_polygon, round6, DecompositionDoc, EdgeCarrier, EdgeDoc, FaceDoc, LineDoc, LinkDoc, RegionDoc,
};
pub use decomposition_png::render_decomposition;
pub use semantic::{
    labels_json, labels_raster, read_inferred, render_categories, render_semantic, semantic_svg, Inferred,
};
