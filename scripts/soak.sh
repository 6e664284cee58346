#!/usr/bin/env bash
# A day of operation: `srp soak --hours 24` on the realistic plant (sidereal passes, feed
# changes, faults at seeded times, and link impairments for the whole day on top of the link
# faults), with the release srp. Fails when the soak's verdict fails; writes its folder to
# target/soak/ and prints the figures a reader checks first.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
out="$target_dir/soak"
cargo build --release -q -p srp
status=0
"$target_dir/release/srp" soak --hours 24 --bit-error-rate 1e-6 --frame-loss 1e-4 \
    --json --out "$out" "$@" >/dev/null || status=$?
summary="$out/summary.json"
if [[ ! -f "$summary" ]]; then
    echo "soak: srp soak failed (exit $status) before writing its summary" >&2
    exit 1
fi
python3 scripts/summary-figure.py "$summary" --show |
    grep -E '^(passed|hours|wall_s|realtime_factor_cpu|spurious_trips|frames_(sent|lost|corrupted|accounted)|focus_error_(max|true_max)_m|servo_error_max_m|feed_changes|watchdog_trips) =' |
    sed -E 's/^/soak: /'
python3 -c "import json,sys; r=json.load(open(sys.argv[1]))['runs'][0]; print('soak: motor_starts_per_hour =', r['motor_starts_per_hour']); [print('soak: FAIL', c['name'], c.get('why') or '') for c in r['checks'] if not c['passed']]" "$summary"
exit "$status"
