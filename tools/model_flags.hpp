#pragma once
// The model-describing flags shared by `info` and `raw`:
//   --model CFG --nc N [--no-distance] [--camera-height]
#include "cli.hpp"
#include "omnidist/engine/model_command.hpp"

namespace omnidist::cli {

struct ModelFlags {
  std::string cfg;
  int nc = 80;
  bool no_distance = false, camera_height = false;

  void declare(Args& a) {
    a.option("--model", cfg, "model YAML (configs/models/*.yaml)")->required();
    a.option("--nc", nc, "number of classes");
    a.flag("--no-distance", no_distance, "without the distance output");
    a.flag("--camera-height", camera_height, "with the camera-height head");
  }
  engine::ModelSpec spec() const { return {cfg, nc, !no_distance, camera_height}; }
};

}  // namespace omnidist::cli
