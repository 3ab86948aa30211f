//! Every parameter of the pipeline, one serde struct per stage, gathered in [`Params`].
//!
//! `semmap params` prints the defaults as TOML; `--params FILE` reads a TOML file in which
//! any subset of fields may be given (the rest keep their defaults); unknown fields are
//! errors, so a typo never passes silently.

use crate::decomposition::DecompositionParams;
use crate::places::PlaceParams;
use crate::structure::{GradientParams, LineParams, OrientationParams, RegionParams};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// All parameters of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Pallets seen by their feet, closed into loads where the rule file allows.
    pub loads: crate::grid::LoadParams,
    pub gradient: GradientParams,
    pub orientations: OrientationParams,
    pub lines: LineParams,
    pub regions: RegionParams,
    pub decomposition: DecompositionParams,
    pub places: PlaceParams,
    /// Rooms and doors, where the rule file makes rooms.
    pub rooms: crate::places::RoomParams,
    /// `semmap landmarks` (Paper A).
    pub landmarks: crate::landmarks::LandmarkParams,
    /// `semmap bearings` (Paper A §3).
    pub bearings: crate::landmarks::BearingParams,
    /// How the cell pitch is read on the grid, where the rule file gives a pitch range.
    pub pitch: PitchParams,
    /// How the route graph places stations along a rack's fronts.
    pub route: RouteParams,
}

/// How the cell pitch along a region's racks is read on the occupancy grid ([`crate::pitch`]);
/// the pitches looked for are the rule file's (`cell_pitch_min`, `cell_pitch_max`), as they
/// describe the site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PitchParams {
    /// A pitch is reported only where the occupancy correlates this well with itself at it
    /// and at its double, on average (Pearson's r, pooled over the stretches read)...
    pub min_correlation: f64,
    /// ...and at its double at least this well.
    pub min_double_correlation: f64,
    /// A pitch that scores at least this share of the best one's, which is a multiple of it,
    /// is the one the pattern repeats at.
    pub fundamental_share: f64,
    /// Stretches of storage shorter than this many of the shortest pitch looked for are not
    /// read: they cannot show its double one and a half times.
    pub min_stretch_pitches: f64,
    /// The least length of storage (metres, summed over the stretches read) a pitch is
    /// measured on: a few walls or shelves the rules took for storage repeat their own
    /// texture, and at the maps' scale correlate more than a hall of racks does. Thirty cells
    /// 1 m deep read along lines 0.1 m apart are 250 m of 1 m cells, 750 m of 3 m ones; the
    /// warehouse family draws halls of 24 to 600 cells, and at 1 km (a hundred cells) 8 of its
    /// 80 draws of seeds 1-40 read too little, and put a station on each face of a cell the
    /// decomposition cut in two, or one on a whole rack side.
    pub min_read_m: f64,
    /// Lines are read across a region this many pixels apart: neighbouring lines through a
    /// rack see the same uprights, and half of them measure the pitch as well at half the
    /// cost.
    pub stripe_px: f64,
    /// Uprights are a place along a rack occupied in at least this share of the periods a
    /// stretch of storage reads and of its empty ones, alone in as many of those...
    pub upright_persistence: f64,
    /// ...on stretches at least this many periods long...
    pub upright_periods: usize,
    /// ...and where at least this share of what is read shows them at a whole multiple or
    /// share of the autocorrelation's period, and not at the period itself, that is the
    /// cells' pitch (see `crate::pitch`).
    pub upright_share: f64,
}

impl Default for PitchParams {
    fn default() -> Self {
        Self {
            min_correlation: 0.12,
            min_double_correlation: 0.05,
            fundamental_share: 0.75,
            min_stretch_pitches: 3.0,
            min_read_m: 250.0,
            stripe_px: 2.0,
            upright_persistence: 0.85,
            upright_periods: 3,
            upright_share: 0.01,
        }
    }
}

/// How the route graph ([`crate::route`]) places stations along a rack's fronts. They travel
/// with the map, as facts of its `sm:Map` ([`RouteParams::facts`]), so that `semmap export`
/// and `semmap serve` place the stations as the run did; a map without them gets the
/// defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RouteParams {
    /// How far into the serving face (metres) a station's interaction node lies from the
    /// edge it shares with the cell, at most; never more than half way to the face's centroid.
    pub access_depth_m: f64,
    /// Fronts end to end within this (metres) on one line are one stretch of a rack's front.
    pub front_gap_m: f64,
    /// A stretch of front this close to a whole number of pitches (a share of the pitch) is a
    /// whole one, beginning and ending at boundaries of cells.
    pub whole_pitch: f64,
    /// How far (metres, across the racks plus along them) a whole stretch's say in where the
    /// cells of another begin falls to 1/e.
    pub phase_reach_m: f64,
    /// A stretch fronting less of a cell than this (a share of the pitch) does not serve it.
    pub min_fronted: f64,
}

impl Default for RouteParams {
    fn default() -> Self {
        Self { access_depth_m: 0.5, front_gap_m: 0.1, whole_pitch: 0.05, phase_reach_m: 5.0, min_fronted: 0.2 }
    }
}

impl RouteParams {
    /// Each parameter's name and the `sm:` property of the map that carries it, in the order
    /// of [`RouteParams::values_mut`].
    const FACTS: [(&'static str, &'static str); 5] = [
        ("access_depth_m", "stationDepth"),
        ("front_gap_m", "frontGap"),
        ("whole_pitch", "wholePitchTolerance"),
        ("phase_reach_m", "phaseReach"),
        ("min_fronted", "leastFrontedShare"),
    ];

    fn values_mut(&mut self) -> [&mut f64; 5] {
        [
            &mut self.access_depth_m,
            &mut self.front_gap_m,
            &mut self.whole_pitch,
            &mut self.phase_reach_m,
            &mut self.min_fronted,
        ]
    }

    /// Each parameter's name, the `sm:` property of the map that carries it, and its value.
    pub fn facts(&self) -> [(&'static str, &'static str, f64); 5] {
        let mut copy = self.clone();
        let values = copy.values_mut();
        std::array::from_fn(|i| (Self::FACTS[i].0, Self::FACTS[i].1, *values[i]))
    }

    /// The parameters `value` gives by property ([`RouteParams::facts`]), the defaults for
    /// those it does not; the first out of its range, with what it must be, if one is.
    pub fn from_facts(value: impl Fn(&str) -> Option<f64>) -> Result<Self, OutOfRange> {
        let mut p = Self::default();
        for ((_, property), v) in Self::FACTS.iter().zip(p.values_mut()) {
            if let Some(x) = value(property) {
                *v = x;
            }
        }
        p.check().map_or(Ok(p), Err)
    }

    /// The first parameter out of its range, and what it must be. Each holds at six decimals,
    /// as the map's facts write it.
    fn check(&self) -> Option<OutOfRange> {
        let metres = |v: f64| v.is_finite() && v >= 0.0;
        [
            ("access_depth_m", metres(self.access_depth_m), "a number of metres, 0 or more"),
            ("front_gap_m", metres(self.front_gap_m), "a number of metres, 0 or more"),
            ("whole_pitch", (0.0..=0.5).contains(&self.whole_pitch), "a share of the pitch from 0 to 0.5"),
            (
                "phase_reach_m",
                metres(self.phase_reach_m) && self.phase_reach_m >= 0.01,
                "a number of metres, 0.01 or more",
            ),
            ("min_fronted", (0.01..=1.0).contains(&self.min_fronted), "a share of the pitch from 0.01 to 1"),
        ]
        .into_iter()
        .find_map(|(name, ok, want)| (!ok).then_some(OutOfRange { name, want }))
    }
}

/// A `[route]` parameter out of its range, and what it must be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`[route] {name}` must be {want}")]
pub struct OutOfRange {
    pub name: &'static str,
    pub want: &'static str,
}

/// A parameter file that does not parse, with its position.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ParamsError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}{position}: {message}")]
    Parse { path: String, position: String, message: String },
}

impl Params {
    /// The defaults as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("parameters serialise to TOML")
    }

    /// Reads a TOML parameter file over the defaults.
    pub fn from_toml_file(path: &Path) -> Result<Self, ParamsError> {
        let text = crate::files::read_text_or_stdin(path, 1 << 20)
            .map_err(|source| ParamsError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text).map_err(|(position, message)| ParamsError::Parse {
            path: path.display().to_string(),
            position,
            message,
        })
    }

    /// Parses TOML text over the defaults; the error carries ":line:column" and the message.
    ///
    /// A table given in part keeps the defaults of the fields it leaves out
    /// (`[lines.coarse] min_relative = 0.05` changes that one threshold of the coarse level):
    /// the text is first checked strictly, for positions in errors, then merged key by key
    /// over the defaults.
    pub fn from_toml_str(text: &str) -> Result<Self, (String, String)> {
        let _: Params = toml::from_str(text).map_err(|e: toml::de::Error| position(text, &e))?;
        let user: toml::Table = toml::from_str(text).map_err(|e: toml::de::Error| position(text, &e))?;
        let mut merged = toml::Table::try_from(Params::default()).expect("defaults serialise");
        merge(&mut merged, user);
        let p: Params = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| (String::new(), e.message().to_string()))?;
        // ":line:column" of a key (its first mention)
        let at = |key: &str| {
            let at = text.find(key).map(|i| crate::files::line_col(text, i));
            at.map(|(line, col)| format!(":{line}:{col}")).unwrap_or_default()
        };
        // lines read a fraction of a pixel apart, or none apart, would never end
        if !(p.pitch.stripe_px >= 1.0 && p.pitch.stripe_px.is_finite()) {
            return Err((at("stripe_px"), "`[pitch] stripe_px` must be a number of pixels, at least 1".into()));
        }
        if let Some(e) = p.route.check() {
            return Err((at(e.name), e.to_string()));
        }
        Ok(p)
    }
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// ":line:column" of a TOML error, and its message.
fn position(text: &str, e: &toml::de::Error) -> (String, String) {
    let position = e
        .span()
        .map(|s| {
            let (line, col) = crate::files::line_col(text, s.start);
            format!(":{line}:{col}")
        })
        .unwrap_or_default();
    (position, e.message().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let p = Params::default();
        assert_eq!(Params::from_toml_str(&p.to_toml()).unwrap(), p);
    }

    #[test]
    fn partial_file_and_typo() {
        let p = Params::from_toml_str("[orientations]\ncount = 2\n").unwrap();
        assert_eq!(p.orientations.count, Some(2));
        // a table given in part keeps the other defaults of that table
        let p = Params::from_toml_str("[lines.coarse]\nmin_relative = 0.5\n").unwrap();
        assert_eq!(p.lines.coarse.min_relative, 0.5);
        assert_eq!(p.lines.coarse.min_importance_m, Params::default().lines.coarse.min_importance_m);
        let (pos, msg) = Params::from_toml_str("[lines]\nlevl = \"fine\"\n").unwrap_err();
        assert_eq!(pos, ":2:1");
        assert!(msg.contains("levl"), "{msg}");
        let (pos, msg) = Params::from_toml_str("[pitch]\nstripe_px = 0\n").unwrap_err();
        assert_eq!(pos, ":2:1");
        assert!(msg.contains("stripe_px"), "{msg}");
        let (pos, msg) = Params::from_toml_str("[route]\naccess_depth_m = 0.4\nmin_fronted = 0\n").unwrap_err();
        assert_eq!(
            (pos.as_str(), msg.as_str()),
            (":3:1", "`[route] min_fronted` must be a share of the pitch from 0.01 to 1")
        );
        let p = Params::from_toml_str("[route]\nwhole_pitch = 0.1\n").unwrap();
        assert_eq!(p.route, RouteParams { whole_pitch: 0.1, ..RouteParams::default() });
        let facts: std::collections::BTreeMap<&str, f64> = p.route.facts().iter().map(|&(_, sm, v)| (sm, v)).collect();
        assert_eq!(RouteParams::from_facts(|property| facts.get(property).copied()), Ok(p.route));
        let err = RouteParams::from_facts(|property| (property == "phaseReach").then_some(0.0)).unwrap_err();
        assert_eq!(err.name, "phase_reach_m");
    }
}
