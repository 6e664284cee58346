#!/usr/bin/env bash
# The processor-in-the-loop pass: the release `srdc` for the PIL board under QEMU flies the
# default antenna pass (699 s simulated) against the plant, SRC and antenna servo controller,
# with every check of `srp track`. Fails when the run fails or any check does; writes the
# summary to target/pil/summary.json (scripts/budgets.sh reads the target's figures there).
#
# Usage: scripts/pil.sh [srp pil options…]     (e.g. --duration 900, --seed 3)
# Needs: the release srdc (scripts/cargo-target.sh build -p srdc --bins --release) and
# qemu-system-arm (scripts/install-ci-tools.sh). Builds srp itself (release).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
elf="$target_dir/thumbv7em-none-eabihf/release/srdc"
out="$target_dir/pil"
[[ -f "$elf" ]] || { echo "pil: no $elf; build it with: scripts/cargo-target.sh build -p srdc --bins --release" >&2; exit 1; }
cargo build --release -q -p srp
mkdir -p "$out"
summary="$out/summary.json"
rm -f "$summary"
status=0
"$target_dir/release/srp" pil --elf "$elf" --json --no-plots --out "$out" "$@" >/dev/null || status=$?
if [[ ! -f "$summary" ]]; then
    echo "pil: srp pil failed (exit $status) before writing its summary" >&2
    exit 1
fi
# The figures a reviewer looks at, one per line.
fig() { python3 scripts/summary-figure.py "$summary" "$@"; }
fig --show | grep -E '^(passed|sim_duration_s|wall_s|realtime_factor|binary|image|scans|target_scans|focus_error_(y|z)_max_m|instructions_per_scan_(max|mean)|startup_s|first_scan_s|exchanges_per_s|qemu_cpu_s|stack_(main_frame|startup|scan)_bytes|target_restarts) =' |
    sed -E 's/^/pil: /'
if [[ "$(fig passed)" != true ]]; then
    echo "pil: a check failed:" >&2
    python3 -c 'import json,sys; [print(" ", c) for r in json.load(open(sys.argv[1]))["runs"] for c in r["checks"] if not c["passed"]]' "$summary" >&2
    exit 1
fi
[[ "$status" -eq 0 ]] || { echo "pil: srp pil exited with $status" >&2; exit 1; }
fig passed binary scans instructions_per_scan_max realtime_factor focus_error_max_m \
    stack_scan_bytes startup_s >/dev/null || { echo "pil: the summary lacks a figure" >&2; exit 1; }
factor="$(fig realtime_factor)"
if awk -v f="$factor" 'BEGIN { exit !(f < 50) }'; then
    echo "pil: note: ${factor}x real time is below the 50x this machine reaches unloaded (busy machine?)" >&2
fi
echo "pil: PASS"
