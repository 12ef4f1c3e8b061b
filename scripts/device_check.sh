#!/usr/bin/env bash
# One prepared check for a GPU machine: build OmniDist against that machine's
# PyTorch (LibTorch 2.x with CUDA), run the CUDA-relevant tests, time
# inference and training on the GPU, and write every figure to one file.
#
#   bash scripts/device_check.sh [OUT_DIR]        (default: $OUT, else device-check/)
#
# The machine needs PyTorch 2.11 with CUDA (python3 -c 'import torch') and no
# internet. What it lacks comes along in .device-bundle.tar.xz, made here by
# scripts/pack_device_bundle.sh: the binaries of the LibTorch 2.11 build
# (build-lt2/) and the Debian libraries they load; the machine's PyTorch
# provides LibTorch, CUDA, cuDNN and NCCL. Without a bundle the script builds
# instead (then the machine needs CMake, ninja, a compiler and OmniDist's
# Debian libraries: the CPU rehearsal on this Debian machine,
# OMNIDIST_DEVICE_PYTHON=.venv-lt2/bin/python bash scripts/device_check.sh).
#
# Steps (each writes its lines to OUT_DIR/device_check.txt, and a failing
# step is recorded and the next one runs):
#   1. unpack the bundle (or configure + build omnidist, test_model, test_engine, test_cli)
#   2. tests: the suite's CUDA cases and the precision/autocast/grad-scaler ones
#   3. bench: yolov7-tiny and yolov7 at 1024, fp32 / fp16 / bf16, on the GPU
#   4. training: a short run in fp16 (grad scaler) and in bf16 autocast, timed
#   5. distributed: a 1-GPU NCCL `--nproc 1` training, and `ddp-check --nproc 2`
#      (Gloo: its MLP lives on the CPU)
# Sized to finish well within 15 minutes on one H100 with the bundle (about
# 5 minutes; building there instead adds about 10 on 16 cores).
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
OUT_DIR="${1:-${OUT:-device-check}}"
mkdir -p "$OUT_DIR"
OUT_DIR=$(cd "$OUT_DIR" && pwd)
REPORT="$OUT_DIR/device_check.txt"
: > "$REPORT"
PY="${OMNIDIST_DEVICE_PYTHON:-python3}"
BUNDLE="${OMNIDIST_BUNDLE:-$ROOT/.device-bundle.tar.xz}"
BUILD="${OMNIDIST_DEVICE_BUILD:-$ROOT/build-lt2}"
JOBS="${OMNIDIST_DEVICE_JOBS:-$(nproc)}"
# OMNIDIST_DEVICE_QUICK=1: small sizes and few runs, to rehearse every step on a CPU.
if [[ "${OMNIDIST_DEVICE_QUICK:-0}" == 1 ]]; then SIZE=128 ITERS=2 WARM=1 EPOCHS=1 N=16; else SIZE=1024 ITERS=50 WARM=10 EPOCHS=2 N=64; fi
T0=$(date +%s)

say() { echo "$*" | tee -a "$REPORT"; }
step() {  # step NAME COMMAND...: runs it, records ok/FAILED and its seconds
  local name=$1; shift
  local t=$(date +%s)
  say "== $name"
  if "$@" >>"$OUT_DIR/$name.log" 2>&1; then
    say "   ok ($(( $(date +%s) - t )) s)"
  else
    say "   FAILED ($(( $(date +%s) - t )) s): see $name.log"; tail -20 "$OUT_DIR/$name.log" | sed 's/^/   | /' | tee -a "$REPORT" >/dev/null
  fi
}

say "device check $(date -u +%FT%TZ) on $(hostname)"
say "$("$PY" -c 'import torch; print("torch", torch.__version__, "cuda", torch.version.cuda, "gpu", torch.cuda.get_device_name(0) if torch.cuda.is_available() else "none")' 2>&1)"
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | sed 's/^/gpu: /' | tee -a "$REPORT"
say "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //') x $(nproc)"

# --- 1. the binaries -----------------------------------------------------------
TORCH_CMAKE=$("$PY" -c 'import torch; print(torch.utils.cmake_prefix_path)')
TORCH_LIB=$(cd "$TORCH_CMAKE/../../lib" && pwd)
unpack() {
  rm -rf "$ROOT/.device-bundle" && mkdir -p "$ROOT/.device-bundle" "$BUILD"
  tar -C "$ROOT/.device-bundle" --strip-components=1 -xJf "$BUNDLE"
  cp "$ROOT/.device-bundle/bin/"* "$BUILD/"
  # The tests know the source and build folders of the checkout they were
  # configured in: link this tree there when it lies elsewhere.
  local was; was=$(cat "$ROOT/.device-bundle/source_dir")
  if [[ "$was" != "$ROOT" && ! -e "$was" ]]; then mkdir -p "$(dirname "$was")" && ln -s "$ROOT" "$was"; fi
}
configure() {
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DOMNIDIST_WITH_ONEDNN=OFF \
    -DCMAKE_PREFIX_PATH="$TORCH_CMAKE" -DCMAKE_LIBRARY_PATH="$TORCH_LIB"
}
build() { cmake --build "$BUILD" -j "$JOBS" --target omnidist_cli test_model test_engine test_cli; }
if [[ -f "$BUNDLE" ]]; then
  step unpack unpack
  export LD_LIBRARY_PATH="$ROOT/.device-bundle/lib:$TORCH_LIB:${LD_LIBRARY_PATH:-}"
else
  step configure configure
  step build build
fi
B="$BUILD/omnidist"
[[ -x "$B" ]] || { say "no binary: stopping after $(( $(date +%s) - T0 )) s"; exit 1; }
say "$("$B" --version 2>&1)"

# --- 2. tests ----------------------------------------------------------------
export OMNIDIST_CPU_BF16=${OMNIDIST_CPU_BF16:-0}
tests() {
  (cd "$BUILD" && ./test_model "[precision],[fused_conv]" && ./test_engine "[grad_scaler],[precision],[low_precision]" \
     && ./test_cli "[distributed]")
}
step tests tests

# --- 3. bench -----------------------------------------------------------------
DEV=$("$PY" -c 'import torch; print("cuda" if torch.cuda.is_available() else "cpu")')
say "device for the timings: $DEV"
bench() {
  for m in yolov7-tiny yolov7; do
    for p in fp32 fp16 bf16; do
      [[ "$DEV" == cpu && "$p" == fp16 ]] && continue
      echo "-- $m $SIZE $p"
      "$B" bench --model "configs/models/$m.yaml" --imgsz "$SIZE" --batch 1 --iters "$ITERS" --warmup "$WARM" \
        --device "$DEV" --precision "$p" --fuse --channels-last 2>&1 | grep -E "forward|FPS" || return 1
    done
  done
}
step bench bench
grep -E "^-- |forward" "$OUT_DIR/bench.log" | sed 's/^/   /' | tee -a "$REPORT" >/dev/null

# --- 4. training ---------------------------------------------------------------
DATA="$OUT_DIR/data"
synth() { "$B" synth --preset loaf --n "$N" --imgsz 320 --seed 0 --out "$DATA" --overwrite --threads 4; }
step synth synth
train_in() {  # train_in PRECISION
  "$B" train data.dataset="$DATA/dataset.yaml" data.imgsz=320 device="$DEV" train.precision="$1" \
    train.epochs="$EPOCHS" train.batch=16 train.nbs=16 hyp.warmup_epochs=0 project="$OUT_DIR/runs" name="$1" \
    train.exist_ok=true train.plots=false
}
for p in fp16 bf16; do
  [[ "$DEV" == cpu && "$p" == fp16 ]] && continue
  step "train_$p" train_in "$p"
  grep -E "done:|it/s|img/s" "$OUT_DIR/train_$p.log" | tail -3 | sed 's/^/   /' | tee -a "$REPORT" >/dev/null
done

# --- 5. distributed ----------------------------------------------------------
nccl_train() {
  [[ "$DEV" == cuda ]] || { echo "no GPU: NCCL not tried"; return 0; }
  "$B" train --nproc 1 data.dataset="$DATA/dataset.yaml" data.imgsz=320 device=cuda distributed.backend=nccl \
    train.epochs=1 train.batch=16 train.nbs=16 hyp.warmup_epochs=0 project="$OUT_DIR/runs" name=nccl \
    train.exist_ok=true train.plots=false
}
step nccl_train nccl_train
ddp_check() { "$B" ddp-check --nproc 2 --steps 20; }
step ddp_check ddp_check
grep -E "ddp-check" "$OUT_DIR/ddp_check.log" | sed 's/^/   /' | tee -a "$REPORT" >/dev/null

say "total $(( $(date +%s) - T0 )) s; logs in $OUT_DIR"
