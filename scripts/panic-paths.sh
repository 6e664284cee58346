#!/usr/bin/env bash
# Names the functions of the release target images that still reach a panic.
#
# The release images link panic-never, so a reachable panic shows only as an undefined-symbol
# link error without a location. This script links them instead with feature `panic-report`
# (a semihosting panic handler), disassembles them, and lists every function that calls into
# the core library's panic entry points (panic_fmt, panic_bounds_check, unwrap_failed,
# slice index failures, …): those are the call sites to fix.
# Writes the list to stdout and to budgets/panic-paths.txt; exits 1 if any path remains.
#
# Usage: scripts/panic-paths.sh    Needs: arm-none-eabi-objdump (Debian: binutils-arm-none-eabi)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
if ! command -v arm-none-eabi-objdump >/dev/null; then
    apt-get install -y -qq --no-install-recommends binutils-arm-none-eabi >/dev/null \
        || { apt-get update -qq && apt-get install -y -qq --no-install-recommends binutils-arm-none-eabi >/dev/null; }
fi
dir="${CARGO_TARGET_DIR:-$root/target}/panic-report"
# One build per board (the two never build in one cargo invocation), in folders of their own.
for board in pil stm32f4; do
    scripts/cargo-target.sh build -p srdc --bins --release --no-default-features \
        --features "panic-report,$board" --target-dir "$dir/$board"
done
report=budgets/panic-paths.txt
{
    echo "# Call sites in the release images that reach a panic (scripts/panic-paths.sh)."
    echo "# Each line: image: function -> panic entry | innermost source line <- our crate's"
    echo "# inlined frames (outward). No lines = panic-free."
    echo "# Usual causes: core/src/cmp.rs (Ord::clamp asserts min <= max: use .max(lo).min(hi)),"
    echo "# slice indexing (use .get), integer division by a runtime divisor (checked_div),"
    echo "# RefCell::borrow_mut (try_borrow_mut), unwrap/expect."
    for image in pil/srdc pil/selftest stm32f4/srdc stm32f4/selftest; do
        bin="$image"
        elf="$dir/${image%/*}/thumbv7em-none-eabihf/release/${image#*/}"
        arm-none-eabi-objdump -d --no-show-raw-insn -C "$elf" |
            awk -v bin="$bin" '
                /^[0-9a-f]+ <.*>:$/ { fn = substr($0, index($0, "<") + 1); sub(/>:$/, "", fn); next }
                /\t(bl|b\.w|b)\t/ && /<.*>/ {
                    callee = substr($0, index($0, "<") + 1); sub(/>.*$/, "", callee)
                    if (fn ~ /^(core::panicking|core::panic|core::result::unwrap_failed|core::option::(unwrap|expect)_failed|core::slice::index|core::cell::panic|rust_begin_unwind|.*panic_fmt|.*panic_bounds_check)/) next
                    if (callee ~ /(core::panicking::|panic_bounds_check|unwrap_failed|expect_failed|slice_(start|end)?_?index_.*fail|slice_index_order_fail|str_index_overflow_fail|rust_begin_unwind|core::cell::panic_already)/) {
                        addr = $1; sub(/:$/, "", addr)
                        print addr "\t" fn "\t" callee
                    }
                }' |
            while IFS=$'\t' read -r addr fn callee; do
                chain="$(arm-none-eabi-addr2line -i -e "$elf" "0x$addr" |
                    sed -E 's#^.*/((firmware|srdc|boards/[^/]+)/src/)#\1#; s|^.*/registry/src/[^/]+/||; s|^/rustc/[0-9a-f]+/||' |
                    awk 'NR == 1 || /^(firmware|srdc|boards\/[^\/]+)\/src\// { printf "%s%s", (n++ ? " <- " : ""), $0 }')"
                echo "$bin: $fn -> $callee | $chain"
            done | sed -E 's/::h[0-9a-f]{16}//g' | sort -u
    done
} | tee "$report"
if grep -q '^[a-z0-9/]*: ' "$report"; then
    echo "panic-paths: the images above still reach a panic" >&2
    exit 1
fi
echo "panic-paths: none"
