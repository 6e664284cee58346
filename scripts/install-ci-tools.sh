#!/usr/bin/env bash
# Installs the Debian packages the target checks need, when missing: QEMU (the Cortex-M4F
# machine mps2-an386, the STM32F405 netduinoplus2), gdb-multiarch (stack measurement),
# binutils (`size`) and binutils-arm-none-eabi (`objdump` of the images).
# Needs root (CI runs as root); does nothing when everything is present.
set -euo pipefail
need=()
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
command -v gdb-multiarch >/dev/null || need+=(gdb-multiarch)
command -v size >/dev/null || need+=(binutils)
command -v arm-none-eabi-objdump >/dev/null || need+=(binutils-arm-none-eabi)
if ((${#need[@]})); then
    echo "installing: ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
qemu-system-arm --version | head -n 1
gdb-multiarch --version | head -n 1
size --version | head -n 1
arm-none-eabi-objdump --version | head -n 1
