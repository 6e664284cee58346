#!/usr/bin/env bash
# The firmware budgets in one command: builds the release target images of both boards and
#   flash_bytes                   GNU `size -A` of `srdc` for the PIL board (QEMU mps2-an386):
#                                 .vector_table + .text + .rodata + .data
#   static_ram_bytes              its .data + .bss + .uninit PLUS main's frame, which holds the
#                                 controller and cabinet state for ever (main never returns; the
#                                 state is not in a `static` because that would need `unsafe`);
#                                 the frame is read from main's prologue (push + sub sp)
#   stack_scan_bytes              `srdc` in the PIL pass: deepest stack below the scan loop over
#                                 every scan (Cabinet::scan, the board's frame exchange, SysTick
#                                 exception frames), painted and read by the board itself
#   stack_step_bytes              `selftest` under QEMU: deepest stack of Controller::step below
#                                 the replay loop over every recorded scan (gdb paint)
#   stack_startup_bytes           `srdc` in the PIL pass: peak from reset to the scan loop
#   instructions_per_scan_*       `selftest` under QEMU -icount: Controller::step alone, max and
#                                 mean over the recorded scans (executed INSTRUCTIONS, not
#                                 Cortex-M4 cycles)
#   pil_instructions_per_scan_*   `srdc` in the PIL pass: the whole Cabinet::scan (the board's
#                                 devices, Controller::step, outputs), max and mean over 34,950
#                                 scans (QEMU instructions)
#   stm32f4_flash_bytes           `srdc` for the STM32F4 board, as flash_bytes
#   stm32f4_static_ram_bytes      its sections plus main's frame, as static_ram_bytes
# (scripts/stack-highwater.gdb.py paints for the self-test; the PIL pass is scripts/pil.sh,
# whose summary this reads when it is newer than the image, and runs otherwise) and compares
# them with the targets and with the figures checked in at budgets/budgets.txt.
# Fails when a figure exceeds its target or differs from the checked-in one by more than the
# tolerance (so growth shows in review: re-run with --update and commit budgets/budgets.txt).
#
# Usage: scripts/budgets.sh [--update]
# Needs: qemu-system-arm, gdb-multiarch, binutils `size`, arm-none-eabi-objdump
# (scripts/install-ci-tools.sh).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
update=0
[[ "${1:-}" == "--update" ]] && update=1

# Targets (issue 5) and the tolerance against the checked-in figures. Revised once (issue 14):
# the PIL image's flash from 48 to 52 KiB for the struts' lean and the table feed-forward
# (+2.5 KB; the STM32F4 image still fits 48 KiB), and the step maximum from 4,000 to 8,192 since
# the self-test's vectors hold the settings download the HIL now makes at start-up: its commit
# scan costs ~7,500. Issue 14 item 8, in part: the self-test replays a third vector,
# worst_case (both downloads, every refusal and interlock, jogs, a feed change); the settings
# commit validates once, divides in u64 and is split over two scans (PROTOCOL.md §10), so its
# scans cost ~4,300 instead of 7,890, and the step maximum is lowered to 5,120. It is a
# worst_case scan that receives a 160-byte over-long frame in auto (~4,880: every received
# byte is un-stuffed in its scan). <= 4,000 stays open: tracking scans reach ~4,050, the
# settings commit's derivation scan ~4,320, and a frame beyond the protocol's largest message
# (40 bytes) costs ~6.5 instructions a byte.
# Revised again (issue 14, brakes and the deadband's filter): static RAM from 8 to 10 KiB on
# both boards. main's frame grew 2.1 KB (PIL 7,072 -> 9,232 B, STM32F4 5,928 -> 8,072 B)
# while the Controller itself grew ~200 B (host size_of 4,200 -> 4,416 B); the cause of the
# rest (a temporary LTO keeps in main's frame?) is not found, so this is a revision, not a fix.
# Revised a third time (issue 14 item 4, the axis reference, controller/reference.rs): flash
# from 52 to 54 KiB (PIL) and 48 to 50 KiB (STM32F4), the step maximum from 5,120 to 5,632.
# The reference costs ~1.7 KB of flash (LTO inlines its profile once per axis; an out-of-line
# copy over a slice came out larger, 3.9 KB, its loops unrolled) and ~300 instructions in the
# mean scan (3,359 -> ~3,670; the worst scan 4,876 -> ~5,170). A size and speed pass over it
# is open, like <= 4,000 above.
# Issue 14 item 8, a second part: the frame codec. The writer stores fields raw and finishes
# with the CRC and COBS in place; a frame whole in a scan's bytes decodes in place, so the
# over-long frame costs ~1 instruction a byte beyond the buffer. Step max 5,155 -> ~4,890,
# mean 3,664 -> ~3,560, flash 53,760 -> ~51,950 B (PIL) and 50,080 -> ~48,270 B (STM32F4):
# the step maximum is lowered to 5,120 and the flash targets to 52 and 48 KiB. <= 4,000 stays open: the settings commit's two scans
# (~4,630 and, in worst_case, ~4,890: 64-bit divisions and Settings copies) and tracking scans
# up to ~4,540 (the status frame ~1,100 of them: ~39 zero bytes to stuff, the CRC).
# scripts/scan-profile.py shows where a scan's instructions go.
# Every instruction figure above is HALF the executed count: the self-test and the PIL board
# calibrated SysTick ticks with cortex_m::asm::delay(n) taken as 2*(1 + n/2) instructions, an
# older release's loop; cortex-m 0.7.10 loops n + 1 times (2*(n + 1) instructions). Fixed
# 2026-12-17; the check below now ties the calibration to QEMU's clock (-icount shift=5:
# 32 ns an instruction; the mps2-an386 SysTick: 25 MHz, 40 ns a tick; so 0.8 ticks an
# instruction). In true counts the step's worst scan is ~10,370 and its mean ~7,610 (with the
# resolver cross-check, ~+500 in the mean: issue 14 item 4); issue 14 item 8's "<= 4,000" was
# written in the halved units, so it means <= 8,000 executed, still open. The step maximum
# target is restated in true counts, 10,752 (the halved 5,120 doubled plus the cross-check),
# and the flash targets go back to 54 KiB (PIL) and 50 KiB (STM32F4): the cross-check costs
# ~1.4 KB (six resolver channels and their check in the unrolled jack loop, three settings
# words) of the 1.8 KB the codec pass freed. Static RAM of the PIL board from 10 to 11 KiB:
# main's frame grew 848 B (8,368 -> 9,216 B) for ~350 B of new state (six ResolverChecks of
# 40 B, the derived limits, six more ADC words in each input image it holds); the rest is the
# growth of main's frame noted above, cause still not found (STM32F4: 9,152 B, inside 10 KiB).
# Issue 14 item 8, a third part (true counts): 64-bit quotients on the 32-bit divider
# (units::divide, its long division out of line: inlined at each caller it cost ~9 KB of
# flash), i64-to-i32 saturation on the halves, the period's quotients taken once, the DAC
# chain's gains computed once per settings commit (by its validation), a frame's room sized
# by its message, no product for a jack that goes its axis's whole way. Step max 10,369 ->
# 9,207, mean 7,614 -> 7,264; flash 53,380 -> 52,344 B (PIL) and 49,572 -> 48,548 B
# (STM32F4). Targets lowered: step max 9,728 (9.5 Ki), flash 52 KiB (PIL) and 48 KiB
# (STM32F4). Static RAM +32 B (main's frame 9,216 -> 9,248 B: the period's cached quotient,
# a u64, in each ScanPeriod the state holds, and the commit's DacGains).
# <= 8,000 stays open: 556 of the 1,441 scans are over it (startup_track 220 of 400), the
# mean being 7,264. The worst (~9,200) are tracking scans with a profiled move and the tail's
# jogs; a scan's largest shares are the status frame (~2,100: the CRC and the COBS of its 116
# bytes, the fields), the jacks' inputs (~1,750 with the resolver cross-check) and the
# references when they step (~1,000). A settings commit's two scans: ~7,200 and 8,350-8,830.
# Issue 14 item 8, a fourth part (true counts): the table's segment guessed from the last scan
# (OffsetTable::offsets_near) and its blend in 32-bit arithmetic, the status frame written
# over last scan's transmit bytes (no zeros copied in), the settings apply's derived constants
# used in place (no byte-wise moves of the result), 8-bit-digit long division for divisors
# below 2^24 (a profiled move's shares), a qsub abs. Step max 9,207 -> 8,711, mean 7,264 ->
# 6,992; stacks of a scan and of the step -320 B (1,800 -> 1,480, 1,788 -> 1,468: the apply's
# moves are gone); flash +216 B (PIL 52,560, STM32F4 48,760: the status's own encode path).
# Then, the same session: the status body's room checked once (no bounds check per field),
# the limit-switch checks out of line with the no-switch case first, a jack's drive bit from
# its index (not bitflags' iterator), the rotation's braking-curve root taken only where the
# step's bounds do not decide (exact: floor(sqrt N) >= y iff N >= y^2), the axes' jacks as
# arrays (the per-scan loops unroll), the elevation samples in a fixed ring, the frame room
# by Vec::resize, and no u64 / u64 left (compiler-builtins' 64-bit division unlinked, -912 B).
# Step max 8,711 -> 8,100, mean 6,992 -> 6,391; flash 52,560 -> 52,372 B (PIL), 48,760 ->
# 48,536 B (STM32F4); static RAM +112 B (main's frame 9,264 -> 9,376 B, PIL; no state was
# added, so LTO's temporaries again, cause not found), stacks of a scan and a step +48 B.
# Then ratio_to out of line (inlined into the profiled step's unrolled loop it cost ~1 KB),
# which paid for the unit feed-forward gain's shortcut (the speed itself, the product bit for
# bit: +644 B); an ack's room checked once; the COBS code walk without saturating adds; the
# elevation rate clamped in 32 bits. Step max 8,100 -> 7,966, mean 6,391 -> 6,329; flash
# 52,864 B (PIL), 49,028 B (STM32F4: 124 B left of its target, the closest budget). Issue 14
# item 8's <= 8,000 is met: no scan of the 1,441 is over it. The step maximum target is
# lowered to 8,192 (8 Ki): 2.8 % of headroom for a change of compiler.
# Then a behaviour fix: a reversal after a near-target hand-over restarts the axis reference
# from rest (the hand-over keeps its jump as the step; only axes that stepped take their
# steps after the loop). Step max 7,966 -> 7,994, mean 6,329 -> 6,357; flash 52,996 B (PIL),
# 49,136 B (STM32F4: 16 B left of its target). Targets unchanged.
declare -A target=(
    [flash_bytes]=53248
    [static_ram_bytes]=11264
    [stack_scan_bytes]=2048
    [stack_step_bytes]=2048
    [instructions_per_scan_max]=8192
    [stm32f4_flash_bytes]=49152
    [stm32f4_static_ram_bytes]=10240
)
# Percent, for figures measured with the same compiler as the file (with another one, e.g.
# Debian's rustc on the fallback route, only the targets are checked); anything beyond it is
# a real change that should be reviewed.
tolerance_pct=5

target_dir="${CARGO_TARGET_DIR:-$root/target}"
out_dir="$target_dir/thumbv7em-none-eabihf/release"
stm32_dir="$target_dir/stm32f4"
# The boards never build in one cargo invocation; the STM32's build has a folder of its own so
# that the PIL image stays where `srp pil` looks for it.
scripts/cargo-target.sh build -p srdc --bins --release
scripts/cargo-target.sh build -p srdc --bins --release --no-default-features --features stm32f4 \
    --target-dir "$stm32_dir"
srdc="$out_dir/srdc"
selftest="$out_dir/selftest"
stm32="$stm32_dir/thumbv7em-none-eabihf/release/srdc"

# "flash ram" of the sections of an image.
sections() {
    size -A "$1" | awk '
        $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { flash += $2 }
        $1 == ".data" { flash += $2; ram += $2 }
        $1 == ".bss" || $1 == ".uninit" { ram += $2 }
        END { print flash + 0, ram + 0 }'
}
# Bytes of main's frame, from its prologue: 4 per pushed register, plus every `sub sp`.
main_frame() {
    arm-none-eabi-objdump -d --no-show-raw-insn -C "$1" | awk '
        /^[0-9a-f]+ <srdc::target::__cortex_m_rt_main>:$/ { on = 1; n = 0; next }
        on && n++ < 8 {
            if ($2 ~ /^push/) { regs = $0; sub(/.*\{/, "", regs); sub(/\}.*/, "", regs); bytes += 4 * split(regs, r, ",") }
            if ($2 ~ /^vpush/) { regs = $0; sub(/.*\{/, "", regs); sub(/\}.*/, "", regs); bytes += 8 * split(regs, r, ",") }
            if ($2 ~ /^sub/ && $0 ~ /sp, (sp, )?#/) { imm = $0; sub(/.*#/, "", imm); sub(/[^0-9].*/, "", imm); bytes += imm }
        }
        on && n >= 8 { on = 0 }
        END { print bytes + 0 }'
}

declare -A got
read -r got[flash_bytes] sections_ram < <(sections "$srdc")
frame="$(main_frame "$srdc")"
got[static_ram_bytes]=$(( sections_ram + frame ))
read -r got[stm32f4_flash_bytes] stm32_sections_ram < <(sections "$stm32")
stm32_frame="$(main_frame "$stm32")"
got[stm32f4_static_ram_bytes]=$(( stm32_sections_ram + stm32_frame ))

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
# The meter's calibration against QEMU's clock (see the targets' note): 0.8 ticks an
# instruction, to 0.1 %.
cal="$(grep '^selftest: calibration' "$log")" || { echo "budgets: no calibration line" >&2; exit 1; }
cal_ticks="$(sed -E 's/.*calibration ([0-9]+) SysTick ticks per ([0-9]+) instructions.*/\1/' <<<"$cal")"
cal_instr="$(sed -E 's/.*calibration ([0-9]+) SysTick ticks per ([0-9]+) instructions.*/\2/' <<<"$cal")"
if (( cal_ticks * 1000 < cal_instr * 799 || cal_ticks * 1000 > cal_instr * 801 )); then
    echo "budgets: the calibration ($cal_ticks ticks per $cal_instr instructions) is not QEMU's 0.8 ticks an instruction: the meter miscounts" >&2
    exit 1
fi
line="$(grep '^selftest: instructions per scan' "$log")"
got[instructions_per_scan_max]="$(sed -E 's/.* max ([0-9]+) .*/\1/' <<<"$line")"
got[instructions_per_scan_mean]="$(sed -E 's/.* mean ([0-9]+) .*/\1/' <<<"$line")"
scans="$(sed -E 's/.* over ([0-9]+) scans.*/\1/' <<<"$line")"

# Stack of Controller::step: the self-test under QEMU + gdb (QEMU waits for gdb with -S).
port=$((20000 + RANDOM % 20000))
timeout 120 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
    -icount shift=5,sleep=off -semihosting-config enable=on,target=native \
    -gdb "tcp::$port" -S -kernel "$selftest" >/dev/null 2>&1 &
qemu_pid=$!
sleep 0.5
step_out="$(SRP_GDB_PORT="$port" timeout 120 \
    gdb-multiarch -q -batch -nx -x scripts/stack-highwater.gdb.py "$selftest" 2>&1 || true)"
wait "$qemu_pid" || true
step_line="$(grep '^STACK' <<<"$step_out")" || { echo "$step_out" >&2; echo "budgets: stack measurement of selftest failed" >&2; exit 1; }
echo "$step_line"
got[stack_step_bytes]="$(sed -E 's/.* scan_bytes=([0-9]+).*/\1/' <<<"$step_line")"

# The srdc figures of the PIL pass (its summary if newer than the image, else a fresh pass).
summary="$target_dir/pil/summary.json"
if [[ ! -f "$summary" || "$summary" -ot "$srdc" ]]; then
    scripts/pil.sh
fi
figure() {
    local v
    v="$(python3 scripts/summary-figure.py "$summary" "$1")" || v=""
    [[ -n "$v" ]] || { echo "budgets: no $1 in $summary" >&2; exit 1; }
    echo "$v"
}
got[stack_scan_bytes]="$(figure stack_scan_bytes)"
got[stack_startup_bytes]="$(figure stack_startup_bytes)"
got[pil_instructions_per_scan_max]="$(figure instructions_per_scan_max)"
got[pil_instructions_per_scan_mean]="$(figure instructions_per_scan_mean)"
pil_scans="$(figure target_scans)"
# The board's own reading of main's frame must agree with the prologue (it adds the few
# bytes of cortex-m-rt's entry trampoline).
measured_frame="$(figure stack_main_frame_bytes)"
if (( measured_frame < frame || measured_frame > frame + 64 )); then
    echo "budgets: main's frame is $frame B by its prologue but $measured_frame B as the PIL board measured it" >&2
    exit 1
fi

rustc_version="$(scripts/cargo-target.sh rustc-version | awk '{print $1, $2}')"
table() {
    echo "# SRDC firmware budgets: thumbv7em-none-eabihf, release, $rustc_version."
    echo "# Written by scripts/budgets.sh --update; CI fails when a figure exceeds its target or"
    echo "# differs from this file by more than ${tolerance_pct} %."
    echo "# instructions: QEMU -icount counts of executed instructions (not Cortex-M4 cycles):"
    echo "# Controller::step over the $scans replayed scans of firmware/vectors/ (selftest), and the"
    echo "# whole Cabinet::scan of srdc on the PIL board over the $pil_scans scans of the PIL pass."
    echo "# static RAM: sections + main's frame (controller and cabinet state, from its prologue):"
    echo "# PIL board $sections_ram + $frame B, STM32F4 board $stm32_sections_ram + $stm32_frame B."
    echo "# Stacks: scan = srdc below its scan loop over the PIL pass, startup = srdc from reset to"
    echo "# the loop (both painted by the PIL board), step = Controller::step (selftest, gdb paint)."
    echo "# flash/static RAM without prefix: srdc for the PIL board. Method: scripts/budgets.sh header."
    printf '%-32s %10s %10s\n' "# figure" measured target
    for key in flash_bytes static_ram_bytes stack_scan_bytes stack_step_bytes \
        stack_startup_bytes instructions_per_scan_max instructions_per_scan_mean \
        pil_instructions_per_scan_max pil_instructions_per_scan_mean \
        stm32f4_flash_bytes stm32f4_static_ram_bytes; do
        printf '%-32s %10s %10s\n' "$key" "${got[$key]}" "${target[$key]:--}"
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
    scripts/readme-budgets.py --write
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
scripts/readme-budgets.py --check || status=1
exit "$status"
