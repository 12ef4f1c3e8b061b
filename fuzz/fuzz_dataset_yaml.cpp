// dataset.yaml (data/dataset_config.cpp) and calibration.yaml
// (geometry/calibration.cpp): first byte even = dataset, odd = calibration.
#include "fuzz_common.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/geometry/calibration.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace omnidist;
  if (size < 1) return 0;
  const std::string text = fuzz::as_text(data + 1, size - 1);
  if (data[0] % 2 == 0)
    return fuzz::run_guarded([&] {
      auto cfg = data::parse_dataset_config(text, "/nonexistent/root", "dataset.yaml");
      // An accepted config must survive its own round trip.
      data::parse_dataset_config(data::format_dataset_config(cfg), "/nonexistent/root", "again.yaml");
    });
  return fuzz::run_guarded([&] {
    auto c = geometry::parse_calibration(text, "calibration.yaml");
    geometry::parse_calibration(geometry::format_calibration(c), "again.yaml");
  });
}
