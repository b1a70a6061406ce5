//! WSP type-test programmes (issue 16): tests, each a scenario with its
//! criteria, run over N seeds through the sweep engine ([`crate::sweep`]),
//! each criterion judged on the worst seed.
//!
//! # The programme file
//!
//! ```toml
//! name = "en15595-style"            # optional
//! description = "…"                 # optional
//! seed = 2024                       # seeds are derived from it (default 0)
//! seeds = 10                        # runs per test and grid point (default 10)
//! scenario = "../scenarios/metro-4-low-adhesion-kalman.toml"
//!                                   # every test's scenario unless it gives
//!                                   # its own: a path relative to this file,
//!                                   # or an inline [scenario] table
//!
//! [set]                             # changes for every test (dotted keys,
//! "sensors.wheel_speed_noise_rad_s" = 0.05   # as a sweep's [set])
//!
//! [axes]                            # grid axes of every test (a sweep's
//! "initial.speed_m_s" = [22.222]    # [axes]); [cases] and [random] too
//!
//! [criteria.extension]              # a criterion of every test
//! metric = "stopping_distance_extension"   # a metric column of the rows
//! max = 0.25                        # the limit: `max` (value ≤ max passes)
//!                                   # or `min` (value ≥ min passes)
//! basis = "placeholder"             # "placeholder": a figure to be set from
//!                                   # the standard; else where it comes from
//! description = "…"                 # optional
//!
//! [[tests]]
//! name = "low-adhesion"             # letters, digits, `-`, `_`; unique
//! description = "…"
//! scenario = "…"                    # optional: replaces the programme's
//! seed = 7                          # optional: replaces the programme's
//! seeds = 5                         # optional: replaces the programme's
//! [tests.set]                       # applied after the programme's [set]
//! "track.surface[0].sliding_floor" = 0.3
//! [tests.axes]  [tests.cases]  [tests.random]   # merged with the programme's
//! [tests.criteria.extension]        # changes the programme's criterion of
//! max = 0.30                        # that name (a new limit needs its own
//! basis = "placeholder"             # `basis`), or adds one
//! [tests.criteria.utilisation]      # or drops it for this test, saying why
//! skip = "the demand, not the WSP, limits the braking here"
//! ```
//!
//! A test is a sweep ([`Sweep`]): its base is its scenario, its `[set]`
//! the programme's and then its own (a key the test sets replaces the
//! programme's value of that key and of every key inside it), then the
//! [`ProgrammeOptions::set`] changes (the command line's `--set`); its axes,
//! cases and random variables are the programme's and its own (the test's
//! replace the programme's of the same key or name); `replications` is its
//! number of seeds, so replication r of every test runs with the seed the
//! sweep engine derives from (seed, r). Every error names the programme
//! file, the line and column, the key as the file writes it
//! (`tests[2].set."initial.speed_m_s"`) and what to change; the whole
//! programme, every test's every grid point, is validated before anything
//! runs.
//!
//! # Judging
//!
//! A criterion takes the value of its metric in every row of its test
//! ([`Criterion::evaluate`]). The worst seed is the one with the largest
//! value (for `max`) or the smallest (for `min`); a row without a value
//! (a failed run, a stop that never came for `stopping_distance_m`, a
//! non-finite value) is the worst of all and fails the criterion. The
//! criterion passes when the worst value meets the limit, the limit itself
//! included: `value ≤ max`, `value ≥ min`. A test passes when all its
//! criteria pass; its worst seed ([`TestVerdict::worst_index`]) is the
//! worst seed of its first failed criterion, or of its first criterion when
//! all pass.
//!
//! ```
//! use antislip_sweep::suite::{Programme, ProgrammeOptions};
//!
//! let text = r#"
//! seeds = 2
//! scenario = "scenarios/paper-straight.toml"
//! [set]
//! "simulation.duration_s" = 0.05
//! [criteria.lock]
//! metric = "wheel_lock_time_s"
//! max = 0.0
//! basis = "no lock: this example's requirement"
//! [[tests]]
//! name = "short"
//! "#;
//! let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
//! let programme = Programme::from_toml(text, "doc.toml", root, &ProgrammeOptions::default())?;
//! let test = &programme.tests()[0];
//! let rows: Vec<_> = (0..test.sweep.len()).map(|i| test.sweep.run(i)).collect::<Result<_, _>>()?;
//! let verdict = test.evaluate(&rows);
//! assert!(verdict.passed);
//! assert_eq!(verdict.criteria[0].values.len(), 2);
//! # Ok::<(), antislip_sweep::SweepError>(())
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

use antislip_sim::Override;
use antislip_sim::{KeyPath, Locator};

use crate::sweep::{self, Ctx, Leaf, Row, Sweep, SweepError, flatten, inline, key};

/// Runs per test and grid point when the programme does not say.
pub const DEFAULT_SEEDS: u64 = 10;

/// Changes a caller makes to a programme as it is read.
#[derive(Debug, Clone, Default)]
pub struct ProgrammeOptions {
    /// Seeds per test and grid point, replacing every `seeds` of the file.
    pub seeds: Option<u64>,
    /// Changes applied to every test after its own `[set]` (the command
    /// line's `--set`, a strategy of `antislip suite --compare`). A change
    /// that removes a key (`value: None`) is refused.
    pub set: Vec<Override>,
}

/// Which side of its limit a criterion's value must stay on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// The value must be ≤ the limit (`max` in the file).
    AtMost(f64),
    /// The value must be ≥ the limit (`min` in the file).
    AtLeast(f64),
}

impl Bound {
    /// The limit, in the metric's unit.
    pub fn limit(self) -> f64 {
        match self {
            Self::AtMost(x) | Self::AtLeast(x) => x,
        }
    }

    /// `"max"` or `"min"`, as the file writes it.
    pub fn key(self) -> &'static str {
        match self {
            Self::AtMost(_) => "max",
            Self::AtLeast(_) => "min",
        }
    }

    /// Whether `value` meets the limit (the limit itself included).
    pub fn accepts(self, value: f64) -> bool {
        match self {
            Self::AtMost(limit) => value <= limit,
            Self::AtLeast(limit) => value >= limit,
        }
    }

    /// Whether `a` is worse than `b` for this bound (larger for `max`,
    /// smaller for `min`).
    fn worse(self, a: f64, b: f64) -> bool {
        match self {
            Self::AtMost(_) => a > b,
            Self::AtLeast(_) => a < b,
        }
    }
}

impl fmt::Display for Bound {
    /// `≤ 0.25`, `≥ 0.85`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::AtMost(x) => write!(f, "≤ {x}"),
            Self::AtLeast(x) => write!(f, "≥ {x}"),
        }
    }
}

/// Where a criterion's limit comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Basis {
    /// `basis = "placeholder"`: not the standard's figure (which is not in
    /// any source this project has), a value to be set from the standard.
    Placeholder,
    /// The source or the reason, as the file gives it.
    Source(String),
}

impl Basis {
    /// Whether the limit is a placeholder.
    pub fn is_placeholder(&self) -> bool {
        matches!(self, Self::Placeholder)
    }
}

impl fmt::Display for Basis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Placeholder => f.write_str("placeholder, to be set from the standard"),
            Self::Source(s) => f.write_str(s),
        }
    }
}

/// One criterion: a metric column and its limit.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// Its name (the key under `[criteria]`).
    pub name: String,
    /// The metric column it reads (`stopping_distance_extension`,
    /// `axle2.wheel_lock_time_above_cut_out_s`, `final_time_s`); the
    /// metric's unit is the limit's.
    pub metric: String,
    /// The limit and its side.
    pub bound: Bound,
    /// Where the limit comes from.
    pub basis: Basis,
    /// What it checks (may be empty).
    pub description: String,
}

/// One seed's value of a criterion.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedValue {
    /// The row's index in its test's sweep.
    pub index: u64,
    /// Its replication.
    pub replication: u64,
    /// Its scenario seed.
    pub seed: u64,
    /// The metric's value; `None` when the row has none (a failed run, a
    /// metric without a value, a non-finite value).
    pub value: Option<f64>,
    /// Why there is no value, when there is none.
    pub missing: Option<String>,
}

impl SeedValue {
    /// Whether this seed meets `bound`.
    pub fn passes(&self, bound: Bound) -> bool {
        self.value.is_some_and(|v| bound.accepts(v))
    }
}

/// A criterion judged over the rows of its test.
#[derive(Debug, Clone, PartialEq)]
pub struct CriterionVerdict {
    /// The criterion.
    pub criterion: Criterion,
    /// Every row's value, in the order of the rows given.
    pub values: Vec<SeedValue>,
    /// The position in `values` of the worst seed (`None` without rows).
    pub worst: Option<usize>,
    /// Whether the worst seed meets the limit (false without rows).
    pub passed: bool,
}

impl CriterionVerdict {
    /// The worst seed's value.
    pub fn worst_value(&self) -> Option<&SeedValue> {
        self.worst.map(|i| &self.values[i])
    }

    /// The seeds that fail.
    pub fn failures(&self) -> impl Iterator<Item = &SeedValue> {
        let bound = self.criterion.bound;
        self.values.iter().filter(move |v| !v.passes(bound))
    }

    /// The spread of the values that exist (`None` when none does).
    pub fn spread(&self) -> Option<Spread> {
        Spread::of(self.values.iter().filter_map(|v| v.value))
    }
}

/// Order statistics of a criterion's values over the seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// How many values.
    pub count: usize,
    /// The smallest.
    pub min: f64,
    /// The median (the mean of the middle two for an even count).
    pub median: f64,
    /// The mean.
    pub mean: f64,
    /// The largest.
    pub max: f64,
    /// The sample standard deviation (0 for one value).
    pub std: f64,
}

impl Spread {
    /// The spread of `values` (`None` when empty).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(Self {
            count: n,
            min: v[0],
            median,
            mean,
            max: v[n - 1],
            std,
        })
    }
}

impl Criterion {
    /// The value of the criterion's metric in `row`.
    pub fn value(&self, row: &Row) -> SeedValue {
        let (value, missing) = if let Some(e) = &row.error {
            (None, Some(format!("the run failed: {e}")))
        } else {
            match row
                .cell(&self.metric)
                .as_ref()
                .and_then(sweep::Cell::as_f64)
            {
                Some(x) if x.is_finite() => (Some(x), None),
                Some(x) => (None, Some(format!("{} is {x}", self.metric))),
                None => (
                    None,
                    Some(format!(
                        "{} has no value in this run{}",
                        self.metric,
                        if self.metric.starts_with("stopping") {
                            " (it did not stop within the time limit)"
                        } else {
                            ""
                        }
                    )),
                ),
            }
        };
        SeedValue {
            index: row.index,
            replication: row.replication,
            seed: row.seed,
            value,
            missing,
        }
    }

    /// Judges the criterion over `rows` (a test's rows, any order): every
    /// value, the worst seed, and whether it meets the limit.
    pub fn evaluate(&self, rows: &[Row]) -> CriterionVerdict {
        let values: Vec<SeedValue> = rows.iter().map(|r| self.value(r)).collect();
        let mut worst: Option<usize> = None;
        for (i, v) in values.iter().enumerate() {
            let replace = match (worst.map(|w| values[w].value), v.value) {
                (None, _) => true,
                // A missing value is the worst; the first missing one stays.
                (Some(None), _) => false,
                (Some(Some(_)), None) => true,
                (Some(Some(w)), Some(x)) => self.bound.worse(x, w),
            };
            if replace {
                worst = Some(i);
            }
        }
        let passed = worst.is_some_and(|w| values[w].passes(self.bound));
        CriterionVerdict {
            criterion: self.clone(),
            values,
            worst,
            passed,
        }
    }
}

/// One test of a programme: a sweep and its criteria.
#[derive(Debug, Clone)]
pub struct Test {
    /// Its name.
    pub name: String,
    /// What it tests.
    pub description: String,
    /// The runs: its scenario over its grid and seeds.
    pub sweep: Sweep,
    /// Its criteria, in the file's order (the programme's, then its own).
    pub criteria: Vec<Criterion>,
    /// The programme's criteria this test skips, each with the reason the
    /// file gives (`skip = "…"`).
    pub skipped: Vec<(String, String)>,
    /// Its scenario as the file gives it: a path (relative to the
    /// programme's directory) or `None` for an inline table.
    pub scenario_path: Option<String>,
}

/// A test judged over its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct TestVerdict {
    /// Each criterion's verdict, in the test's order.
    pub criteria: Vec<CriterionVerdict>,
    /// Whether every criterion passed.
    pub passed: bool,
    /// The row index (in the test's sweep) of the test's worst seed: the
    /// worst of its first failed criterion, else of its first criterion.
    pub worst_index: Option<u64>,
}

impl Test {
    /// Judges every criterion over `rows`.
    pub fn evaluate(&self, rows: &[Row]) -> TestVerdict {
        let criteria: Vec<CriterionVerdict> =
            self.criteria.iter().map(|c| c.evaluate(rows)).collect();
        let passed = criteria.iter().all(|c| c.passed);
        let decisive = criteria
            .iter()
            .find(|c| !c.passed)
            .or_else(|| criteria.first());
        let worst_index = decisive
            .and_then(CriterionVerdict::worst_value)
            .map(|v| v.index)
            .or_else(|| rows.first().map(|r| r.index));
        TestVerdict {
            criteria,
            passed,
            worst_index,
        }
    }
}

/// A validated programme: see the module documentation.
#[derive(Debug, Clone)]
pub struct Programme {
    file: String,
    text: Option<String>,
    name: String,
    description: String,
    seed: u64,
    seeds: u64,
    tests: Vec<Test>,
    base_dir: PathBuf,
}

impl Programme {
    /// Reads and validates the programme at `path` (scenario paths are
    /// relative to its directory).
    ///
    /// # Errors
    /// [`SweepError`] naming the file, the place, the key and what to change.
    pub fn from_file(
        path: impl AsRef<Path>,
        options: &ProgrammeOptions,
    ) -> Result<Self, SweepError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = sweep::read_text(path, &file, "programme file")?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_toml(&text, &file, dir, options)
    }

    /// Parses and validates programme text; `file` names it in errors,
    /// `base_dir` is where scenario paths are relative to.
    ///
    /// # Errors
    /// [`SweepError`] naming the file, the place, the key and what to change.
    pub fn from_toml(
        text: &str,
        file: &str,
        base_dir: &Path,
        options: &ProgrammeOptions,
    ) -> Result<Self, SweepError> {
        let doc =
            toml::from_str::<toml::Table>(text).map_err(|e| sweep::syntax_error(text, file, &e))?;
        parse(&doc, file, Some(text), base_dir, options)
    }

    /// Validates a document shaped as a programme file (errors then name
    /// the key, not a line).
    ///
    /// # Errors
    /// [`SweepError`] naming the key and what to change.
    pub fn from_document(
        document: &toml::Table,
        file: &str,
        base_dir: &Path,
        options: &ProgrammeOptions,
    ) -> Result<Self, SweepError> {
        parse(document, file, None, base_dir, options)
    }

    /// The programme file (or the name given).
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The file's text, when it was read from text.
    pub fn text(&self) -> Option<&str> {
        self.text.as_deref()
    }

    /// Its name (empty when the file gives none).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What it is for.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The programme's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The programme's seeds per test and grid point (after
    /// [`ProgrammeOptions::seeds`]; a test may give its own).
    pub fn seeds(&self) -> u64 {
        self.seeds
    }

    /// The directory scenario paths are relative to.
    pub fn base_dir(&self) -> &Path {
        &self.base_dir
    }

    /// The tests, in the file's order.
    pub fn tests(&self) -> &[Test] {
        &self.tests
    }

    /// The test called `name`.
    pub fn test(&self, name: &str) -> Option<&Test> {
        self.tests.iter().find(|t| t.name == name)
    }

    /// Runs in all: the sum of the tests' sweep lengths.
    pub fn runs(&self) -> u64 {
        self.tests.iter().map(|t| t.sweep.len()).sum()
    }
}

// ------------------------------------------------------------------ parsing

const TOP_LEVEL: &[&str] = &[
    "name",
    "description",
    "seed",
    "seeds",
    "scenario",
    "set",
    "axes",
    "cases",
    "random",
    "criteria",
    "tests",
];

const TEST_KEYS: &[&str] = &[
    "name",
    "description",
    "scenario",
    "seed",
    "seeds",
    "set",
    "axes",
    "cases",
    "random",
    "criteria",
];

const CRITERION_KEYS: &[&str] = &["metric", "max", "min", "basis", "description", "skip"];

fn at(path: &KeyPath, k: &str) -> KeyPath {
    path.clone().key(k)
}

fn to_i64(x: u64) -> i64 {
    i64::try_from(x).unwrap_or(i64::MAX)
}

/// One entry of a merged section of a test's sweep document: its key in
/// the document, its value, and where the programme file holds it.
#[derive(Clone)]
struct Entry {
    key: String,
    value: toml::Value,
    origin: KeyPath,
}

/// Adds `leaves` (from `source`) to `merged`: an entry of the same key,
/// or one inside a key a new leaf sets whole, is replaced.
fn merge(merged: &mut Vec<Entry>, leaves: Vec<Leaf<'_>>, nested: bool) {
    for (dotted, path, value) in leaves {
        merged.retain(|e| {
            let inside = e.key == dotted
                || (nested
                    && (e.key.starts_with(&format!("{dotted}."))
                        || e.key.starts_with(&format!("{dotted}["))));
            !inside
        });
        merged.push(Entry {
            key: dotted,
            value: value.clone(),
            origin: path,
        });
    }
}

fn table_at<'a>(
    doc: &'a toml::Table,
    name: &str,
    path: &KeyPath,
    c: &Ctx<'_>,
) -> Result<Option<&'a toml::Table>, SweepError> {
    match doc.get(name) {
        None => Ok(None),
        Some(toml::Value::Table(t)) => Ok(Some(t)),
        Some(v) => Err(c.err(
            &at(path, name),
            format!("must be a table, not {}", v.type_str()),
        )),
    }
}

fn text_at(
    doc: &toml::Table,
    name: &str,
    path: &KeyPath,
    c: &Ctx<'_>,
) -> Result<Option<String>, SweepError> {
    match doc.get(name) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s.clone())),
        Some(v) => Err(c.err(
            &at(path, name),
            format!("must be a string, not {}", v.type_str()),
        )),
    }
}

fn count_at(
    doc: &toml::Table,
    name: &str,
    min: i64,
    path: &KeyPath,
    c: &Ctx<'_>,
) -> Result<Option<u64>, SweepError> {
    match doc.get(name) {
        None => Ok(None),
        Some(toml::Value::Integer(i)) if *i >= min => Ok(Some(*i as u64)),
        Some(v) => Err(c.err(
            &at(path, name),
            format!(
                "{} is out of range: it must be an integer >= {min}",
                inline(v)
            ),
        )),
    }
}

/// The sections a test's sweep document merges from the programme and the
/// test.
#[derive(Clone, Default)]
struct Sections {
    set: Vec<Entry>,
    axes: Vec<Entry>,
    random: Vec<Entry>,
    cases: Vec<Entry>,
}

impl Sections {
    fn add(&mut self, doc: &toml::Table, path: &KeyPath, c: &Ctx<'_>) -> Result<(), SweepError> {
        if let Some(t) = table_at(doc, "set", path, c)? {
            let mut leaves = Vec::new();
            flatten(t, "", &at(path, "set"), &|_| false, &mut leaves);
            merge(&mut self.set, leaves, true);
        }
        if let Some(t) = table_at(doc, "axes", path, c)? {
            let mut leaves = Vec::new();
            flatten(t, "", &at(path, "axes"), &|_| false, &mut leaves);
            merge(&mut self.axes, leaves, false);
        }
        if let Some(t) = table_at(doc, "random", path, c)? {
            let mut leaves = Vec::new();
            flatten(
                t,
                "",
                &at(path, "random"),
                &|t| t.contains_key("distribution"),
                &mut leaves,
            );
            merge(&mut self.random, leaves, false);
        }
        if let Some(t) = table_at(doc, "cases", path, c)? {
            let leaves = t
                .iter()
                .map(|(k, v)| (k.clone(), at(&at(path, "cases"), k), v))
                .collect();
            merge(&mut self.cases, leaves, false);
        }
        Ok(())
    }
}

/// A criterion as the file gives it, merged from the programme's and the
/// test's tables.
#[derive(Clone)]
struct RawCriterion {
    name: String,
    fields: toml::Table,
    /// Where each field stands.
    origins: Vec<(String, KeyPath)>,
    /// Where the criterion's table stands (the last one that changed it).
    path: KeyPath,
}

impl RawCriterion {
    fn origin(&self, field: &str) -> KeyPath {
        self.origins
            .iter()
            .find(|(k, _)| k == field)
            .map_or_else(|| self.path.clone(), |(_, p)| p.clone())
    }
}

fn criteria_tables(
    doc: &toml::Table,
    path: &KeyPath,
    c: &Ctx<'_>,
    into: &mut Vec<RawCriterion>,
    skipped: &mut Vec<(String, String)>,
) -> Result<(), SweepError> {
    let Some(t) = table_at(doc, "criteria", path, c)? else {
        return Ok(());
    };
    let base = at(path, "criteria");
    // The file's order (a table's keys come sorted).
    let mut names: Vec<&String> = t.keys().collect();
    names.sort_by_key(|n| c.locate(&at(&base, n)).unwrap_or((usize::MAX, 0)));
    for name in names {
        let here = at(&base, name);
        let Some(fields) = t[name.as_str()].as_table() else {
            return Err(c.err(
                &here,
                format!(
                    "a criterion is a table: [criteria.{name}] with metric, max or min, basis; not {}",
                    t[name.as_str()].type_str()
                ),
            ));
        };
        if let Some(k) = fields
            .keys()
            .find(|k| !CRITERION_KEYS.contains(&k.as_str()))
        {
            return Err(c.err(
                &at(&here, k),
                format!("unknown key: a criterion has {}", CRITERION_KEYS.join(", ")),
            ));
        }
        if let Some(skip) = fields.get("skip") {
            let reason = match skip {
                toml::Value::String(r) if !r.trim().is_empty() => r.trim().to_owned(),
                v => {
                    return Err(c.err(
                        &at(&here, "skip"),
                        format!(
                            "{} is not a reason: `skip` takes the reason the criterion does not apply to this test (a non-empty string)",
                            inline(v)
                        ),
                    ));
                }
            };
            if path.is_root() {
                return Err(c.err(
                    &at(&here, "skip"),
                    "only a test skips a criterion: remove the programme's criterion instead",
                ));
            }
            if fields.len() > 1 {
                return Err(c.err(&here, "a skipped criterion has only `skip = \"reason\"`"));
            }
            let Some(i) = into.iter().position(|r| &r.name == name) else {
                return Err(c.err(
                    &here,
                    format!(
                        "the programme has no criterion `{name}` to skip: its criteria are {}",
                        into.iter()
                            .map(|r| r.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            };
            into.remove(i);
            skipped.push((name.clone(), reason));
            continue;
        }
        let gives_limit = fields.contains_key("max") || fields.contains_key("min");
        match into.iter_mut().find(|r| &r.name == name) {
            Some(existing) => {
                if gives_limit && !fields.contains_key("basis") {
                    return Err(c.err(
                        &here,
                        format!(
                            "this changes the limit of criterion `{name}`: give its `basis` too (\"placeholder\", or where the figure comes from)"
                        ),
                    ));
                }
                if gives_limit {
                    existing.fields.remove("max");
                    existing.fields.remove("min");
                }
                for (k, v) in fields {
                    existing.fields.insert(k.clone(), v.clone());
                    existing.origins.retain(|(f, _)| f != k);
                    existing.origins.push((k.clone(), at(&here, k)));
                }
                existing.path = here;
            }
            None => into.push(RawCriterion {
                name: name.clone(),
                fields: fields.clone(),
                origins: fields.keys().map(|k| (k.clone(), at(&here, k))).collect(),
                path: here,
            }),
        }
    }
    Ok(())
}

fn criterion(raw: &RawCriterion, sweep: &Sweep, c: &Ctx<'_>) -> Result<Criterion, SweepError> {
    let f = &raw.fields;
    let metric = match f.get("metric") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(c.err(
                &raw.origin("metric"),
                format!("must be a metric's name (a string), not {}", v.type_str()),
            ));
        }
        None => {
            return Err(c.err(
                &raw.path,
                "the criterion needs `metric`: a metric column such as stopping_distance_extension",
            ));
        }
    };
    let columns: Vec<&str> = sweep
        .columns()
        .iter()
        .filter(|col| {
            col.role == sweep::ColumnRole::Metric || col.name == sweep::RunColumn::FinalTime.name()
        })
        .map(|col| col.name.as_str())
        .collect();
    if !columns.contains(&metric.as_str()) {
        let hint = if sweep::is_metric_name(&metric) {
            format!(
                "the test's scenario has {} axle(s): this column does not exist for it",
                sweep.axles()
            )
        } else {
            let car: Vec<&str> = columns
                .iter()
                .copied()
                .filter(|n| !n.starts_with("axle"))
                .collect();
            format!("use a metric column: {}, or axleN.<metric>", car.join(", "))
        };
        return Err(c.err(
            &raw.origin("metric"),
            format!("`{metric}` is not a metric of the rows: {hint}"),
        ));
    }
    let number = |k: &str| -> Result<Option<f64>, SweepError> {
        match f.get(k) {
            None => Ok(None),
            Some(toml::Value::Float(x)) if x.is_finite() => Ok(Some(*x)),
            Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
            Some(v) => Err(c.err(
                &raw.origin(k),
                format!(
                    "{} is out of range: the limit must be a finite number",
                    inline(v)
                ),
            )),
        }
    };
    let bound = match (number("max")?, number("min")?) {
        (Some(x), None) => Bound::AtMost(x),
        (None, Some(x)) => Bound::AtLeast(x),
        (Some(_), Some(_)) => {
            return Err(c.err(
                &raw.origin("min"),
                "give `max` or `min`, not both (two limits are two criteria)",
            ));
        }
        (None, None) => {
            return Err(c.err(
                &raw.path,
                "the criterion needs a limit: `max = …` (the value must not exceed it) or `min = …`",
            ));
        }
    };
    let basis = match f.get("basis") {
        Some(toml::Value::String(s)) if s.trim() == "placeholder" => Basis::Placeholder,
        Some(toml::Value::String(s)) if !s.trim().is_empty() => Basis::Source(s.trim().to_owned()),
        Some(v) => {
            return Err(c.err(
                &raw.origin("basis"),
                format!(
                    "{} is not a basis: write \"placeholder\" (a figure to be set from the standard) or where the figure comes from",
                    inline(v)
                ),
            ));
        }
        None => {
            return Err(c.err(
                &raw.path,
                "the criterion needs `basis`: \"placeholder\" (a figure to be set from the standard) or where the figure comes from",
            ));
        }
    };
    let description = match f.get("description") {
        None => String::new(),
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(c.err(
                &raw.origin("description"),
                format!("must be a string, not {}", v.type_str()),
            ));
        }
    };
    Ok(Criterion {
        name: raw.name.clone(),
        metric,
        bound,
        basis,
        description,
    })
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
}

fn parse(
    doc: &toml::Table,
    file: &str,
    text: Option<&str>,
    base_dir: &Path,
    options: &ProgrammeOptions,
) -> Result<Programme, SweepError> {
    let locator = text.map(Locator::new);
    let c = Ctx {
        file,
        text: locator.as_ref(),
        relocate: None,
    };
    for k in doc.keys() {
        if !TOP_LEVEL.contains(&k.as_str()) {
            return Err(c.err(
                &key(k),
                format!("unknown key: a programme has {}", TOP_LEVEL.join(", ")),
            ));
        }
    }
    let name = text_at(doc, "name", &KeyPath::root(), &c)?.unwrap_or_default();
    let description = text_at(doc, "description", &KeyPath::root(), &c)?.unwrap_or_default();
    let seed = count_at(doc, "seed", 0, &KeyPath::root(), &c)?.unwrap_or(0);
    let seeds = match options.seeds {
        Some(0) => {
            return Err(SweepError {
                file: file.to_owned(),
                location: None,
                key: "seeds".into(),
                message: "0 seeds is out of range: give at least 1".into(),
            });
        }
        Some(n) => n,
        None => count_at(doc, "seeds", 1, &KeyPath::root(), &c)?.unwrap_or(DEFAULT_SEEDS),
    };
    let mut programme_sections = Sections::default();
    programme_sections.add(doc, &KeyPath::root(), &c)?;
    let mut programme_criteria = Vec::new();
    criteria_tables(
        doc,
        &KeyPath::root(),
        &c,
        &mut programme_criteria,
        &mut Vec::new(),
    )?;
    for o in &options.set {
        if o.value.is_none() {
            return Err(SweepError {
                file: file.to_owned(),
                location: None,
                key: o.key.to_string(),
                message: format!(
                    "{}: a programme's change must set a value, not remove the key",
                    o.label
                ),
            });
        }
    }

    let tests_value = match doc.get("tests") {
        Some(toml::Value::Array(items)) if !items.is_empty() => items,
        Some(toml::Value::Array(_)) | None => {
            return Err(c.err(
                &KeyPath::root(),
                "the programme has no test: add [[tests]] tables (name, and the scenario's changes and criteria)",
            ));
        }
        Some(v) => {
            return Err(c.err(
                &key("tests"),
                format!(
                    "must be an array of tables ([[tests]]), not {}",
                    v.type_str()
                ),
            ));
        }
    };
    let mut tests: Vec<Test> = Vec::new();
    for (i, item) in tests_value.iter().enumerate() {
        let here = key("tests").index(i);
        let Some(t) = item.as_table() else {
            return Err(c.err(
                &here,
                format!("a test is a table ([[tests]]), not {}", item.type_str()),
            ));
        };
        if let Some(k) = t.keys().find(|k| !TEST_KEYS.contains(&k.as_str())) {
            return Err(c.err(
                &at(&here, k),
                format!("unknown key: a test has {}", TEST_KEYS.join(", ")),
            ));
        }
        let name = match t.get("name") {
            Some(toml::Value::String(s)) if valid_name(s) => s.clone(),
            Some(v) => {
                return Err(c.err(
                    &at(&here, "name"),
                    format!(
                        "{} is not a test name: use letters, digits, `-` and `_` (it names the test on the command line)",
                        inline(v)
                    ),
                ));
            }
            None => return Err(c.err(&here, "the test needs a `name`")),
        };
        if tests.iter().any(|x| x.name == name) {
            return Err(c.err(&at(&here, "name"), format!("two tests are named `{name}`")));
        }
        let test_description = text_at(t, "description", &here, &c)?.unwrap_or_default();
        let mut sections = programme_sections.clone();
        sections.add(t, &here, &c)?;
        for o in &options.set {
            let dotted = o.key.to_string();
            let value = o.value.clone().unwrap_or(toml::Value::Boolean(false));
            sections
                .set
                .retain(|e| !(e.key == dotted || e.key.starts_with(&format!("{dotted}."))));
            sections.set.push(Entry {
                key: dotted,
                value,
                origin: key(&o.label),
            });
        }
        // The test's sweep document, and where each of its parts stands in
        // the programme file.
        let mut sweep_doc = toml::Table::new();
        let mut places: Vec<(KeyPath, KeyPath)> = Vec::new();
        let (scenario, scenario_origin) = match t.get("scenario") {
            Some(v) => (v.clone(), at(&here, "scenario")),
            None => match doc.get("scenario") {
                Some(v) => (v.clone(), key("scenario")),
                None => {
                    return Err(c.err(
                        &here,
                        "the test has no scenario: give `scenario` (a path, or an inline table) here or for the whole programme",
                    ));
                }
            },
        };
        let scenario_path = scenario.as_str().map(str::to_owned);
        sweep_doc.insert("base".into(), scenario);
        places.push((key("base"), scenario_origin));
        let test_seed = count_at(t, "seed", 0, &here, &c)?;
        sweep_doc.insert(
            "seed".into(),
            toml::Value::Integer(to_i64(test_seed.unwrap_or(seed))),
        );
        places.push((
            key("seed"),
            if test_seed.is_some() {
                at(&here, "seed")
            } else {
                key("seed")
            },
        ));
        let test_seeds = count_at(t, "seeds", 1, &here, &c)?;
        let replications = match (options.seeds, test_seeds) {
            (Some(n), _) => n,
            (None, Some(n)) => n,
            (None, None) => seeds,
        };
        sweep_doc.insert(
            "replications".into(),
            toml::Value::Integer(to_i64(replications)),
        );
        places.push((
            key("replications"),
            if test_seeds.is_some() && options.seeds.is_none() {
                at(&here, "seeds")
            } else {
                key("seeds")
            },
        ));
        for (section, entries) in [
            ("set", &sections.set),
            ("axes", &sections.axes),
            ("random", &sections.random),
            ("cases", &sections.cases),
        ] {
            if entries.is_empty() {
                continue;
            }
            let mut table = toml::Table::new();
            for e in entries {
                table.insert(e.key.clone(), e.value.clone());
                places.push((key(section).key(&e.key), e.origin.clone()));
            }
            sweep_doc.insert(section.into(), toml::Value::Table(table));
        }
        let relocate = |path: &KeyPath| -> KeyPath {
            let best = places
                .iter()
                .filter(|(from, _)| path.starts_with(from))
                .max_by_key(|(from, _)| from.segments().len());
            match best {
                Some((from, to)) => to.clone().join(&path.segments()[from.segments().len()..]),
                None => here.clone().join(path.segments()),
            }
        };
        let test_ctx = Ctx {
            file,
            text: locator.as_ref(),
            relocate: Some(&relocate),
        };
        let sweep = sweep::parse(&sweep_doc, &test_ctx, base_dir)?;

        let mut raw = programme_criteria.clone();
        let mut skipped = Vec::new();
        criteria_tables(t, &here, &c, &mut raw, &mut skipped)?;
        if raw.is_empty() {
            return Err(c.err(
                &here,
                "the test has no criterion: add [criteria.NAME] for the programme or [tests.criteria.NAME] here",
            ));
        }
        let criteria = raw
            .iter()
            .map(|r| criterion(r, &sweep, &c))
            .collect::<Result<Vec<_>, _>>()?;
        tests.push(Test {
            name,
            description: test_description,
            sweep,
            criteria,
            skipped,
            scenario_path,
        });
    }
    let runs = tests
        .iter()
        .fold(0u64, |n, t| n.saturating_add(t.sweep.len()));
    if runs > sweep::MAX_RUNS {
        return Err(c.err(
            &key("seeds"),
            format!(
                "the programme has {runs} runs in all, more than the limit of {}: give fewer seeds or tests, or split it",
                sweep::MAX_RUNS
            ),
        ));
    }
    Ok(Programme {
        file: file.to_owned(),
        text: text.map(str::to_owned),
        name,
        description,
        seed,
        seeds,
        tests,
        base_dir: base_dir.to_path_buf(),
    })
}

#[cfg(test)]
mod tests;
