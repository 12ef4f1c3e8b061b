#!/usr/bin/env bash
# Packs what scripts/device_check.sh runs on a GPU machine that has the same
# PyTorch as the LibTorch 2.x build here (torch 2.11.0+cu130, scripts/setup.sh
# OMNIDIST_TORCH=pip) but no Debian libraries and no internet: the binaries of
# build-lt2/ and the shared libraries they load that are neither LibTorch's
# nor CUDA's (the machine's PyTorch brings those) nor the C/C++ runtime.
#
#   OMNIDIST_TORCH=pip BUILD_TARGETS="omnidist_cli test_model test_engine test_cli" bash scripts/setup.sh
#   bash scripts/pack_device_bundle.sh      -> .device-bundle.tar.xz (and its size)
#
# The tests inside were configured for this checkout's path; device_check.sh
# links the tree there on the GPU machine when it lies elsewhere.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${BUILD_DIR:-build-lt2}"
STAGE=$(mktemp -d)
trap 'rm -rf "$STAGE"' EXIT
B="$STAGE/device-bundle"
mkdir -p "$B/bin" "$B/lib"
BINS=(omnidist test_model test_engine test_cli)
for b in "${BINS[@]}"; do
  [[ -x "$BUILD/$b" ]] || { echo "pack: $BUILD/$b missing (build it first, see above)"; exit 1; }
  cp "$BUILD/$b" "$B/bin/"
done
for b in "${BINS[@]}"; do ldd "$BUILD/$b"; done | awk '/=> \// {print $3}' | sort -u | while read -r lib; do
  case "$lib" in
    */site-packages/*) continue ;;  # LibTorch, CUDA, cuDNN, NCCL: the machine's PyTorch
    */libc.so.*|*/libm.so.*|*/libdl.so.*|*/libpthread.so.*|*/librt.so.*|*/ld-linux*|*/libstdc++.so.*|*/libgcc_s.so.*) continue ;;
    */libcuda.so*|*/libnvidia*) continue ;;  # the driver
  esac
  cp -L "$lib" "$B/lib/"
done
strip --strip-unneeded "$B"/bin/* "$B"/lib/*.so* 2>/dev/null || true
echo "$(cd "$PWD" && pwd)" > "$B/source_dir"
tar -C "$STAGE" -cJf .device-bundle.tar.xz device-bundle
echo "pack: $(ls "$B/lib" | wc -l) libraries, $(du -sh "$B" | cut -f1) unpacked, $(du -h .device-bundle.tar.xz | cut -f1) packed: .device-bundle.tar.xz"
