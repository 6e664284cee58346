#!/usr/bin/env bash
# Mutation testing of the firmware's safety logic (issue 14): every mutant of the interlocks,
# the controller's checks, the mode rules, the jack loop's clamps and the deadband must be
# caught by tests/safety_checks.rs, the test file that names one test per safety check, and
# tests/axis_reference.rs, one test per rule of the axis reference.
#
#   scripts/mutants-safety.sh                # the safety files against those two
#   TESTS="--lib --test refusals" scripts/mutants-safety.sh   # against other test targets
#   OUT=/tmp/m scripts/mutants-safety.sh     # where mutants.out goes (default: target/)
#
# Needs cargo-mutants (`cargo install cargo-mutants --locked`). Runs one job (the machines
# are small); about 5 s per mutant once the baseline is built, ~290 mutants. Not in .ci/run
# (too slow for every submission). Equivalent mutants are listed in docs/safety-checks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
TESTS=${TESTS:---test=safety_checks --test=axis_reference}
OUT=${OUT:-target/mutants-safety}
files=(
  firmware/src/interlocks.rs
  firmware/src/controller/inputs.rs
  firmware/src/controller/links.rs
  firmware/src/controller/outputs.rs
  firmware/src/controller/setpoints.rs
  firmware/src/controller/reference.rs
  firmware/src/controller/jacks.rs
  firmware/src/controller/mod.rs
  firmware/src/controller/rotation.rs
  firmware/src/mode.rs
  firmware/src/position_loop.rs
  firmware/src/deadband.rs
  firmware/src/brake.rs
)
args=()
for f in "${files[@]}"; do args+=(-f "$f"); done
cargo_args=()
for t in $TESTS; do cargo_args+=("--cargo-arg=$t"); done
mkdir -p "$OUT"
exec cargo mutants -p firmware "${args[@]}" -j 1 --timeout 60 --build-timeout 600 \
  --copy-target true -o "$OUT" "${cargo_args[@]}" "$@"
