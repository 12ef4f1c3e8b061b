#pragma once
// The model a checkpoint stores, rebuilt from the config saved with it:
// defaults ⊕ the saved config ⊕ overrides, the EMA weights when present,
// in fp32 on the CPU, eval mode, not fused. Inference commands then move,
// fuse and cast it (engine/checkpoint_loading.hpp); export writes it as it
// is (export/exporter.hpp), so an exported file never inherits the
// precision a run was saved with.
//
//   auto cm = rebuild_checkpoint_model(load_checkpoint(path), path);
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

struct CheckpointModel {
  Yolo model{nullptr};
  Config cfg;                      ///< resolved: defaults ⊕ the saved config ⊕ overrides
  int nc = 0;
  double d_max = 0;
  std::vector<std::string> names;  ///< from the checkpoint; empty if it stores none
  std::string distance_calibration;  ///< JSON (eval/distance_interval.hpp); "" when not calibrated
  std::string int8_calibration;      ///< JSON (model/quantization.hpp); "" when not quantized
};

/// `source` names the file in errors. Machine settings (threads, log_level)
/// come from this machine's defaults, not from the run that trained it.
CheckpointModel rebuild_checkpoint_model(const Checkpoint& c, const std::string& source,
                                         const std::vector<std::string>& overrides = {});

}  // namespace omnidist::model
