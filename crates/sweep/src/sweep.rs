//! Sweeps and Monte Carlo (model §12): a base scenario, axes whose product
//! is a grid, random variables, replications; one [`Row`] per run.
//!
//! # The sweep file
//!
//! ```toml
//! name = "k1-noise"                 # optional
//! description = "…"                 # optional
//! seed = 42                         # the sweep's seed (default 0)
//! base = "../scenarios/paper-straight.toml"   # relative to this file,
//!                                   # or an inline table: [base] …
//! replications = 200                # runs per grid point (default 1)
//! streams = []                      # streams to keep (default none):
//!                                   # vehicle, track, speed, plant,
//!                                   # sensors, estimator, controller
//!
//! [set]                             # changes applied to the base for
//! "sensors.speed_noise_m_s" = 0.01  # every run (dotted keys)
//!
//! [axes]                            # dotted key -> list of values
//! "controller.stsmc.k1_sqrt_m_per_s" = [50.0, 100.0, 200.0]
//! "track.surface[1].preset" = ["wet", "ice"]
//!
//! [cases]                           # named axes: each case sets several
//! law = [                           # keys together; the column `law`
//!   { name = "stsmc-implicit", set = { "controller.kind" = "stsmc", "controller.discretisation" = "implicit" } },
//!   { name = "rule-based", set = { "controller.kind" = "rule-based" } },
//! ]                                 # holds the case's name
//! # (or, TOML 1.0's array-of-tables form, which Python's tomllib reads:
//! #  [[cases.track]]  name = "paper"
//! #  [[cases.track.set."track.surface"]]  start_s = 0.0  preset = "dry" …)
//!
//! [random."sensors.wheel_speed_noise_rad_s"]
//! distribution = "uniform"          # uniform {low, high}, normal {mean,
//! low = 0.0                         # std}, log-uniform {low, high},
//! high = 0.05                       # choice {values}
//! ```
//!
//! Keys may be written quoted (`"controller.kind"`) or bare
//! (`controller.kind`, which TOML reads as nested tables: the same key);
//! keys with array indices must be quoted. A table value in `[set]` or a
//! case's `set` sets each key in it (merged into the scenario's table); an
//! array value (`"track.surface" = [{…}, {…}]`) replaces the array whole.
//! An axis value that is a table or an array is set whole and its column
//! holds it as inline TOML text. Every error names the file, the line and
//! column, the key, and the range or the values allowed.
//!
//! # Order, seeds and draws
//!
//! - The grid dimensions (the axes and the named axes together) are
//!   ordered by their column name (byte order of the UTF-8 key), whatever
//!   the file's order, so a sweep read from TOML and one built from a
//!   Python dict number their runs alike. The last dimension varies
//!   fastest; within one, values keep the order of their list.
//! - `index = replication · grid_size + grid_point`: replication 0 of every
//!   grid point comes first, so the first `grid_size` rows are a whole
//!   grid, and raising `replications` keeps every existing row's index
//!   (`--resume` then runs only the new ones).
//! - Replication r of every grid point shares its scenario seed and its
//!   random draws (common random numbers: differences between grid points
//!   are not sampling noise). The seed is a function of (sweep seed, r),
//!   below 2⁶³; each random variable draws from its own stream, a
//!   function of (sweep seed, r, its key): a row's values depend on its
//!   index alone, never on which other rows ran or in which thread.
//! - Without `replications` in the file the runs keep the base scenario's
//!   own seed (an axis may then set `seed`); with it, the seeds are
//!   derived and `seed` may not be swept.
//!
//! # Validation
//!
//! Reading a sweep validates it whole before anything runs: the file, the
//! base, `[set]`, the distributions, and every grid point's scenario (each
//! axis value in every combination). A bad axis value is an error of the
//! sweep naming the file, the line of the value and the key. A random draw
//! that makes a scenario invalid (a normal draw below a bound) is not: its
//! variant becomes a failed row, as does a run that panics.
//!
//! # API
//!
//! ```text
//! Sweep::from_file(path) / from_toml(text, file, base_dir) / from_document(table, file, base_dir)
//!     -> Result<Sweep, SweepError>
//! sweep.len() -> u64                      runs (grid_len() · replications())
//! sweep.columns() -> &[Column]            the table's columns, typed, in order
//! sweep.variant(index) -> Result<Variant, SweepError>
//!     Variant { index, replication, values, seed, scenario: Result<Scenario, String> }
//! variant.run() -> Row                    (run_with(&mut recorder) to keep streams)
//!     Row { index, replication, values, seed, error, stop_reason, final_time_s, metrics }
//! row.cells(sweep.columns()) -> Vec<Option<Cell>>     Cell = Int | Float | Bool | Text
//! sweep.run(index) -> Result<Row, SweepError>          variant(index)?.run()
//! ```
//!
//! Columns, in order: `index`, `replication` (int), the parameters (one
//! per axis, named axis and random variable, in grid order then key
//! order; typed by their values: int, float, bool or text), `seed` (int),
//! `status` (text: `ok` or the error), `stop_reason` (text:
//! `standstill`, `time-limit`), `final_time_s` (float), then every scalar
//! metric of [`antislip_sim::Metrics`] in its field order (floats; counts as
//! ints) and each axle's as `axle1.adhesion_utilisation`, … up to the
//! largest axle count of the grid. The per-segment lists `convergence`
//! and `fit_error` are left out.
//!
//! ```
//! use antislip_sweep::{Cell, Sweep};
//!
//! let sweep = Sweep::from_toml(
//!     r#"
//!     base = "scenarios/paper-straight.toml"
//!     replications = 2
//!     [set]
//!     "simulation.duration_s" = 0.05
//!     [axes]
//!     "controller.kind" = ["stsmc", "smc"]
//!     "#,
//!     "doc.toml",
//!     std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")),
//! )?;
//! assert_eq!(sweep.len(), 4);
//! let v = sweep.variant(3)?;
//! assert_eq!((v.replication, v.values[0].1.clone()), (1, Cell::Text("smc".into())));
//! let row = v.run();
//! assert!(row.is_ok());
//! assert_eq!(row.metrics, sweep.run(3)?.metrics);
//! # Ok::<(), antislip_sweep::SweepError>(())
//! ```

mod draw;
mod row;

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

pub use draw::Distribution;
pub use row::{Cell, Column, ColumnRole, ColumnType, Row, RunColumn, stop_reason_name};

pub use antislip_sim::{AxleStream, Stream};
use antislip_sim::{
    ControllerSample, EstimatorSample, NullRecorder, PlantSample, Recorder, SensorSample,
    SpeedSample, TrackSample, VehicleSample,
};
use antislip_sim::{KeyPath, Locator, Override, line_column};
use antislip_sim::{Scenario, ScenarioError};

/// The most runs a sweep may have (grid points × replications), and a
/// test programme (all its tests together): one limit for files and the
/// command line alike (`replications`, `seeds`, `--seeds`). Beyond it the
/// sweep is refused before anything runs: split it into several.
pub const MAX_RUNS: u64 = 1_000_000;

/// A sweep file that cannot be used: where, which key, and what to change.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepError {
    /// The sweep file (or `<string>`, `<dict>`).
    pub file: String,
    /// 1-based line and column in it, when the problem has a place there.
    pub location: Option<(usize, usize)>,
    /// The key, as TOML writes it (`axes."controller.kind"[1]`); empty for
    /// the file as a whole.
    pub key: String,
    /// What is wrong and what to change (the range or the values allowed).
    pub message: String,
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some((line, column)) = self.location {
            write!(f, ":{line}:{column}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SweepError {}

/// A recorder that passes on only the chosen streams to `inner` (and
/// `start` always).
#[derive(Debug)]
pub struct StreamFilter<'a, R: Recorder> {
    inner: &'a mut R,
    keep: [bool; Stream::COUNT],
}

impl<'a, R: Recorder> StreamFilter<'a, R> {
    /// Keeps `streams`, drops the rest.
    pub fn new(inner: &'a mut R, streams: &[Stream]) -> Self {
        let mut keep = [false; Stream::COUNT];
        for s in streams {
            keep[s.index()] = true;
        }
        Self { inner, keep }
    }

    fn keeps(&self, s: Stream) -> bool {
        self.keep[s.index()]
    }
}

impl<R: Recorder> Recorder for StreamFilter<'_, R> {
    fn start(&mut self, axles: usize) {
        self.inner.start(axles);
    }
    fn vehicle(&mut self, t: f64, s: &VehicleSample) {
        if self.keeps(Stream::Vehicle) {
            self.inner.vehicle(t, s);
        }
    }
    fn speed(&mut self, t: f64, s: &SpeedSample) {
        if self.keeps(Stream::Speed) {
            self.inner.speed(t, s);
        }
    }
    fn plant(&mut self, t: f64, axle: usize, s: &PlantSample) {
        if self.keeps(Stream::Axle(AxleStream::Plant)) {
            self.inner.plant(t, axle, s);
        }
    }
    fn sensors(&mut self, t: f64, axle: usize, s: &SensorSample) {
        if self.keeps(Stream::Axle(AxleStream::Sensors)) {
            self.inner.sensors(t, axle, s);
        }
    }
    fn estimator(&mut self, t: f64, axle: usize, s: &EstimatorSample) {
        if self.keeps(Stream::Axle(AxleStream::Estimator)) {
            self.inner.estimator(t, axle, s);
        }
    }
    fn controller(&mut self, t: f64, axle: usize, s: &ControllerSample) {
        if self.keeps(Stream::Axle(AxleStream::Controller)) {
            self.inner.controller(t, axle, s);
        }
    }
    fn track(&mut self, t: f64, s: &TrackSample) {
        if self.keeps(Stream::Track) {
            self.inner.track(t, s);
        }
    }
}

/// One value of a grid dimension: its cell in the table and the changes
/// it makes.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// The value the column holds (a named axis: the case's name).
    pub value: Cell,
    /// The changes it makes to the scenario.
    pub overrides: Vec<Override>,
}

/// A grid dimension: an axis (one key, a list of values) or a named axis
/// (cases that set several keys).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The column name: the dotted key, or the named axis's name.
    pub name: String,
    /// Whether it is a named axis (`[cases]`).
    pub named: bool,
    /// Its values, in the file's order.
    pub levels: Vec<Level>,
    /// The column's type.
    pub kind: ColumnType,
}

/// A random variable: a key and its distribution.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomVariable {
    /// The dotted key (the column name).
    pub key: KeyPath,
    /// Its distribution.
    pub distribution: Distribution,
    /// The column's type (float, or the choice values' type).
    pub kind: ColumnType,
    label: String,
    /// Where the document holds it.
    path: KeyPath,
}

/// A validated sweep: see the module documentation.
#[derive(Debug, Clone)]
pub struct Sweep {
    file: String,
    name: String,
    description: String,
    seed: u64,
    base: Scenario,
    axes: Vec<Axis>,
    random: Vec<RandomVariable>,
    replications: u64,
    derive_seeds: bool,
    streams: Vec<Stream>,
    columns: Vec<Column>,
    grid_len: u64,
    axles: usize,
}

/// One run of a sweep, before it runs.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Its index (0-based).
    pub index: u64,
    /// Its replication: index / grid size.
    pub replication: u64,
    /// The values the sweep sets, one per parameter column, in column order.
    pub values: Vec<(String, Cell)>,
    /// The scenario seed.
    pub seed: u64,
    /// The scenario to run, or why these values make none (the variant is
    /// then a failed row).
    pub scenario: Result<Scenario, String>,
}

impl Variant {
    /// Runs it without keeping any stream.
    pub fn run(&self) -> Row {
        self.run_with(&mut NullRecorder)
    }

    /// Runs it, giving every sample to `recorder` (wrap it in a
    /// [`StreamFilter`] to keep the sweep's streams only). A scenario error
    /// or a panic of the run gives a failed row.
    pub fn run_with<R: Recorder>(&self, recorder: &mut R) -> Row {
        let mut row = Row {
            index: self.index,
            replication: self.replication,
            values: self.values.clone(),
            seed: self.seed,
            error: None,
            stop_reason: None,
            final_time_s: None,
            metrics: Vec::new(),
        };
        let scenario = match &self.scenario {
            Ok(s) => s,
            Err(e) => {
                row.error = Some(e.clone());
                return row;
            }
        };
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            antislip_sim::run(scenario, recorder)
        }));
        match result {
            Ok(result) => {
                row.stop_reason = Some(result.stop_reason);
                row.final_time_s = Some(result.final_time_s);
                row.metrics = row::metric_cells(&result.metrics);
            }
            Err(panic) => {
                let message = panic
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                row.error = Some(format!("the run panicked: {message}"));
            }
        }
        row
    }
}

impl Sweep {
    /// Reads and validates the sweep file at `path` (its `base` path is
    /// relative to the file's directory).
    ///
    /// # Errors
    /// [`SweepError`] naming the file, the place, the key and what to change.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, SweepError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = read_text(path, &file, "sweep file")?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_toml(&text, &file, dir)
    }

    /// [`Sweep::from_file`], calling `progress(done, points)` while the
    /// grid's scenarios are validated (at most every
    /// [`VALIDATION_PROGRESS_STEP`] points, and once at the end): validating
    /// takes ≈ 0.15 ms per grid point in a release build, over two minutes
    /// for a million.
    ///
    /// # Errors
    /// As [`Sweep::from_file`].
    pub fn from_file_with_progress(
        path: impl AsRef<Path>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Self, SweepError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = read_text(path, &file, "sweep file")?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_toml_with_progress(&text, &file, dir, progress)
    }

    /// Parses and validates sweep text; `file` names it in errors, `base_dir`
    /// is where a `base` path is relative to.
    ///
    /// # Errors
    /// [`SweepError`] naming the file, the place, the key and what to change.
    pub fn from_toml(text: &str, file: &str, base_dir: &Path) -> Result<Self, SweepError> {
        Self::from_toml_with_progress(text, file, base_dir, &mut |_, _| {})
    }

    /// [`Sweep::from_toml`] with the validation's progress, as
    /// [`Sweep::from_file_with_progress`] reports it.
    ///
    /// # Errors
    /// As [`Sweep::from_toml`].
    pub fn from_toml_with_progress(
        text: &str,
        file: &str,
        base_dir: &Path,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Self, SweepError> {
        let locator = Locator::new(text);
        let ctx = Ctx {
            file,
            text: Some(&locator),
            relocate: None,
        };
        let doc = toml::from_str::<toml::Table>(text).map_err(|e| syntax_error(text, file, &e))?;
        parse_reporting(&doc, &ctx, base_dir, progress)
    }

    /// Validates a document shaped as a sweep file (a Python dict); `file`
    /// names it in errors (which then name the key, not a line).
    ///
    /// # Errors
    /// [`SweepError`] naming the key and what to change.
    pub fn from_document(
        document: toml::Table,
        file: &str,
        base_dir: &Path,
    ) -> Result<Self, SweepError> {
        Self::from_document_with_progress(document, file, base_dir, &mut |_, _| {})
    }

    /// [`Sweep::from_document`] with the validation's progress, as
    /// [`Sweep::from_file_with_progress`] reports it.
    ///
    /// # Errors
    /// As [`Sweep::from_document`].
    pub fn from_document_with_progress(
        document: toml::Table,
        file: &str,
        base_dir: &Path,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Self, SweepError> {
        parse_reporting(
            &document,
            &Ctx {
                file,
                text: None,
                relocate: None,
            },
            base_dir,
            progress,
        )
    }

    /// The sweep file (or `<string>`, `<dict>`).
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Its name (empty when the file gives none).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What it studies.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The sweep's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The base scenario, `[set]` applied.
    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The grid dimensions, in grid order (the last varies fastest).
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The random variables, in key order.
    pub fn random(&self) -> &[RandomVariable] {
        &self.random
    }

    /// Runs per grid point.
    pub fn replications(&self) -> u64 {
        self.replications
    }

    /// Whether the scenario seeds are derived from (seed, replication)
    /// (the file gives `replications`) rather than kept.
    pub fn derives_seeds(&self) -> bool {
        self.derive_seeds
    }

    /// Grid points: the product of the axes' lengths (1 without axes).
    pub fn grid_len(&self) -> u64 {
        self.grid_len
    }

    /// Runs: grid points × replications.
    pub fn len(&self) -> u64 {
        self.grid_len.saturating_mul(self.replications)
    }

    /// Whether the sweep has no run (never: a sweep has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The streams to keep for each run.
    pub fn streams(&self) -> &[Stream] {
        &self.streams
    }

    /// The largest axle count of the grid's scenarios (the `axle{i}.…`
    /// columns go up to it).
    pub fn axles(&self) -> usize {
        self.axles
    }

    /// The table's columns, typed, in order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The variant at `index`: its values, seed and scenario.
    ///
    /// # Errors
    /// When `index` is out of range (0..len).
    pub fn variant(&self, index: u64) -> Result<Variant, SweepError> {
        if index >= self.len() {
            return Err(SweepError {
                file: self.file.clone(),
                location: None,
                key: "index".into(),
                message: format!(
                    "{index} is out of range: the sweep has {} runs (0..{})",
                    self.len(),
                    self.len()
                ),
            });
        }
        let replication = index / self.grid_len;
        let point = index % self.grid_len;
        let mut values = Vec::new();
        let mut overrides = Vec::new();
        for (axis, level) in self.axes.iter().zip(self.levels(point)) {
            let level = &axis.levels[level];
            values.push((axis.name.clone(), column_cell(&level.value, axis.kind)));
            overrides.extend(level.overrides.iter().cloned());
        }
        for var in &self.random {
            let key = var.key.to_string();
            let mut rng = draw::stream(self.seed, replication, &key);
            let cell = column_cell(&var.distribution.draw(&mut rng), var.kind);
            overrides.push(Override {
                key: var.key.clone(),
                value: Some(cell.to_toml()),
                label: format!("{} = {cell}", var.label),
            });
            values.push((key, cell));
        }
        let mut seed = self.base.seed();
        if self.derive_seeds {
            seed = draw::replication_seed(self.seed, replication);
            overrides.push(Override {
                key: seed_key(),
                value: Some(toml::Value::Integer(row::to_i64(seed))),
                label: format!("replication {replication}: seed = {seed}"),
            });
        }
        let scenario = self
            .base
            .with_overrides(&overrides)
            .map_err(|e| e.to_string())
            .and_then(|s| {
                let n = s.vehicle().axles();
                if n > self.axles {
                    Err(format!(
                        "these values give {n} axles, but the sweep's columns have {} (the largest axle count of its grid): sweep the axle count on an axis",
                        self.axles
                    ))
                } else {
                    Ok(s)
                }
            });
        if let Ok(s) = &scenario {
            seed = s.seed();
        }
        Ok(Variant {
            index,
            replication,
            values,
            seed,
            scenario,
        })
    }

    /// Runs the variant at `index` (no streams kept).
    ///
    /// # Errors
    /// When `index` is out of range.
    pub fn run(&self, index: u64) -> Result<Row, SweepError> {
        Ok(self.variant(index)?.run())
    }

    /// The level of each axis at grid point `point`.
    fn levels(&self, mut point: u64) -> Vec<usize> {
        let mut levels = vec![0; self.axes.len()];
        for (i, axis) in self.axes.iter().enumerate().rev() {
            let n = axis.levels.len() as u64;
            levels[i] = (point % n) as usize;
            point /= n;
        }
        levels
    }
}

/// The key path `seed`.
fn seed_key() -> KeyPath {
    "seed"
        .parse()
        .unwrap_or_else(|e| unreachable!("`seed` is a key path: {e}"))
}

/// A cell in its column's type (an integer in a float column is a float).
fn column_cell(cell: &Cell, kind: ColumnType) -> Cell {
    match (cell, kind) {
        (Cell::Int(i), ColumnType::Float) => Cell::Float(*i as f64),
        _ => cell.clone(),
    }
}

// ------------------------------------------------------------------ parsing

/// A path of one key: `key("axes")` is `axes`.
pub(crate) fn key(k: &str) -> KeyPath {
    KeyPath::root().key(k)
}

/// Maps a path of a sweep document to the path of the text that holds it.
pub(crate) type Relocate<'a> = &'a dyn Fn(&KeyPath) -> KeyPath;

/// Where the sweep's errors point.
pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
    /// The text's keys (none for a document that has no text: a dict).
    pub(crate) text: Option<&'a Locator<'a>>,
    /// Maps a path of the sweep document to the path in `text` that holds
    /// it (a test programme builds each test's sweep document from its own
    /// file: `crate::suite`); `None`: the document is the text.
    pub(crate) relocate: Option<Relocate<'a>>,
}

impl<'a> Ctx<'a> {
    /// The path in the text that holds `path` of the document.
    pub(crate) fn place(&self, path: &KeyPath) -> KeyPath {
        match self.relocate {
            Some(f) => f(path),
            None => path.clone(),
        }
    }

    pub(crate) fn locate(&self, path: &KeyPath) -> Option<(usize, usize)> {
        self.text?.locate(&self.place(path))
    }

    pub(crate) fn err(&self, path: &KeyPath, message: impl Into<String>) -> SweepError {
        SweepError {
            file: self.file.to_owned(),
            location: self.locate(path),
            key: self.place(path).to_string(),
            message: message.into(),
        }
    }

    /// An override's label: where it stands and what it sets.
    fn label(&self, path: &KeyPath, value: &toml::Value) -> String {
        let place = match self.locate(path) {
            Some((l, c)) => format!("{}:{l}:{c}", self.file),
            None => self.file.to_owned(),
        };
        format!("{place}: {} = {}", self.place(path), inline(value))
    }
}

/// A value as inline TOML (`"ice"`, `1.5`, `{ c1 = 1.0 }`).
pub(crate) fn inline(value: &toml::Value) -> String {
    let mut t = toml::Table::new();
    t.insert("v".into(), value.clone());
    toml::to_string(&t)
        .ok()
        .and_then(|s| s.strip_prefix("v = ").map(|v| v.trim_end().to_owned()))
        .unwrap_or_else(|| value.to_string())
}

const TOP_LEVEL: &[&str] = &[
    "name",
    "description",
    "seed",
    "base",
    "replications",
    "streams",
    "set",
    "axes",
    "cases",
    "random",
];

/// What an override came from, to turn a scenario error back into a place
/// in the sweep file.
struct Origin {
    label: String,
    path: KeyPath,
}

pub(crate) fn parse(
    doc: &toml::Table,
    ctx: &Ctx<'_>,
    base_dir: &Path,
) -> Result<Sweep, SweepError> {
    parse_reporting(doc, ctx, base_dir, &mut |_, _| {})
}

/// A TOML syntax error of `text` as a [`SweepError`] at its line and
/// column. An integer beyond 64 bits (which the TOML reader reports as
/// "invalid type: integer … as i128") says so, naming the key of its line.
pub(crate) fn syntax_error(text: &str, file: &str, e: &toml::de::Error) -> SweepError {
    let location = e.span().map(|s| line_column(text, s.start));
    let message = e.message().trim().replace('\n', " ");
    let too_big = message
        .strip_prefix("invalid type: integer `")
        .and_then(|rest| rest.split_once("` as i128"))
        .map(|(n, _)| n.to_owned());
    let Some(n) = too_big else {
        return SweepError {
            file: file.to_owned(),
            location,
            key: String::new(),
            message,
        };
    };
    // The key of the line it is on (`seed = 99999999999999999999`).
    let key = location
        .and_then(|(line, _)| text.lines().nth(line - 1))
        .and_then(|l| l.split_once('='))
        .map(|(k, _)| k.trim().to_owned())
        .unwrap_or_default();
    SweepError {
        file: file.to_owned(),
        location,
        key,
        message: format!(
            "{n} is out of range: TOML integers are 64-bit ({} to {})",
            i64::MIN,
            i64::MAX
        ),
    }
}

/// The text of the `what` (a sweep file, a programme file) at `path`; a
/// file that is not UTF-8 is an error at the line and column of its first
/// invalid byte.
pub(crate) fn read_text(path: &Path, file: &str, what: &str) -> Result<String, SweepError> {
    let error = |location, message| SweepError {
        file: file.to_owned(),
        location,
        key: String::new(),
        message,
    };
    let bytes =
        std::fs::read(path).map_err(|e| error(None, format!("cannot read the {what}: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        // The bytes before it are valid UTF-8.
        let before = std::str::from_utf8(&e.as_bytes()[..at]).unwrap_or_default();
        error(
            Some(line_column(before, before.len())),
            format!(
                "not a text file: invalid UTF-8 at byte {at} (byte 0x{:02x}): a {what} is a UTF-8 TOML file",
                e.as_bytes()[at]
            ),
        )
    })
}

/// The grid points validated between two calls of a validation's progress
/// callback ([`Sweep::from_file_with_progress`]).
pub const VALIDATION_PROGRESS_STEP: u64 = 1024;

/// [`parse`], calling `progress(done, points)` as the grid's points are
/// validated.
pub(crate) fn parse_reporting(
    doc: &toml::Table,
    ctx: &Ctx<'_>,
    base_dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Sweep, SweepError> {
    for k in doc.keys() {
        if !TOP_LEVEL.contains(&k.as_str()) {
            return Err(ctx.err(
                &key(k),
                format!("unknown key: a sweep has {}", TOP_LEVEL.join(", ")),
            ));
        }
    }
    let text_of = |name: &str| -> Result<String, SweepError> {
        match doc.get(name) {
            None => Ok(String::new()),
            Some(toml::Value::String(s)) => Ok(s.clone()),
            Some(v) => Err(ctx.err(
                &key(name),
                format!("must be a string, not {}", v.type_str()),
            )),
        }
    };
    let name = text_of("name")?;
    let description = text_of("description")?;
    let count = |name: &str, min: i64| -> Result<Option<u64>, SweepError> {
        match doc.get(name) {
            None => Ok(None),
            Some(toml::Value::Integer(i)) if *i >= min => Ok(Some(*i as u64)),
            Some(v) => Err(ctx.err(
                &key(name),
                format!(
                    "{} is out of range: it must be an integer >= {min}",
                    inline(v)
                ),
            )),
        }
    };
    let seed = count("seed", 0)?.unwrap_or(0);
    let replications = count("replications", 1)?;
    if let Some(r) = replications.filter(|&r| r > MAX_RUNS) {
        return Err(ctx.err(
            &key("replications"),
            format!(
                "{r} is out of range: a sweep has at most {MAX_RUNS} runs (1 <= replications <= {MAX_RUNS}); split it into several sweeps"
            ),
        ));
    }
    let streams = parse_streams(doc, ctx)?;

    let mut origins: Vec<Origin> = Vec::new();
    let base = parse_base(doc, ctx, base_dir)?;
    let set = match doc.get("set") {
        None => Vec::new(),
        Some(toml::Value::Table(t)) => {
            let mut leaves = Vec::new();
            flatten(t, "", &key("set"), &|_| false, &mut leaves);
            leaves
                .into_iter()
                .map(|(k, path, value)| make_override(ctx, &k, &path, value, &mut origins))
                .collect::<Result<Vec<_>, _>>()?
        }
        Some(v) => return Err(not_a_table(ctx, "set", v)),
    };
    let base = base
        .with_overrides(&set)
        .map_err(|e| scenario_error(ctx, &e, &origins, "[set]"))?;

    let mut axes = parse_axes(doc, ctx, &mut origins)?;
    axes.extend(parse_cases(doc, ctx, &mut origins)?);
    axes.sort_by(|a, b| a.name.cmp(&b.name));
    let random = parse_random(doc, ctx)?;

    check_columns(&axes, &random, ctx, replications.is_some())?;

    let mut grid_len: u64 = 1;
    for axis in &axes {
        grid_len = grid_len
            .checked_mul(axis.levels.len() as u64)
            .ok_or_else(|| ctx.err(&key("axes"), "the grid has more than 2^64 points"))?;
    }
    let runs = grid_len.saturating_mul(replications.unwrap_or(1));
    if runs > MAX_RUNS {
        let place = if replications.is_some_and(|r| r > 1) {
            key("replications")
        } else {
            key("axes")
        };
        return Err(ctx.err(
            &place,
            format!(
                "the sweep has {grid_len} grid point(s) × {} replication(s) = {runs} runs, more than the limit of {MAX_RUNS}: split it into several sweeps",
                replications.unwrap_or(1)
            ),
        ));
    }
    let mut sweep = Sweep {
        file: ctx.file.to_owned(),
        name,
        description,
        seed,
        axles: base.vehicle().axles(),
        base,
        axes,
        random,
        replications: replications.unwrap_or(1),
        derive_seeds: replications.is_some(),
        streams,
        columns: Vec::new(),
        grid_len,
    };
    // Every value alone (so the first bad one is the one named), then
    // every grid point's scenario, before anything runs.
    for axis in &sweep.axes {
        for level in &axis.levels {
            sweep.base.with_overrides(&level.overrides).map_err(|e| {
                scenario_error(
                    ctx,
                    &e,
                    &origins,
                    &format!("{} = {}", axis.name, level.value),
                )
            })?;
        }
    }
    for point in 0..grid_len {
        let levels = sweep.levels(point);
        let overrides: Vec<Override> = sweep
            .axes
            .iter()
            .zip(&levels)
            .flat_map(|(axis, &l)| axis.levels[l].overrides.iter().cloned())
            .collect();
        let scenario = sweep.base.with_overrides(&overrides).map_err(|e| {
            let values: Vec<String> = sweep
                .axes
                .iter()
                .zip(&levels)
                .map(|(a, &l)| format!("{} = {}", a.name, a.levels[l].value))
                .collect();
            scenario_error(
                ctx,
                &e,
                &origins,
                &format!("grid point {point} ({})", values.join(", ")),
            )
        })?;
        sweep.axles = sweep.axles.max(scenario.vehicle().axles());
        if (point + 1) % VALIDATION_PROGRESS_STEP == 0 {
            progress(point + 1, grid_len);
        }
    }
    progress(grid_len, grid_len);
    check_random_keys(&sweep, ctx, &mut origins)?;
    sweep.columns = columns(&sweep);
    Ok(sweep)
}

/// Every random variable's key is one the scenario has and takes its
/// values, checked at the first grid point before anything runs (a
/// misspelt key is an error of the sweep, not a table of failed rows):
/// each value of a choice must be valid there (as an axis value must);
/// a continuous distribution must have one valid value among its centre
/// and its ends (low, high; mean ± std): draws outside the key's range
/// stay failed rows, a key no value fits is refused.
fn check_random_keys(
    sweep: &Sweep,
    ctx: &Ctx<'_>,
    origins: &mut Vec<Origin>,
) -> Result<(), SweepError> {
    if sweep.random.is_empty() {
        return Ok(());
    }
    let first: Vec<Override> = sweep
        .axes
        .iter()
        .flat_map(|a| a.levels[0].overrides.iter().cloned())
        .collect();
    let point = sweep
        .base
        .with_overrides(&first)
        .map_err(|e| scenario_error(ctx, &e, origins, "grid point 0"))?;
    for var in &sweep.random {
        let (candidates, each): (Vec<toml::Value>, bool) = match &var.distribution {
            Distribution::Uniform { low, high } | Distribution::LogUniform { low, high } => {
                let centre = if matches!(var.distribution, Distribution::LogUniform { .. }) {
                    (low * high).sqrt()
                } else {
                    0.5 * (low + high)
                };
                (
                    vec![centre, *low, *high]
                        .into_iter()
                        .map(toml::Value::Float)
                        .collect(),
                    false,
                )
            }
            Distribution::Normal { mean, std } => (
                vec![*mean, mean - std, mean + std]
                    .into_iter()
                    .map(toml::Value::Float)
                    .collect(),
                false,
            ),
            Distribution::Choice { values } => (
                values
                    .iter()
                    .map(|c| column_cell(c, var.kind).to_toml())
                    .collect(),
                true,
            ),
        };
        let mut first_error = None;
        let mut any_valid = false;
        for value in candidates {
            let label = format!("{} (checking its key)", ctx.label(&var.path, &value));
            origins.push(Origin {
                label: label.clone(),
                path: var.path.clone(),
            });
            let o = Override {
                key: var.key.clone(),
                value: Some(value),
                label,
            };
            match point.with_overrides(std::slice::from_ref(&o)) {
                Ok(_) => any_valid = true,
                Err(e) => {
                    let err = scenario_error(ctx, &e, origins, &o.label);
                    if each {
                        return Err(err);
                    }
                    first_error.get_or_insert(err);
                }
            }
        }
        if !any_valid && let Some(e) = first_error {
            return Err(e);
        }
    }
    Ok(())
}

fn not_a_table(ctx: &Ctx<'_>, name: &str, v: &toml::Value) -> SweepError {
    ctx.err(
        &key(name),
        format!(
            "must be a table ([{name}] with dotted keys), not {}",
            v.type_str()
        ),
    )
}

fn parse_streams(doc: &toml::Table, ctx: &Ctx<'_>) -> Result<Vec<Stream>, SweepError> {
    let names: Vec<&str> = Stream::ALL.iter().map(|s| s.name()).collect();
    let Some(value) = doc.get("streams") else {
        return Ok(Vec::new());
    };
    let Some(items) = value.as_array() else {
        return Err(ctx.err(
            &key("streams"),
            format!(
                "must be a list of stream names ({}), not {}",
                names.join(", "),
                value.type_str()
            ),
        ));
    };
    let mut streams = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let s = item.as_str().and_then(Stream::from_name).ok_or_else(|| {
            ctx.err(
                &key("streams").index(i),
                format!("{} is not a stream: use {}", inline(item), names.join(", ")),
            )
        })?;
        if !streams.contains(&s) {
            streams.push(s);
        }
    }
    streams.sort();
    Ok(streams)
}

fn parse_base(doc: &toml::Table, ctx: &Ctx<'_>, base_dir: &Path) -> Result<Scenario, SweepError> {
    match doc.get("base") {
        None => Err(ctx.err(
            &KeyPath::root(),
            "the sweep has no `base`: give a scenario file (base = \"scenario.toml\", relative to the sweep file) or an inline [base] table",
        )),
        Some(toml::Value::String(path)) => {
            let full = base_dir.join(path);
            Scenario::from_file(&full).map_err(|e| {
                ctx.err(
                    &key("base"),
                    format!("the base scenario is invalid: {e}"),
                )
            })
        }
        Some(toml::Value::Table(t)) => {
            Scenario::from_document(t.clone(), &format!("{} [base]", ctx.file)).map_err(|e| {
                let mut path = key("base");
                if let Ok(p) = e.path.parse::<KeyPath>() {
                    path = path.join(p.segments());
                }
                ctx.err(&path, e.message.clone())
            })
        }
        Some(v) => Err(ctx.err(
            &key("base"),
            format!(
                "must be a scenario file's path (a string) or an inline table, not {}",
                v.type_str()
            ),
        )),
    }
}

pub(crate) type Leaf<'a> = (String, KeyPath, &'a toml::Value);

/// The leaves of `table` under `prefix`, their dotted keys (the scenario's
/// key paths) and their paths in the document: tables are walked into
/// unless `is_leaf` says a table is a leaf.
pub(crate) fn flatten<'a>(
    table: &'a toml::Table,
    prefix: &str,
    path: &KeyPath,
    is_leaf: &dyn Fn(&toml::Table) -> bool,
    out: &mut Vec<Leaf<'a>>,
) {
    for (k, v) in table {
        let dotted = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let p = path.clone().key(k);
        match v {
            toml::Value::Table(t) if !is_leaf(t) => flatten(t, &dotted, &p, is_leaf, out),
            _ => out.push((dotted, p, v)),
        }
    }
}

fn key_path(ctx: &Ctx<'_>, dotted: &str, path: &KeyPath) -> Result<KeyPath, SweepError> {
    dotted
        .parse::<KeyPath>()
        .map_err(|e| ctx.err(path, format!("not a key path: {e}")))
}

fn make_override(
    ctx: &Ctx<'_>,
    dotted: &str,
    path: &KeyPath,
    value: &toml::Value,
    origins: &mut Vec<Origin>,
) -> Result<Override, SweepError> {
    let label = ctx.label(path, value);
    origins.push(Origin {
        label: label.clone(),
        path: path.clone(),
    });
    Ok(Override {
        key: key_path(ctx, dotted, path)?,
        value: Some(value.clone()),
        label,
    })
}

/// A scenario error in a sweep: at the override that holds the bad value
/// when one does, else at `what` (the base, a grid point).
fn scenario_error(ctx: &Ctx<'_>, e: &ScenarioError, origins: &[Origin], what: &str) -> SweepError {
    let field = if e.path.is_empty() {
        String::new()
    } else {
        format!("field `{}`: ", e.path)
    };
    match e
        .via
        .as_ref()
        .and_then(|via| origins.iter().find(|o| &o.label == via))
    {
        Some(origin) => ctx.err(
            &origin.path,
            format!(
                "this value makes the scenario invalid ({}): {field}{}",
                e.file, e.message
            ),
        ),
        None => SweepError {
            file: ctx.file.to_owned(),
            location: None,
            key: String::new(),
            message: format!("{what} makes the scenario invalid: {e}"),
        },
    }
}

/// A scalar TOML value as a cell; a table or an array as inline TOML text.
fn cell_of(value: &toml::Value) -> Cell {
    match value {
        toml::Value::Integer(i) => Cell::Int(*i),
        toml::Value::Float(x) => Cell::Float(*x),
        toml::Value::Boolean(b) => Cell::Bool(*b),
        toml::Value::String(s) => Cell::Text(s.clone()),
        other => Cell::Text(inline(other)),
    }
}

/// The one type of a column holding `cells` (integers and floats together
/// make a float column), or the index of the first cell that breaks it.
fn common_type(cells: &[Cell]) -> Result<ColumnType, usize> {
    let mut kind = match cells.first() {
        Some(c) => c.column_type(),
        None => return Ok(ColumnType::Float),
    };
    for (i, c) in cells.iter().enumerate().skip(1) {
        kind = match (kind, c.column_type()) {
            (a, b) if a == b => a,
            (ColumnType::Int, ColumnType::Float) | (ColumnType::Float, ColumnType::Int) => {
                ColumnType::Float
            }
            _ => return Err(i),
        };
    }
    Ok(kind)
}

fn type_clash(ctx: &Ctx<'_>, path: &KeyPath, cells: &[Cell], i: usize) -> SweepError {
    ctx.err(
        path,
        format!(
            "{} is {}, but the first value is {}: a column has one type (int and float mix as float)",
            cells[i],
            cells[i].column_type().name(),
            cells[0].column_type().name()
        ),
    )
}

fn parse_axes(
    doc: &toml::Table,
    ctx: &Ctx<'_>,
    origins: &mut Vec<Origin>,
) -> Result<Vec<Axis>, SweepError> {
    let table = match doc.get("axes") {
        None => return Ok(Vec::new()),
        Some(toml::Value::Table(t)) => t,
        Some(v) => return Err(not_a_table(ctx, "axes", v)),
    };
    let mut leaves = Vec::new();
    flatten(table, "", &key("axes"), &|_| false, &mut leaves);
    let mut axes = Vec::new();
    for (dotted, path, value) in leaves {
        let key_path = key_path(ctx, &dotted, &path)?;
        let items = match value {
            toml::Value::Array(items) if !items.is_empty() => items,
            toml::Value::Array(_) => {
                return Err(ctx.err(&path, "the axis has no value: give a list of at least one"));
            }
            other => {
                return Err(ctx.err(
                    &path,
                    format!(
                        "an axis is a list of values ({dotted} = [a, b, …]), not {} (a key every run shares goes in [set])",
                        inline(other)
                    ),
                ));
            }
        };
        let cells: Vec<Cell> = items.iter().map(cell_of).collect();
        let kind = common_type(&cells).map_err(|i| {
            let mut p = path.clone();
            p.push_index(i);
            type_clash(ctx, &p, &cells, i)
        })?;
        let mut levels = Vec::new();
        for (i, (item, cell)) in items.iter().zip(cells).enumerate() {
            let mut p = path.clone();
            p.push_index(i);
            if levels.iter().any(|l: &Level| l.value == cell) {
                return Err(ctx.err(&p, format!("{cell} is in the list twice")));
            }
            let label = ctx.label(&p, item);
            origins.push(Origin {
                label: label.clone(),
                path: p,
            });
            levels.push(Level {
                value: cell,
                overrides: vec![Override {
                    key: key_path.clone(),
                    value: Some(item.clone()),
                    label,
                }],
            });
        }
        axes.push(Axis {
            name: dotted,
            named: false,
            levels,
            kind,
        });
    }
    Ok(axes)
}

fn parse_cases(
    doc: &toml::Table,
    ctx: &Ctx<'_>,
    origins: &mut Vec<Origin>,
) -> Result<Vec<Axis>, SweepError> {
    let table = match doc.get("cases") {
        None => return Ok(Vec::new()),
        Some(toml::Value::Table(t)) => t,
        Some(v) => return Err(not_a_table(ctx, "cases", v)),
    };
    let mut axes = Vec::new();
    for (name, value) in table {
        let path = key("cases").key(name);
        let items = match value {
            toml::Value::Array(items) if !items.is_empty() => items,
            _ => {
                return Err(ctx.err(
                    &path,
                    format!(
                        "a named axis is a non-empty list of cases: {name} = [{{ name = \"…\", set = {{ \"key\" = value, … }} }}, …]"
                    ),
                ));
            }
        };
        let mut levels: Vec<Level> = Vec::new();
        for (i, item) in items.iter().enumerate() {
            let mut p = path.clone();
            p.push_index(i);
            let Some(case) = item.as_table() else {
                return Err(ctx.err(
                    &p,
                    format!(
                        "a case is a table {{ name = \"…\", set = {{ … }} }}, not {}",
                        item.type_str()
                    ),
                ));
            };
            if let Some(k) = case.keys().find(|k| !["name", "set"].contains(&k.as_str())) {
                let mut q = p.clone();
                q.push_key(k);
                return Err(ctx.err(&q, "unknown key: a case has `name` and `set`"));
            }
            let case_name = match case.get("name") {
                Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
                _ => {
                    return Err(ctx.err(&p, "the case needs a `name` (a non-empty string)"));
                }
            };
            if levels
                .iter()
                .any(|l| l.value == Cell::Text(case_name.clone()))
            {
                let mut q = p.clone();
                q.push_key("name");
                return Err(ctx.err(&q, format!("two cases are named `{case_name}`")));
            }
            let set = match case.get("set") {
                Some(toml::Value::Table(t)) => t,
                _ => {
                    return Err(ctx.err(
                        &p,
                        "the case needs `set`, a table of dotted keys and values",
                    ));
                }
            };
            let mut set_path = p.clone();
            set_path.push_key("set");
            let mut leaves = Vec::new();
            flatten(set, "", &set_path, &|_| false, &mut leaves);
            let overrides = leaves
                .into_iter()
                .map(|(k, lp, v)| make_override(ctx, &k, &lp, v, origins))
                .collect::<Result<Vec<_>, _>>()?;
            levels.push(Level {
                value: Cell::Text(case_name),
                overrides,
            });
        }
        axes.push(Axis {
            name: name.clone(),
            named: true,
            levels,
            kind: ColumnType::Text,
        });
    }
    Ok(axes)
}

fn parse_random(doc: &toml::Table, ctx: &Ctx<'_>) -> Result<Vec<RandomVariable>, SweepError> {
    let table = match doc.get("random") {
        None => return Ok(Vec::new()),
        Some(toml::Value::Table(t)) => t,
        Some(v) => return Err(not_a_table(ctx, "random", v)),
    };
    let mut leaves = Vec::new();
    flatten(
        table,
        "",
        &key("random"),
        &|t| t.contains_key("distribution"),
        &mut leaves,
    );
    let mut vars = Vec::new();
    for (dotted, path, value) in leaves {
        let key_path = key_path(ctx, &dotted, &path)?;
        let Some(t) = value.as_table() else {
            return Err(ctx.err(
                &path,
                "a random variable is a table with `distribution` (uniform, normal, log-uniform, choice) and its parameters",
            ));
        };
        let distribution = parse_distribution(t, &path, ctx)?;
        let kind = match &distribution {
            Distribution::Choice { values } => common_type(values).map_err(|i| {
                let mut p = path.clone();
                p.push_key("values");
                p.push_index(i);
                type_clash(ctx, &p, values, i)
            })?,
            _ => ColumnType::Float,
        };
        let label = match ctx.locate(&path) {
            Some((l, c)) => format!("{}:{l}:{c}: {}", ctx.file, ctx.place(&path)),
            None => format!("{}: {}", ctx.file, ctx.place(&path)),
        };
        vars.push(RandomVariable {
            key: key_path,
            distribution,
            kind,
            label,
            path,
        });
    }
    vars.sort_by_key(|v| v.key.to_string());
    Ok(vars)
}

fn parse_distribution(
    t: &toml::Table,
    path: &KeyPath,
    ctx: &Ctx<'_>,
) -> Result<Distribution, SweepError> {
    let at = |k: &str| {
        let mut p = path.clone();
        p.push_key(k);
        p
    };
    let kinds = "uniform, normal, log-uniform, choice";
    let kind = t
        .get("distribution")
        .and_then(toml::Value::as_str)
        .ok_or_else(|| ctx.err(&at("distribution"), format!("must be one of {kinds}")))?;
    let expected: &[&str] = match kind {
        "uniform" | "log-uniform" => &["low", "high"],
        "normal" => &["mean", "std"],
        "choice" => &["values"],
        other => {
            return Err(ctx.err(
                &at("distribution"),
                format!("unknown distribution `{other}`: use {kinds}"),
            ));
        }
    };
    for k in t.keys() {
        if k != "distribution" && !expected.contains(&k.as_str()) {
            return Err(ctx.err(
                &at(k),
                format!(
                    "unknown key: a {kind} distribution has {}",
                    expected.join(", ")
                ),
            ));
        }
    }
    let number = |k: &str| -> Result<f64, SweepError> {
        match t.get(k) {
            Some(toml::Value::Float(x)) => Ok(*x),
            Some(toml::Value::Integer(i)) => Ok(*i as f64),
            Some(v) => Err(ctx.err(&at(k), format!("must be a number, not {}", v.type_str()))),
            None => Err(ctx.err(path, format!("a {kind} distribution needs `{k}`"))),
        }
    };
    let d = match kind {
        "uniform" => Distribution::Uniform {
            low: number("low")?,
            high: number("high")?,
        },
        "log-uniform" => Distribution::LogUniform {
            low: number("low")?,
            high: number("high")?,
        },
        "normal" => Distribution::Normal {
            mean: number("mean")?,
            std: number("std")?,
        },
        _ => match t.get("values") {
            Some(toml::Value::Array(items)) => Distribution::Choice {
                values: items.iter().map(cell_of).collect(),
            },
            _ => return Err(ctx.err(path, "a choice distribution needs `values`, a list")),
        },
    };
    d.validate().map_err(|m| ctx.err(path, m))?;
    Ok(d)
}

/// Column names are unique, no two dimensions set overlapping keys, and a
/// sweep with `replications` does not also set `seed`.
fn check_columns(
    axes: &[Axis],
    random: &[RandomVariable],
    ctx: &Ctx<'_>,
    derive_seeds: bool,
) -> Result<(), SweepError> {
    // (column, key set) of every dimension and variable.
    let mut owners: Vec<(String, KeyPath)> = Vec::new();
    let mut names: BTreeMap<String, ()> = BTreeMap::new();
    let section = |named: bool| if named { "cases" } else { "axes" };
    for axis in axes {
        let path = key(section(axis.named)).key(&axis.name);
        if names.insert(axis.name.clone(), ()).is_some() {
            return Err(ctx.err(&path, "two columns have this name"));
        }
        if axis.named && (RunColumn::from_name(&axis.name).is_some() || is_metric(&axis.name)) {
            return Err(ctx.err(&path, "this name is taken by a column of every sweep"));
        }
        let mut keys: Vec<KeyPath> = Vec::new();
        for level in &axis.levels {
            for o in &level.overrides {
                if !keys.contains(&o.key) {
                    keys.push(o.key.clone());
                }
            }
        }
        for k in keys {
            if derive_seeds && k.to_string() == "seed" {
                return Err(ctx.err(
                    &path,
                    "the sweep has `replications`, which derives every run's seed: remove `seed` here, or remove `replications`",
                ));
            }
            owners.push((axis.name.clone(), k));
        }
    }
    for var in random {
        let name = var.key.to_string();
        let path = key("random").key(&name);
        if names.insert(name.clone(), ()).is_some() {
            return Err(ctx.err(&path, "an axis already has this name"));
        }
        if name == "seed" {
            return Err(ctx.err(
                &path,
                "the seed is not a random variable: use `replications`",
            ));
        }
        owners.push((name, var.key.clone()));
    }
    for (i, (a, ka)) in owners.iter().enumerate() {
        for (b, kb) in &owners[i + 1..] {
            if a != b && overlaps(ka, kb) {
                return Err(SweepError {
                    file: ctx.file.to_owned(),
                    location: None,
                    key: a.clone(),
                    message: format!(
                        "`{a}` sets `{ka}` and `{b}` sets `{kb}`: two columns may not set the same key (or one inside the other)"
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Whether setting `a` and setting `b` touch the same value: one is the
/// other or lies inside it (`track.surface` holds `track.surface[0].preset`).
fn overlaps(a: &KeyPath, b: &KeyPath) -> bool {
    a.starts_with(b) || b.starts_with(a)
}

fn is_metric(name: &str) -> bool {
    is_metric_name(name)
}

/// Whether `name` is a metric column's name (`adhesion_utilisation`,
/// `axle3.max_slip_m_s`), as a table read back from a file tells them.
pub fn is_metric_name(name: &str) -> bool {
    let axle = name
        .strip_prefix("axle")
        .and_then(|rest| rest.split_once('.'))
        .filter(|(n, _)| n.parse::<usize>().is_ok_and(|n| n >= 1));
    match axle {
        Some((_, metric)) => row::metric_columns(1)
            .iter()
            .any(|c| c.name.strip_prefix("axle1.") == Some(metric)),
        None => row::metric_columns(0).iter().any(|c| c.name == name),
    }
}

fn columns(sweep: &Sweep) -> Vec<Column> {
    let (before, after): (Vec<RunColumn>, Vec<RunColumn>) = RunColumn::ALL
        .into_iter()
        .partition(|c| c.before_parameters());
    let mut columns: Vec<Column> = before.into_iter().map(RunColumn::column).collect();
    for axis in &sweep.axes {
        columns.push(Column {
            name: axis.name.clone(),
            kind: axis.kind,
            role: ColumnRole::Parameter,
            nullable: false,
        });
    }
    for var in &sweep.random {
        columns.push(Column {
            name: var.key.to_string(),
            kind: var.kind,
            role: ColumnRole::Parameter,
            nullable: false,
        });
    }
    columns.extend(after.into_iter().map(RunColumn::column));
    columns.extend(row::metric_columns(sweep.axles));
    columns
}

#[cfg(test)]
mod tests;
