#pragma once
// YoloOptions from a config: the one place the `model.*` architecture keys
// are read (a free function: TORCH_ARG leaves YoloOptions' members private).
#include "omnidist/model/yolo.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::model {

/// The `model.*` keys of a config, with the class count and d_max resolved
/// by the caller (the config's may be 0 = "from the dataset").
YoloOptions yolo_options_from_config(const Config& cfg, int nc, double d_max);

}  // namespace omnidist::model
