#pragma once
// The valid range of every numeric option in configs/default.yaml. Config::load
// and Config::defaults check the merged config against this table, so a bad
// value (train.nbs=0, hyp.lr0=-1, .inf) fails with ConfigError naming the key
// before anything runs. A test keeps the table and default.yaml in step.
#include <string>
#include <vector>

namespace omnidist {

class Config;

struct ConfigRange {
  const char* key;
  double lo, hi;       ///< bounds (use kInf for none)
  bool lo_open = false;  ///< true: value > lo, else value >= lo
  bool hi_open = false;  ///< true: value < hi
  bool integer = false;  ///< must be a whole number
};

/// The table (one entry per numeric key of configs/default.yaml).
const std::vector<ConfigRange>& config_ranges();
/// ConfigError(key, "...") for the first numeric key out of range, not a
/// number, or not finite.
void check_config_ranges(const Config& c);

}  // namespace omnidist
