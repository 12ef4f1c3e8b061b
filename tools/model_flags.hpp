#pragma once
// The model-describing flags shared by `info` and `raw`:
//   --model CFG --nc N [--no-distance] [--camera-height]
#include "cli.hpp"
#include "omnidist/model/yolo.hpp"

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
  model::YoloOptions options() const {
    return model::YoloOptions(cfg).nc(nc).distance(!no_distance).camera_height(camera_height);
  }
};

}  // namespace omnidist::cli
