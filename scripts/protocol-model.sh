#!/usr/bin/env bash
# The protocol model's long run (issue 8): at least 10^7 frames through the real
# Controller::step beside the reference model of firmware/PROTOCOL.md
# (firmware/tests/protocol_model, the same harness as the short run of `cargo test`).
# Prints frames/s, violations and panics; exits non-zero on a violation or a panic.
#
# Usage: scripts/protocol-model.sh [FRAMES]        (default 10000000)
# Environment: PROTOCOL_MODEL_THREADS (default 1), PROTOCOL_MODEL_SEED (first seed, default
# 1000), PROTOCOL_MODEL_SCANS (scans per seed, default 20000), PROTOCOL_MODEL_STRICT=1 (fail on
# the listed findings of firmware/tests/protocol_model/findings.rs too).
set -euo pipefail
cd "$(dirname "$0")/.."
frames=${1:-10000000}

# A release build that keeps overflow checks and debug assertions, so that an arithmetic wrap
# in the controller counts as a panic here instead of passing silently. The profile is defined
# through cargo's environment, which leaves the workspace's own profiles untouched.
export CARGO_PROFILE_MODEL_INHERITS=release
export CARGO_PROFILE_MODEL_LTO=false
export CARGO_PROFILE_MODEL_CODEGEN_UNITS=16
export CARGO_PROFILE_MODEL_OVERFLOW_CHECKS=true
export CARGO_PROFILE_MODEL_DEBUG_ASSERTIONS=true
export CARGO_PROFILE_MODEL_DEBUG=1

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
cargo test --profile model -p firmware --test protocol_model --no-run
t0=$(date +%s%N)
PROTOCOL_MODEL_FRAMES=$frames cargo test --profile model -p firmware --test protocol_model \
    long_run -- --ignored --nocapture --test-threads 1
t1=$(date +%s%N)
ms=$(( (t1 - t0) / 1000000 ))
echo "long run: $((ms / 1000)).$(printf %03d $((ms % 1000))) s wall for the test process (build excluded)"
