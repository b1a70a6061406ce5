#!/usr/bin/env bash
# Peak memory (max RSS) of `antislip inspect`, `antislip plot` and
# `antislip suite --html` on a 1x and a 10x-long run (issue 26, item 10):
# reading a log streams it and decimates it into per-pixel-column buckets,
# and the report records its re-run through decimating envelopes, so each
# command's peak should not grow with the log's length (goal: the 10x
# figure within 1.5x of the 1x one).
#
#   bash scripts/rss-benchmark.sh            # prints a table, fails beyond 1.5x
#
# The runs: paper scenario A (scenarios/paper-straight.toml) from 120 m/s on
# its dry -> wet -> ice track, 20 s (1x) and 200 s (10x) long (it stops after ~260 s), every
# sample logged (about 5.5 and 55 MB of MCAP); the suite: a one-test,
# one-seed programme of the same scenario at each length, its report
# re-running the worst (only) row. About 2-3 minutes on 2 busy cores
# (most of it the 10x run and the suite's two runs of it).
# Measured (dev profile, 2 busy cores), peak RSS 1x / 10x [MB]:
#   before streaming and decimation: inspect 14.1 / 59.5 (4.22x),
#     plot 30.3 / 154.9 (5.12x), suite --html 18.3 / 45.8 (2.50x);
#   after: inspect 9.4 / 9.2 (0.98x), plot 18.6 / 19.8 (1.06x),
#     suite --html 15.3 / 15.2 (0.99x).
# Not in test.sh: it takes minutes (the 10x runs), not the 60 s allowed there.
# Uses ANTISLIP_BIN when set, else builds the dev profile. Needs GNU time
# (/usr/bin/time).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
fail() { printf '\n!!!!!!!! rss-benchmark: %s !!!!!!!!\n\n' "$*" >&2; exit 1; }
[ -x /usr/bin/time ] || fail "GNU time (/usr/bin/time) is missing: apt-get install time"
if [ -n "${ANTISLIP_BIN:-}" ]; then
    BIN=$ANTISLIP_BIN
else
    cargo build -p antislip-cli --locked
    BIN="$ROOT/target/debug/antislip"
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
SCEN="$ROOT/scenarios/paper-straight.toml"
LIMIT=${RSS_LIMIT:-1.5}

# Peak RSS [kB] of a command (its output discarded).
rss() {
    /usr/bin/time -f '%M' -o "$WORK/time" "$@" >/dev/null 2>"$WORK/stderr" || {
        cat "$WORK/stderr" >&2
        fail "$* failed"
    }
    tail -1 "$WORK/time"
}

declare -A peak
for n in 1 10; do
    duration=$((20 * n))
    log="$WORK/run-${n}x.mcap"
    "$BIN" run "$SCEN" --set "simulation.duration_s=$duration" --set "initial.speed_m_s=120.0" \
        -o "$log" >/dev/null 2>&1 || fail "the ${n}x run failed"
    size=$(stat -c %s "$log")
    echo "${n}x: $duration s simulated, log $((size / 1000000)) MB"
    peak[inspect-$n]=$(rss "$BIN" inspect "$log")
    peak[plot-$n]=$(rss "$BIN" plot "$log" -o "$WORK/fig-${n}x")
    cat >"$WORK/prog-${n}x.toml" <<TOML
name = "rss-${n}x"
seed = 1
seeds = 1
scenario = "$SCEN"
[set]
"simulation.duration_s" = $duration.0
"initial.speed_m_s" = 120.0
[criteria.extension]
metric = "stopping_distance_extension"
max = 10.0
basis = "placeholder"
[[tests]]
name = "long"
TOML
    status=0
    /usr/bin/time -f '%M' -o "$WORK/time" "$BIN" suite "$WORK/prog-${n}x.toml" --html "$WORK/report-${n}x.html" \
        >/dev/null 2>"$WORK/stderr" || status=$?
    [ "$status" = 0 ] || [ "$status" = 1 ] || { cat "$WORK/stderr" >&2; fail "suite --html exited $status"; }
    peak[suite-$n]=$(tail -1 "$WORK/time")
done

printf '\n%-14s %10s %10s %7s\n' command "1x [MB]" "10x [MB]" ratio
bad=0
for c in inspect plot suite; do
    a=${peak[$c-1]}
    b=${peak[$c-10]}
    ratio=$(awk -v a="$a" -v b="$b" 'BEGIN { printf "%.2f", b / a }')
    printf '%-14s %10.1f %10.1f %7s\n' "$c" "$(awk -v a="$a" 'BEGIN{print a/1000}')" "$(awk -v b="$b" 'BEGIN{print b/1000}')" "$ratio"
    awk -v r="$ratio" -v l="$LIMIT" 'BEGIN { exit !(r > l) }' && bad=1
done
[ "$bad" = 0 ] || fail "a command's peak memory grows more than ${LIMIT}x with a 10x-long log"
echo "rss-benchmark: passed (every 10x peak within ${LIMIT}x of the 1x one)"
