#pragma once
// OmniDist's public C++ API: the one header a program includes
// (docs/api.md). It needs OpenCV's core headers only; link
// OmniDist::omnidist (find_package(OmniDist 0.1 REQUIRED)). Everything under
// omnidist/ other than this header and omnidist/api/ is internal and may change.
//
//   #include <omnidist/omnidist.hpp>
//   omnidist::Detector det("best.ckpt");
//   omnidist::Tracker tracker(det, {/*fps=*/10});
//   auto tracks = tracker.update(det.detect(image), t);
//
// Errors are std::runtime_error whose what() names the file, line or key.
#include <string>

#include "omnidist/api/detector.hpp"
#include "omnidist/api/evaluation.hpp"
#include "omnidist/api/objects.hpp"
#include "omnidist/api/tracker.hpp"
#include "omnidist/api/training.hpp"

namespace omnidist {

/// The library's version, "MAJOR.MINOR.PATCH" (the CMake package's).
std::string version();

}  // namespace omnidist
