#!/usr/bin/env bash
# Fallback toolchain for the thumbv7em-none-eabihf target, from Debian's packages only.
#
# WHEN IT IS NEEDED: on machines where `rustup target add thumbv7em-none-eabihf` fails or hangs
# (offline or air-gapped machines that reach a Debian mirror but not the rustup servers, or a
# rustup without the target's prebuilt core library). `scripts/install-target.sh` calls it after
# the rustup route failed; you can also run it by hand.
#
# What it does: downloads Debian 12's rustc-web 1.96 (compiler, core library sources) and lld-22
# with `apt-get download` (nothing is installed system-wide), unpacks them with `dpkg -x` into
# PREFIX, and writes PREFIX/env.sh. `scripts/cargo-target.sh` sources that file, which makes
# cargo build `core` from source (`-Zbuild-std=core`, enabled on the stable cargo through
# RUSTC_BOOTSTRAP=1) with Debian's rustc and link with lld-22's ld.lld.
# Measured here: download + unpack about 30 s; PREFIX about 560 MB.
#
# Usage: scripts/target-fallback-debian.sh [PREFIX]   (default: target/debian-toolchain)
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
prefix="${1:-$root/target/debian-toolchain}"
mkdir -p "$prefix/debs"
prefix="$(cd "$prefix" && pwd)"

packages=(rustc-web cargo-web rust-web-src libstd-rust-web-1.96 libstd-rust-web-dev libllvm22 lld-22)

if ! apt-cache show rustc-web >/dev/null 2>&1 || ! apt-cache show lld-22 >/dev/null 2>&1; then
    apt-get update -qq
fi
(cd "$prefix/debs" && apt-get download "${packages[@]}")
for deb in "$prefix"/debs/*.deb; do
    dpkg -x "$deb" "$prefix"
done
rm -rf "$prefix/debs"

rustc="$prefix/usr/bin/rustc"
libdir="$prefix/usr/lib/x86_64-linux-gnu"
lld="$(find "$prefix/usr/lib" -path '*llvm-22/bin/ld.lld' | head -n 1)"
[[ -x "$rustc" ]] || { echo "fallback: no rustc in $prefix" >&2; exit 1; }
[[ -n "$lld" ]] || { echo "fallback: no ld.lld in $prefix" >&2; exit 1; }

# build-std looks for the library sources under the compiler's sysroot; Debian's package keeps
# them in /usr/src and links them from the sysroot with an absolute path, which points outside
# the prefix after `dpkg -x`. Point the link into the prefix.
src_link="$prefix/usr/lib/rustlib/src/rust"
src_dir="$(find "$prefix/usr/src" -maxdepth 1 -name 'rustc-*' | head -n 1)"
if [[ -n "$src_dir" ]]; then
    mkdir -p "$(dirname "$src_link")"
    rm -rf "$src_link"
    ln -s "$src_dir" "$src_link"
fi
[[ -d "$src_link/library/core" ]] || { echo "fallback: no core sources under $src_link" >&2; exit 1; }

LD_LIBRARY_PATH="$libdir" "$rustc" --version

cat > "$prefix/env.sh" <<ENV
# Written by scripts/target-fallback-debian.sh: the Debian toolchain for thumbv7em-none-eabihf.
export LD_LIBRARY_PATH="$libdir\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
export RUSTC="$rustc"
export RUSTC_BOOTSTRAP=1
export CARGO_TARGET_THUMBV7EM_NONE_EABIHF_LINKER="$lld"
export SRP_TARGET_BUILD_STD="-Zbuild-std=core"
ENV
echo "fallback toolchain ready: source $prefix/env.sh"
