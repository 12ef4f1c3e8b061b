#!/usr/bin/env bash
# Build the libFuzzer targets (clang, ASan + UBSan) and run each for N seconds.
#   bench/fuzz.sh [SECONDS=60] [TARGET ...]      (default: all targets)
# Seed corpora come from the synthetic generator (omnidist synth) and the
# shipped configs; they are rebuilt when missing. Crashes land in
# build-fuzz/findings/<target>/ and make the script exit non-zero. The exec
# count of each run is printed ("fuzz_x: N execs in S s").
#   FUZZ_BUILD=build-fuzz  OMNIDIST=build/omnidist (the binary that renders seeds)
#   FUZZ_PREPARE=1: only build and make the seeds; FUZZ_NO_BUILD=1: skip the build
#   (to run several copies of this script at once on one prepared build folder)
#   FUZZ_NICE=N: run the fuzzers under nice -n N; FUZZ_BIN=DIR: take the binaries from DIR
#   FUZZ_PARALLEL=N: run N targets at a time (default 1)
set -euo pipefail
cd "$(dirname "$0")/.."
SECS="${1:-60}"
shift || true
ALL=(fuzz_labels fuzz_dataset_yaml fuzz_config fuzz_predictions fuzz_coco fuzz_checkpoint)
TARGETS=("$@")
((${#TARGETS[@]})) || TARGETS=("${ALL[@]}")
B="${FUZZ_BUILD:-build-fuzz}"
OMNIDIST="${OMNIDIST:-build/omnidist}"

# clang and its libFuzzer runtime come with the "fuzz" purpose of the set-up
# (which also builds the omnidist command that renders the seeds).
if ! command -v clang++ >/dev/null 2>&1; then
  OMNIDIST_PURPOSE=fuzz BUILD_TARGETS=omnidist_cli bash scripts/setup.sh
fi

# -O1 -g: libFuzzer's advice; vptr off (torch's shared library carries no
# UBSan type info); every UB report aborts so the input is saved.
FLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined,fuzzer-no-link -fno-sanitize=vptr -fno-sanitize-recover=undefined"
if [[ ! -f "$B/build.ninja" ]]; then
  CXX=clang++ cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DOMNIDIST_BUILD_FUZZ=ON \
    -DOMNIDIST_BUILD_TESTS=OFF -DCMAKE_CXX_FLAGS="$FLAGS" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="" >/dev/null
fi
[[ "${FUZZ_NO_BUILD:-0}" == 1 ]] || cmake --build "$B" -j "${FUZZ_JOBS:-$(nproc)}" --target "${TARGETS[@]}"

# Seed corpora: a small synthetic dataset's labels, polygons, dataset.yaml,
# calibration.yaml, predictions and COCO made from its labels; shipped configs.
SEEDS="$B/seeds"
if [[ ! -f "$SEEDS/.done" ]]; then
  rm -rf "$SEEDS"
  mkdir -p "$SEEDS"
  "$OMNIDIST" synth --preset loaf --n 12 --seed 1 --imgsz 64 --out "$SEEDS/synth" >/dev/null
  python3 bench/fuzz_seeds.py "$SEEDS/synth" "$SEEDS" configs
  if [[ -x "$B/fuzz/fuzz_checkpoint" ]]; then
    mkdir -p "$SEEDS/fuzz_checkpoint"
    OMNIDIST_FUZZ_WRITE_SEED="$SEEDS/fuzz_checkpoint/tiny.ckpt" "$B/fuzz/fuzz_checkpoint" >/dev/null 2>&1
  fi
  touch "$SEEDS/.done"
fi

[[ "${FUZZ_PREPARE:-0}" == 1 ]] && exit 0

export ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# FUZZ_PARALLEL=N runs N targets at once (CI: one per core); each prints its
# own result line when it ends.
run_one() {
  local t=$1 corpus="$B/corpus/$1" findings="$B/findings/$1" log="$B/$1.log" execs
  mkdir -p "$corpus" "$findings"
  cp -n "$SEEDS/$t"/* "$corpus/" 2>/dev/null || true
  # rss 2 GB: a parser that allocates without bound is a finding too.
  if ! nice -n "${FUZZ_NICE:-0}" "${FUZZ_BIN:-$B/fuzz}/$t" "$corpus" -max_total_time="$SECS" -rss_limit_mb=2048 \
      -max_len=65536 -timeout=10 -print_final_stats=1 -artifact_prefix="$findings/" >"$log" 2>&1; then
    echo "$t: FAILED (see $log and $findings/)"
    tail -30 "$log"
    return 1
  fi
  execs=$(grep -ao 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  echo "$t: $execs execs in $SECS s, corpus $(ls "$corpus" | wc -l) files"
}
status=0
P=${FUZZ_PARALLEL:-1}
pids=()
for t in "${TARGETS[@]}"; do
  run_one "$t" &
  pids+=($!)
  if ((${#pids[@]} >= P)); then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
