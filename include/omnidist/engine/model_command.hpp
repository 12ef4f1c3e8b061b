#pragma once
// `omnidist info` and `omnidist raw`: a model described by its YAML and
// outputs (no checkpoint), its layer table, and its decoded head output on a
// saved tensor with imported weights (the check of converted weights
// against PyTorch).
#include <string>

namespace omnidist::engine {

/// A model from its YAML: --model CFG --nc N [--no-distance] [--camera-height].
struct ModelSpec {
  std::string cfg;
  int nc = 80;
  bool distance = true, camera_height = false;
};

/// The layer table, the parameter count and the GFLOPs at 640 (after fusing when `fuse`).
std::string model_info(const ModelSpec& m, bool fuse);

struct RawRequest {
  ModelSpec model;
  std::string weights;  ///< a state dict of official YOLOv7 names (torch.save(dict(state_dict), f))
  int weights_nc = -1;  ///< the class count of the head in `weights` when the file does not record it
  std::string input;    ///< a B×3×H×W tensor (torch.save)
  std::string out;      ///< where the decoded head output [B, A, no] goes (torch::pickle_save)
  bool fuse = false;
};
/// Imports the weights (an Error when they do not fit the model), runs the
/// model on the input and writes the decoded output; returns a one-line summary.
std::string run_raw(const RawRequest& r);

}  // namespace omnidist::engine
