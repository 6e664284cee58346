#!/usr/bin/env bash
# Mutation testing of the firmware's safety logic (issue 14): every mutant of the interlocks,
# the controller's checks, the mode rules, the axis reference, the jack loop's clamps, the
# deadband and the brakes must be caught by the firmware's tests (by default all of them:
# the unit tests, tests/safety_checks.rs with one test per safety check, and the rest), or
# be listed as equivalent with its reason in docs/safety-checks.md.
#
#   scripts/mutants-safety.sh                # the safety files against every firmware test
#   TESTS="--test=safety_checks --test=axis_reference" scripts/mutants-safety.sh  # faster, fewer
#   JOBS=2 OUT=/tmp/m scripts/mutants-safety.sh   # parallel jobs; where mutants.out goes
#   scripts/mutants-safety.sh --re 'reference.rs:145:'   # extra cargo-mutants arguments
#
# Needs cargo-mutants (`cargo install cargo-mutants --locked`). ~520 mutants; against every
# test about 40 s a mutant on one of a 2-core machine's jobs (a rebuild of the test binaries
# each), so hours: not in .ci/run. Against the two test files above ~5 s a mutant; rerun
# what they miss against all (`--re` from missed.txt), as docs/safety-checks.md did.
set -euo pipefail
cd "$(dirname "$0")/.."
TESTS=${TESTS:-}
JOBS=${JOBS:-1}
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
exec cargo mutants -p firmware "${args[@]}" -j "$JOBS" --timeout 120 --build-timeout 600 \
  --copy-target true -o "$OUT" "${cargo_args[@]}" "$@"
