#!/usr/bin/env bash
# Writes `antislip run --json` of every shipped scenario, and of scenario A
# under the other laws and discretisations, into OUT_DIR: the before/after
# comparison that a refactor must pass byte for byte (`diff -r BEFORE AFTER`).
#
#   scripts/shipped-json.sh OUT_DIR [path/to/antislip]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:?usage: scripts/shipped-json.sh OUT_DIR [antislip]}"
bin="${2:-${ANTISLIP_BIN:-target/release/antislip}}"
mkdir -p "$out"
run() { # name, then the arguments of `antislip run`
    local name="$1"; shift
    "$bin" run "$@" --json --no-log > "$out/$name.json" 2> "$out/$name.stderr" &
}
for s in scenarios/*.toml; do
    run "$(basename "$s" .toml)" "$s"
    # Two at a time: the machine's cores.
    [ "$(jobs -r | wc -l)" -ge 2 ] && wait -n
done
A=scenarios/paper-straight.toml
run A-smc-implicit "$A" --set controller.kind=smc --set controller.discretisation=implicit
run A-smc-explicit "$A" --set controller.kind=smc --set controller.discretisation=explicit
wait -n
run A-stsmc-explicit "$A" --set controller.kind=stsmc --set controller.discretisation=explicit
run A-rule-based "$A" --set controller.kind=rule-based
wait -n
run A-none "$A" --set controller.kind=none
wait
ls "$out"/*.json | wc -l
