#pragma once
// A model rebuilt from one of our checkpoints (last.ckpt or best.ckpt), for
// evaluation, detection and export.
//
//   auto lm = load_model_checkpoint("runs/y7-d/best.ckpt", torch::kCPU, /*fuse=*/true);
//   lm.model->forward(images);
#include <c10/core/Device.h>

#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::engine {

/// A checkpoint's model with its resolved config (defaults ⊕ the stored
/// config ⊕ overrides), the EMA weights when the checkpoint has them.
struct LoadedModel {
  model::Yolo model{nullptr};
  Config cfg;
  int nc = 0;
  double d_max = 0;
  std::vector<std::string> names;  ///< from the checkpoint; empty if it stores none
};

/// In eval mode on `device`, channels-last, fused when asked, in the
/// inference precision the config's `precision` chooses.
LoadedModel load_model_checkpoint(const std::string& path, c10::Device device, bool fuse,
                                  const std::vector<std::string>& overrides = {});

}  // namespace omnidist::engine
