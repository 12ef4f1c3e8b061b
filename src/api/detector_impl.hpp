#pragma once
// What a public Detector holds (shared with the Tracker, which reads its config).
#include "omnidist/api/detector.hpp"
#include "omnidist/engine/predictor_loading.hpp"

namespace omnidist {

struct Detector::Impl {
  engine::LoadedPredictor loaded;
};

}  // namespace omnidist
