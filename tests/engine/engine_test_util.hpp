#pragma once
// Helpers shared by the engine tests (header-only).
#include <filesystem>
#include <string>

#include "omnidist/data/synth.hpp"
#include "test_support.hpp"

namespace omnidist::test {

/// A small synthetic dataset under a fresh temp folder `name`; returns its
/// dataset.yaml. Made once per process per call site (keep it in a static).
inline std::string make_synth_dataset(const std::string& name, const std::string& preset, int n, int imgsz,
                                      uint64_t seed, int supersample = 0) {
  auto d = temp_dir(name);
  data::SynthOptions o;
  o.preset = preset;
  o.n = n;
  o.imgsz = imgsz;
  o.seed = seed;
  if (supersample > 0) o.supersample = supersample;
  o.out = d.string();
  o.progress = false;
  data::generate_synth_dataset(o);
  return (d / "dataset.yaml").string();
}

}  // namespace omnidist::test
