#!/usr/bin/env bash
# Boot smoke test of the STM32F4 board's image: the release `srdc` built for `stm32f4`
# (panic-never) runs under QEMU's netduinoplus2 (STM32F405) and must send its start-up banner
# over USART1, then the scan loop's status frames. Only the boot is proven here: QEMU's
# netduinoplus2 leaves GPIO unimplemented (reads 0), answers SPI with zeros, has no IWDG and
# runs SysTick at a fixed 168 MHz (see ../shared/PIL.md).
#
# Usage: scripts/stm32f4-smoke.sh [ELF]   (default: the build in target/stm32f4)
# Needs: qemu-system-arm; the image (scripts/cargo-target.sh build -p srdc --bins --release
# --no-default-features --features stm32f4 --target-dir target/stm32f4).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
elf="${1:-${CARGO_TARGET_DIR:-$root/target}/stm32f4/thumbv7em-none-eabihf/release/srdc}"
[[ -f "$elf" ]] || { echo "stm32f4-smoke: no image at $elf" >&2; exit 1; }
banner='(stm32f4, STM32F405, HSI 16 MHz)'
dir="$(mktemp -d)"
qemu_pid=
cleanup() {
    local rc=$?
    if [[ -n "$qemu_pid" ]]; then
        kill -9 "$qemu_pid" 2>/dev/null || true
        wait "$qemu_pid" 2>/dev/null || true
    fi
    rm -rf "$dir"
    exit "$rc"
}
trap cleanup EXIT
# USART1 is the first -serial; the monitor off so that nothing reads stdin.
qemu-system-arm -machine netduinoplus2 -display none -monitor none \
    -chardev "file,id=usart1,path=$dir/usart1.bin" -serial chardev:usart1 \
    -kernel "$elf" >"$dir/qemu.log" 2>&1 &
qemu_pid=$!
t0=$(date +%s%N)
for _ in $(seq 100); do
    if grep -aqF "$banner" "$dir/usart1.bin" 2>/dev/null \
        && (( $(stat -c %s "$dir/usart1.bin") > 2000 )); then
        break
    fi
    kill -0 "$qemu_pid" 2>/dev/null || break
    sleep 0.1
done
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
line="$(grep -aoE "srdc [^\r]*$banner[^\r]*" "$dir/usart1.bin" | head -n 1 || true)"
bytes=$(stat -c %s "$dir/usart1.bin" 2>/dev/null || echo 0)
if [[ -z "$line" ]]; then
    echo "stm32f4-smoke: no banner on USART1 within ${ms} ms; QEMU said:" >&2
    cat "$dir/qemu.log" >&2
    head -c 300 "$dir/usart1.bin" | od -c | head -n 10 >&2
    exit 1
fi
echo "stm32f4-smoke: banner on USART1 after ${ms} ms: $line"
# After the banner and its frame delimiter come the scan loop's COBS frames (status every scan).
frames=$(tr -cd '\000' <"$dir/usart1.bin" | wc -c)
if (( frames < 3 )); then
    echo "stm32f4-smoke: the banner came, but no scan loop frames after it ($bytes bytes)" >&2
    exit 1
fi
echo "stm32f4-smoke: PASS ($bytes bytes on USART1, $((frames - 1)) frames after the banner)"
