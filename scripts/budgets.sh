#!/usr/bin/env bash
# The firmware budgets in one command: builds the release target images and measures
#   flash_bytes            GNU `size -A` of the production image `srdc`:
#                          .vector_table + .text + .rodata + .data
#   static_ram_bytes       .data + .bss + .uninit of `srdc` PLUS main's frame, which holds the
#                          controller and cabinet state for ever (main never returns; the state
#                          is not in a `static` because that would need `unsafe`)
#   stack_scan_bytes       `srdc` under QEMU: deepest stack below the scan loop over 100 scans
#                          of Cabinet::scan, SysTick exception frames included (gdb paint)
#   stack_step_bytes       `selftest` under QEMU: deepest stack of Controller::step below the
#                          replay loop over every recorded scan of firmware/vectors/
#   stack_startup_bytes    `srdc`: peak from reset to the scan loop (for information)
#   instructions_per_scan  `selftest` under QEMU -icount: max and mean over the recorded
#                          scans (executed INSTRUCTIONS, not Cortex-M4 cycles)
# (scripts/stack-highwater.gdb.py does the painting) and compares them with the targets and
# with the figures checked in at budgets/budgets.txt.
# Fails when a figure exceeds its target or differs from the checked-in one by more than the
# tolerance (so growth shows in review: re-run with --update and commit budgets/budgets.txt).
#
# Usage: scripts/budgets.sh [--update]
# Needs: qemu-system-arm, gdb-multiarch, binutils `size` (scripts/install-ci-tools.sh).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
update=0
[[ "${1:-}" == "--update" ]] && update=1

# Targets (issue 5) and the tolerance against the checked-in figures.
declare -A target=(
    [flash_bytes]=49152
    [static_ram_bytes]=8192
    [stack_scan_bytes]=2048
    [stack_step_bytes]=2048
    [instructions_per_scan_max]=4000
)
# Percent, for figures measured with the same compiler as the file (with another one, e.g.
# Debian's rustc on the fallback route, only the targets are checked); anything beyond it is
# a real change that should be reviewed.
tolerance_pct=5

out_dir="${CARGO_TARGET_DIR:-$root/target}/thumbv7em-none-eabihf/release"
scripts/cargo-target.sh build -p firmware --bins --release
srdc="$out_dir/srdc"
selftest="$out_dir/selftest"

declare -A got
read -r got[flash_bytes] got[static_ram_bytes] < <(size -A "$srdc" | awk '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
    $1 == ".data" { flash += $2; ram += $2 }
    $1 == ".bss" || $1 == ".uninit" { ram += $2 }
    END { print flash + 0, ram + 0 }')

qemu=(qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic -icount shift=5
      -semihosting-config enable=on,target=native)

log="$(mktemp)"
trap 'rm -f "$log"' EXIT
if ! timeout 120 "${qemu[@]}" -kernel "$selftest" >"$log" 2>&1; then
    cat "$log"
    echo "budgets: the QEMU self-test failed" >&2
    exit 1
fi
cat "$log"
grep -q '^selftest: PASS' "$log" || { cat "$log"; echo "budgets: no PASS line" >&2; exit 1; }
line="$(grep '^selftest: instructions per scan' "$log")"
got[instructions_per_scan_max]="$(sed -E 's/.* max ([0-9]+) .*/\1/' <<<"$line")"
got[instructions_per_scan_mean]="$(sed -E 's/.* mean ([0-9]+) .*/\1/' <<<"$line")"
scans="$(sed -E 's/.* over ([0-9]+) scans.*/\1/' <<<"$line")"

# Stack: one QEMU + gdb run per image (QEMU waits for gdb with -S).
measure_stack() {
    local image="$1" elf="$2" port=$((20000 + RANDOM % 20000)) out
    timeout 120 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
        -icount shift=5,sleep=off -semihosting-config enable=on,target=native \
        -gdb "tcp::$port" -S -kernel "$elf" >/dev/null 2>&1 &
    local qemu_pid=$!
    sleep 0.5
    out="$(SRP_STACK_IMAGE="$image" SRP_STACK_SCANS=100 SRP_GDB_PORT="$port" timeout 120 \
        gdb-multiarch -q -batch -nx -x scripts/stack-highwater.gdb.py "$elf" 2>&1 || true)"
    wait "$qemu_pid" || true
    grep '^STACK' <<<"$out" || { echo "$out" >&2; echo "budgets: stack measurement of $image failed" >&2; return 1; }
}
field() { sed -E "s/.* $1=([0-9]+).*/\1/" <<<"$2"; }
step_line="$(measure_stack selftest "$selftest")"
echo "$step_line"
srdc_line="$(measure_stack srdc "$srdc")"
echo "$srdc_line"
got[stack_step_bytes]="$(field scan_bytes "$step_line")"
got[stack_scan_bytes]="$(field scan_bytes "$srdc_line")"
got[stack_startup_bytes]="$(field init_peak_bytes "$srdc_line")"
main_frame="$(field main_frame_bytes "$srdc_line")"
sections_ram="${got[static_ram_bytes]}"
got[static_ram_bytes]=$(( sections_ram + main_frame ))

rustc_version="$(scripts/cargo-target.sh rustc-version | awk '{print $1, $2}')"
table() {
    echo "# SRDC firmware budgets: thumbv7em-none-eabihf, release, $rustc_version."
    echo "# Written by scripts/budgets.sh --update; CI fails when a figure exceeds its target or"
    echo "# differs from this file by more than ${tolerance_pct} %."
    echo "# instructions: QEMU -icount count of executed instructions per Controller::step"
    echo "# (not Cortex-M4 cycles), over the $scans replayed scans of firmware/vectors/."
    echo "# static RAM: .data/.bss/.uninit $sections_ram + main's frame (controller and cabinet"
    echo "# state) $main_frame. Stacks by gdb paint under QEMU: scan = srdc below its scan loop"
    echo "# (SysTick frames included), step = Controller::step over the recorded scans,"
    echo "# startup = srdc from reset to the scan loop. Method: scripts/budgets.sh header."
    printf '%-28s %10s %10s\n' "# figure" measured target
    for key in flash_bytes static_ram_bytes stack_scan_bytes stack_step_bytes \
        stack_startup_bytes instructions_per_scan_max instructions_per_scan_mean; do
        printf '%-28s %10s %10s\n' "$key" "${got[$key]}" "${target[$key]:--}"
    done
}
table

status=0
for key in "${!target[@]}"; do
    if (( got[$key] > target[$key] )); then
        echo "budgets: OVER TARGET: $key = ${got[$key]} > ${target[$key]}" >&2
        status=1
    fi
done

file=budgets/budgets.txt
if (( update )); then
    table >"$file"
    echo "budgets: wrote $file"
elif [[ -f "$file" ]] && ! grep -q "release, $rustc_version\.\$" "$file"; then
    # Sizes and counts depend on the compiler (rustup's rustc vs Debian's on the fallback
    # route differ by up to ~35 % in the largest scan): compare like with like only.
    echo "budgets: $file was measured with another compiler ($(sed -nE '1s/.*release, (.*)\.$/\1/p' "$file"));" \
        "this build uses $rustc_version: targets checked, comparison with the file skipped"
elif [[ -f "$file" ]]; then
    while read -r key value _; do
        [[ -z "$key" || "$key" == \#* ]] && continue
        now="${got[$key]:-}"
        [[ -n "$now" ]] || { echo "budgets: unknown figure $key in $file" >&2; status=1; continue; }
        diff=$(( now > value ? now - value : value - now ))
        if (( diff * 100 > value * tolerance_pct )); then
            echo "budgets: $key = $now differs from $file ($value) by more than ${tolerance_pct} %;" \
                "review and run scripts/budgets.sh --update" >&2
            status=1
        fi
    done <"$file"
else
    echo "budgets: $file missing; run scripts/budgets.sh --update" >&2
    status=1
fi
exit "$status"
