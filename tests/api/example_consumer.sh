#!/usr/bin/env bash
# ctest's api_example_consumer: `cmake --install` into a fresh prefix (only
# the public headers there), find_package(OmniDist 0.x) meaning its version,
# examples/cpp configured against that prefix alone, built and run on the
# fixture's images and frames, and its objects and tracks compared with
# `omnidist detect` / `omnidist track` (tests/api/compare_example.py).
#   example_consumer.sh SOURCE_DIR BUILD_DIR FIXTURE_DIR CMAKE GENERATOR [PYTHON]
# PYTHON: the interpreter of the Python module, which must import from the prefix too.
set -euo pipefail
src=$1 bin=$2 fixture=$3 cmake=$4 generator=$5 python=${6:-}
work=$(mktemp -d "${TMPDIR:-/tmp}/omnidist_example.XXXXXX")
trap 'rm -rf "$work"' EXIT
# shellcheck source=/dev/null
source "$fixture/settings.env"
prefix=$work/prefix

"$cmake" --install "$bin" --prefix "$prefix" >/dev/null
for f in bin/omnidist include/omnidist/omnidist.hpp include/omnidist/api/detector.hpp \
         lib/cmake/OmniDist/OmniDistConfig.cmake lib/cmake/OmniDist/OmniDistConfigVersion.cmake \
         share/omnidist/configs/models/yolov7-tiny.yaml; do
  [[ -e "$prefix/$f" ]] || { echo "not installed: $f"; exit 1; }
done
ls "$prefix"/lib/libomnidist.so* >/dev/null
internal=$(find "$prefix/include/omnidist" -name '*.hpp' | grep -v -E '/omnidist/(omnidist\.hpp|api/[a-z_]+\.hpp)$' || true)
[[ -z "$internal" ]] || { echo "internal headers installed: $internal"; exit 1; }
# The installed command runs from the prefix, and the installed module imports.
"$prefix/bin/omnidist" --help >/dev/null
if [[ -n "$python" ]]; then
  PYTHONPATH="$prefix/lib/python3/dist-packages" "$python" -c "import omnidist; assert omnidist.__file__.startswith('$prefix')"
fi

# The version file: 0.1 is this package; 0.2 and 1.0 are not.
for want in 0.2 1.0; do
  if "$cmake" -S "$src/tests/api/version_probe" -B "$work/probe$want" -DWANT=$want \
       -DCMAKE_PREFIX_PATH="$prefix" >/dev/null 2>&1; then
    echo "find_package(OmniDist $want) accepted version $(cat "$src/include/omnidist/core/version.hpp" | grep -o '"[0-9.]*"')"
    exit 1
  fi
done

# The example, against the prefix alone.
"$cmake" -S "$src/examples/cpp" -B "$work/build" -G "$generator" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" >"$work/configure.log" 2>&1 || { cat "$work/configure.log"; exit 1; }
"$cmake" --build "$work/build" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
exe=$work/build/omnidist_detect_track
linked=$(ldd "$exe" | grep libomnidist || true)
[[ "$linked" == *"$prefix/lib/libomnidist.so"* ]] || { echo "the example does not link the installed library: $linked"; exit 1; }

"$exe" "$WEIGHTS" "$IMAGES" --conf "$CONF" "precision=$PRECISION" >"$work/images.txt"
# shellcheck disable=SC2086  # TRACK is several key=value words
"$exe" "$WEIGHTS" "$FRAMES" --fps "$FPS" --conf "$CONF" "precision=$PRECISION" $TRACK >"$work/frames.txt"
python3 "$src/tests/api/compare_example.py" "$work/images.txt" "$fixture/cli/detect/detections.jsonl" \
  "$work/frames.txt" "$fixture/cli/track/tracks.jsonl"
