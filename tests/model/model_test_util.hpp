#pragma once
// Shared by the model tests. LibTorch (built with glog here) defines a CHECK
// macro that clashes with Catch's: include torch first, drop glog's CHECK,
// then Catch.
#include <torch/torch.h>
#undef CHECK
#include <catch2/catch.hpp>

#include <fstream>
#include <string>

namespace omnidist::test {
inline std::string cfg_path(const std::string& name) {
  return std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/" + name;
}
}  // namespace omnidist::test
