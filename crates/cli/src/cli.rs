//! The command line: subcommands and their options (clap derive).

use std::path::PathBuf;

use antislip_hil::Fault;
use clap::{Args, Parser, Subcommand, ValueEnum};

pub use crate::safety::EXIT_CODES;

/// Railway wheel-slide protection: simulate braking runs, log them to MCAP,
/// compare controllers and plot the paper's figures.
#[derive(Debug, Parser)]
#[command(
    name = "antislip",
    version,
    propagate_version = true,
    max_term_width = 100,
    after_help = EXIT_CODES
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario, write its MCAP log and print the metrics.
    #[command(after_help = EXIT_CODES)]
    Run(RunArgs),
    /// Run several controllers or scenarios and print their metrics side by side.
    #[command(after_help = EXIT_CODES)]
    Compare(CompareArgs),
    /// Validate scenario files without running them.
    #[command(after_help = EXIT_CODES)]
    Check(CheckArgs),
    /// Print an adhesion curve's peak and a table of its values.
    #[command(after_help = EXIT_CODES)]
    Curve(CurveArgs),
    /// Draw the paper's figures (5–9) from one or more logs.
    #[command(after_help = EXIT_CODES)]
    Plot(PlotArgs),
    /// Show the channels, schemas, counts, time range and metadata of a log.
    #[command(after_help = EXIT_CODES)]
    Inspect(InspectArgs),
    /// Run every variant of a sweep file on all cores; write one row per run (Parquet).
    #[command(after_help = EXIT_CODES)]
    Sweep(SweepArgs),
    /// Summarise a sweep's Parquet table: counts and quantiles per group.
    #[command(after_help = EXIT_CODES)]
    Summarise(SummariseArgs),
    /// Run a WSP type-test programme: each test over N seeds, each criterion
    /// judged on the worst seed (exit 1 when a criterion fails).
    #[command(after_help = SUITE_EXIT)]
    Suite(SuiteArgs),
    /// List the scenarios, sweeps and programmes here, each with its description.
    #[command(after_help = EXIT_CODES)]
    List(ListArgs),
    /// Run the scenario's car on a hardware-in-the-loop bench: its brake
    /// control is a controller in another process (`antislip ecu`), over UDP.
    #[command(after_help = EXIT_CODES)]
    Hil(HilArgs),
    /// Run the scenario's car unit as a bench's controller (the other side
    /// of `antislip hil`), over UDP on 127.0.0.1.
    #[command(after_help = EXIT_CODES)]
    Ecu(EcuArgs),
    /// Export a scenario as an FMI 2.0 co-simulation FMU: the controller or the car.
    #[command(after_help = EXIT_CODES)]
    Fmu(FmuArgs),
}

/// The exit status of `antislip suite`, as its help prints it.
/// The codes are those of [`EXIT_CODES`], every command's.
pub const SUITE_EXIT: &str = "Exit status: 0 every criterion of every test passed; 1 a criterion failed \
(or, with --rerun, failed on that seed; with --compare, the table was written whatever failed: 0); \
2 a usage error: a bad option, an invalid programme file, an output that is one of the inputs or \
that another process is writing (nothing ran, nothing was written); 3 the runs finished but a \
result could not be written; 130, 143, 129 stopped by SIGINT (Ctrl-C), SIGTERM, SIGHUP (128 + the \
signal: the runs in progress finish, nothing is written; a second signal quits at once).";

/// Changes applied to a scenario file before it is validated.
#[derive(Debug, Clone, Default, Args)]
pub struct ScenarioOptions {
    /// Seed of every random stream (the same as `--set seed=N`).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Override a scenario field: a dotted key and a TOML value, e.g.
    /// `--set controller.kind=smc --set simulation.duration_s=3`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
}

impl ScenarioOptions {
    /// The overrides as the simulator takes them, `--seed` last so it wins.
    pub fn overrides(&self) -> Vec<(String, String)> {
        let mut all = self.set.clone();
        if let Some(seed) = self.seed {
            all.push(("seed".to_owned(), seed.to_string()));
        }
        all
    }
}

fn parse_key_value(s: &str) -> Result<(String, String), String> {
    let (key, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not KEY=VALUE (for example controller.kind=smc)"))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("`{s}` has an empty key"));
    }
    Ok((key.to_owned(), value.trim().to_owned()))
}

/// `antislip run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file (TOML).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Where to write the MCAP log [default: the scenario's file stem with
    /// `.mcap`, in the current directory].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Do not write a log (only the summary).
    #[arg(long, conflicts_with = "output")]
    pub no_log: bool,
    /// Print the summary as JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario_options: ScenarioOptions,
}

/// `antislip compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// One or more scenario files (TOML).
    #[arg(value_name = "SCENARIO.toml", required = true)]
    pub scenarios: Vec<PathBuf>,
    /// A controller to run each scenario with (repeat for several); without
    /// it each scenario runs with its own controller.
    #[arg(short, long = "controller", value_name = "NAME")]
    pub controllers: Vec<ControllerChoice>,
    /// Directory for the logs, named `<scenario>[-<controller>].mcap`.
    #[arg(short, long, value_name = "DIR", default_value = ".")]
    pub output_dir: PathBuf,
    /// Do not write logs.
    #[arg(long)]
    pub no_log: bool,
    /// Print the summaries as a JSON array on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario_options: ScenarioOptions,
}

/// A controller for `compare --controller`: a kind, optionally with its
/// discretisation (otherwise the scenario's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerChoice {
    /// No anti-slip: the demand goes straight to the brake.
    None,
    /// Classic SMC, the scenario's discretisation.
    Smc,
    /// Classic SMC, forward Euler.
    SmcExplicit,
    /// Classic SMC, backward Euler.
    SmcImplicit,
    /// Super-twisting SMC (the paper's), the scenario's discretisation.
    Stsmc,
    /// Super-twisting SMC, forward Euler.
    StsmcExplicit,
    /// Super-twisting SMC, backward Euler.
    StsmcImplicit,
    /// Rule-based wheel-slide protection.
    RuleBased,
}

impl ControllerChoice {
    /// The name as given on the command line (and used in log names).
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Smc => "smc",
            Self::SmcExplicit => "smc-explicit",
            Self::SmcImplicit => "smc-implicit",
            Self::Stsmc => "stsmc",
            Self::StsmcExplicit => "stsmc-explicit",
            Self::StsmcImplicit => "stsmc-implicit",
            Self::RuleBased => "rule-based",
        }
    }

    /// The scenario overrides that select this controller.
    pub fn overrides(self) -> Vec<(String, String)> {
        let (kind, discretisation) = match self {
            Self::None => ("none", None),
            Self::Smc => ("smc", None),
            Self::SmcExplicit => ("smc", Some("explicit")),
            Self::SmcImplicit => ("smc", Some("implicit")),
            Self::Stsmc => ("stsmc", None),
            Self::StsmcExplicit => ("stsmc", Some("explicit")),
            Self::StsmcImplicit => ("stsmc", Some("implicit")),
            Self::RuleBased => ("rule-based", None),
        };
        let mut overrides = vec![("controller.kind".to_owned(), format!("\"{kind}\""))];
        if let Some(d) = discretisation {
            overrides.push(("controller.discretisation".to_owned(), format!("\"{d}\"")));
        }
        overrides
    }
}

/// `antislip check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// One or more scenario files (TOML).
    #[arg(value_name = "SCENARIO.toml", required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Print the result as JSON on stdout.
    #[arg(long, conflicts_with = "resolved")]
    pub json: bool,
    /// Print each scenario as the simulator reads it, every default filled
    /// in (TOML on stdout: a valid scenario file, giving the same run).
    #[arg(long)]
    pub resolved: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario_options: ScenarioOptions,
}

/// `antislip list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// The directory holding `scenarios/`, `sweeps/` and `suites/`.
    #[arg(value_name = "DIR", default_value = ".")]
    pub dir: PathBuf,
    /// Print the list as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `antislip curve`.
#[derive(Debug, Args)]
pub struct CurveArgs {
    /// A preset (dry, wet, ice, dry-moving, wet-moving, ice-moving) or the
    /// double-exponential parameters `c1,c2,a,b`; several give one column each.
    #[arg(value_name = "CURVE", required = true, allow_hyphen_values = false)]
    pub curves: Vec<String>,
    /// The largest slip velocity of the table [m/s].
    #[arg(long, value_name = "M_S", default_value_t = 5.0)]
    pub max_slip: f64,
    /// Rows of the table (slip velocities from 0 to --max-slip).
    #[arg(long, value_name = "N", default_value_t = 11, value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub points: u32,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Image format of `antislip plot`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum PlotFormat {
    /// PNG bitmaps.
    #[default]
    Png,
    /// SVG vector images.
    Svg,
}

impl PlotFormat {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Png => "png",
            Self::Svg => "svg",
        }
    }
}

/// `antislip plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// One or more MCAP logs written by `antislip run` or `compare`; several
    /// are overlaid.
    #[arg(value_name = "LOG.mcap", required = true)]
    pub logs: Vec<PathBuf>,
    /// Directory for the figures (created if missing).
    #[arg(short, long, value_name = "DIR", default_value = ".")]
    pub output_dir: PathBuf,
    /// Image format.
    #[arg(long, value_enum, default_value_t = PlotFormat::Png)]
    pub format: PlotFormat,
    /// Figure width \[px\].
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(200..=10_000))]
    pub width: u32,
    /// Figure height \[px\].
    #[arg(long, default_value_t = 800, value_parser = clap::value_parser!(u32).range(200..=10_000))]
    pub height: u32,
    /// Draw from this simulated time on \[s\] (default: the log's start).
    #[arg(long, value_name = "S", value_parser = parse_time)]
    pub from: Option<f64>,
    /// Draw up to this simulated time \[s\] (default: the log's end).
    #[arg(long, value_name = "S", value_parser = parse_time)]
    pub to: Option<f64>,
}

fn parse_time(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!(
            "`{s}` is not a time in seconds (a finite number >= 0)"
        )),
    }
}

/// `antislip inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The MCAP log.
    #[arg(value_name = "LOG.mcap")]
    pub log: PathBuf,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Print long metadata values (the scenario text) in full.
    #[arg(long)]
    pub full: bool,
}

/// Which groups and metrics a summary shows.
#[derive(Debug, Clone, Default, Args)]
pub struct SummaryOptions {
    /// Group by this column (repeat for several; e.g. `--by law --by track`).
    #[arg(long = "by", value_name = "COLUMN")]
    pub by: Vec<String>,
    /// Metrics to summarise (comma-separated or repeated) [default:
    /// adhesion_utilisation, wheel_lock_time_above_cut_out_s, max_slip_m_s].
    #[arg(long = "metrics", value_name = "METRIC", value_delimiter = ',', num_args = 1..)]
    pub metrics: Vec<String>,
    /// Also draw each metric's distribution per group (empirical CDFs, one
    /// panel per metric) into this file (.png or .svg).
    #[arg(long, value_name = "FILE.png|svg")]
    pub plot: Option<PathBuf>,
}

/// `antislip sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML).
    #[arg(value_name = "SWEEP.toml")]
    pub sweep: PathBuf,
    /// The Parquet table of results, written atomically (complete or absent).
    /// With `--only`: an existing table is compared with the re-run row, a
    /// missing one is written with that row alone.
    #[arg(
        short,
        long,
        value_name = "FILE.parquet",
        required_unless_present = "only"
    )]
    pub output: Option<PathBuf>,
    /// Also write the table as CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// Skip the runs already in the output (same sweep: checked), run the rest.
    #[arg(long, conflicts_with = "only")]
    pub resume: bool,
    /// Re-run the one variant with this index and print its row.
    #[arg(long, value_name = "INDEX")]
    pub only: Option<u64>,
    /// With --only: also write that run's full MCAP log (what `antislip
    /// run` writes), atomically.
    #[arg(long, value_name = "LOG.mcap", requires = "only")]
    pub log: Option<PathBuf>,
    /// Stop at the first failed variant and exit 1 (the rows done are
    /// written); without it a failure is a row and the exit code is 0.
    #[arg(long)]
    pub fail_fast: bool,
    /// Threads [default: every core]; 1 runs a plain loop on this thread.
    #[arg(short, long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Print per-group quantiles of metrics after the sweep.
    #[arg(long)]
    pub summary: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub summary_options: SummaryOptions,
    /// Print the result (the summary, or the `--only` row) as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// A change to the base scenario of every run, as if in the file's
    /// `[set]` (replacing the same key there; an axis or case that sets
    /// the key still wins): a dotted key and a TOML value (repeatable),
    /// e.g. `--set controller.kind=rule-based`. Recorded in the table's
    /// metadata; `--resume` needs the same changes.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
    /// Runs per grid point, replacing the file's `replications` (seeds
    /// derived per replication; 1 to 1000000). Raising it and `--resume`
    /// adds runs and keeps the rows done.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=antislip_sweep::sweep::MAX_RUNS))]
    pub replications: Option<u64>,
}

/// `antislip summarise`.
#[derive(Debug, Args)]
pub struct SummariseArgs {
    /// A Parquet table written by `antislip sweep` (or Python's `to_parquet`).
    #[arg(value_name = "FILE.parquet")]
    pub table: PathBuf,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub summary_options: SummaryOptions,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `antislip suite`.
#[derive(Debug, Clone, Args)]
pub struct SuiteArgs {
    /// The programme file (TOML; see `antislip_sweep::suite`).
    #[arg(
        value_name = "PROGRAMME.toml",
        default_value = "suites/en15595-style.toml"
    )]
    pub programme: PathBuf,
    /// Seeds per test (and grid point), replacing the programme's `seeds`
    /// (1 to 1000000, `antislip_sweep::sweep::MAX_RUNS`, the limit of runs of
    /// a sweep file and a programme too).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=antislip_sweep::sweep::MAX_RUNS))]
    pub seeds: Option<u64>,
    /// A change to every test's scenario, applied after the programme's:
    /// a dotted key and a TOML value (repeatable), e.g.
    /// `--set controller.kind=rule-based`.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
    /// Run only this test (repeat for several).
    #[arg(long = "test", value_name = "NAME")]
    pub tests: Vec<String>,
    /// Print the results as JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write the self-contained HTML report (figures inline, works offline),
    /// atomically: complete or absent.
    #[arg(long, value_name = "REPORT.html", conflicts_with_all = ["rerun", "compare"])]
    pub html: Option<PathBuf>,
    /// Threads [default: every core].
    #[arg(short, long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Re-run one row, TEST:INDEX (the index of the report and --json), write
    /// its MCAP log (-o) and print its values against the criteria.
    #[arg(long, value_name = "TEST:INDEX", value_parser = parse_rerun, conflicts_with = "compare")]
    pub rerun: Option<(String, u64)>,
    /// The log of --rerun [default: TEST-INDEX.mcap].
    #[arg(short, long, value_name = "LOG.mcap", requires = "rerun")]
    pub output: Option<PathBuf>,
    /// Run the programme for every strategy: every law of the controller
    /// crate (STSMC and SMC, implicit and explicit; the rule-based WSP with
    /// its simple and its full phases; perturbation and sliding-mode
    /// extremum seeking; the disturbance observer; no WSP), each with ideal
    /// actuation and with pneumatic valves, and print a Markdown table.
    #[arg(long)]
    pub compare: bool,
    /// With --compare: write the Markdown table to this file (atomically)
    /// as well as printing it.
    #[arg(long, value_name = "FILE.md", requires = "compare")]
    pub markdown: Option<PathBuf>,
}

fn parse_rerun(s: &str) -> Result<(String, u64), String> {
    let (test, index) = s
        .rsplit_once(':')
        .ok_or_else(|| format!("`{s}` is not TEST:INDEX (for example low-adhesion:3)"))?;
    let index = index
        .parse::<u64>()
        .map_err(|_| format!("`{index}` in `{s}` is not a row index (0, 1, …)"))?;
    if test.is_empty() {
        return Err(format!("`{s}` has no test name before the colon"));
    }
    Ok((test.to_owned(), index))
}

/// A `--fault` of `antislip hil` (see [`antislip_hil::Fault`]'s syntax).
fn parse_fault(s: &str) -> Result<Fault, String> {
    s.parse()
}

/// The bench's default UDP port on 127.0.0.1.
pub const DEFAULT_PORT: u16 = 47100;

/// `antislip ecu`.
#[derive(Debug, Args)]
pub struct EcuArgs {
    /// The scenario whose car unit (its `[controller]`, `[estimator]`,
    /// `[speed_estimator]` … as `antislip run` builds it) runs here.
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// The UDP port on 127.0.0.1 to listen on.
    #[arg(long, value_name = "PORT", default_value_t = DEFAULT_PORT)]
    pub port: u16,
    /// Exit when nothing has arrived for this long, in seconds (0: wait for ever).
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub idle_timeout_s: f64,
    /// Print what was served as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario_options: ScenarioOptions,
}

/// `antislip hil`.
#[derive(Debug, Args)]
pub struct HilArgs {
    /// The scenario whose car (vehicle, rail, sensors, actuation) the bench
    /// simulates; its brake control runs elsewhere.
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// The controller's UDP port on 127.0.0.1 (refused with --in-process,
    /// which has no UDP).
    #[arg(long, value_name = "PORT", default_value_t = DEFAULT_PORT, conflicts_with = "in_process")]
    pub port: u16,
    /// Lock-step (the default): the plant waits for the reply to each
    /// period; deterministic.
    #[arg(long, conflicts_with = "wall_clock")]
    pub lock_step: bool,
    /// Wall-clock: each period starts at its absolute deadline k·h (1 kHz
    /// for h = 1 ms); a reply later than --window-us is missing.
    #[arg(long)]
    pub wall_clock: bool,
    /// Wall-clock mode: the reply's window after the period's start, in µs
    /// (refused without --wall-clock).
    #[arg(
        long,
        value_name = "US",
        default_value_t = 800,
        requires = "wall_clock"
    )]
    pub window_us: u64,
    /// Lock-step mode over UDP: how long to wait for one reply before it
    /// counts as missing, in seconds (refused with --wall-clock or
    /// --in-process, which never wait).
    #[arg(long, value_name = "S", default_value_t = 5.0, conflicts_with_all = ["wall_clock", "in_process"])]
    pub timeout_s: f64,
    /// d: apply the reply to period k at period k + d (a bus and
    /// actuation delay).
    #[arg(long, value_name = "D", default_value_t = 0)]
    pub delay_periods: u64,
    /// Periods the last fresh command is held before the watchdog trips
    /// to the safe state (the demand without WSP).
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    pub hold_periods: u64,
    /// Inject a link fault: KIND@START_S[+PERIODS], KIND one of
    /// lost-sense, lost-reply, late-reply, frozen-seq, silent (repeatable).
    #[arg(long = "fault", value_name = "FAULT", value_parser = parse_fault)]
    pub faults: Vec<Fault>,
    /// Run the controller in this process (the scenario's car unit behind
    /// the same frames, no UDP): the in-process comparison run.
    #[arg(long)]
    pub in_process: bool,
    /// Ask for SCHED_FIFO at this priority in wall-clock mode (a warning
    /// when not permitted; 0: do not ask; refused without --wall-clock).
    #[arg(long, value_name = "P", default_value_t = 10, requires = "wall_clock")]
    pub fifo_priority: i32,
    /// Write the run's MCAP log here (as `antislip run -o`; the bench's
    /// counts and events in its `hil` metadata record). No log without it.
    #[arg(short, long, value_name = "LOG.mcap")]
    pub output: Option<PathBuf>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario_options: ScenarioOptions,
}

/// Which FMU to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FmuPart {
    /// The car's brake control: tacho speeds, accelerometer, ground speed,
    /// demand, measured torques in; torque commands, the speed estimate
    /// and its bound, health and diagnostics out.
    Controller,
    /// The simulated car (vehicle, rail, sensors with faults, actuation):
    /// the commands in; what the sensors read and the truth out, the
    /// metrics at the end (`results_path`).
    Car,
}

/// `antislip fmu`'s arguments.
#[derive(Debug, Args)]
pub struct FmuArgs {
    /// The scenario file (TOML), bundled as `resources/scenario.toml`.
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Which part of the loop the FMU is.
    #[arg(long, value_enum)]
    pub part: FmuPart,
    /// The FMU to write.
    #[arg(short, long, value_name = "OUT.fmu")]
    pub output: PathBuf,
    /// The FMU's shared library [default: $ANTISLIP_FMI_LIBRARY, else
    /// `libantislip_fmi.so` beside this executable, which
    /// `cargo build -p antislip-fmi` writes].
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
    /// The scenario's changes (`--seed`, `--set`), bundled with it.
    #[command(flatten)]
    pub scenario_options: ScenarioOptions,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn key_values_split_at_the_first_equals_sign() {
        assert_eq!(
            parse_key_value("a.b = \"x=y\"").unwrap(),
            ("a.b".to_owned(), "\"x=y\"".to_owned())
        );
        assert!(parse_key_value("novalue").is_err());
        assert!(parse_key_value("=3").is_err());
    }

    #[test]
    fn the_seed_option_comes_last() {
        let o = ScenarioOptions {
            seed: Some(7),
            set: vec![("seed".into(), "3".into())],
        };
        assert_eq!(
            o.overrides().last().unwrap(),
            &("seed".to_owned(), "7".to_owned())
        );
    }

    #[test]
    fn controller_choices_map_to_kind_and_discretisation() {
        let o = ControllerChoice::StsmcExplicit.overrides();
        assert_eq!(o[0], ("controller.kind".into(), "\"stsmc\"".into()));
        assert_eq!(
            o[1],
            ("controller.discretisation".into(), "\"explicit\"".into())
        );
        assert_eq!(ControllerChoice::Smc.overrides().len(), 1);
        for c in ControllerChoice::value_variants() {
            assert_eq!(c.to_possible_value().unwrap().get_name(), c.name());
        }
    }
}
