#!/usr/bin/env bash
# Makes the thumbv7em-none-eabihf target buildable: rustup first (bounded by a timeout, since
# it can hang without network), else the Debian fallback (scripts/target-fallback-debian.sh).
# Idempotent: does nothing when the target or the fallback is already there.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
target=thumbv7em-none-eabihf
if rustup target list --installed 2>/dev/null | grep -qx "$target"; then
    echo "target $target: installed (rustup)"
    exit 0
fi
if timeout "${SRP_RUSTUP_TIMEOUT_S:-180}" rustup target add "$target"; then
    echo "target $target: installed by rustup"
    exit 0
fi
echo "rustup target add failed or timed out: using the Debian fallback" >&2
env_file="${SRP_FALLBACK_ENV:-$root/target/debian-toolchain/env.sh}"
if [[ -f "$env_file" ]]; then
    echo "target $target: Debian fallback already in $(dirname "$env_file")"
    exit 0
fi
"$root/scripts/target-fallback-debian.sh" "$(dirname "$env_file")"
