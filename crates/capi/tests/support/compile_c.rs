//! Compiles one of the C examples (`examples/c/*.c`) with the system C
//! compiler (`$CC`, else `cc`) against the C ABI's host staticlib. Cargo
//! builds every crate type of a library it builds, so the `cargo test` that
//! built the running test (`--workspace`, or `-p antislip-capi`) left the
//! staticlib in the profile's `deps/` directory; `cargo build -p
//! antislip-capi` leaves one in the profile directory itself. Shared by the
//! C ABI's tests and the CLI's HiL tests (`#[path]`), so the flags and the
//! library's lookup are written once.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository's root.
pub fn repository_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Compiles `examples/c/{name}.c` into `dir/{name}` and returns its path.
///
/// Panics (a test helper) when the staticlib is missing, when it is older
/// than the committed header (a library from before the last ABI change
/// would link against structs of another layout: the program would run and
/// read garbage), or when the compiler fails.
pub fn compile_example(name: &str, dir: &Path) -> PathBuf {
    let root = repository_root();
    let exe = std::env::current_exe().expect("the test's path");
    let deps_dir = exe.parent().expect("target/<profile>/deps");
    let profile_dir = deps_dir.parent().expect("target/<profile>");
    // The newer of the two: a `cargo build -p antislip-capi` after the tests
    // were built leaves the fresher library in the profile directory.
    let lib = [deps_dir, profile_dir]
        .iter()
        .map(|d| d.join("libantislip_capi.a"))
        .filter(|p| p.exists())
        .max_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok())
        .unwrap_or_else(|| profile_dir.join("libantislip_capi.a"));
    let header = root.join("crates/capi/include/antislip.h");
    let modified = |p: &Path| {
        std::fs::metadata(p)
            .and_then(|m| m.modified())
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    };
    assert!(
        lib.exists(),
        "{} is missing: run the tests with `cargo test --workspace` or `-p antislip-capi`, \
         or `cargo build -p antislip-capi` first",
        lib.display()
    );
    assert!(
        modified(&lib) >= modified(&header),
        "{} is older than {}: `cargo build -p antislip-capi` first (if cargo finds \
         nothing to build, `touch crates/capi/src/lib.rs`)",
        lib.display(),
        header.display()
    );
    let bin = dir.join(name);
    let source = root.join(format!("examples/c/{name}.c"));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
    let status = Command::new(&cc)
        .args([
            "-std=c99",
            "-O1",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-I",
        ])
        .arg(root.join("crates/capi/include"))
        .arg(&source)
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&bin)
        .status()
        .unwrap_or_else(|e| panic!("{cc} does not run: {e}"));
    assert!(
        status.success(),
        "{cc} failed to compile {}",
        source.display()
    );
    bin
}
