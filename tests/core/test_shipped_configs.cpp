#include <catch2/catch.hpp>

#include <filesystem>

#include "omnidist/core/config.hpp"

namespace fs = std::filesystem;

TEST_CASE("every shipped experiment and hyp config loads and validates", "[config]") {
  int n = 0;
  for (auto dir : {"configs/experiments", "configs/hyp"}) {
    for (auto& e : fs::recursive_directory_iterator(fs::path(OMNIDIST_SOURCE_DIR) / dir)) {
      if (e.path().extension() != ".yaml") continue;
      INFO(e.path().string());
      CHECK_NOTHROW(omnidist::Config::load(e.path().string()));
      ++n;
    }
  }
  CHECK(n >= 20);
  auto d = omnidist::Config::load(std::string(OMNIDIST_SOURCE_DIR) + "/configs/experiments/synth-loaf/y7-dc.yaml");
  CHECK(d.get<bool>("model.camera_height"));
  CHECK(d.get<double>("hyp.dist_fraction") == Approx(1.0 / 6));
  CHECK(d.get<double>("hyp.lrf") == Approx(0.01));   // from hyp/tiny.yaml
  CHECK(d.get<double>("hyp.scale") == Approx(0.0));  // fisheye.yaml overrides tiny's 0.5
}
