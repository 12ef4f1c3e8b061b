// JSONL predictions reader (eval/predictions.cpp). First byte: class count
// (0 = unchecked) and whether the image set is restricted.
#include "fuzz_common.hpp"
#include "omnidist/eval/predictions.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace omnidist;
  if (size < 1) return 0;
  const int nc = data[0] % 4;
  std::set<std::string> images;
  if (data[0] & 0x80) images = {"a", "b", "img_000001"};
  const std::string text = fuzz::as_text(data + 1, size - 1);
  return fuzz::run_guarded([&] {
    auto preds = eval::parse_predictions(text, "preds.jsonl", images, nc);
    std::string again;
    for (const auto& [stem, dets] : preds)
      for (const auto& d : dets) again += eval::format_prediction(stem, d) + "\n";
    eval::parse_predictions(again, "again.jsonl", images, nc);  // ours must read back
  });
}
