//! Places (Paper C II-A): simulated range scans from free pixels and the 13 geometric
//! features of Mozos et al. (2005) computed on them — the input of unsupervised place
//! categories.

mod raycast;

pub use raycast::{features, sample_origins, Features, Origin, RaycastParams, FEATURE_NAMES};
