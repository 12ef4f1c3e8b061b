#pragma once
// The Python interpreter that holds the PyPI clients the suite checks our
// files with (ONNX Runtime, TensorBoard): the virtual environment that
// scripts/setup_clients.sh makes (.venv-clients in the source tree), or
// $OMNIDIST_CLIENTS_PYTHON. Tests skip visibly without it (a failure under
// OMNIDIST_REQUIRE_ALL=1, see test_support.hpp).
#include <cstdlib>
#include <filesystem>
#include <string>

namespace omnidist::test {

/// The interpreter, when it exists and imports `module`; "" otherwise.
inline std::string client_python(const std::string& module) {
  std::string py;
  if (const char* e = std::getenv("OMNIDIST_CLIENTS_PYTHON"); e && *e)
    py = e;
  else
    py = std::string(OMNIDIST_SOURCE_DIR) + "/.venv-clients/bin/python";
  if (!std::filesystem::exists(py)) return "";
  const std::string cmd = "'" + py + "' -c 'import " + module + "' >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0 ? py : "";
}

/// The path of a helper script in tests/clients/.
inline std::string client_script(const std::string& name) {
  return std::string(OMNIDIST_SOURCE_DIR) + "/tests/clients/" + name;
}

}  // namespace omnidist::test
