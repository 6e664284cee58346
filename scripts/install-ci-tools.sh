#!/usr/bin/env bash
# Installs the Debian packages the target checks need, when missing: QEMU (the Cortex-M4F
# machine mps2-an386), gdb-multiarch (stack measurement) and binutils (`size`).
# Needs root (CI runs as root); does nothing when everything is present.
set -euo pipefail
need=()
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
command -v gdb-multiarch >/dev/null || need+=(gdb-multiarch)
command -v size >/dev/null || need+=(binutils)
if ((${#need[@]})); then
    echo "installing: ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
qemu-system-arm --version | head -n 1
gdb-multiarch --version | head -n 1
size --version | head -n 1
