#!/usr/bin/env bash
# ASan + UBSan build of the test binaries that need no large compile (core,
# geometry, data, loss, eval), run under ctest. Called by .ci/run after the
# normal suite; runs alone too (after scripts/setup.sh installed the packages).
#   SAN_BUILD=build-asan  SAN_LAYERS="core geometry data loss eval"  SAN_JOBS=N
# Skipped under ASan: the allocator test (tune_allocator changes glibc malloc,
# which ASan replaces). vptr is off: LibTorch's shared library carries no
# UBSan type information, so its classes would be reported falsely.
set -euo pipefail
cd "$(dirname "$0")/.."
B="${SAN_BUILD:-build-asan}"
LAYERS=(${SAN_LAYERS:-core geometry data loss eval})
# -g1 (line tables): all a report's stack trace needs, and 40 % less compile
# time than -g for a LibTorch source (src/core/runtime.cpp: 19 s against 32 s).
# bool is off too: LibTorch 1.13's at::indexing::TensorIndex leaves its bool
# member uninitialised and copies it (TensorIndexing.h:108, "load of value
# 144, which is not a valid value for type 'bool'"), a header's, not ours.
FLAGS="-O1 -g1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize=vptr,bool -fno-sanitize-recover=undefined"
if [[ ! -f "$B/build.ninja" ]]; then
  cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="" \
    -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
fi
targets=()
for l in "${LAYERS[@]}"; do targets+=("test_$l"); done
cmake --build "$B" -j "${SAN_JOBS:-$(nproc)}" --target "${targets[@]}"
regex=$(IFS='|'; echo "${targets[*]}")
# halt_on_error: a report fails the test; leaks are checked (LSan) at exit.
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=${SAN_LEAKS:-1}:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
# Only the chosen layers' binaries exist in $B: ctest runs what it finds.
source scripts/ctest_tmp.sh
# (model_precision_as_avx2_cpu runs test_model, and the api and python tests the
# installed library and the omnidist command, which this build leaves out.)
run_ctest --test-dir "$B" --output-on-failure -j "$(nproc)" -E 'tune_allocator|NOT_BUILT|model_precision_as_avx2_cpu|^api_|^python_api$' "$@"
