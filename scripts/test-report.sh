#!/usr/bin/env bash
# The HTML report of `antislip suite --html` in a real headless browser
# (Debian's chromium): it opens, no console message or uncaught error, and
# every figure rendered. The report's own inline script counts, once the
# page has loaded, each figure's drawn marks (lines, dots) with a non-zero
# bounding box and writes `data-figures` / `data-rendered` into the page;
# `--dump-dom` reads them back. Two broken copies of the report (a hidden
# figure, figures whose lines have no points) and one with a script error
# must be caught: the check proves it can fail.
#
#   bash scripts/test-report.sh
#
# Installs chromium with apt-get when it is missing (as root, or through
# sudo); fails loudly when it cannot. Builds the CLI in the dev profile
# (which ./test.sh's cargo test has built already; the simulation crates are
# optimised in it), runs a small fast programme (the 4-axle car from 8 m/s, 2 seeds, ideal and pneumatic
# actuation, a sudden change; about 15 s on 2 cores), then the checks
# (a few seconds).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

fail() { printf '\n!!!!!!!! test-report: %s !!!!!!!!\n\n' "$*" >&2; exit 1; }

find_browser() {
    for b in chromium chromium-browser; do
        if command -v "$b" >/dev/null 2>&1; then
            command -v "$b"
            return 0
        fi
    done
    return 1
}

if ! BROWSER=$(find_browser); then
    echo "chromium is missing: installing Debian's package"
    if [ "$(id -u)" = 0 ]; then
        SUDO=()
    elif command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo -n)
    else
        fail "chromium is not installed and this user can neither apt-get (not root) nor sudo: install the Debian package chromium"
    fi
    "${SUDO[@]}" apt-get update -qq || fail "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -qq --no-install-recommends chromium >/dev/null \
        || fail "apt-get install chromium failed"
    BROWSER=$(find_browser) || fail "chromium is still not on PATH after apt-get install"
fi
echo "browser: $("$BROWSER" --version 2>/dev/null || echo "$BROWSER")"

# ./test.sh passes the binary its cargo test built (ANTISLIP_BIN).
if [ -n "${ANTISLIP_BIN:-}" ]; then
    BIN=$ANTISLIP_BIN
else
    cargo build -p antislip-cli --locked
    BIN="$ROOT/target/debug/antislip"
fi
[ -x "$BIN" ] || fail "no CLI binary at $BIN"

WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cat >"$WORK/programme.toml" <<EOF
# A small fast programme for the report's browser test.
name = "report-test"
description = "The 4-axle car from 8 m/s on low adhesion, ideal and pneumatic actuation, and a sudden change"
seed = 1
seeds = 2
scenario = "$ROOT/scenarios/metro-4-low-adhesion-kalman.toml"

[set]
"initial.speed_m_s" = 8.0
"demand.start_s" = 2.0
"simulation.duration_s" = 25.0

[criteria.extension]
metric = "stopping_distance_extension"
max = 0.25
basis = "placeholder"

[criteria.utilisation]
metric = "adhesion_utilisation"
min = 0.85
basis = "UIC 541-05, 85 % (docs/references.md: unchecked)"

[criteria.no-lock]
metric = "wheel_lock_time_above_cut_out_s"
max = 0.0
basis = "this test's requirement"

[[tests]]
name = "low"

[[tests]]
name = "low-pneumatic"
[tests.set]
"actuation.kind" = "pneumatic"

[[tests]]
name = "sudden-change"
[tests.set]
"track.surface" = [
    { start_m = 0.0, double_exponential = { c1 = 0.524, c2 = 0.524, a_s_per_m = 0.405, b_s_per_m = 0.9 }, sliding_floor = 0.4 },
    { start_m = 25.0, double_exponential = { c1 = 0.2096, c2 = 0.2096, a_s_per_m = 0.405, b_s_per_m = 0.9 }, sliding_floor = 0.4 },
    { start_m = 35.0, double_exponential = { c1 = 0.524, c2 = 0.524, a_s_per_m = 0.405, b_s_per_m = 0.9 }, sliding_floor = 0.4 },
]
[tests.criteria.utilisation]
skip = "the demand, not the WSP, limits the braking on high adhesion"
EOF

REPORT="$WORK/report.html"
started=$(date +%s.%N)
status=0
"$BIN" suite "$WORK/programme.toml" --html "$REPORT" >"$WORK/table.txt" || status=$?
cat "$WORK/table.txt"
# 0: every criterion passed, 1: one failed (a finding, not a broken report).
[ "$status" = 0 ] || [ "$status" = 1 ] || fail "antislip suite exited $status"
[ -s "$REPORT" ] || fail "no report written"
runs_done=$(date +%s.%N)
# REPORT_KEEP=FILE keeps a copy of the report (to look at it).
[ -z "${REPORT_KEEP:-}" ] || cp "$REPORT" "$REPORT_KEEP"

expected=$(grep -c '<figure class="plot"' "$REPORT" || true)
traces=$(grep -c 'data-figure="traces"' "$REPORT" || true)
criteria=$(grep -c 'data-figure="criterion"' "$REPORT" || true)
[ "$traces" = 3 ] || fail "the report has $traces trace figures, expected 3 (one per test)"
[ "$criteria" = 3 ] || fail "the report has $criteria criterion charts, expected 3 (one per criterion)"
[ "$expected" = 6 ] || fail "the report has $expected figures, expected 6"

# The header names what is under test, from the resolved scenarios.
header() { grep -q -- "$1" "$REPORT" || fail "the report's header lacks $2 ($1)"; }
header '<table class="under-test">' "the table of what is under test"
header '<td data-field="law">stsmc, implicit discretisation</td>' "the law and its discretisation"
header '<td data-field="estimator">RLS (bank variant), optimum searcher de</td>' "the estimator and searcher"
header '<td data-field="actuation">ideal (no valves)</td>' "the ideal actuation"
header '<td data-field="actuation">pneumatic: WSP valves per axle</td>' "the valves per axle of low-pneumatic"
header '<td data-field="speed-estimator">kalman</td>' "the speed estimator"
header '<td data-field="car">metro-4: 4 axle(s), 62 t</td>' "the car"
header '<th>seeds</th><td><code>2 per test' "the seeds per test"
header '<th>software</th><td><code>antislip [0-9.]* (git ' "the software version"
# Valves fitted: the low-pneumatic figure has valve-state and vented-air panels.
header 'WSP valve state of each axle' "the valve-state panel"
header 'air vented by each axle' "the vented-air panel"
# Axes of test names, the worst case named by test and seed.
header 'worst: [a-z-]*, seed [0-9]*' "the worst case named by test and seed"
! grep -q '>row</text>' "$REPORT" || fail "a chart's axis is still called row"
echo "ok: the header names the law, estimator, actuation, speed estimator, car, seeds and version"

# Loads $1 in the browser; sets DOM (the page after its scripts ran) and LOG
# (the browser's log on stderr).
load() {
    DOM="$WORK/dom.html"
    LOG="$WORK/browser.log"
    "$BROWSER" --headless --no-sandbox --disable-gpu --no-first-run \
        --user-data-dir="$WORK/profile" --enable-logging=stderr --v=0 \
        --dump-dom "file://$1" >"$DOM" 2>"$LOG" || fail "chromium could not open $1"
}
# The figure counts the page's script wrote: "figures rendered".
counts() {
    grep -o '<p id="render-check"[^>]*>' "$DOM" \
        | sed -E 's/.*data-figures="([0-9]+)".*data-rendered="([0-9]+)".*/\1 \2/'
}
# Saturated lines, clipped dots and the densest line's share of its panel.
saturation() {
    grep -o '<p id="render-check"[^>]*>' "$DOM" \
        | sed -E 's/.*data-saturated="([0-9]+)".*data-clipped="([0-9]+)".*data-coverage="([0-9.]+)".*/\1 \2 \3/'
}
console() { grep -E 'CONSOLE|Uncaught' "$LOG" || true; }

load "$REPORT"
read -r figures rendered < <(counts) || fail "the page's figure check did not run (no #render-check counts in the DOM)"
[ -z "$(console)" ] || { console; fail "the report logged to the console"; }
[ "$figures" = "$expected" ] || fail "the browser saw $figures figures, the file has $expected"
[ "$rendered" = "$expected" ] || {
    grep -o '<figure class="plot"[^>]*>' "$DOM"
    fail "only $rendered of $expected figures rendered"
}
echo "ok: $rendered of $expected figures rendered, no console message"
read -r saturated clipped coverage < <(saturation) || fail "the page's saturation check did not run"
[ "$saturated" = 0 ] || {
    grep -o '<figure class="plot"[^>]*>' "$DOM"
    fail "$saturated line(s) cover more than half of their panel: a saturated block"
}
[ "$clipped" = 0 ] || fail "$clipped dot(s) lie outside their chart's plot area"
echo "ok: no figure is a saturated block (the densest line covers $coverage of its panel), no dot clipped"

# The check must catch a broken report.
sed '0,/<svg /s/<svg /<svg style="display:none" /' "$REPORT" >"$WORK/hidden.html"
load "$WORK/hidden.html"
read -r figures rendered < <(counts)
[ "$rendered" -lt "$figures" ] || fail "a hidden figure was counted as rendered"
sed 's/ points="/ data-points="/g' "$REPORT" >"$WORK/no-lines.html"
load "$WORK/no-lines.html"
read -r figures rendered < <(counts)
[ "$rendered" -lt "$figures" ] || fail "figures without lines were counted as rendered"
sed '0,/<script>/s//<script>throw new Error("planted");<\/script><script>/' "$REPORT" >"$WORK/error.html"
load "$WORK/error.html"
console | grep -q 'planted' || fail "a script error was not seen in the browser's log"
# A saturated figure: a line zigzagging from the bottom to the top of the
# first figure's first panel, as a chattering torque drawn sample by sample.
python3 - "$REPORT" "$WORK/saturated.html" <<'PY'
import re, sys
text = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r'data-panels="(-?\d+) (-?\d+) (-?\d+) (-?\d+)', text)
x0, y0, x1, y1 = map(int, m.groups())
points = " ".join(f"{x},{y0 if i % 2 else y1}" for i, x in enumerate(range(x0, x1, 2)))
line = f'<polyline fill="none" stroke="#1F77B4" points="{points}"/>'
i = text.index("</svg>", m.end())
open(sys.argv[2], "w", encoding="utf-8").write(text[:i] + line + text[i:])
PY
load "$WORK/saturated.html"
read -r saturated clipped coverage < <(saturation)
[ "$saturated" -ge 1 ] || fail "a saturated figure (a line chattering over its whole panel) was not caught"
# A dot outside its chart.
sed '0,/<circle cx="[0-9]*" cy="[0-9]*"/s//<circle cx="-40" cy="-40"/' "$REPORT" >"$WORK/clipped.html"
load "$WORK/clipped.html"
read -r saturated clipped coverage < <(saturation)
[ "$clipped" -ge 1 ] || fail "a dot outside its chart was not caught"
echo "ok: a hidden figure, figures without lines, a script error, a saturated figure and a clipped dot are caught"

finished=$(date +%s.%N)
awk -v a="$started" -v b="$runs_done" -v c="$finished" \
    'BEGIN { printf "test-report: passed (runs %.1f s, browser checks %.1f s)\n", b - a, c - b }'
