#!/usr/bin/env bash
# Runs a cargo command for the thumbv7em-none-eabihf target, e.g.
#   scripts/cargo-target.sh build -p srdc --bins --release
#   scripts/cargo-target.sh rustc-version     (which compiler that is)
# With rustup's target installed it is plain `cargo … --target thumbv7em-none-eabihf`; without
# it, it uses the Debian fallback toolchain written by scripts/target-fallback-debian.sh
# (SRP_FALLBACK_ENV, default target/debian-toolchain/env.sh) and builds `core` from source.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
env_file="${SRP_FALLBACK_ENV:-$root/target/debian-toolchain/env.sh}"
[[ $# -ge 1 ]] || { echo "usage: $0 CARGO-SUBCOMMAND [ARGS…]" >&2; exit 2; }
sub="$1"
shift
extra=()
if [[ "${SRP_FORCE_FALLBACK:-0}" == 1 ]] \
    || ! rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
    if [[ ! -f "$env_file" ]]; then
        echo "no thumbv7em-none-eabihf target and no fallback toolchain ($env_file);" \
            "run scripts/install-target.sh" >&2
        exit 1
    fi
    # shellcheck source=/dev/null
    source "$env_file"
    extra=("$SRP_TARGET_BUILD_STD")
fi
if [[ "$sub" == rustc-version ]]; then
    # The compiler the target build uses (for the budget table's header).
    exec "${RUSTC:-rustc}" --version
fi
exec cargo "$sub" "${extra[@]}" --target thumbv7em-none-eabihf "$@"
