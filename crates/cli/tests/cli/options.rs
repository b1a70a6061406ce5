//! Every documented option of every sub-command has an effect or is
//! refused (issue 25: "an option no code reads must not exist").
//!
//! [`CASES`] holds, for each (sub-command, option) of clap's command tree,
//! an invocation without and one with the option and what must differ
//! between them (the exit status, stdout, a JSON value of stdout, the
//! files written), or an invocation that must be refused (exit 2, the
//! option named), or the name of the test elsewhere that checks its
//! effect (checked to exist). `every_option_is_in_the_table` fails when
//! clap has an option the table lacks (or the table one clap lacks).
//!
//! Each invocation runs in a fresh scratch directory (its working
//! directory) that holds `old.parquet`, a complete table of `{sweep}`.
//! Placeholders: `{small}` the 1.5 s fixture scenario, `{sweep}` a 4-run
//! sweep of it, `{failing}` a sweep with failing rows, `{prog}` a 3-run
//! programme, `{log}` a log of `{small}`, `{table}` the sweep's table,
//! `{dir}` a directory with one scenario.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use antislip_cli::cli::Cli;
use clap::CommandFactory;
use serde_json::Value;

use crate::common::{antislip, manifest_dir, write};

/// What is compared between the invocation without and with the option.
#[derive(Debug, Clone, Copy)]
enum Look {
    /// The exit status.
    Exit,
    /// Stdout, byte for byte (for commands whose output is deterministic).
    Stdout,
    /// The value at this JSON pointer of stdout.
    Json(&'static str),
    /// Whether stdout is JSON.
    IsJson,
    /// Whether stdout holds this text.
    Has(&'static str),
    /// Every file written in the working directory: its path and bytes.
    Tree,
    /// The paths of the files written in the working directory.
    Names,
}

#[derive(Debug)]
enum Effect {
    /// `without` and `with` differ in `look`.
    Differs {
        without: &'static [&'static str],
        with: &'static [&'static str],
        look: Look,
    },
    /// Exits 2 naming the option (an option that does nothing here).
    Refused(&'static [&'static str]),
    /// Its effect is checked by this test function in this test file
    /// (for the bench's UDP side, which needs two processes).
    Elsewhere(&'static str, &'static str),
    /// One of the scenario options (`--seed`, `--set`), flattened from one
    /// struct and read by one function for every command: its effect is
    /// checked on the commands this table runs it on.
    Shared,
}

struct Case {
    command: &'static str,
    option: &'static str,
    effect: Effect,
}

const fn d(
    command: &'static str,
    option: &'static str,
    without: &'static [&'static str],
    with: &'static [&'static str],
    look: Look,
) -> Case {
    Case {
        command,
        option,
        effect: Effect::Differs {
            without,
            with,
            look,
        },
    }
}

const fn r(command: &'static str, option: &'static str, args: &'static [&'static str]) -> Case {
    Case {
        command,
        option,
        effect: Effect::Refused(args),
    }
}

use Look::{Exit, Has, IsJson, Json, Names, Stdout, Tree};

const CASES: &[Case] = &[
    // run
    d(
        "run",
        "output",
        &["run", "{small}"],
        &["run", "{small}", "-o", "x.mcap"],
        Names,
    ),
    d(
        "run",
        "no-log",
        &["run", "{small}"],
        &["run", "{small}", "--no-log"],
        Names,
    ),
    d(
        "run",
        "json",
        &["run", "{small}", "--no-log"],
        &["run", "{small}", "--no-log", "--json"],
        IsJson,
    ),
    d(
        "run",
        "seed",
        &[
            "run",
            "{small}",
            "--no-log",
            "--json",
            "--set",
            "sensors.speed_noise_m_s=0.02",
        ],
        &[
            "run",
            "{small}",
            "--no-log",
            "--json",
            "--set",
            "sensors.speed_noise_m_s=0.02",
            "--seed",
            "9",
        ],
        Json("/metrics/rms_error_to_reference_m_s"),
    ),
    d(
        "run",
        "set",
        &["run", "{small}", "--no-log", "--json"],
        &[
            "run",
            "{small}",
            "--no-log",
            "--json",
            "--set",
            "simulation.duration_s=0.5",
        ],
        Json("/final_time_s"),
    ),
    // compare
    d(
        "compare",
        "controller",
        &["compare", "{small}", "--no-log"],
        &["compare", "{small}", "--no-log", "-c", "smc"],
        Stdout,
    ),
    d(
        "compare",
        "output-dir",
        &["compare", "{small}"],
        &["compare", "{small}", "-o", "logs"],
        Names,
    ),
    d(
        "compare",
        "no-log",
        &["compare", "{small}"],
        &["compare", "{small}", "--no-log"],
        Names,
    ),
    d(
        "compare",
        "json",
        &["compare", "{small}", "--no-log"],
        &["compare", "{small}", "--no-log", "--json"],
        IsJson,
    ),
    d(
        "compare",
        "seed",
        &[
            "compare",
            "{small}",
            "--no-log",
            "--set",
            "sensors.speed_noise_m_s=0.02",
        ],
        &[
            "compare",
            "{small}",
            "--no-log",
            "--set",
            "sensors.speed_noise_m_s=0.02",
            "--seed",
            "9",
        ],
        Stdout,
    ),
    d(
        "compare",
        "set",
        &["compare", "{small}", "--no-log"],
        &[
            "compare",
            "{small}",
            "--no-log",
            "--set",
            "simulation.duration_s=0.5",
        ],
        Stdout,
    ),
    // check
    d(
        "check",
        "json",
        &["check", "{small}"],
        &["check", "{small}", "--json"],
        IsJson,
    ),
    d(
        "check",
        "resolved",
        &["check", "{small}"],
        &["check", "{small}", "--resolved"],
        Stdout,
    ),
    d(
        "check",
        "seed",
        &["check", "{small}", "--resolved"],
        &["check", "{small}", "--resolved", "--seed", "9"],
        Stdout,
    ),
    d(
        "check",
        "set",
        &["check", "{small}", "--resolved"],
        &[
            "check",
            "{small}",
            "--resolved",
            "--set",
            "simulation.duration_s=0.5",
        ],
        Stdout,
    ),
    // curve
    d(
        "curve",
        "max-slip",
        &["curve", "dry"],
        &["curve", "dry", "--max-slip", "2"],
        Stdout,
    ),
    d(
        "curve",
        "points",
        &["curve", "dry"],
        &["curve", "dry", "--points", "3"],
        Stdout,
    ),
    d(
        "curve",
        "json",
        &["curve", "dry"],
        &["curve", "dry", "--json"],
        IsJson,
    ),
    // plot
    d(
        "plot",
        "output-dir",
        &["plot", "{log}"],
        &["plot", "{log}", "-o", "figs"],
        Names,
    ),
    d(
        "plot",
        "format",
        &["plot", "{log}"],
        &["plot", "{log}", "--format", "svg"],
        Names,
    ),
    d(
        "plot",
        "width",
        &["plot", "{log}"],
        &["plot", "{log}", "--width", "600"],
        Tree,
    ),
    d(
        "plot",
        "height",
        &["plot", "{log}"],
        &["plot", "{log}", "--height", "500"],
        Tree,
    ),
    d(
        "plot",
        "from",
        &["plot", "{log}"],
        &["plot", "{log}", "--from", "0.5"],
        Tree,
    ),
    d(
        "plot",
        "to",
        &["plot", "{log}"],
        &["plot", "{log}", "--to", "1"],
        Tree,
    ),
    // inspect
    d(
        "inspect",
        "json",
        &["inspect", "{log}"],
        &["inspect", "{log}", "--json"],
        IsJson,
    ),
    d(
        "inspect",
        "full",
        &["inspect", "{log}"],
        &["inspect", "{log}", "--full"],
        Stdout,
    ),
    // sweep
    d(
        "sweep",
        "output",
        &["sweep", "{sweep}", "-o", "t.parquet"],
        &["sweep", "{sweep}", "-o", "u.parquet"],
        Names,
    ),
    d(
        "sweep",
        "csv",
        &["sweep", "{sweep}", "-o", "t.parquet"],
        &["sweep", "{sweep}", "-o", "t.parquet", "--csv", "t.csv"],
        Names,
    ),
    d(
        "sweep",
        "resume",
        &["sweep", "{sweep}", "-o", "old.parquet", "--json"],
        &[
            "sweep",
            "{sweep}",
            "-o",
            "old.parquet",
            "--json",
            "--resume",
        ],
        Json("/resumed"),
    ),
    d(
        "sweep",
        "only",
        &["sweep", "{sweep}", "-o", "t.parquet"],
        &["sweep", "{sweep}", "--only", "1"],
        Names,
    ),
    d(
        "sweep",
        "log",
        &["sweep", "{sweep}", "--only", "1"],
        &["sweep", "{sweep}", "--only", "1", "--log", "row.mcap"],
        Names,
    ),
    d(
        "sweep",
        "fail-fast",
        &["sweep", "{failing}", "-o", "t.parquet", "-j", "1"],
        &[
            "sweep",
            "{failing}",
            "-o",
            "t.parquet",
            "-j",
            "1",
            "--fail-fast",
        ],
        Exit,
    ),
    d(
        "sweep",
        "jobs",
        &["sweep", "{sweep}", "-o", "t.parquet", "--json"],
        &["sweep", "{sweep}", "-o", "t.parquet", "--json", "-j", "7"],
        Json("/jobs"),
    ),
    d(
        "sweep",
        "summary",
        &["sweep", "{sweep}", "-o", "t.parquet", "--json"],
        &["sweep", "{sweep}", "-o", "t.parquet", "--json", "--summary"],
        Json("/summary"),
    ),
    d(
        "sweep",
        "by",
        &["sweep", "{sweep}", "-o", "t.parquet", "--json", "--summary"],
        &[
            "sweep",
            "{sweep}",
            "-o",
            "t.parquet",
            "--json",
            "--summary",
            "--by",
            "controller.kind",
        ],
        Json("/summary"),
    ),
    d(
        "sweep",
        "metrics",
        &["sweep", "{sweep}", "-o", "t.parquet", "--json", "--summary"],
        &[
            "sweep",
            "{sweep}",
            "-o",
            "t.parquet",
            "--json",
            "--summary",
            "--metrics",
            "max_slip_m_s",
        ],
        Json("/summary"),
    ),
    d(
        "sweep",
        "plot",
        &["sweep", "{sweep}", "-o", "t.parquet"],
        &["sweep", "{sweep}", "-o", "t.parquet", "--plot", "d.png"],
        Names,
    ),
    d(
        "sweep",
        "json",
        &["sweep", "{sweep}", "-o", "t.parquet"],
        &["sweep", "{sweep}", "-o", "t.parquet", "--json"],
        IsJson,
    ),
    d(
        "sweep",
        "set",
        &["sweep", "{sweep}", "--only", "1", "--json"],
        &[
            "sweep",
            "{sweep}",
            "--only",
            "1",
            "--json",
            "--set",
            "simulation.duration_s=0.1",
        ],
        Stdout,
    ),
    d(
        "sweep",
        "replications",
        &["sweep", "{sweep}", "-o", "t.parquet", "--json"],
        &[
            "sweep",
            "{sweep}",
            "-o",
            "t.parquet",
            "--json",
            "--replications",
            "1",
        ],
        Json("/runs"),
    ),
    // summarise
    d(
        "summarise",
        "by",
        &["summarise", "{table}"],
        &["summarise", "{table}", "--by", "controller.kind"],
        Stdout,
    ),
    d(
        "summarise",
        "metrics",
        &["summarise", "{table}"],
        &["summarise", "{table}", "--metrics", "max_slip_m_s"],
        Stdout,
    ),
    d(
        "summarise",
        "plot",
        &["summarise", "{table}"],
        &["summarise", "{table}", "--plot", "d.png"],
        Names,
    ),
    d(
        "summarise",
        "json",
        &["summarise", "{table}"],
        &["summarise", "{table}", "--json"],
        IsJson,
    ),
    // suite
    d(
        "suite",
        "seeds",
        &["suite", "{prog}", "--json"],
        &["suite", "{prog}", "--json", "--seeds", "2"],
        Json("/runs"),
    ),
    d(
        "suite",
        "set",
        &["suite", "{prog}", "--json"],
        &[
            "suite",
            "{prog}",
            "--json",
            "--set",
            "simulation.duration_s=0.2",
        ],
        Json("/tests/0/rows"),
    ),
    d(
        "suite",
        "test",
        &["suite", "{prog}", "--json"],
        &["suite", "{prog}", "--json", "--test", "dry"],
        Json("/runs"),
    ),
    d(
        "suite",
        "json",
        &["suite", "{prog}"],
        &["suite", "{prog}", "--json"],
        IsJson,
    ),
    d(
        "suite",
        "html",
        &["suite", "{prog}"],
        &["suite", "{prog}", "--html", "r.html"],
        Names,
    ),
    d(
        "suite",
        "jobs",
        &["suite", "{prog}", "--json"],
        &["suite", "{prog}", "--json", "-j", "7"],
        Json("/jobs"),
    ),
    d(
        "suite",
        "rerun",
        &["suite", "{prog}"],
        &["suite", "{prog}", "--rerun", "dry:0"],
        Names,
    ),
    d(
        "suite",
        "output",
        &["suite", "{prog}", "--rerun", "dry:0"],
        &["suite", "{prog}", "--rerun", "dry:0", "-o", "row.mcap"],
        Names,
    ),
    d(
        "suite",
        "compare",
        &["suite", "{prog}", "--test", "dry"],
        &["suite", "{prog}", "--test", "dry", "--compare"],
        Has("| "),
    ),
    d(
        "suite",
        "markdown",
        &["suite", "{prog}", "--test", "dry", "--compare"],
        &[
            "suite",
            "{prog}",
            "--test",
            "dry",
            "--compare",
            "--markdown",
            "t.md",
        ],
        Names,
    ),
    // list
    d(
        "list",
        "json",
        &["list", "{dir}"],
        &["list", "{dir}", "--json"],
        IsJson,
    ),
    // hil (in-process; the UDP side is tests/hil.rs's)
    r(
        "hil",
        "port",
        &["hil", "{small}", "--in-process", "--port", "47999"],
    ),
    r(
        "hil",
        "lock-step",
        &[
            "hil",
            "{small}",
            "--in-process",
            "--lock-step",
            "--wall-clock",
        ],
    ),
    d(
        "hil",
        "wall-clock",
        &["hil", "{small}", "--in-process", "--json"],
        &["hil", "{small}", "--in-process", "--json", "--wall-clock"],
        Json("/bench/mode"),
    ),
    r(
        "hil",
        "window-us",
        &["hil", "{small}", "--in-process", "--window-us", "500"],
    ),
    r(
        "hil",
        "timeout-s",
        &["hil", "{small}", "--in-process", "--timeout-s", "1"],
    ),
    d(
        "hil",
        "delay-periods",
        &["hil", "{small}", "--in-process", "--json"],
        &[
            "hil",
            "{small}",
            "--in-process",
            "--json",
            "--delay-periods",
            "3",
        ],
        Json("/bench/delay_periods"),
    ),
    d(
        "hil",
        "hold-periods",
        &[
            "hil",
            "{small}",
            "--in-process",
            "--json",
            "--fault",
            "silent@0.5+20",
        ],
        &[
            "hil",
            "{small}",
            "--in-process",
            "--json",
            "--fault",
            "silent@0.5+20",
            "--hold-periods",
            "1",
        ],
        Json("/bench/held_periods"),
    ),
    d(
        "hil",
        "fault",
        &["hil", "{small}", "--in-process", "--json"],
        &[
            "hil",
            "{small}",
            "--in-process",
            "--json",
            "--fault",
            "silent@0.5+20",
        ],
        Json("/bench/silent_periods"),
    ),
    Case {
        command: "hil",
        option: "in-process",
        effect: Effect::Elsewhere(
            "hil.rs",
            "a_delay_over_udp_equals_the_in_process_delayed_run",
        ),
    },
    r(
        "hil",
        "fifo-priority",
        &["hil", "{small}", "--in-process", "--fifo-priority", "5"],
    ),
    d(
        "hil",
        "output",
        &["hil", "{small}", "--in-process"],
        &["hil", "{small}", "--in-process", "-o", "b.mcap"],
        Names,
    ),
    d(
        "hil",
        "json",
        &["hil", "{small}", "--in-process"],
        &["hil", "{small}", "--in-process", "--json"],
        IsJson,
    ),
    d(
        "hil",
        "seed",
        &["hil", "{small}", "--in-process", "--json"],
        &["hil", "{small}", "--in-process", "--json", "--seed", "9"],
        Json("/seed"),
    ),
    d(
        "hil",
        "set",
        &["hil", "{small}", "--in-process", "--json"],
        &[
            "hil",
            "{small}",
            "--in-process",
            "--json",
            "--set",
            "simulation.duration_s=0.5",
        ],
        Json("/final_time_s"),
    ),
    // ecu (served to a bench: tests/hil.rs); an ecu invocation is stopped
    // after ECU_LIMIT (code None) if it has not ended by then.
    Case {
        command: "ecu",
        option: "port",
        effect: Effect::Elsewhere("hil.rs", "lock_step_over_udp_equals_antislip_run"),
    },
    d(
        "ecu",
        "idle-timeout-s",
        &["ecu", "{small}", "--port", "47991"],
        &[
            "ecu",
            "{small}",
            "--port",
            "47991",
            "--idle-timeout-s",
            "0.2",
        ],
        Exit,
    ),
    d(
        "ecu",
        "json",
        &[
            "ecu",
            "{small}",
            "--port",
            "47992",
            "--idle-timeout-s",
            "0.2",
        ],
        &[
            "ecu",
            "{small}",
            "--port",
            "47992",
            "--idle-timeout-s",
            "0.2",
            "--json",
        ],
        IsJson,
    ),
    Case {
        command: "ecu",
        option: "seed",
        effect: Effect::Shared,
    },
    d(
        "ecu",
        "set",
        &[
            "ecu",
            "{small}",
            "--port",
            "47993",
            "--idle-timeout-s",
            "0.2",
        ],
        &[
            "ecu",
            "{small}",
            "--port",
            "47993",
            "--idle-timeout-s",
            "0.2",
            "--set",
            "simulation.duration_s=-1",
        ],
        Exit,
    ),
    // fmu (`{lib}` a stand-in for the FMU's shared library)
    d(
        "fmu",
        "part",
        &["fmu", "{small}", "-o", "a.fmu", "--library", "{lib}"],
        &[
            "fmu",
            "{small}",
            "--part",
            "controller",
            "-o",
            "a.fmu",
            "--library",
            "{lib}",
        ],
        Exit,
    ),
    d(
        "fmu",
        "output",
        &[
            "fmu",
            "{small}",
            "--part",
            "controller",
            "-o",
            "a.fmu",
            "--library",
            "{lib}",
        ],
        &[
            "fmu",
            "{small}",
            "--part",
            "controller",
            "-o",
            "b.fmu",
            "--library",
            "{lib}",
        ],
        Names,
    ),
    d(
        "fmu",
        "library",
        &[
            "fmu",
            "{small}",
            "--part",
            "controller",
            "-o",
            "a.fmu",
            "--library",
            "missing.so",
        ],
        &[
            "fmu",
            "{small}",
            "--part",
            "controller",
            "-o",
            "a.fmu",
            "--library",
            "{lib}",
        ],
        Exit,
    ),
    Case {
        command: "fmu",
        option: "seed",
        effect: Effect::Shared,
    },
    Case {
        command: "fmu",
        option: "set",
        effect: Effect::Shared,
    },
];

/// How long an `ecu` invocation may wait for a bench before it is stopped.
const ECU_LIMIT: std::time::Duration = std::time::Duration::from_secs(5);

/// The scratch files every case reads.
struct Setup {
    _dir: tempfile::TempDir,
    subs: Vec<(&'static str, String)>,
    table: PathBuf,
}

fn setup() -> &'static Setup {
    static SETUP: OnceLock<Setup> = OnceLock::new();
    SETUP.get_or_init(|| {
        let dir = tempfile::tempdir().expect("a scratch directory");
        let small = manifest_dir().join("tests/fixtures/small.toml");
        let sweep = write(
            dir.path(),
            "sweep.toml",
            &format!(
                "seed = 5\nbase = \"{}\"\nreplications = 2\n[set]\n\"simulation.duration_s\" = 0.2\n\"sensors.speed_noise_m_s\" = 0.01\n[axes]\n\"controller.kind\" = [\"stsmc\", \"smc\"]\n",
                small.display()
            ),
        );
        let failing = write(
            dir.path(),
            "failing.toml",
            &format!(
                "seed = 1\nbase = \"{}\"\nreplications = 12\n[set]\n\"simulation.duration_s\" = 0.1\n[random.\"sensors.wheel_speed_noise_rad_s\"]\ndistribution = \"normal\"\nmean = 0.0\nstd = 0.01\n",
                small.display()
            ),
        );
        let prog = write(
            dir.path(),
            "prog.toml",
            &format!(
                "name = \"tiny\"\nseed = 3\nseeds = 1\nscenario = \"{}\"\n[set]\n\"simulation.duration_s\" = 0.3\n\"sensors.speed_noise_m_s\" = 0.01\n[criteria.slip]\nmetric = \"max_slip_m_s\"\nmax = 10.0\nbasis = \"a test's own figure\"\n[[tests]]\nname = \"dry\"\n[[tests]]\nname = \"laws\"\n[tests.axes]\n\"controller.kind\" = [\"stsmc\", \"smc\"]\n",
                small.display()
            ),
        );
        let lib = write(dir.path(), "libstandin.so", "not a library: bundled as bytes");
        let listed = dir.path().join("listed");
        fs::create_dir_all(listed.join("scenarios")).expect("a directory");
        fs::copy(&small, listed.join("scenarios/small.toml")).expect("copy the fixture");
        let log = dir.path().join("small.mcap");
        let table = dir.path().join("table.parquet");
        let status = antislip()
            .arg("run")
            .arg(&small)
            .arg("-o")
            .arg(&log)
            .output()
            .expect("run");
        assert!(status.status.success(), "{status:?}");
        let status = antislip()
            .arg("sweep")
            .arg(&sweep)
            .arg("-o")
            .arg(&table)
            .output()
            .expect("sweep");
        assert!(status.status.success(), "{status:?}");
        let text = |p: &Path| p.display().to_string();
        let subs = vec![
            ("{small}", text(&small)),
            ("{sweep}", text(&sweep)),
            ("{failing}", text(&failing)),
            ("{prog}", text(&prog)),
            ("{log}", text(&log)),
            ("{table}", text(&table)),
            ("{dir}", text(&listed)),
            ("{lib}", text(&lib)),
        ];
        Setup {
            _dir: dir,
            subs,
            table,
        }
    })
}

/// What one invocation did.
#[derive(Debug, Clone)]
struct Observed {
    code: Option<i32>,
    stdout: Vec<u8>,
    stderr: String,
    files: BTreeMap<String, Vec<u8>>,
}

fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
    for entry in fs::read_dir(dir).expect("a readable directory") {
        let path = entry.expect("an entry").path();
        if path.is_dir() {
            walk(root, &path, out);
        } else {
            let name = path
                .strip_prefix(root)
                .expect("under the root")
                .display()
                .to_string();
            out.insert(name, fs::read(&path).unwrap_or_default());
        }
    }
}

/// `args` with the placeholders replaced.
fn substituted(args: &[&str]) -> Vec<String> {
    let s = setup();
    args.iter()
        .map(|a| {
            s.subs
                .iter()
                .fold((*a).to_owned(), |acc, (k, v)| acc.replace(k, v))
        })
        .collect()
}

/// Runs `args` (placeholders replaced) in a fresh directory holding
/// `old.parquet`; the same invocation is run once.
fn observe(args: &[&str]) -> Observed {
    static SEEN: OnceLock<Mutex<HashMap<Vec<String>, Observed>>> = OnceLock::new();
    let key = substituted(args);
    let seen = SEEN.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(o) = seen.lock().expect("the cache").get(&key) {
        return o.clone();
    }
    let o = observe_fresh(args);
    seen.lock().expect("the cache").insert(key, o.clone());
    o
}

/// Runs `args` (placeholders replaced) in a fresh directory holding
/// `old.parquet`.
fn observe_fresh(args: &[&str]) -> Observed {
    let s = setup();
    let args = substituted(args);
    let cwd = tempfile::tempdir().expect("a scratch directory");
    fs::copy(&s.table, cwd.path().join("old.parquet")).expect("copy the table");
    let out = antislip()
        .args(&args)
        .current_dir(cwd.path())
        .env("NO_COLOR", "1")
        .timeout(if args[0] == "ecu" {
            ECU_LIMIT
        } else {
            std::time::Duration::from_secs(300)
        })
        .output()
        .expect("the binary runs");
    let mut files = BTreeMap::new();
    walk(cwd.path(), cwd.path(), &mut files);
    files.remove("old.parquet");
    Observed {
        code: out.status.code(),
        stdout: out.stdout,
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        files,
    }
}

fn looked(o: &Observed, look: Look) -> String {
    let json = || serde_json::from_slice::<Value>(&o.stdout).ok();
    match look {
        Exit => format!("{:?}", o.code),
        Stdout => String::from_utf8_lossy(&o.stdout).into_owned(),
        Json(pointer) => json()
            .and_then(|v| v.pointer(pointer).cloned())
            .map_or_else(|| "(absent)".to_owned(), |v| v.to_string()),
        IsJson => json().is_some().to_string(),
        Has(text) => String::from_utf8_lossy(&o.stdout)
            .contains(text)
            .to_string(),
        Tree => format!("{:?}", o.files),
        Names => format!("{:?}", o.files.keys().collect::<Vec<_>>()),
    }
}

/// The short name of `command`'s `--option`, if it has one.
fn short_of(command: &str, option: &str) -> Option<char> {
    Cli::command()
        .find_subcommand(command)?
        .get_arguments()
        .find(|a| a.get_long() == Some(option))?
        .get_short()
}

/// `--name` of every non-positional argument of every sub-command.
fn clap_options() -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for sub in Cli::command().get_subcommands() {
        for arg in sub.get_arguments() {
            if arg.is_positional() {
                continue;
            }
            let Some(long) = arg.get_long() else {
                panic!("`{} {}` has no long name", sub.get_name(), arg.get_id());
            };
            if matches!(long, "help" | "version") {
                continue;
            }
            out.insert((sub.get_name().to_owned(), long.to_owned()));
        }
    }
    out
}

#[test]
fn every_option_is_in_the_table() {
    let ours: BTreeSet<(String, String)> = CASES
        .iter()
        .map(|c| (c.command.to_owned(), c.option.to_owned()))
        .collect();
    assert_eq!(ours.len(), CASES.len(), "an option listed twice");
    let clap = clap_options();
    let missing: Vec<_> = clap.difference(&ours).collect();
    let stale: Vec<_> = ours.difference(&clap).collect();
    assert!(
        missing.is_empty(),
        "options with no row in CASES (say what each does, or refuse it): {missing:?}"
    );
    assert!(
        stale.is_empty(),
        "rows for options clap does not have: {stale:?}"
    );
    // Shared is only for the scenario options.
    for c in CASES {
        if matches!(c.effect, Effect::Shared) {
            assert!(
                matches!(c.option, "seed" | "set"),
                "{} --{}",
                c.command,
                c.option
            );
        }
    }
}

fn check(case: &Case) -> Result<(), String> {
    let flag = format!("--{}", case.option);
    match &case.effect {
        Effect::Differs {
            without,
            with,
            look,
        } => {
            let short = short_of(case.command, case.option).map(|c| format!("-{c}"));
            if !with
                .iter()
                .any(|a| *a == flag || Some(*a) == short.as_deref())
            {
                return Err(format!("the second invocation must have {flag}"));
            }
            let (a, b) = (observe(without), observe(with));
            for (o, which) in [(&a, without), (&b, with)] {
                // The rows that compare exit statuses aside, every
                // invocation must succeed (or both end alike: `ecu`'s
                // idle timeout is exit 1).
                let alike = a.code.is_some() && a.code == b.code;
                if !matches!(look, Exit) && o.code != Some(0) && !alike {
                    return Err(format!("{which:?} exited {:?}: {}", o.code, o.stderr));
                }
            }
            // A whole output compared: the same invocation twice gives the
            // same, so the difference is the option's.
            if matches!(look, Stdout | Tree) {
                let again = observe_fresh(without);
                if looked(&again, *look) != looked(&a, *look) {
                    return Err(format!("{without:?} is not deterministic in {look:?}"));
                }
            }
            let (x, y) = (looked(&a, *look), looked(&b, *look));
            if x == y {
                return Err(format!(
                    "no difference in {look:?} between {without:?} and {with:?}: {x}"
                ));
            }
        }
        Effect::Refused(args) => {
            let o = observe(args);
            if o.code != Some(2) || !o.stderr.contains(&flag) {
                return Err(format!(
                    "{args:?} must be refused (exit 2, naming {flag}): exit {:?}: {}",
                    o.code, o.stderr
                ));
            }
            if !o.files.is_empty() {
                return Err(format!(
                    "{args:?} was refused but wrote {:?}",
                    o.files.keys()
                ));
            }
        }
        Effect::Elsewhere(file, test) => {
            let text = fs::read_to_string(manifest_dir().join("tests").join(file))
                .map_err(|e| format!("tests/{file}: {e}"))?;
            if !text.contains(&format!("fn {test}()")) {
                return Err(format!("tests/{file} has no test `{test}`"));
            }
        }
        Effect::Shared => {
            let checked = CASES
                .iter()
                .filter(|c| c.option == case.option && matches!(c.effect, Effect::Differs { .. }));
            if checked.count() < 3 {
                return Err(format!("{flag} is checked on fewer than three commands"));
            }
        }
    }
    Ok(())
}

#[test]
fn every_option_has_an_effect_or_is_refused() {
    let failures: Vec<String> = CASES
        .iter()
        .filter_map(|c| {
            check(c)
                .err()
                .map(|e| format!("{} --{}: {e}", c.command, c.option))
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
