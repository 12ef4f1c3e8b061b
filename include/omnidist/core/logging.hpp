#pragma once
// spdlog set-up: console sink with levels, optional file sink for a run folder.
#include <string>

namespace omnidist {

/// Configure the default logger. `level`: trace|debug|info|warn|error|off.
void setup_logging(const std::string& level = "info");
/// Also write everything at info and above to `path` (e.g. runs/x/train.log).
void add_log_file(const std::string& path);
/// Remove file sinks (used between runs in one process, e.g. ablations).
void remove_log_files();

}  // namespace omnidist
