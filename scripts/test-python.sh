#!/usr/bin/env bash
# The Python tests of antislip, on a fresh clone: builds the wheel with
# maturin, installs it into .venv, checks the type stubs, runs pytest on
# crates/py/tests (and on crates/cli/tests/python when it exists, against the
# CLI binary; the sweep tests compare its Parquet files with Python's, and
# the Dask tests start a LocalCluster of worker processes on localhost), and
# executes the example notebooks with nbclient on the freshly built wheel.
#
# Called by ./test.sh; runs alone too: bash scripts/test-python.sh
# Needs python3 (≥ 3.9, with venv), cargo, and network access to PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

step() { printf '\n--- %s\n' "$*"; }
started=$SECONDS

venv=$root/.venv
python=$venv/bin/python
# pytest's exit code 5 means "no tests collected": always a failure here.
run_pytest() {
    local status=0
    "$python" -m pytest "$@" || status=$?
    if [ "$status" = 5 ]; then
        printf '\n!!!!!!!! pytest collected no tests in %s !!!!!!!!\n\n' "$*" >&2
        exit 1
    fi
    return "$status"
}

step "virtual environment ($venv)"
if ! "$python" -c 'import sys; assert sys.version_info >= (3, 9)' 2>/dev/null; then
    rm -rf "$venv"
    python3 -m venv "$venv"
fi
"$python" -m pip install --quiet --disable-pip-version-check -r crates/py/requirements-test.txt
"$python" -m pip --version

step "wheel (maturin, dev profile, abi3)"
# The dev profile (the simulation crates at opt-level 3, dependencies at 2,
# debug assertions and overflow checks on), whose crates ./test.sh's cargo
# test has built already: only pyo3, numpy and the extension itself are
# compiled here, not the whole workspace a second time in release. The
# arithmetic is the same IEEE arithmetic as a release build's (no fast-math,
# no FMA contraction), which the bit-for-bit tests against the CLI check.
# `pip install ./crates/py` builds the release profile.
wheels=$root/target/wheels
rm -f "$wheels"/antislip-*.whl
"$venv/bin/maturin" build --profile dev --locked -m crates/py/Cargo.toml -o "$wheels"
wheel=$(ls "$wheels"/antislip-*.whl)
"$python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"

step "type stubs (mypy.stubtest) and mypy --strict on the package"
# From a neutral directory, so `antislip` is the installed wheel.
(cd "$venv" && "$python" -m mypy.stubtest antislip._native && "$python" -m mypy --strict -p antislip)

cli_tests=crates/cli/tests/python
if [ -d "$cli_tests" ] || [ -f crates/cli/src/main.rs ]; then
    # The dev build (already built by cargo test in ./test.sh), the profile
    # of the wheel above.
    step "CLI binary for the comparisons"
    if [ -z "${ANTISLIP_BIN:-}" ]; then
        cargo build --locked -p antislip-cli
        export ANTISLIP_BIN=$root/target/debug/antislip
    fi
    "$ANTISLIP_BIN" --version
fi

step "pytest crates/py/tests (test_readme.py runs the examples of crates/py/README.md)"
export ANTISLIP_WHEEL=$wheel
export MPLBACKEND=Agg
# Two workers; a file's tests (and its module-scoped fixtures) stay on one.
run_pytest crates/py/tests -n 2 --dist loadfile

if [ -d "$cli_tests" ]; then
    step "pytest $cli_tests"
    run_pytest "$cli_tests" -p no:cacheprovider -n 2 --dist loadfile
fi

step "example notebooks (nbclient): crates/py/examples/*.ipynb"
# A cell that raises fails this step; the executed copies (with their
# figures) go to target/py-notebooks for a look.
"$python" scripts/run-notebooks.py --keep-outputs "$root/target/py-notebooks" crates/py/examples/*.ipynb

step "Python tests passed in $((SECONDS - started)) s"
