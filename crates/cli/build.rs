//! Records `git describe` of the checkout the CLI is built from (when
//! there is one) as `ANTISLIP_GIT_DESCRIBE`, for the software version the
//! suite report names; "" without git or a repository.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn main() {
    let describe = git(&["describe", "--always", "--tags"]).unwrap_or_default();
    println!("cargo:rustc-env=ANTISLIP_GIT_DESCRIBE={describe}");
    // Rebuilt when HEAD moves (a commit, a checkout).
    for path in ["HEAD", "logs/HEAD"] {
        if let Some(p) = git(&["rev-parse", "--git-path", path]) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
