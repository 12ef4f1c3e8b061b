#pragma once
// Shared by the model tests. LibTorch (built with glog here) defines a CHECK
// macro that clashes with Catch's: include torch first, drop glog's CHECK,
// then Catch.
#include <torch/torch.h>
#undef CHECK
#include <catch2/catch.hpp>

#include <fstream>
#include <string>

#include "omnidist/model/modules.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::test {
inline std::string cfg_path(const std::string& name) {
  return std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/" + name;
}

/// A fused, channels-last Conv with non-trivial BN statistics folded in.
inline model::Conv fused_conv(int64_t c1, int64_t c2, int64_t k, int64_t s, model::Activation act) {
  model::Conv c(model::ConvOptions(c1, c2, k, s).act(act));
  {
    torch::NoGradGuard ng;
    c->bn->running_mean.uniform_(-0.3, 0.3);
    c->bn->running_var.uniform_(0.5, 2.0);
    c->bn->bias.uniform_(-0.5, 0.5);
  }
  c->eval();
  c->fuse();
  model::compat::module_to_channels_last(*c);
  return c;
}
}  // namespace omnidist::test
