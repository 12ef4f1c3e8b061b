#!/usr/bin/env bash
# Set up (packages + build) and run the whole test suite through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/setup_clients.sh   # ONNX Runtime and TensorBoard, which check what the project writes
# OMNIDIST_TORCH=pip: the same suite against LibTorch 2.x (build-lt2/, scripts/setup.sh).
if [[ "${OMNIDIST_TORCH:-debian}" == "pip" ]]; then BUILD_DIR="${BUILD_DIR:-build-lt2}"; fi
BUILD_DIR="${BUILD_DIR:-build}"
source scripts/ctest_tmp.sh
run_ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" "$@"
