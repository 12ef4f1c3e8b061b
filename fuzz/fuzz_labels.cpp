// Label + polygon parser (data/labels.cpp). First byte picks the image size
// and class count so both checks are exercised; the rest is a label file, and
// after a NUL byte a polygon file for the same objects.
#include "fuzz_common.hpp"
#include "omnidist/data/labels.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace omnidist;
  if (size < 1) return 0;
  const int w = 16 + (data[0] & 0x0f) * 40, h = 16 + (data[0] >> 4) * 40;
  const int nc = data[0] % 5;
  std::string text = fuzz::as_text(data + 1, size - 1), poly;
  if (auto z = text.find('\0'); z != std::string::npos) {
    poly = text.substr(z + 1);
    text.resize(z);
  }
  // With diagnostics: all problems recorded, never a throw.
  data::Diagnostics diag;
  auto objs = data::parse_labels(text, "fuzz.txt", {w, h}, &diag, nc);
  if (objs) {
    data::format_labels(*objs, {w, h});
    data::parse_polygons(poly, "fuzz_poly.txt", {w, h}, *objs, &diag);
  }
  // Without: the first problem throws InputError.
  return fuzz::run_guarded([&] { data::parse_labels(text, "fuzz.txt", {w, h}, nullptr, nc); });
}
