#!/usr/bin/env bash
# Installs Debian's chromium if it is missing and runs the report test with the browser check
# required (srp report's page rendered headless, every embedded plot decoded, a screenshot).
# SRP_REPORT_SCREENSHOT=path keeps the screenshot. `--workspace` keeps the features of the test
# step, so nothing is compiled a second time.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null; then
    apt-get update -qq
    timeout 900 apt-get install -y -qq chromium
fi
SRP_REQUIRE_CHROMIUM=1 cargo test --workspace --test report -- --nocapture
