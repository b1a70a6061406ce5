//! What every module of the CLI's tests uses: the binary, the repository's
//! files, and a scratch directory's files.

use std::fs;
use std::path::{Path, PathBuf};

use assert_cmd::Command;

/// The `antislip` binary cargo built for these tests.
pub fn antislip() -> Command {
    Command::cargo_bin("antislip").expect("the antislip binary is built")
}

/// `crates/cli`.
pub fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The paper's scenario A, `scenarios/paper-straight.toml`.
pub fn paper_straight() -> PathBuf {
    manifest_dir().join("../../scenarios/paper-straight.toml")
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).expect("write the test's file");
    path
}

/// The names in `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .expect("a readable directory")
        .map(|e| {
            e.expect("a directory entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}
