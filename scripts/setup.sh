#!/usr/bin/env bash
# Install the Debian packages OmniDist needs for a purpose (only what is
# missing) and build. Idempotent: a second run installs nothing and rebuilds
# only what changed.
#   BUILD_DIR=build  BUILD_TYPE=Release  OMNIDIST_SKIP_APT=1 (skip the install step)
#   BUILD_TARGETS="omnidist_cli"  only these targets (default: everything, tests included)
#   OMNIDIST_PURPOSE="build test fuzz"  what to install for (default: "build" when
#     BUILD_TARGETS names no test target, as the quickstart's does, else "build test"):
#       build  compiler, LibTorch, OpenCV, ...: the `omnidist` command (PACKAGES)
#       test   + the test suite's extras: python3-torch (cross-checks), pdflatex (TEST_PACKAGES)
#       fuzz   + clang and its sanitizer runtime for bench/fuzz.sh (FUZZ_PACKAGES)
#   OMNIDIST_LIST_PACKAGES=1  print the packages the purpose needs, one a line, and stop
#   OMNIDIST_SKIP_BUILD=1  install only
#   CI=true  compiler warnings in the project's sources are errors
#   OMNIDIST_TORCH=pip  the second build: LibTorch 2.x with CUDA from PyPI's
#     `torch` wheel (pinned below, in the virtual environment .venv-lt2), into
#     build-lt2/ (docs/performance.md "LibTorch 2.x and CUDA"); the Debian
#     packages are the same, Debian's LibTorch stays the default build.
#     OMNIDIST_LT2_TORCH=torch==2.11.0  OMNIDIST_LT2_VENV=.venv-lt2
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  libtorch-dev libgloo-dev libopenblas0-pthread
  libopencv-dev libeigen3-dev libyaml-cpp-dev libspdlog-dev catch2
  nlohmann-json3-dev libcli11-dev   # JSON files; command-line flags (both header-only)
  libonnx-dev libprotobuf-dev   # ONNX export: protobuf classes, checker, shape inference
  libdnnl-dev   # oneDNN headers: fused conv+activation for inference (the libdnnl2 LibTorch links)
  python3-dev pybind11-dev python3-numpy   # the Python module omnidist (python/, docs/api.md)
)
# The test suite's extras (purpose "test").
TEST_PACKAGES=(
  python3-torch   # the weight converter (scripts/convert_yolov7_weights.py) and its cross-check test
  texlive-latex-base texlive-latex-recommended   # the tables.tex pdflatex test (~50 MB)
)
# The libFuzzer targets (purpose "fuzz": bench/fuzz.sh).
FUZZ_PACKAGES=(
  clang libclang-rt-14-dev
)

if [[ -z "${OMNIDIST_PURPOSE:-}" ]]; then
  OMNIDIST_PURPOSE="build test"
  if [[ -n "${BUILD_TARGETS:-}" ]]; then
    OMNIDIST_PURPOSE="build"
    for t in ${BUILD_TARGETS}; do [[ "$t" == test* ]] && OMNIDIST_PURPOSE="build test"; done
  fi
fi
WANTED=()
for purpose in ${OMNIDIST_PURPOSE}; do
  case "$purpose" in
    build) WANTED+=("${PACKAGES[@]}") ;;
    test) WANTED+=("${PACKAGES[@]}" "${TEST_PACKAGES[@]}") ;;
    fuzz) WANTED+=("${PACKAGES[@]}" "${FUZZ_PACKAGES[@]}") ;;
    *) echo "[setup] OMNIDIST_PURPOSE: unknown purpose '$purpose' (build, test, fuzz)" >&2; exit 2 ;;
  esac
done
mapfile -t WANTED < <(printf '%s\n' "${WANTED[@]}" | awk '!seen[$0]++')
if [[ "${OMNIDIST_LIST_PACKAGES:-0}" == "1" ]]; then
  printf '%s\n' "${WANTED[@]}"
  exit 0
fi

if [[ "${OMNIDIST_SKIP_APT:-0}" != "1" ]]; then
  missing=()
  for p in "${WANTED[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "[setup] installing for ${OMNIDIST_PURPOSE}: ${missing[*]}"
    SUDO=""
    [[ $(id -u) -ne 0 ]] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
  else
    echo "[setup] all packages for ${OMNIDIST_PURPOSE} present"
  fi
fi
[[ "${OMNIDIST_SKIP_BUILD:-0}" == "1" ]] && exit 0

CMAKE_ARGS=()
if [[ "${OMNIDIST_TORCH:-debian}" == "pip" ]]; then
  # torch 2.11 with CUDA 13: what GPU machines run today (docs/performance.md).
  PIN="${OMNIDIST_LT2_TORCH:-torch==2.11.0}"
  VENV="${OMNIDIST_LT2_VENV:-.venv-lt2}"
  [[ -x "$VENV/bin/python" ]] || python3 -m venv "$VENV"
  if ! "$VENV/bin/python" -c "import sys, torch; sys.exit(torch.__version__.split('+')[0] != '${PIN#torch==}')" 2>/dev/null; then
    echo "[setup] installing $PIN from PyPI into $VENV (LibTorch with CUDA, ~3 GB)"
    "$VENV/bin/pip" install -q --disable-pip-version-check "$PIN"
  fi
  TORCH_PREFIX=$("$VENV/bin/python" -c "import torch; print(torch.utils.cmake_prefix_path)" 2>/dev/null)
  # The wheel's oneDNN is linked in statically, without a libdnnl.so to share:
  # the fused conv+activation path stays off in this build (it declines and
  # LibTorch's own kernels run).
  # CMAKE_LIBRARY_PATH: TorchConfig's find_library(torch, c10) would otherwise
  # take Debian's /usr/lib copies before the wheel's (cmake/torch_flavour.cmake checks).
  CMAKE_ARGS+=(-DCMAKE_PREFIX_PATH="$TORCH_PREFIX" -DCMAKE_LIBRARY_PATH="$TORCH_PREFIX/../../lib"
               -DOMNIDIST_WITH_ONEDNN=OFF)
  BUILD_DIR="${BUILD_DIR:-build-lt2}"
fi
BUILD_DIR="${BUILD_DIR:-build}"
BUILD_TYPE="${BUILD_TYPE:-Release}"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="$BUILD_TYPE" "${CMAKE_ARGS[@]}" >/dev/null
# Torch translation units need ~1.1 GB each; cap parallelism by memory too.
JOBS=$(nproc)
TARGETS=()
for t in ${BUILD_TARGETS:-}; do TARGETS+=(--target "$t"); done
set -o pipefail
cmake --build "$BUILD_DIR" -j "$JOBS" "${TARGETS[@]}" 2>&1 | tee "$BUILD_DIR/build.log"
# Warnings in our own sources (ccache replays a cached compile's warnings too).
OWN_WARNINGS=$(grep -E '^(\.\./)*(src|include|tools|tests|fuzz)/[^:]+:[0-9]+:[0-9]+: warning:' "$BUILD_DIR/build.log" || true)
if [[ -n "$OWN_WARNINGS" ]]; then
  echo "[setup] compiler warnings in the project's sources:"
  echo "$OWN_WARNINGS"
  [[ "${CI:-}" == "true" ]] && { echo "[setup] CI keeps the sources warning-free"; exit 1; }
fi
echo "[setup] built: $BUILD_DIR/omnidist"
