//! The `semmap` command line: parses arguments, calls the library, maps errors to exit
//! codes (0 success, 1 internal failure, 2 bad input or usage).

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use semmap::document::DecompositionDoc;
use semmap::output::{write_atomically, OutputDir};
use semmap::products::render_decomposition;
use semmap::structure::Level;
use semmap::synth::{self, ScannerHeight};
use semmap::{app, facts, load_map, rules, LoadOptions, Params};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "semmap",
    version,
    about = "Occupancy grid maps to semantic maps (adaptive cell decomposition, Paper B/C)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate a synthetic map with ground truth (map.yaml, map.pgm, truth.png, truth.json).
    Synth(SynthArgs),
    /// Decompose a map: decomposition.json and decomposition.png.
    Decompose(DecomposeArgs),
    /// Decompose a map (or read a decomposition.json) and write its RDF facts (TriG, Turtle,
    /// N-Triples, N-Quads).
    Facts(FactsArgs),
    /// Decompose a map, emit its facts, run a rule file on them and write the semantic map.
    Run(RunArgs),
    /// Explain what was inferred about a face, edge or link of a `semmap run` output.
    Explain {
        /// The folder `semmap run` wrote.
        dir: PathBuf,
        /// `face/17`, `edge/3`, `link/5` or a full IRI.
        term: String,
    },
    /// Answer a SPARQL query over a `semmap run` folder or an RDF file, from the shell.
    Query(QueryArgs),
    /// Serve a `semmap run` folder or an RDF file as a SPARQL 1.1 Protocol endpoint.
    Serve(ServeArgs),
    /// Export a semantic map for fleets and GIS: a VDMA LIF layout, a nav2 route graph, GeoJSON.
    Export(ExportArgs),
    /// Model a landmark map of rack pillars (CSV or JSON) as lines of pillars (Paper A).
    Landmarks {
        /// CSV with the header x,y,cov_xx,cov_xy,cov_yy (metres, m²), or a JSON array of such objects.
        file: PathBuf,
        /// Folder to write models.json, models.ttl and models.svg to.
        #[arg(long)]
        out: PathBuf,
        /// Base IRI of the models (default: https://w3id.org/semmap/map/<file stem>/).
        #[arg(long)]
        base: Option<String>,
        /// Parameter file (TOML; its [landmarks] table).
        #[arg(long)]
        params: Option<PathBuf>,
    },
    /// Map pillars from bearings seen from known poses (Paper A §3: a bearing-only EKF with
    /// constrained initialisation), for `semmap landmarks`.
    Bearings {
        /// CSV with the header x,y,theta,bearing,track (metres, radians; the track groups
        /// sightings of one pillar).
        file: PathBuf,
        /// Landmark map to write (CSV: x,y,cov_xx,cov_xy,cov_yy).
        #[arg(long)]
        out: PathBuf,
        /// Parameter file (TOML; its [bearings] table).
        #[arg(long)]
        params: Option<PathBuf>,
    },
    /// Run regression suites on inferred triples (exit status 1 when a case fails).
    Test {
        /// Suite files (TOML; see tests/regression/).
        #[arg(required = true)]
        suites: Vec<PathBuf>,
        /// Rewrite the golden TriG files instead of comparing with them.
        #[arg(long)]
        bless: bool,
    },
    /// Check or compile a rule file.
    Rules {
        #[command(subcommand)]
        action: RulesAction,
    },
    /// Print every parameter with its default value, as TOML.
    Params,
    /// Generate a synthetic warehouse and decompose it, writing everything to a folder.
    Demo {
        /// Folder to write to.
        #[arg(long, default_value = "semmap-demo")]
        out: PathBuf,
    },
}

#[derive(Args)]
struct ExportArgs {
    /// What to write.
    #[arg(value_enum)]
    format: ExportFormat,
    /// A `semmap run` folder (its semantic-map.trig) or a .trig, .ttl, .nt or .nq file.
    data: PathBuf,
    /// File to write.
    #[arg(long)]
    out: PathBuf,
    /// LIF: a vehicle type every node and edge is for (repeat for more).
    #[arg(long = "vehicle-type", default_value = "forklift")]
    vehicle_types: Vec<String>,
    /// LIF: the project's name (default: the map's name).
    #[arg(long)]
    project: Option<String>,
    /// LIF: the export timestamp, ISO 8601 UTC (default: SOURCE_DATE_EPOCH if set, else now).
    #[arg(long)]
    timestamp: Option<String>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ExportFormat {
    /// VDMA LIF 1.0 layout (JSON).
    Lif,
    /// nav2 Route Server graph (GeoJSON).
    Nav2Route,
    /// Faces, walls, rooms and doors as GeoJSON features.
    Geojson,
}

#[derive(Args)]
struct QueryArgs {
    /// A `semmap run` folder (its semantic-map.trig) or a .trig, .ttl, .nt or .nq file.
    data: PathBuf,
    /// The query text (or give --file).
    #[arg(required_unless_present = "file", conflicts_with = "file")]
    query: Option<String>,
    /// Read the query from a file (for example examples/queries/junctions.rq).
    #[arg(long)]
    file: Option<PathBuf>,
    /// How to print the answer.
    #[arg(long, value_enum, default_value_t = QueryFormat::Table)]
    format: QueryFormat,
    /// Graphs that make the default graph (default: the union of all graphs).
    #[arg(long = "default-graph")]
    default_graphs: Vec<String>,
    /// Named graphs the query may see (default: all).
    #[arg(long = "named-graph")]
    named_graphs: Vec<String>,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum QueryFormat {
    /// An aligned table with the file's prefixes (Turtle for CONSTRUCT/DESCRIBE).
    Table,
    Json,
    Xml,
    Csv,
    Tsv,
    Turtle,
    Ntriples,
}

#[derive(Args)]
struct ServeArgs {
    /// A `semmap run` folder (its semantic-map.trig, picture and legend) or an RDF file.
    data: PathBuf,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:7878")]
    addr: std::net::SocketAddr,
    /// Seconds a query may run before it is cancelled (503).
    #[arg(long, default_value_t = 10.0)]
    timeout: f64,
    /// Most solutions or triples in one answer.
    #[arg(long, default_value_t = 100_000)]
    max_rows: usize,
    /// Largest request body, bytes (413 beyond).
    #[arg(long, default_value_t = 1 << 20)]
    max_body: usize,
    /// Serve /update (SPARQL UPDATE), for clients with the bearer token of --token-file.
    #[arg(long, requires = "token_file")]
    allow_update: bool,
    /// File holding the bearer token for /update (its first line).
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// No access log lines on stderr.
    #[arg(long)]
    quiet: bool,
    /// Evaluate queries on the server's threads instead of in worker processes: a little
    /// faster, but a query past --timeout then stops only where oxigraph checks its
    /// cancellation (reading the store), and may hold a core until it finishes.
    #[arg(long)]
    no_isolate: bool,
    /// Most connections open at once; reaching it closes the idle keep-alive ones (default:
    /// the descriptor limit less 64, at most 4096).
    #[arg(long)]
    max_connections: Option<usize>,
}

#[derive(Subcommand)]
enum RulesAction {
    /// Report every error of a rule file with file:line:column, the line and a caret.
    Check { file: PathBuf },
    /// Print the SPARQL updates a rule file compiles to, each with where it comes from.
    Compile { file: PathBuf },
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    input: MapArgs,
    /// The rule file (for example rules/warehouse.rules or rules/office.rules).
    #[arg(long)]
    rules: PathBuf,
    /// Folder to write the semantic map to.
    #[arg(long)]
    out: PathBuf,
    /// Base IRI of the map's terms (default: https://w3id.org/semmap/map/<file stem>/).
    #[arg(long)]
    base: Option<String>,
    /// What semantic-map.png shows: the inferred labels, or the unsupervised place categories
    /// of the sampled pixels (Paper C Fig. 6a).
    #[arg(long, value_enum, default_value_t = View::Labels)]
    view: View,
    /// A landmark map of rack pillars (as for `semmap landmarks`): its rack models' lines join
    /// the decomposition's and the models and their cell openings join the facts.
    #[arg(long)]
    landmarks: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum View {
    Labels,
    Categories,
}

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    Warehouse,
    Office,
    Polygon,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Preset {
    /// A layout drawn from the seed: cell and aisle sizes, rack kinds, pallets, uprights,
    /// scanner height, rotation, noise, exploration (the warehouse family of issue #19).
    Family,
    /// The fixed layout of 2.7 m cells and 3.2 m aisles the goldens are made of.
    Classic,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum SensorArg {
    /// A simulated 2-D lidar driving the corridors (free / occupied / unknown like SLAM).
    Lidar,
    /// Every cell known exactly.
    Ideal,
}

#[derive(Args)]
struct SynthArgs {
    kind: Kind,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
    /// Warehouse: draw the layout from the seed, or the classic layout; the options below
    /// override what is drawn.
    #[arg(long, value_enum, default_value = "family")]
    preset: Preset,
    /// Width of a hall or building, metres (classic warehouse 60, office 40).
    #[arg(long)]
    width: Option<f64>,
    /// Length of a hall or building, metres (classic warehouse 45, office 24).
    #[arg(long)]
    length: Option<f64>,
    /// Metres per pixel.
    #[arg(long, default_value_t = 0.05)]
    resolution: f64,
    /// Rotation of the (first) hall, degrees (default 0 but for a drawn warehouse).
    #[arg(long, allow_negative_numbers = true)]
    rotation: Option<f64>,
    /// Warehouse: add a second hall at this rotation (degrees).
    #[arg(long, allow_negative_numbers = true)]
    second_hall: Option<f64>,
    /// Warehouse: what the scanner sees (goods height or pallet-foot height; classic: goods).
    #[arg(long, value_enum)]
    scanner: Option<ScannerHeight>,
    /// How the map is surveyed (default lidar but for a drawn warehouse).
    #[arg(long, value_enum)]
    sensor: Option<SensorArg>,
    /// Lidar: metres between scans along the path (default 1).
    #[arg(long)]
    scan_step: Option<f64>,
    /// Lidar: range noise (standard deviation), metres (default 0.01).
    #[arg(long)]
    range_noise: Option<f64>,
    /// Warehouse: pallet cells per rack block.
    #[arg(long)]
    cells_per_block: Option<usize>,
    /// Polygon: number of sides.
    #[arg(long, default_value_t = 5)]
    sides: usize,
    /// Warehouse: also write the racks' pillars (pillars.csv) and bearings to them seen along
    /// the robot's path (observations.csv: pose, bearing with 0.5° noise, track).
    #[arg(long)]
    pillars: bool,
}

#[derive(Args)]
struct DecomposeArgs {
    #[command(flatten)]
    input: MapArgs,
    /// Folder to write decomposition.json and decomposition.png to.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct FactsArgs {
    #[command(flatten)]
    input: MapArgs,
    /// File to write: .trig, .ttl, .nt or .nq.
    #[arg(long)]
    out: PathBuf,
    /// Base IRI of the map's terms (default: https://w3id.org/semmap/map/<file stem>/).
    #[arg(long)]
    base: Option<String>,
}

/// A map and how to decompose it.
#[derive(Args)]
struct MapArgs {
    /// A map YAML (ROS map_server / nav2) or a bare image (PGM, PNG) with --resolution.
    map: PathBuf,
    /// Parameter file (TOML, any subset of `semmap params`).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Metres per pixel of a bare image.
    #[arg(long, allow_negative_numbers = true)]
    resolution: Option<f64>,
    /// Number of dominant orientations (found automatically when absent).
    #[arg(long)]
    orientations: Option<usize>,
    /// Resolution of the decomposition: coarse (for labelling) or fine (for paths).
    #[arg(long, value_enum)]
    level: Option<Level>,
}

/// An error and the exit status it deserves.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

trait BadInput<T> {
    fn bad_input(self) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> BadInput<T> for Result<T, E> {
    fn bad_input(self) -> Result<T, Failure> {
        self.map_err(|e| Failure { code: 2, error: e.into() })
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure { code: 1, error: e.into() }
    }
}

/// A refused output folder is bad input (2); one that could not be written, a failure (1).
fn output_failure(e: semmap::output::OutputError) -> Failure {
    Failure { code: if e.is_refusal() { 2 } else { 1 }, error: e.into() }
}

/// The warehouse rule file, built in so that the demo runs from any folder.
const WAREHOUSE_RULES: &str = include_str!("../rules/warehouse.rules");

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Synth(a) => synth_cmd(&a),
        Command::Decompose(a) => decompose_cmd(&a).map(|_| ()),
        Command::Facts(a) => facts_cmd(&a),
        Command::Run(a) => run_cmd(&a, None).map(|_| ()),
        Command::Rules { action } => rules_cmd(&action),
        Command::Explain { dir, term } => explain_cmd(&dir, &term),
        Command::Query(a) => query_cmd(&a),
        Command::Test { suites, bless } => test_cmd(&suites, bless),
        Command::Serve(a) => serve_cmd(&a),
        Command::Export(a) => export_cmd(&a),
        Command::Landmarks { file, out, base, params } => {
            landmarks_cmd(&file, &out, base.as_deref(), params.as_deref())
        }
        Command::Bearings { file, out, params } => bearings_cmd(&file, &out, params.as_deref()),
        Command::Params => {
            print!("{}", Params::default().to_toml());
            Ok(())
        }
        Command::Demo { out } => demo(&out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            let text = format!("{:#}", f.error);
            // rule-file diagnostics come formatted, each with its own `error:` heading
            if text.starts_with("error: ") {
                eprintln!("{text}");
            } else {
                eprintln!("semmap: error: {text}");
            }
            ExitCode::from(f.code)
        }
    }
}

/// The survey `drawn` (or the default lidar) with the command line's choices applied.
fn synth_cmd(a: &SynthArgs) -> Result<(), Failure> {
    let request = synth::Request {
        kind: match a.kind {
            Kind::Warehouse => synth::Kind::Warehouse,
            Kind::Office => synth::Kind::Office,
            Kind::Polygon => synth::Kind::Polygon,
        },
        seed: a.seed,
        preset: match a.preset {
            Preset::Family => synth::Preset::Family,
            Preset::Classic => synth::Preset::Classic,
        },
        width: a.width,
        length: a.length,
        resolution: a.resolution,
        rotation: a.rotation,
        second_hall: a.second_hall,
        scanner: a.scanner,
        sensor: a.sensor.map(|s| match s {
            SensorArg::Lidar => synth::Sensor::Lidar,
            SensorArg::Ideal => synth::Sensor::Ideal,
        }),
        scan_step: a.scan_step,
        range_noise: a.range_noise,
        cells_per_block: a.cells_per_block,
        sides: a.sides,
    };
    synthesise(&request, a.pillars, &a.out)
}

/// Draws the map of `request` and writes it to `out`, with bearings to its pillars if asked.
fn synthesise(request: &synth::Request, pillars: bool, out: &Path) -> Result<(), Failure> {
    let spinner = spinner("synthesising");
    let map = request.draw().bad_input();
    spinner.finish_and_clear();
    let map = map?;
    let observations = if pillars {
        if map.pillars.is_empty() {
            return Err(Failure { code: 2, error: anyhow::anyhow!("--pillars: only warehouses have pillars") });
        }
        synth::observe_pillars(&map, &synth::PillarSurvey::default(), request.seed)
    } else {
        Vec::new()
    };
    let dir = synth::write(&map, &observations, out).map_err(output_failure)?;
    println!(
        "wrote {} ({} x {} px at {} m/px)",
        dir.join("map.yaml").display(),
        map.grid.width(),
        map.grid.height(),
        map.grid.frame().resolution
    );
    Ok(())
}

fn spinner(msg: &str) -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    pb.set_style(ProgressStyle::with_template("{spinner} {msg} {elapsed}").expect("template"));
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb.set_message(msg.to_string());
    pb
}

/// Runs a pipeline stage by stage under a spinner that names the stage under way.
fn staged<T>(f: impl FnOnce(&mut dyn FnMut(&str)) -> T) -> T {
    let pb = spinner("loading");
    let out = f(&mut |stage| pb.set_message(stage.to_string()));
    pb.finish_and_clear();
    out
}

fn load_params(path: Option<&Path>) -> Result<Params, Failure> {
    match path {
        Some(p) => Params::from_toml_file(p).bad_input(),
        None => Ok(Params::default()),
    }
}

/// The parameters of a map command: its parameter file and the options that override it.
fn map_params(a: &MapArgs) -> Result<Params, Failure> {
    let mut params = load_params(a.params.as_deref())?;
    if let Some(n) = a.orientations {
        if n == 0 {
            return Err(Failure { code: 2, error: anyhow::anyhow!("--orientations must be at least 1") });
        }
        params.orientations.count = Some(n);
    }
    if let Some(l) = a.level {
        params.lines.level = l;
    }
    Ok(params)
}

/// Loads a map and decomposes it with `params`, with a spinner naming each stage.
fn load_and_decompose(
    a: &MapArgs,
    params: Params,
    rack_lines: &[[[f64; 2]; 2]],
) -> Result<(semmap::OccupancyGrid, Params, semmap::Structure, semmap::Decomposition, semmap::Timings), Failure> {
    let grid = load_input(a)?;
    let (structure, dec, timings) = decompose(&grid, &params, rack_lines);
    Ok((grid, params, structure, dec, timings))
}

fn load_input(a: &MapArgs) -> Result<semmap::OccupancyGrid, Failure> {
    let bare = a.resolution.map(|r| LoadOptions { resolution: r, ..LoadOptions::default() });
    let is_yaml = matches!(a.map.extension().and_then(|e| e.to_str()), Some("yaml" | "yml"));
    if !is_yaml && bare.is_none() {
        return Err(Failure {
            code: 2,
            error: anyhow::anyhow!("{}: a bare image needs --resolution (metres per pixel)", a.map.display()),
        });
    }
    load_map(&a.map, bare.as_ref()).bad_input()
}

/// The stages' times on standard error, as every long command reports them.
fn print_timings(t: &semmap::Timings) {
    let stages: Vec<String> = t.0.iter().map(|(n, s)| format!("{n} {s:.2}s")).collect();
    eprintln!("timings: {}", stages.join(", "));
}

/// Decomposes a grid with a spinner naming each stage.
fn decompose(
    grid: &semmap::OccupancyGrid,
    params: &Params,
    rack_lines: &[[[f64; 2]; 2]],
) -> (semmap::Structure, semmap::Decomposition, semmap::Timings) {
    let out = staged(|observer| semmap::decompose_map_with(grid, grid, params, rack_lines, observer));
    print_timings(&out.2);
    out
}

/// [`semmap::decompose_and_categorise`] with a spinner naming each stage.
fn decompose_and_categorise(
    grid: &semmap::OccupancyGrid,
    params: &Params,
) -> Result<(semmap::Structure, semmap::Decomposition, semmap::Categorised, semmap::Timings), Failure> {
    let out = staged(|observer| {
        semmap::decompose_and_categorise(grid, grid, params, &[], None, observer, semmap::Timings::default())
    })
    .map_err(|e| Failure { code: 1, error: e.into() })?;
    print_timings(&out.3);
    Ok(out)
}

fn decompose_cmd(a: &DecomposeArgs) -> Result<PathBuf, Failure> {
    semmap::output::check_target(&a.out).map_err(output_failure)?;
    let (grid, params, structure, dec, _) = load_and_decompose(&a.input, map_params(&a.input)?, &[])?;
    let out = OutputDir::create(&a.out).map_err(output_failure)?;
    out.write("decomposition.json", DecompositionDoc::of(&dec, &structure, &params).to_json())?;
    out.write("decomposition.png", render_decomposition(&grid, &dec, 1600.0))?;
    let dir = out.commit().map_err(output_failure)?;
    let degs: Vec<String> = structure
        .orientations
        .angles
        .iter()
        .map(|&t| format!("{:.2}", (grid.frame().orientation_to_world(t).to_degrees() * 100.0).round() / 100.0 + 0.0))
        .collect();
    println!(
        "{}: {} orientations [{}], {} lines, {} faces, {} edges ({} cogent), {} junctions -> {}",
        a.input.map.display(),
        degs.len(),
        degs.join(", "),
        dec.lines.len(),
        dec.subdivision.faces.len(),
        dec.subdivision.edges.len(),
        dec.cogent.iter().filter(|&&c| c).count(),
        dec.places.iter().filter(|p| matches!(p, semmap::Place::TJunction | semmap::Place::XJunction)).count(),
        dir.display()
    );
    Ok(dir)
}

fn facts_cmd(a: &FactsArgs) -> Result<(), Failure> {
    let Some(format) = facts::format_for(&a.out) else {
        return Err(Failure {
            code: 2,
            error: anyhow::anyhow!("{}: the extension must be .trig, .ttl, .nt or .nq", a.out.display()),
        });
    };
    let base = base_iri(a.base.as_deref(), &a.input.map)?;
    let quads = if a.input.map.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
        // a decomposition already made (or written by hand): its facts, without categories
        let doc = DecompositionDoc::read(&a.input.map).map_err(|e| anyhow::anyhow!(e)).bad_input()?;
        facts::document_facts(&doc, &base)
    } else {
        let params = map_params(&a.input)?;
        let grid = load_input(&a.input)?;
        let (structure, dec, places, _) = decompose_and_categorise(&grid, &params)?;
        facts::map_facts(&DecompositionDoc::of(&dec, &structure, &params), &places, &base)
    };
    let bytes = facts::serialize(&quads, format, &base)?;
    write_atomically(&a.out, &bytes).with_context(|| format!("writing {}", a.out.display()))?;
    println!("{}: {} triples -> {}", a.input.map.display(), quads.len(), a.out.display());
    Ok(())
}

fn base_iri(given: Option<&str>, map: &Path) -> Result<String, Failure> {
    match given {
        Some(b) => {
            let ok = oxigraph::model::NamedNode::new(b).is_ok() && (b.ends_with('/') || b.ends_with('#'));
            if !ok {
                return Err(Failure {
                    code: 2,
                    error: anyhow::anyhow!("--base {b:?}: an absolute IRI ending with '/' or '#' is needed"),
                });
            }
            Ok(b.to_string())
        }
        None => Ok(facts::default_base(map)),
    }
}

fn explain_cmd(dir: &Path, term: &str) -> Result<(), Failure> {
    let summary_path = dir.join("summary.json");
    let summary: serde_json::Value = std::fs::read(&summary_path)
        .map_err(anyhow::Error::from)
        .and_then(|b| serde_json::from_slice(&b).map_err(anyhow::Error::from))
        .map_err(|e| Failure {
            code: 2,
            error: anyhow::anyhow!("{}: not a `semmap run` output: {e}", summary_path.display()),
        })?;
    let base = summary["base"].as_str().unwrap_or_default().to_string();
    let trig = dir.join("semantic-map.trig");
    let bytes =
        std::fs::read(&trig).map_err(|e| Failure { code: 2, error: anyhow::anyhow!("{}: {e}", trig.display()) })?;
    let store = oxigraph::store::Store::new()?;
    store
        .load_from_reader(oxigraph::io::RdfParser::from_format(oxigraph::io::RdfFormat::TriG), bytes.as_slice())
        .map_err(|e| Failure { code: 2, error: anyhow::anyhow!("{}: {e}", trig.display()) })?;
    let iri = semmap::explain::resolve(term, &base);
    let text = semmap::explain::explain(&store, &iri, &base).map_err(|e| match e {
        semmap::explain::ExplainError::NotInMap(_) => Failure { code: 2, error: e.into() },
        e => Failure { code: 1, error: e.into() },
    })?;
    print!("{text}");
    Ok(())
}

fn bad_input(e: impl std::fmt::Display) -> Failure {
    Failure { code: 2, error: anyhow::anyhow!("{e}") }
}

fn load_dataset(path: &Path) -> Result<semmap::sparql::Dataset, Failure> {
    let pb = spinner("loading the dataset");
    let d = semmap::sparql::load(path).map_err(bad_input)?;
    pb.finish_and_clear();
    Ok(d)
}

fn landmarks_cmd(file: &Path, out_dir: &Path, base: Option<&str>, params: Option<&Path>) -> Result<(), Failure> {
    semmap::output::check_target(out_dir).map_err(output_failure)?;
    let base = base_iri(base, file)?;
    let params = load_params(params)?;
    let lms = semmap::landmarks::read(file).bad_input()?;
    let t = std::time::Instant::now();
    let models = semmap::landmarks::model(&lms, &params.landmarks);
    let seconds = t.elapsed().as_secs_f64();
    let out = OutputDir::create(out_dir).map_err(output_failure)?;
    out.write("models.json", serde_json::to_string_pretty(&models)? + "\n")?;
    out.write("models.svg", semmap::products::landmarks_svg(&lms, &models))?;
    // no faces, so nothing to place inside a rack
    let quads = facts::rack_model_facts(&models, &[], None, &base);
    out.write("models.ttl", facts::serialize(&quads, oxigraph::io::RdfFormat::Turtle, &base)?)?;
    let dir = out.commit().map_err(output_failure)?;
    let modelled: usize = models.iter().map(|m| m.landmarks.len()).sum();
    println!(
        "{}: {} landmarks, {} models ({} landmarks in them) in {seconds:.2}s -> {}",
        file.display(),
        lms.len(),
        models.len(),
        modelled,
        dir.display()
    );
    Ok(())
}

fn bearings_cmd(file: &Path, out: &Path, params: Option<&Path>) -> Result<(), Failure> {
    let params = load_params(params)?;
    let obs = semmap::landmarks::read_observations(file).bad_input()?;
    let lms = semmap::landmarks::map_bearings(&obs, &params.bearings);
    if lms.is_empty() {
        return Err(bad_input(format!("{}: no track spans the parallax to place a pillar", file.display())));
    }
    semmap::output::write_atomically(out, semmap::landmarks::to_csv(&lms).as_bytes())
        .with_context(|| format!("writing {}", out.display()))?;
    println!("{}: {} observations, {} pillars -> {}", file.display(), obs.len(), lms.len(), out.display());
    Ok(())
}

fn export_cmd(a: &ExportArgs) -> Result<(), Failure> {
    use semmap::products as p;
    use semmap::route::RouteGraph;
    // bad options are refused before the dataset is loaded
    let timestamp = match a.format {
        ExportFormat::Lif => export_timestamp(a.timestamp.as_deref())?,
        _ => String::new(),
    };
    let data = load_dataset(&a.data)?;
    let (doc, what) = match a.format {
        ExportFormat::Geojson => {
            let doc = p::geojson(&data.store)?;
            let n = doc["features"].as_array().map_or(0, Vec::len);
            (doc, format!("{n} features"))
        }
        format => {
            let graph = RouteGraph::from_store(&data.store)?;
            if graph.nodes.is_empty() {
                return Err(bad_input(format!(
                    "{}: no face has a label with a drivable functionality (`drivable`, or one declared `function NAME role drivable;`): is this the output of `semmap run`?",
                    a.data.display()
                )));
            }
            if graph.dropped > 0 {
                eprintln!(
                    "semmap: {} drivable faces that the main network of their region does not reach were left out",
                    graph.dropped
                );
            }
            let what =
                format!("{} nodes, {} edges, {} stations", graph.nodes.len(), graph.edges.len(), graph.stations.len());
            let doc = match format {
                ExportFormat::Lif => {
                    let name = map_name(&data);
                    let options = p::LifOptions {
                        project: a.project.clone().unwrap_or_else(|| name.clone()),
                        layout_id: name,
                        timestamp,
                        vehicle_types: a.vehicle_types.clone(),
                    };
                    p::lif(&graph, &options)
                }
                _ => p::nav2_route(&graph),
            };
            (doc, what)
        }
    };
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    write_atomically(&a.out, text.as_bytes()).with_context(|| format!("writing {}", a.out.display()))?;
    println!("{}: {what} -> {}", a.data.display(), a.out.display());
    Ok(())
}

/// The map's name: the last segment of the base IRI its `map:` prefix names, else "map".
fn map_name(data: &semmap::sparql::Dataset) -> String {
    data.prefixes
        .iter()
        .find(|(p, _)| p == "map")
        .and_then(|(_, iri)| iri.trim_end_matches(['/', '#']).rsplit(['/', '#']).next().map(str::to_string))
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| "map".into())
}

/// An ISO 8601 UTC timestamp: the one given (checked), else SOURCE_DATE_EPOCH's (for
/// reproducible files), else now.
fn export_timestamp(given: Option<&str>) -> Result<String, Failure> {
    if let Some(t) = given {
        let ok = t.len() >= 20
            && t.ends_with('Z')
            && t.as_bytes().get(10) == Some(&b'T')
            && t[..10].chars().enumerate().all(|(i, c)| if i == 4 || i == 7 { c == '-' } else { c.is_ascii_digit() });
        return if ok {
            Ok(t.to_string())
        } else {
            Err(bad_input(format!("--timestamp {t:?}: not ISO 8601 UTC, e.g. 2026-12-16T12:00:00.00Z")))
        };
    }
    let secs = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(v) => v
            .trim()
            .parse::<i64>()
            .map_err(|_| bad_input(format!("SOURCE_DATE_EPOCH={v:?} is not a number of seconds")))?,
        Err(_) => std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() as i64),
    };
    Ok(semmap::products::iso8601_utc(secs))
}

fn query_cmd(a: &QueryArgs) -> Result<(), Failure> {
    use oxigraph::sparql::results::QueryResultsFormat as R;
    use semmap::sparql::{self as sq, Form, Output};
    let text = match (&a.query, &a.file) {
        (Some(q), _) => q.clone(),
        (None, Some(f)) => {
            semmap::files::read_text(f, 16 << 20).map_err(|e| bad_input(format!("{}: {e}", f.display())))?
        }
        (None, None) => unreachable!("clap requires a query or --file"),
    };
    let data = load_dataset(&a.data)?;
    let q = sq::parse(&text, &data.prefixes).map_err(|e| match &a.file {
        Some(f) => bad_input(format!("{}: {e}", f.display())),
        None => bad_input(format!("the query: {e}")),
    })?;
    let output = match a.format {
        QueryFormat::Table => Output::Table,
        QueryFormat::Json => Output::Results(R::Json),
        QueryFormat::Xml => Output::Results(R::Xml),
        QueryFormat::Csv => Output::Results(R::Csv),
        QueryFormat::Tsv => Output::Results(R::Tsv),
        QueryFormat::Turtle => Output::Graph(oxigraph::io::RdfFormat::Turtle),
        QueryFormat::Ntriples => Output::Graph(oxigraph::io::RdfFormat::NTriples),
    };
    if matches!(
        (output, q.form),
        (Output::Results(_), Form::Graph) | (Output::Graph(_), Form::Solutions | Form::Boolean)
    ) {
        return Err(bad_input(match q.form {
            Form::Graph => "a CONSTRUCT or DESCRIBE query gives RDF: use --format turtle, ntriples or table",
            _ => "a SELECT or ASK query gives results: use --format table, json, xml, csv or tsv",
        }));
    }
    let graphs = sq::GraphSelection { default_graphs: a.default_graphs.clone(), named_graphs: a.named_graphs.clone() };
    let answer = sq::evaluate(&data.store, &q, &graphs, output, &data.prefixes, &sq::Limits::default()).map_err(
        |e| match e {
            sq::SparqlError::Syntax(_) => bad_input(e),
            e => Failure { code: 1, error: e.into() },
        },
    )?;
    use std::io::Write;
    std::io::stdout().write_all(&answer.body).context("writing the answer")?;
    Ok(())
}

fn test_cmd(suites: &[PathBuf], bless: bool) -> Result<(), Failure> {
    let (mut passed, mut failed) = (0, Vec::new());
    for suite in suites {
        println!("\nrunning {}", suite.display());
        let reports = semmap::suite::run_suite(suite, bless, &mut |r| {
            let verdict = match (r.failures.is_empty(), r.blessed) {
                (true, true) => "ok, golden written",
                (true, false) => "ok",
                (false, _) => "FAILED",
            };
            println!("case {} ... {verdict} ({:.2} s)", r.name, r.seconds);
        })
        .map_err(bad_input)?;
        for r in reports {
            if r.failures.is_empty() {
                passed += 1;
            } else {
                failed.push(r);
            }
        }
    }
    if !failed.is_empty() {
        println!("\nfailures:");
        for r in &failed {
            println!("\n---- {} ----\n{}", r.name, r.failures.join("\n"));
        }
    }
    let result = if failed.is_empty() { "ok" } else { "FAILED" };
    println!("\ntest result: {result}. {passed} passed; {} failed", failed.len());
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Failure { code: 1, error: anyhow::anyhow!("{} case(s) failed", failed.len()) })
    }
}

fn serve_cmd(a: &ServeArgs) -> Result<(), Failure> {
    use semmap::server::{AppState, ServerConfig};
    if !(a.timeout > 0.0 && a.timeout.is_finite()) {
        return Err(bad_input("--timeout must be a positive number of seconds"));
    }
    let update_token = match (&a.allow_update, &a.token_file) {
        (true, Some(f)) => {
            let text = semmap::files::read_text(f, 4096).map_err(|e| bad_input(format!("{}: {e}", f.display())))?;
            let token = text.lines().next().unwrap_or("").trim().to_string();
            if token.len() < 16 {
                return Err(bad_input(format!("{}: the token must be at least 16 characters", f.display())));
            }
            Some(token)
        }
        _ => None,
    };
    let data = load_dataset(&a.data)?;
    let config = ServerConfig {
        timeout: std::time::Duration::from_secs_f64(a.timeout),
        max_rows: a.max_rows,
        max_body: a.max_body,
        update_token,
        log: !a.quiet,
        max_connections: connection_budget(a.max_connections),
        isolate: !a.no_isolate,
        ..ServerConfig::default()
    };
    let updates = config.update_token.is_some();
    let run_dir = a.data.is_dir().then_some(a.data.as_path());
    let state = std::sync::Arc::new(AppState::new(data, run_dir, config));
    // Updates, and queries under --no-isolate, parse and evaluate on the blocking pool within
    // MAX_NESTING and MAX_OPERATORS (worker processes run on a copy of their own 64-MiB thread);
    // 64 MiB of stack holds their deepest recursion (reserved, touched only as needed). A
    // handful of threads suffices on a small machine, and a query whose time ran out no longer
    // holds one once it notices its cancellation.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_stack_size(64 << 20)
        .max_blocking_threads(16)
        .build()
        .context("starting the runtime")?;
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(a.addr)
            .await
            .map_err(|e| bad_input(format!("cannot listen on {}: {e}", a.addr)))?;
        let addr = listener.local_addr().context("the listening address")?;
        eprintln!(
            "semmap serve: {} quads from {}; listening on http://{addr}/ ({})",
            state.dataset.quads,
            state.dataset.source.display(),
            if updates { "updates allowed with the token" } else { "read-only" }
        );
        semmap::server::serve(listener, state).await.context("serving")?;
        Ok(())
    });
    // a query still running past its cancellation must not keep the process alive
    runtime.shutdown_timeout(std::time::Duration::from_secs(1));
    served
}

/// How many connections the server keeps open at most: the process's descriptor limit
/// (raised to its hard limit where that is allowed) less a margin for the store, the log and
/// the listener.
fn connection_budget(asked: Option<usize>) -> usize {
    // SAFETY: getrlimit and setrlimit only read and write the struct passed to them.
    unsafe {
        let mut l = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut l) != 0 {
            return asked.unwrap_or(256);
        }
        if l.rlim_cur < l.rlim_max {
            let raised = libc::rlimit { rlim_cur: l.rlim_max.min(65_536), rlim_max: l.rlim_max };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &raised) == 0 {
                l.rlim_cur = raised.rlim_cur;
            }
        }
        let budget = (l.rlim_cur as usize).saturating_sub(64).clamp(16, 4096);
        asked.map_or(budget, |n| n.clamp(1, budget))
    }
}

fn rules_cmd(action: &RulesAction) -> Result<(), Failure> {
    match action {
        RulesAction::Check { file } => {
            let p = rules::load(file).map_err(|d| Failure { code: 2, error: anyhow::anyhow!("{d}") })?;
            println!(
                "{}: ok — {} labels, {} rules ({} files)",
                file.display(),
                p.labels.len(),
                p.rules.len(),
                p.files.len()
            );
        }
        RulesAction::Compile { file } => {
            let p = rules::load(file).map_err(|d| Failure { code: 2, error: anyhow::anyhow!("{d}") })?;
            println!("# label table -> <{}>\n{}", p.table_graph, p.table_update);
            for (i, r) in p.rules.iter().enumerate() {
                let from = r.origin.as_ref().map_or("derived from the label table".to_string(), |s| s.location());
                println!(
                    "# rule {i}: {} ({from}) -> <{}>{}\n{}",
                    r.title,
                    r.graph,
                    if r.recursive { ", to a fixpoint" } else { "" },
                    r.sparql
                );
            }
        }
    }
    Ok(())
}

/// The files of a run made from the semantic map, ready to write.
fn run_cmd(a: &RunArgs, builtin: Option<(&str, &str)>) -> Result<PathBuf, Failure> {
    // a refused folder is said before the map is loaded (app::run checks again, for its
    // other callers)
    semmap::output::check_target(&a.out).map_err(output_failure)?;
    let program = match builtin {
        Some((name, text)) => rules::load_str(name, text),
        None => rules::load(&a.rules),
    }
    .map_err(|d| Failure { code: 2, error: anyhow::anyhow!("{d}") })?;
    let base = base_iri(a.base.as_deref(), &a.input.map)?;
    let params = map_params(&a.input)?;
    let landmarks = a.landmarks.as_deref().map(semmap::landmarks::read).transpose().bad_input()?;
    let map = load_input(&a.input)?;
    // the report shows each rule file; the demo's is built in
    let rule_files: Vec<(String, String)> = program
        .files
        .iter()
        .map(|f| {
            let text = match builtin {
                Some((name, text)) if name == f => text.to_string(),
                _ => std::fs::read_to_string(f).unwrap_or_else(|e| format!("({e})")),
            };
            (f.clone(), text)
        })
        .collect();
    let run = app::Run {
        map_name: a.input.map.display().to_string(),
        grid: &map,
        landmarks: landmarks.as_deref(),
        params: &params,
        program: &program,
        base: &base,
        view: match a.view {
            View::Labels => app::View::Labels,
            View::Categories => app::View::Categories,
        },
        rule_files,
    };
    let written = staged(|observer| app::run(&run, &a.out, observer)).map_err(|e| match e {
        app::RunError::Output(e) => output_failure(e),
        e => Failure { code: 1, error: e.into() },
    })?;
    print_timings(&written.timings);
    println!("{}", written.line);
    Ok(written.dir)
}

fn demo(out: &Path) -> Result<(), Failure> {
    let map_dir = out.join("map");
    synthesise(&synth::Request::new(synth::Kind::Warehouse, 7), false, &map_dir)?;
    let input =
        || MapArgs { map: map_dir.join("map.yaml"), params: None, resolution: None, orientations: None, level: None };
    let dir = decompose_cmd(&DecomposeArgs { input: input(), out: out.join("decomposition") })?;
    let rules_path = out.join("warehouse.rules");
    std::fs::write(&rules_path, WAREHOUSE_RULES).with_context(|| format!("writing {}", rules_path.display()))?;
    let sem = run_cmd(
        &RunArgs {
            input: input(),
            rules: rules_path.clone(),
            out: out.join("semantic"),
            base: None,
            view: View::Labels,
            landmarks: None,
        },
        Some((rules_path.to_str().unwrap_or("warehouse.rules"), WAREHOUSE_RULES)),
    )?;
    println!("demo: open {} and {}", dir.join("decomposition.png").display(), sem.join("semantic-map.png").display());
    Ok(())
}
