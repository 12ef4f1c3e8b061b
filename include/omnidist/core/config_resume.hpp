#pragma once
// The --resume check of a run's saved config.yaml against the live config.
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"

namespace omnidist {

/// Config::diff(saved, live) for --resume, where `saved` may predate keys
/// added to default.yaml since: a key absent from `saved` whose live value is
/// its built-in default is not a difference (the run trained with that
/// default); keys under `ignore_prefixes` are never differences.
std::vector<std::string> resume_config_diff(const Config& saved, const Config& live,
                                            const std::vector<std::string>& ignore_prefixes = {});

}  // namespace omnidist
