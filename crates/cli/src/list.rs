//! `antislip list`: the shipped scenarios, sweeps and programmes, each with
//! its one-line description, so a newcomer finds what there is to run.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::cli::ListArgs;
use crate::table;

/// The kinds of file `list` looks for: the directory, what runs them.
const KINDS: [(&str, &str, &str); 3] = [
    ("scenarios", "scenario", "antislip run"),
    ("sweeps", "sweep", "antislip sweep"),
    ("suites", "programme", "antislip suite"),
];

/// One file found.
#[derive(Debug, Serialize)]
struct Entry {
    kind: &'static str,
    file: String,
    name: String,
    description: String,
    runs_with: &'static str,
}

/// `antislip list`.
///
/// # Errors
/// When the directory holds none of `scenarios/`, `sweeps/`, `suites/`,
/// or a file in them cannot be read.
pub fn list(args: &ListArgs) -> Result<ExitCode> {
    let entries = entries(&args.dir)?;
    if args.json {
        crate::emit(&format!("{}\n", serde_json::to_string_pretty(&entries)?))?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = String::new();
    for (dir, kind, runs_with) in KINDS {
        let rows: Vec<Vec<String>> = entries
            .iter()
            .filter(|e| e.kind == kind)
            .map(|e| vec![e.file.clone(), e.description.clone()])
            .collect();
        if rows.is_empty() {
            continue;
        }
        out.push_str(&format!("{dir} ({runs_with} FILE):\n"));
        let mut table_rows = vec![vec![kind.to_owned(), "description".to_owned()]];
        table_rows.extend(rows);
        out.push_str(&table::render(&table_rows));
        out.push('\n');
    }
    crate::emit(&out)?;
    Ok(ExitCode::SUCCESS)
}

fn entries(root: &Path) -> Result<Vec<Entry>> {
    let mut entries = Vec::new();
    let mut found_a_directory = false;
    for (dir, kind, runs_with) in KINDS {
        let dir = root.join(dir);
        if !dir.is_dir() {
            continue;
        }
        found_a_directory = true;
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for file in files {
            let (name, description) = describe(&file)?;
            entries.push(Entry {
                kind,
                // `scenarios/x.toml`, not `./scenarios/x.toml`, from here.
                file: file
                    .strip_prefix(".")
                    .unwrap_or(&file)
                    .display()
                    .to_string(),
                name,
                description,
                runs_with,
            });
        }
    }
    if !found_a_directory {
        return Err(crate::safety::usage(format!(
            "{} has no scenarios/, sweeps/ or suites/ directory: run `antislip list` in the \
             repository's root, or give its path (`antislip list PATH`)",
            root.display()
        )));
    }
    Ok(entries)
}

/// A file's `name` and `description` (its first comment line when it has
/// no description; `antislip check` validates the file, this only reads it).
fn describe(file: &Path) -> Result<(String, String)> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let table: Option<toml::Table> = text.parse().ok();
    let field = |key: &str| {
        table
            .as_ref()
            .and_then(|t| t.get(key))
            .and_then(toml::Value::as_str)
            .map(str::to_owned)
    };
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = field("name").filter(|n| !n.is_empty()).unwrap_or(stem);
    let description = match (table.is_some(), field("description")) {
        (false, _) => "(not valid TOML: `antislip check` says why)".to_owned(),
        (true, Some(d)) if !d.is_empty() => d,
        (true, _) => text
            .lines()
            .find_map(|l| l.strip_prefix('#').map(str::trim))
            .filter(|l| !l.is_empty())
            .unwrap_or("")
            .to_owned(),
    };
    Ok((name, description))
}
