//! A test programme's outcome (its tests' rows and verdicts) and the words
//! that describe it: the numbers, limits and shell commands that the
//! suite's table, JSON and `--compare` footer (`suite.rs`) and its HTML
//! report (`report.rs`) both print. Below both: it imports neither.

use antislip_sweep::Row;
use antislip_sweep::suite::{Criterion, Programme, Test, TestVerdict};

use crate::cli::SuiteArgs;

/// One test's rows and verdict.
pub struct TestOutcome<'a> {
    /// The test.
    pub test: &'a Test,
    /// Its rows, by index.
    pub rows: Vec<Row>,
    /// Its verdict.
    pub verdict: TestVerdict,
}

/// A programme's outcome.
pub struct SuiteOutcome<'a> {
    /// The programme.
    pub programme: &'a Programme,
    /// The tests run, in the programme's order.
    pub tests: Vec<TestOutcome<'a>>,
    /// Wall time of the runs \[s\].
    pub wall_s: f64,
    /// Threads used.
    pub jobs: usize,
    /// The runs of the tests selected (all of them ran unless a signal
    /// stopped the programme).
    pub runs: u64,
}

impl SuiteOutcome<'_> {
    /// Whether every criterion of every test passed.
    pub fn passed(&self) -> bool {
        self.tests.iter().all(|t| t.verdict.passed)
    }
}

/// A value as the table prints it: the extension in per cent, others as
/// numbers in the metric's unit.
pub fn value_text(metric: &str, value: Option<f64>) -> String {
    match value {
        None => "no value".to_owned(),
        Some(x) if metric.ends_with("stopping_distance_extension") => {
            format!("{:+.2} %", 100.0 * x)
        }
        Some(x) => short(x),
    }
}

/// A number with four significant digits (integers plainly).
pub fn short(x: f64) -> String {
    if x == 0.0 || (x.fract() == 0.0 && x.abs() < 1e9) {
        return format!("{x:.0}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 8) as usize;
    format!("{x:.digits$}")
}

/// The limit as the table prints it, `≤ 25 %`, `≥ 0.85`, with `*` for a
/// placeholder: the figure as the file gives it.
pub fn limit_text(c: &Criterion) -> String {
    let op = match c.bound {
        antislip_sweep::suite::Bound::AtMost(_) => "≤",
        antislip_sweep::suite::Bound::AtLeast(_) => "≥",
    };
    let x = c.bound.limit();
    let v = if c.metric.ends_with("stopping_distance_extension") {
        format!("{} %", 100.0 * x)
    } else {
        format!("{x}")
    };
    format!(
        "{op} {v}{}",
        if c.basis.is_placeholder() { " *" } else { "" }
    )
}

/// A word for the shell: quoted when it holds anything but plain characters.
pub fn shell_word(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c));
    if plain {
        s.to_owned()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The words every command of one programme's rows starts with: `antislip
/// suite`, the programme, `--seeds` and every `--set`, each quoted for a
/// shell.
fn programme_words(args: &SuiteArgs) -> Vec<String> {
    let mut words = vec![
        "antislip".to_owned(),
        "suite".to_owned(),
        shell_word(&args.programme.display().to_string()),
    ];
    if let Some(n) = args.seeds {
        words.push(format!("--seeds {n}"));
    }
    for (k, v) in &args.set {
        words.push(format!("--set {}", shell_word(&format!("{k}={v}"))));
    }
    words
}

/// The command that re-runs row `index` of `test` and writes its log.
pub fn rerun_command(args: &SuiteArgs, test: &str, index: u64) -> String {
    let mut words = programme_words(args);
    words.push(format!(
        "--rerun {}",
        shell_word(&format!("{test}:{index}"))
    ));
    words.push(format!(
        "-o {}",
        shell_word(&format!("{test}-{index}.mcap"))
    ));
    words.join(" ")
}

/// The words of an `antislip suite` command that runs the same rows: the
/// programme and every option that changes them (`--seeds`, `--set`,
/// `--test`), each quoted for a shell.
pub fn suite_command_words(args: &SuiteArgs) -> Vec<String> {
    let mut words = programme_words(args);
    for t in &args.tests {
        words.push(format!("--test {}", shell_word(t)));
    }
    words
}
