#pragma once
// The model-describing flags shared by `info` and `raw`:
//   --model CFG --nc N [--no-distance] [--camera-height]
#include "cli.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::cli {

inline model::YoloOptions model_options_from_flags(Args& a) {
  return model::YoloOptions(a.require("model"))
      .nc(a.get_int("nc", 80))
      .distance(!a.flag("no-distance"))
      .camera_height(a.flag("camera-height"));
}

}  // namespace omnidist::cli
