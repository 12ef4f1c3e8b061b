#include "omnidist/engine/device.hpp"

#include <torch/cuda.h>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::engine {

c10::Device device_from_string(const std::string& want) {
  if (want == "cpu") return c10::kCPU;
  if (want == "auto") return torch::cuda::is_available() ? c10::Device(c10::kCUDA) : c10::Device(c10::kCPU);
  if (want.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available()) throw ConfigError("device", "CUDA requested but this LibTorch/machine has none");
    return c10::Device(want);
  }
  throw ConfigError("device", "unknown device '" + want + "' (auto|cpu|cuda|cuda:N)");
}

c10::Device device_from_overrides(const std::vector<std::string>& overrides) {
  return device_from_string(Config::defaults(overrides).get<std::string>("device"));
}

}  // namespace omnidist::engine
