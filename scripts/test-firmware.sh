#!/usr/bin/env bash
# The embedded proof (issues 8 and 13): builds the firmware for
# thumbv7em-none-eabihf, runs it under qemu (mps2-an386, Cortex-M4F,
# -icount shift=0), and fails unless every checksum it prints equals the
# host's, in f32 and in f64, the f64 default unit reproduces the simulator's
# own outputs (on the host and on the MCU), the input table is what the
# simulator records now, and the instruction goals of issues 8 and 13 hold
# in f32. Prints the instruction counts (an emulator's, not cycles on
# silicon), writes them to firmware/counts.json (one row per pipeline and
# precision, committed so they can be compared across commits), and prints
# the firmware's flash and RAM.
#
# Installs qemu-system-arm (Debian's apt) when missing; when it cannot, says
# so loudly and skips (exit 0). Same for the thumbv7em-none-eabihf target.
set -euo pipefail
cd "$(dirname "$0")/.."

loud() { printf '\n!!!!!!!! %s !!!!!!!!\n\n' "$*"; }
step() { printf '\n--- %s\n' "$*"; }

TARGET=thumbv7em-none-eabihf
HOST=$(rustc -vV | sed -n 's/^host: //p')
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

if ! rustup target list --installed 2>/dev/null | grep -qx "$TARGET"; then
    if ! rustup target add "$TARGET" >/dev/null 2>&1; then
        loud "FIRMWARE TEST SKIPPED: the $TARGET target could not be installed"
        exit 0
    fi
fi

have_qemu() { qemu-system-arm --version >/dev/null 2>&1; }
if ! have_qemu; then
    step "installing qemu-system-arm"
    sudo=""
    if [ "$(id -u)" != 0 ]; then
        if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
            sudo="sudo -n"
        fi
    fi
    if command -v apt-get >/dev/null 2>&1; then
        { $sudo apt-get update -q && $sudo env DEBIAN_FRONTEND=noninteractive \
            apt-get install -y -q --no-install-recommends qemu-system-arm; } >/tmp/antislip-qemu-install.log 2>&1 || true
    fi
    if ! have_qemu; then
        loud "FIRMWARE TEST SKIPPED: qemu-system-arm is not installed and could not be installed (see /tmp/antislip-qemu-install.log)"
        exit 0
    fi
fi
qemu-system-arm --version | head -1

cd firmware
# The firmware workspace has its own target dir, whatever the environment says.
export CARGO_TARGET_DIR="$PWD/target"
step "rustfmt and clippy (-D warnings) of the firmware workspace"
cargo fmt --all --check
cargo clippy --release --locked -p antislip-firmware -p antislip-fw-loop -- -D warnings
cargo clippy --release --locked -p antislip-fw-host --target "$HOST" -- -D warnings
# The generator links the simulator; lint the generator itself (the
# simulator is linted by the host workspace's clippy).
cargo clippy --release --locked -p antislip-fw-gen-inputs --target "$HOST" --no-deps -- -D warnings
step "the input table is what the simulator records now (gen-inputs --check)"
cargo run --release --locked -q -p antislip-fw-gen-inputs --target "$HOST" -- --check
step "build the firmware ($TARGET, release)"
cargo build --release --locked -p antislip-firmware
ELF=target/$TARGET/release/antislip-firmware

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# The host runs the same loop twice: with the core crates as the firmware
# builds them (default features off) and as a std application builds them.
step "build and run the host side ($HOST, release; core crates without, then with std)"
cargo build --release -p antislip-fw-host --target "$HOST"
"target/$HOST/release/antislip-fw-host" >"$out/host.txt"
cargo build --release -p antislip-fw-host --target "$HOST" --features std
"target/$HOST/release/antislip-fw-host" >"$out/host-std.txt"
if ! diff "$out/host.txt" "$out/host-std.txt"; then
    echo "FAIL: the host's checksums depend on the std features (diff above: < no_std, > std)" >&2
    exit 1
fi
cat "$out/host.txt"

# Runs the firmware built at $ELF under qemu into $1; fails unless it ran to
# its end ("done"). $2 names it in the failure.
run_qemu() {
    local rc=0
    timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
        -icount shift=0 -semihosting-config enable=on,target=native \
        -kernel "$ELF" >"$1" 2>&1 || rc=$?
    if [ "$rc" != 0 ] || ! grep -qx done "$1"; then
        cat "$1"
        echo "FAIL: the $2 did not run to the end under qemu (exit status $rc)" >&2
        exit 1
    fi
}

step "qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -icount shift=0"
run_qemu "$out/qemu.txt" firmware
grep '^checksum' "$out/qemu.txt" >"$out/qemu-checksums.txt" || true

# The car row runs in a firmware of its own (--features car): in the same
# binary the car's code changes how LTO inlines the unit pipelines' shared
# code, and so their counts. Its checksums join the others'; then the
# default firmware is put back for the flash and RAM report.
step "the car row: the firmware with --features car, under qemu"
cargo build --release --locked -p antislip-firmware --features car
run_qemu "$out/qemu-car.txt" "car firmware"
grep '^checksum' "$out/qemu-car.txt" >>"$out/qemu-checksums.txt" || true
cargo build --release --locked -p antislip-firmware
cat "$out/qemu-checksums.txt"

step "compare host and qemu"
fail=0
for p in f32 f64; do
    h=$(grep -c "^checksum $p " "$out/host.txt" || true)
    if [ "$h" = 0 ]; then
        echo "FAIL: the host printed no $p checksum" >&2
        fail=1
    elif diff <(grep "^checksum $p " "$out/host.txt") <(grep "^checksum $p " "$out/qemu-checksums.txt"); then
        echo "$p: all $h checksums equal (host no_std = host std = qemu)"
    else
        echo "FAIL: $p checksums differ between the host and qemu (diff above: < host, > qemu)" >&2
        fail=1
    fi
done
for f in "$out/host.txt" "$out/qemu.txt"; do
    line=$(grep '^simulator ' "$f" || true)
    echo "${f##*/}: $line"
    case "$line" in
        *" match") ;;
        *) echo "FAIL: the f64 default unit did not reproduce the simulator's outputs (${f##*/}; regenerate the table if the simulator changed: see firmware/README.md)" >&2
           fail=1 ;;
    esac
done
[ "$fail" = 0 ] || exit 1

step "instruction counts (qemu -icount shift=0: instructions on an emulator, NOT cycles on silicon)"
grep -E '^(calibration|state|ram)' "$out/qemu.txt"
grep -E '^ram' "$out/qemu-car.txt" | sed 's/^/car firmware: /'
echo "(SysTick on the processor clock: 25 MHz in qemu's mps2, so 40 instructions per tick under -icount shift=0)"
# Budget: one 16 ms estimation period at 168 MHz = 2 688 000 cycles.
awk -v budget=2688000 '
    $1 == "icount" {
        key = $2 " " $3
        if (!(key in seen)) { seen[key] = 1; order[n++] = key }
        mean[key, $4] = $8; max[key, $4] = $10
    }
    END {
        printf "%-4s %-18s %14s %14s %14s %12s %12s  %s\n", "prec", "pipeline", "est. update", "est. max", "ctrl update", "period mean", "period max", "max period fits 16 ms @ 168 MHz?"
        for (i = 0; i < n; i++) {
            k = order[i]; split(k, a, " ")
            if ((k, "period") in mean) {
                fits = (max[k, "period"] + 0 <= budget) ? "yes" : "NO"
                printf "%-4s %-18s %14s %14s %14s %12s %12s  %s\n", a[1], a[2], mean[k, "estimation-update"], max[k, "estimation-update"], mean[k, "control-update"], mean[k, "period"], max[k, "period"], fits
            } else {
                printf "%-4s %-18s %14s %14s (one RLS bank update)\n", a[1], a[2], mean[k, "update"], max[k, "update"]
            }
        }
    }' "$out/qemu.txt" "$out/qemu-car.txt"
echo "(period = the 16 unit updates of one 16 ms estimation period, the first of which runs the estimator; budget 2 688 000 cycles; instructions per cycle on silicon vary)"
grep '^kernel' "$out/qemu.txt" | awk '{ printf "kernel %s: e^x %s (libm %s), one mu evaluation %s instructions per call (mean of %s calls)\n", $2, $6, $10, $8, $4 }'

# One JSON row per pipeline and precision, as the firmware printed them.
{
    echo "["
    cat "$out/qemu.txt" "$out/qemu-car.txt" | grep '^count ' | sed 's/^count /  /; $!s/$/,/'
    echo "]"
} >counts.json
if command -v python3 >/dev/null 2>&1; then
    python3 -c 'import json, sys; rows = json.load(open(sys.argv[1])); assert rows and all("max_instructions" in r for r in rows)' counts.json
fi
echo "wrote firmware/counts.json ($(grep -c '"pipeline"' counts.json) rows)"

step "flash and RAM of $ELF"
if command -v llvm-size >/dev/null 2>&1; then
    llvm-size -A "$ELF" | grep -E '^(\.vector_table|\.text|\.rodata|\.data|\.bss|\.uninit) '
    sizes=$(llvm-size -A "$ELF")
else
    # readelf understands ARM ELFs on any host: name, size (hex) per section.
    sizes=$(readelf -SW "$ELF" | sed -n 's/^ *\[ *[0-9]*\] *//p' | while read -r name _type _addr _off size _rest; do
        case "$size" in [0-9a-fA-F]*) echo "$name $((16#$size))" ;; esac
    done)
    echo "$sizes" | grep -E '^(\.vector_table|\.text|\.rodata|\.data|\.bss|\.uninit) '
fi
# The recorded input table (readelf prints sizes above 99999 in hex).
table=$(readelf -sW "$ELF" | awk '
    function num(x,    n, i) {
        if (x !~ /^0x/) return x + 0
        for (i = 3; i <= length(x); i++) n = n * 16 + index("0123456789abcdef", tolower(substr(x, i, 1))) - 1
        return n
    }
    $8 ~ /inputs[0-9]*(CONTROL|SAMPLES)/ { s += num($3) }
    END { print s + 0 }')
echo "$sizes" | awk -v table="$table" '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
    $1 == ".data" { flash += $2; ram += $2 }
    $1 == ".bss" || $1 == ".uninit" { ram += $2 }
    END { printf "flash %d bytes (of which the input table %d), static RAM %d bytes (+ stack, above)\n", flash, table, ram }'

step "the instruction goals of issues 8 and 13"
# The goals, enforced in f32 (the precision of a Cortex-M4F's FPU), each on
# the worst period (or update) measured over the whole input table. qemu's
# instruction counts are deterministic for a given binary, so this is a
# budget check like a size limit, not a timing test.
max_of() {
    sed -n "s/.*\"pipeline\": \"$1\", \"precision\": \"f32\".*\"max_instructions\": \([0-9]*\).*/\1/p" counts.json
}
mean_of() {
    sed -n "s/.*\"pipeline\": \"$1\", \"precision\": \"f32\".*\"mean_instructions\": \([0-9]*\).*/\1/p" counts.json
}
goals=0
# goal NAME PIPELINE LIMIT: fails unless the f32 max of PIPELINE <= LIMIT.
goal() {
    local max mean
    max=$(max_of "$2")
    mean=$(mean_of "$2")
    if [ -z "$max" ]; then
        echo "FAIL: no f32 count for '$2' in counts.json" >&2
        goals=1
        return
    fi
    awk -v name="$1" -v max="$max" -v mean="$mean" -v limit="$3" 'BEGIN {
        ok = (max <= limit)
        printf "goal: %s <= %d: %s (mean %d, max %d, %.2f of the limit)\n", name, limit, (ok ? "yes" : "NO"), mean, max, max / limit
        exit !ok
    }' || goals=1
}
# Issue 13.
goal "one bank update (f32: the default RLS, worst case)" "bank update" 150000
goal "the default unit's 16 ms period (f32: bank + paper DE + 16 controller updates), 0.85 of the budget of 2 688 000" "bank + paper DE" 2284800
goal "the closed-form period (f32: paper RLS + closed form + 16 controller updates)" "paper RLS + closed form" 10000
# Issue 8.
goal "the paper-faithful period (f32: paper RLS + paper DE + 16 controller updates)" "paper RLS + paper DE" 2688000
echo
echo "firmware: host and qemu agree bit for bit in f32 and f64, and the f64 default unit reproduces the simulator's outputs ($SECONDS s)"
if [ "$goals" != 0 ]; then
    echo "FAIL: an instruction goal of issue 8 or 13 is missed (above; the counts are in firmware/counts.json)" >&2
    exit 1
fi
