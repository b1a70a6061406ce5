#!/usr/bin/env bash
# Runs every test of antislip on a fresh machine: it installs what it needs
# (the thumbv7em-none-eabihf target, a Python virtual environment, qemu), then
# runs rustfmt, clippy, the Rust tests with doctests, the no_std builds of the
# core crates one by one, the Python tests against a freshly built wheel, and
# the firmware under an emulated Cortex-M4F, and the HTML report of
# `antislip suite` in a headless browser (chromium, installed when missing).
#
#   ./test.sh            everything
#   ./test.sh --quick    skip the Python and firmware steps
set -euo pipefail
cd "$(dirname "$0")"

quick=0
[ "${1:-}" = "--quick" ] && quick=1

# Each step's title, and the seconds since the start (the CI budget is 30 min).
step() { printf '\n=== %s   [%d s]\n' "$*" "$SECONDS"; }
loud() { printf '\n!!!!!!!! %s !!!!!!!!\n\n' "$*"; }

export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
CORE_CRATES=(antislip-numeric antislip-adhesion antislip-estimator antislip-controller antislip-pneumatic antislip-reference-speed antislip-wsp antislip-car)
TARGET=thumbv7em-none-eabihf

step "toolchain"
cargo --version
have_target=0
if rustup target list --installed 2>/dev/null | grep -qx "$TARGET"; then
    have_target=1
elif rustup target add "$TARGET" >/dev/null 2>&1; then
    have_target=1
fi

step "rustfmt"
cargo fmt --all --check

step "clippy (-D warnings)"
# antislip-nostd-check is a no_std staticlib: it builds only with panic=abort (below).
cargo clippy --workspace --all-targets --exclude antislip-nostd-check --locked -- -D warnings

step "cargo test (workspace: unit and integration tests, then doctests)"
# The Python extension is tested through its wheel below (pytest). `--tests`
# leaves out the examples, which plain `cargo test` builds only to see that
# they compile (clippy --all-targets above has checked that); `--doc` then
# runs the doctests against the libraries the first command built.
# The C examples (examples/c/*.c) are compiled inside the tests that run
# them (crates/capi/tests/c_trace.rs, crates/cli/tests/hil.rs) with the
# system C compiler, C99 -Wall -Wextra -pedantic -Werror, against the
# committed header and the C ABI's staticlib this same build leaves in
# target/debug/deps (cargo builds every crate type of a library).
cargo test --workspace --exclude antislip-py --exclude antislip-nostd-check --locked --tests
cargo test --workspace --exclude antislip-py --exclude antislip-nostd-check --locked --doc

# The firmware step (its own workspace and target directory: release
# builds, then the emulator on one core) needs nothing the steps below
# build, and much of them runs on one core (rustdoc's last crates, the
# no_std builds one by one, the emulator): it runs in the background from
# here, beside the documentation, Markdown, no_std and Python steps. Its
# output is kept in a file and printed after the Python step, under its own
# title. (`--quick` skips it.)
firmware_pid=
if [ "$quick" = 0 ]; then
    step "scripts/test-firmware.sh, in the background (its output follows the Python step's)"
    firmware_log=$(mktemp)
    bash scripts/test-firmware.sh >"$firmware_log" 2>&1 &
    firmware_pid=$!
    trap 'kill "$firmware_pid" 2>/dev/null || true' EXIT
fi

step "cargo doc (-D warnings: every intra-doc link resolves, no unit bracket read as a link)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --exclude antislip-nostd-check --locked

# The CLI binary cargo test built for the CLI's integration tests: the
# Python comparisons and the report check below run it. (`cargo build -p
# antislip-cli` alone resolves other features and would build it again.)
export ANTISLIP_BIN="$PWD/target/debug/antislip"

step "Markdown: every relative link resolves inside the repository; every generated table is current"
# The fast generators (single runs of the shipped scenarios) run again with
# $ANTISLIP_BIN; the slow ones (the Monte-Carlo sweep, the suite comparison)
# are rendered from their committed result files in docs/data/. A table
# that differs fails: `python3 scripts/generated.py --write` rewrites it.
python3 scripts/check-links.py --self-test
python3 scripts/check-links.py
python3 scripts/generated.py --check

step "no_std builds of the core crates, one by one"
for crate in "${CORE_CRATES[@]}"; do
    if [ "$have_target" = 1 ]; then
        echo "-- $crate --no-default-features --target $TARGET"
        cargo build -p "$crate" --no-default-features --target "$TARGET" --locked
    else
        echo "-- $crate --no-default-features (host)"
        cargo build -p "$crate" --no-default-features --locked
    fi
done
# A staticlib with its own panic handler: fails if std leaks into a core crate.
cargo rustc -p antislip-nostd-check --lib --locked -- -C panic=abort
if [ "$have_target" = 1 ]; then
    cargo build -p antislip-nostd-check --target "$TARGET" --locked
    # The C ABI as a no_std staticlib for C firmware (no TOML, no heap:
    # handles placed by *_init; its own panic handler). Cargo drops the
    # cdylib crate type there, with a warning.
    cargo build -p antislip-capi --no-default-features --features panic-handler --target "$TARGET" --locked
else
    loud "CROSS-BUILD SKIPPED: the $TARGET target could not be installed; only the host no_std staticlib check ran"
fi

if [ "$quick" = 1 ]; then
    loud "--quick: Python and firmware steps skipped"
    exit 0
fi

step "scripts/test-python.sh"
bash scripts/test-python.sh

step "scripts/test-firmware.sh (run in the background since the cargo doc step began)"
firmware_status=0
wait "$firmware_pid" || firmware_status=$?
trap - EXIT
cat "$firmware_log"
rm -f "$firmware_log"
if [ "$firmware_status" != 0 ]; then
    loud "scripts/test-firmware.sh FAILED (exit status $firmware_status; its output above)"
    exit "$firmware_status"
fi

step "scripts/test-report.sh"
bash scripts/test-report.sh

step "FMI 2.0 co-simulation FMUs through FMPy (tests/fmu)"
# The FMUs' shared library is the one the workspace's `cargo test` above
# built (cargo builds every crate type of a library it builds and leaves the
# cdylib in target/debug/deps), named through $ANTISLIP_FMI_LIBRARY: a
# `cargo build -p antislip-fmi` would resolve the features of that package
# alone and build wsp, car and sim again (about 60 s). FMPy from
# crates/py/requirements-test.txt, in the venv of scripts/test-python.sh.
# FMPy validates both modelDescriptions, a Python master reproduces
# `antislip run` bit for bit, and the controller alone replays a recorded
# trace through simulate_fmu.
export ANTISLIP_FMI_LIBRARY="${ANTISLIP_FMI_LIBRARY:-$PWD/target/debug/deps/libantislip_fmi.so}"
if [ ! -f "$ANTISLIP_FMI_LIBRARY" ] || [ "$ANTISLIP_FMI_LIBRARY" -ot crates/fmi/src/lib.rs ]; then
    loud "$ANTISLIP_FMI_LIBRARY is missing or older than crates/fmi/src/lib.rs: the cargo test step should have built it"
    exit 1
fi
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r crates/py/requirements-test.txt
.venv/bin/python -m pytest -q tests/fmu

step "all tests passed"
