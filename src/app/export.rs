//! `semmap export`: a semantic map for fleets and GIS, as a VDMA LIF layout, a nav2 route
//! graph or GeoJSON.

use super::Error;
use crate::products as p;
use crate::route::RouteGraph;
use crate::sparql::Dataset;
use serde_json::Value;
use std::path::Path;

/// What to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// VDMA LIF 1.0 layout (JSON)
    Lif,
    /// nav2 Route Server graph (GeoJSON)
    Nav2Route,
    /// Faces, walls, rooms and doors as GeoJSON features
    Geojson,
}

/// The LIF layout's project, its export timestamp (checked by [`timestamp`]) and the vehicle
/// types every node and edge is for.
#[derive(Debug, Clone)]
pub struct LifSettings {
    pub project: Option<String>,
    pub timestamp: String,
    pub vehicle_types: Vec<String>,
}

/// An export made: the document, what it holds (for the closing line), and how many drivable
/// faces the main networks of their regions do not reach and were left out.
#[derive(Debug)]
pub struct Exported {
    pub doc: Value,
    pub what: String,
    pub dropped: usize,
}

/// Exports `data` (read from `source`) in `format`.
pub fn export(data: &Dataset, source: &Path, format: Format, lif: &LifSettings) -> Result<Exported, Error> {
    if format == Format::Geojson {
        let doc = p::geojson(&data.store)?;
        let n = doc["features"].as_array().map_or(0, Vec::len);
        return Ok(Exported { doc, what: format!("{n} features"), dropped: 0 });
    }
    let graph = RouteGraph::from_store(&data.store)?;
    if graph.nodes.is_empty() {
        return Err(Error::bad(format!(
            "{}: no face has a label with a drivable functionality (`drivable`, or one declared `function NAME role drivable;`): is this the output of `semmap run`?",
            source.display()
        )));
    }
    let what = format!("{} nodes, {} edges, {} stations", graph.nodes.len(), graph.edges.len(), graph.stations.len());
    let doc = if format == Format::Lif {
        let name = map_name(data);
        let options = p::LifOptions {
            project: lif.project.clone().unwrap_or_else(|| name.clone()),
            layout_id: name,
            timestamp: lif.timestamp.clone(),
            vehicle_types: lif.vehicle_types.clone(),
        };
        p::lif(&graph, &options)
    } else {
        p::nav2_route(&graph)
    };
    Ok(Exported { doc, what, dropped: graph.dropped })
}

/// The map's name: the last segment of the base IRI its `map:` prefix names, else "map".
fn map_name(data: &Dataset) -> String {
    data.prefixes
        .iter()
        .find(|(p, _)| p == "map")
        .and_then(|(_, iri)| iri.trim_end_matches(['/', '#']).rsplit(['/', '#']).next().map(str::to_string))
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "map".into())
}

/// An ISO 8601 UTC timestamp: the one given (checked), else SOURCE_DATE_EPOCH's (for
/// reproducible files), else now.
pub fn timestamp(given: Option<&str>) -> Result<String, Error> {
    if let Some(t) = given {
        let ok = t.len() >= 20
            && t.ends_with('Z')
            && t.as_bytes().get(10) == Some(&b'T')
            && t[..10].chars().enumerate().all(|(i, c)| if i == 4 || i == 7 { c == '-' } else { c.is_ascii_digit() });
        return if ok {
            Ok(t.to_string())
        } else {
            Err(Error::bad(format!("--timestamp {t:?}: not ISO 8601 UTC, e.g. 2026-12-16T12:00:00.00Z")))
        };
    }
    let secs = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(v) => v
            .trim()
            .parse::<i64>()
            .map_err(|_| Error::bad(format!("SOURCE_DATE_EPOCH={v:?} is not a number of seconds")))?,
        Err(_) => std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() as i64),
    };
    Ok(p::iso8601_utc(secs))
}
