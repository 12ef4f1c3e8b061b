#pragma once
// The valid range of every numeric option in configs/default.yaml, in one
// table. Config::load, Config::defaults and checkpoint loading check the merged
// config against it, so a bad value (train.nbs=0, hyp.lr0=-1, .inf) fails with
// ConfigError naming the key, the value and the range before anything runs.
// Values that reach the code without a Config (option structs filled in code,
// flags that are not overrides) go through check_range, the same rule. A test
// keeps the table and default.yaml in step.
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
/// ConfigError(key, "must be <range>, got <value>") for the first numeric key
/// out of range, not a number, or not finite.
void check_config_ranges(const Config& c);
/// The same ConfigError when `value` is outside the range the table gives
/// `key`; omnidist::Error when the table has no such key.
void check_range(const std::string& key, double value);

}  // namespace omnidist
