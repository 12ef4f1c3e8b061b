// COCO annotation importer (data/coco.cpp), with and without diagnostics.
#include "fuzz_common.hpp"
#include "omnidist/data/coco.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace omnidist;
  if (size < 1) return 0;
  data::CocoOptions opt;
  opt.use_rotated = data[0] & 1;
  opt.keep_polygons = data[0] & 2;
  const std::string text = fuzz::as_text(data + 1, size - 1);
  fuzz::run_guarded([&] {
    data::Diagnostics diag;
    data::parse_coco(text, "ann.json", "/nonexistent/images", opt, &diag);
  });
  return fuzz::run_guarded([&] { data::parse_coco(text, "ann.json", "/nonexistent/images", opt, nullptr); });
}
