#!/usr/bin/env bash
# Runs per second of `antislip sweep` on every core against a
# single-threaded loop over the same runs (`--jobs 1`: a plain loop on one
# thread, no pool), measured side by side: the two alternate ROUNDS times on
# the same sweep, so load from elsewhere falls on both alike.
#
#   scripts/bench-sweep.sh [BIN] [REPLICATIONS] [ROUNDS] [JOBS]
#
# BIN defaults to target/release/antislip (build it with
# `cargo build --release -p antislip-cli`); the sweep is
# sweeps/monte-carlo-lock.toml with REPLICATIONS (default 8) seeds, i.e.
# 21 x REPLICATIONS runs (its 21 grid points); JOBS defaults to the core count.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-target/release/antislip}"
reps="${2:-8}"
rounds="${3:-3}"
jobs="${4:-$(nproc)}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
sed "s/^replications = .*/replications = $reps/; s#^base = \"../#base = \"$PWD/#" \
    sweeps/monte-carlo-lock.toml > "$tmp/bench.toml"
rate() {
    "$bin" sweep "$tmp/bench.toml" -o "$tmp/out-$1.parquet" --jobs "$1" --json \
        | python3 -c 'import json, sys; d = json.load(sys.stdin); print("%.3f %.2f" % (d["runs_per_s"], d["wall_s"]))'
}
echo "$(nproc) cores, $((21 * reps)) runs per sweep, $rounds rounds"
printf '%-6s %-18s %-18s %s\n' round "1 thread (runs/s)" "$jobs threads (runs/s)" ratio
s1=0; sn=0
for r in $(seq 1 "$rounds"); do
    read -r a wa < <(rate 1)
    read -r b wb < <(rate "$jobs")
    printf '%-6s %-18s %-18s %s\n' "$r" "$a (${wa} s)" "$b (${wb} s)" "$(python3 -c "print(f'{$b / $a:.2f}')")"
    s1=$(python3 -c "print($s1 + $a)"); sn=$(python3 -c "print($sn + $b)")
done
echo "mean: $(python3 -c "print(f'{$s1 / $rounds:.3f} vs {$sn / $rounds:.3f} runs/s, ratio {$sn / $s1:.2f}')")"
cmp <("$bin" summarise "$tmp/out-1.parquet" --by law --json) \
    <("$bin" summarise "$tmp/out-$jobs.parquet" --by law --json) >/dev/null \
    && echo "the two tables summarise identically"
