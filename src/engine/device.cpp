#include "omnidist/engine/device.hpp"

#include "omnidist/core/config.hpp"
#include "omnidist/engine/run_inputs.hpp"

namespace omnidist::engine {

c10::Device device_from_overrides(const std::vector<std::string>& overrides) {
  return RunInputs::from_config(Config::defaults(overrides)).torch_device();
}

}  // namespace omnidist::engine
