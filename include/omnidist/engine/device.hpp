#pragma once
// Which torch device a command runs on: the `device` config value.
#include <c10/core/Device.h>

#include "omnidist/model/device_precision.hpp"

#include <string>
#include <vector>

namespace omnidist::engine {

/// `device` config value → torch device (model/device_precision.hpp).
using model::device_from_string;
/// The device of the built-in defaults with the command line's `key=value`
/// overrides: where a checkpoint's model goes before its own config is read.
c10::Device device_from_overrides(const std::vector<std::string>& overrides);

}  // namespace omnidist::engine
