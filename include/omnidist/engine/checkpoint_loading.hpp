#pragma once
// A model rebuilt from one of our checkpoints (last.ckpt or best.ckpt), ready
// for evaluation and detection: on the device, fused, in the inference
// precision its config asks for. (Export rebuilds it in fp32 alone:
// export/exporter.hpp.)
//
//   auto lm = load_model_checkpoint("runs/y7-d/best.ckpt", torch::kCPU, /*fuse=*/true);
//   lm.model->forward(images);
#include <c10/core/Device.h>

#include <string>
#include <vector>

#include "omnidist/model/checkpoint_model.hpp"

namespace omnidist::engine {

/// A checkpoint's model with its resolved config (model/checkpoint_model.hpp).
using LoadedModel = model::CheckpointModel;

/// In eval mode on `device`, channels-last, fused when asked, in the
/// inference precision the config's `precision` chooses.
LoadedModel load_model_checkpoint(const std::string& path, c10::Device device, bool fuse,
                                  const std::vector<std::string>& overrides = {});

}  // namespace omnidist::engine
