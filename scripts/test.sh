#!/usr/bin/env bash
# Set up (packages + build) and run the whole test suite through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR="${BUILD_DIR:-build}"
source scripts/ctest_tmp.sh
run_ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" "$@"
