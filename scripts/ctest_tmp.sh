# Sourced by scripts/test.sh and scripts/sanitize.sh: `run_ctest ARGS...` runs
# ctest with TMPDIR set to a fresh folder, so the tests' scratch datasets and
# runs (several GB per suite run) do not pile up in /tmp. The folder is removed
# when every test passed and kept, with its path printed, when one failed.
run_ctest() {
  local tmp status=0
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/omnidist-ctest.XXXXXX")
  TMPDIR="$tmp" ctest "$@" || status=$?
  if ((status == 0)); then
    rm -rf "$tmp"
  else
    echo "[test] a test failed; its temporary files are kept in $tmp" >&2
  fi
  return "$status"
}
