//! The committed header `include/antislip.h` is what cbindgen generates
//! from the sources now. Regenerate it with
//! `ANTISLIP_BLESS=1 cargo test -p antislip-capi --test header`.

use std::path::Path;

/// The header cbindgen writes for this crate, with rustdoc's escaped unit
/// brackets (`\[N·m\]`) written plainly.
fn generate() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let config = cbindgen::Config::from_file(Path::new(dir).join("cbindgen.toml"))
        .expect("crates/capi/cbindgen.toml reads");
    let bindings = cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header");
    let mut bytes = Vec::new();
    bindings.write(&mut bytes);
    String::from_utf8(bytes)
        .expect("the header is UTF-8")
        .replace("\\[", "[")
        .replace("\\]", "]")
}

#[test]
fn committed_header_is_current() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/antislip.h");
    let fresh = generate();
    if std::env::var_os("ANTISLIP_BLESS").is_some() {
        std::fs::write(&path, &fresh).expect("include/antislip.h writes");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != fresh {
        let line = committed
            .lines()
            .zip(fresh.lines())
            .position(|(a, b)| a != b)
            .map_or_else(
                || committed.lines().count().min(fresh.lines().count()) + 1,
                |i| i + 1,
            );
        panic!(
            "crates/capi/include/antislip.h is stale (first difference at line {line}); \
             regenerate it with `ANTISLIP_BLESS=1 cargo test -p antislip-capi --test header`"
        );
    }
}

/// Every exported function of the sources is declared in the header (a
/// function cbindgen skipped, e.g. one made by a macro, would be missing).
#[test]
fn header_declares_every_exported_function() {
    let header = generate();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).expect("src lists") {
        let text = std::fs::read_to_string(entry.expect("entry").path()).expect("reads");
        for line in text.lines() {
            let Some(rest) = line
                .trim_start()
                .strip_prefix("pub unsafe extern \"C\" fn ")
                .or_else(|| line.trim_start().strip_prefix("pub extern \"C\" fn "))
            else {
                continue;
            };
            let name = rest.split('(').next().expect("a name");
            assert!(
                header.contains(&format!(" {name}(")) || header.contains(&format!("*{name}(")),
                "{name} is exported but not in the header"
            );
            count += 1;
        }
    }
    assert!(count >= 40, "only {count} exported functions found");
}
