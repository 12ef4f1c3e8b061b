#include "omnidist/engine/device.hpp"

#include "omnidist/core/config.hpp"

namespace omnidist::engine {

c10::Device device_from_overrides(const std::vector<std::string>& overrides) {
  return device_from_string(Config::defaults(overrides).get<std::string>("device"));
}

}  // namespace omnidist::engine
