// Hostile dataset input: numbers that overflow float32, a UTF-8
// BOM in every text file, an infinite d_max, empty splits, a missing labels/.
#include <catch2/catch.hpp>

#include <filesystem>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/dataset_check.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/labels.hpp"
#include "omnidist/data/synth.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist::data;

namespace {
fs::path tiny_dataset(const std::string& name, int n = 12) {
  auto d = omnidist::test::temp_dir(name);
  SynthOptions o;
  o.preset = "loaf";
  o.n = n;
  o.imgsz = 64;
  o.seed = 2;
  o.out = d.string();
  o.progress = false;
  generate_synth_dataset(o);
  return d;
}
}  // namespace

TEST_CASE("label values that are not finite in float32 are rejected with file and line", "[data][labels][robust]") {
  const cv::Size size(100, 100);
  // 1e308 is finite as a double but inf as the float we store.
  CHECK_THROWS_WITH(parse_labels("0 0.5 0.5 0.1 0.1 5\n0 0.5 0.5 0.1 0.1 1e308\n", "l.txt", size),
                    Catch::Contains("l.txt:2") && Catch::Contains("1e308"));
  CHECK_THROWS_WITH(parse_labels("0 0.5 0.5 3.5e38 0.1 5\n", "l.txt", size), Catch::Contains("l.txt:1"));
  Diagnostics diag;
  CHECK_FALSE(parse_labels("0 0.5 0.5 0.1 0.1 1e39\n", "l.txt", size, &diag));
  CHECK(diag.count() == 1);
  // The largest float still parses as a number; as a distance it is then
  // beyond kMaxDistance (it would make every distance error 3e38).
  CHECK_THROWS_WITH(parse_labels("0 0.5 0.5 0.1 0.1 3.4e38\n", "l.txt", size),
                    Catch::Contains("l.txt:1: distance 3.4e+38 m beyond 100000 m"));
  // Polygons use the same number reader.
  std::vector<Object> objs = *parse_labels("0 0.5 0.5 0.1 0.1 5\n", "l.txt", size);
  CHECK_THROWS_WITH(parse_polygons("0.4 0.4 0.6 0.4 1e300 0.6\n", "p.txt", size, objs), Catch::Contains("p.txt:1"));
}

TEST_CASE("a class id beyond int is a named problem (fuzzer finding: it was cast first, UB)", "[data][labels][robust]") {
  const cv::Size size(64, 64);
  CHECK_THROWS_WITH(parse_labels("0 0.2 0.38 0.04 0.02\n5072050720 0.20315 0.386719 0.046875 0.023\n", "l.txt", size),
                    Catch::Contains("l.txt:2") && Catch::Contains("class"));
  CHECK_NOTHROW(parse_labels("1000000 0.5 0.5 0.1 0.1 3\n", "l.txt", size));
}

TEST_CASE("dataset check names a 1e308 distance instead of reporting mean inf", "[data][check][robust]") {
  auto d = tiny_dataset("robust_inf");
  fs::path label;
  for (auto& e : fs::directory_iterator(d / "labels" / "train"))
    if (fs::file_size(e.path()) > 0) label = e.path();
  REQUIRE(!label.empty());
  omnidist::write_file_atomic(label.string(), "0 0.5 0.5 0.1 0.1 1e308\n");
  auto r = check_dataset(d.string());
  bool named = false;
  for (auto& i : r.issues) named |= i.file == label.string() && i.line == 1;
  INFO(format_check_report(r));
  CHECK(named);
  for (auto& s : r.splits) CHECK(std::isfinite(s.d_mean));
}

TEST_CASE("a UTF-8 BOM at the start of label, polygon, list and yaml files is tolerated", "[data][robust]") {
  auto d = tiny_dataset("robust_bom");
  const std::string bom = "\xEF\xBB\xBF";
  size_t with_bom = 0;
  for (const char* kind : {"labels", "polygons"})
    for (auto& e : fs::recursive_directory_iterator(d / kind))
      if (e.is_regular_file()) {
        omnidist::write_file_atomic(e.path().string(), bom + omnidist::read_file(e.path().string()));
        ++with_bom;
      }
  REQUIRE(with_bom > 0);
  for (const char* f : {"dataset.yaml", "calibration.yaml"})
    omnidist::write_file_atomic((d / f).string(), bom + omnidist::read_file((d / f).string()));
  const auto clean = check_dataset(tiny_dataset("robust_bom_ref").string());
  auto r = check_dataset(d.string());
  INFO(format_check_report(r));
  CHECK(r.ok());
  REQUIRE(r.splits.size() == clean.splits.size());
  for (size_t k = 0; k < r.splits.size(); ++k) {
    CHECK(r.splits[k].objects == clean.splits[k].objects);
    CHECK(r.splits[k].with_polygons == clean.splits[k].with_polygons);
  }
  // A YOLO-style .txt image list with a BOM.
  std::string list = bom;
  for (auto& e : fs::directory_iterator(d / "images" / "train")) list += e.path().string() + "\n";
  omnidist::write_file_atomic((d / "train.txt").string(), list);
  auto cfg = read_dataset_config(d.string());
  cfg.splits["train"] = "train.txt";
  Dataset ds(cfg, "train");
  CHECK(ds.size() == Dataset(read_dataset_config(d.string()), "train").size());
  CHECK(ds.load(0));
}

TEST_CASE("a dataset file's wrong-typed value names its key, a repeated key is an error", "[data][config][robust]") {
  const std::string base = "names: [a]\ntrain: images/train\nd_max: 30\n";
  CHECK_THROWS_WITH(parse_dataset_config(base + "nc: 99999999999999999999\n", "/r", "data.yaml"),
                    Catch::Equals("config key 'nc': must be a whole number within int, got '99999999999999999999' "
                                  "(in data.yaml)"));
  CHECK_THROWS_WITH(parse_dataset_config(base + "val: [a, b]\n", "/r", "data.yaml"),
                    Catch::StartsWith("config key 'val': must be a string"));
  CHECK_THROWS_WITH(parse_dataset_config(base + "d_max: 40\n", "/r", "data.yaml"),
                    Catch::Equals("data.yaml:4: key 'd_max' appears twice in one mapping (first at line 3); keep one"));
  CHECK_THROWS_WITH(parse_dataset_config(base + "info:\n  n: 3\n  n: 4\n", "/r", "data.yaml"),
                    Catch::Contains("key 'n' appears twice"));
}

TEST_CASE("d_max must be finite", "[data][config][robust]") {
  const std::string base = "names: [a]\ntrain: images/train\n";
  CHECK_THROWS_WITH(parse_dataset_config(base + "d_max: .inf\n", "/r"), Catch::Contains("'d_max'"));
  CHECK_THROWS_WITH(parse_dataset_config(base + "d_max: .nan\n", "/r"), Catch::Contains("'d_max'"));
  CHECK_THROWS_WITH(parse_dataset_config(base + "d_max: 1e39\n", "/r"), Catch::Contains("'d_max'"));  // inf as float
  CHECK(parse_dataset_config(base + "d_max: 36\n", "/r").d_max == 36.f);
}

TEST_CASE("dataset check reports an empty split", "[data][check][robust]") {
  auto d = tiny_dataset("robust_empty");
  for (auto& e : fs::directory_iterator(d / "images" / "train")) fs::remove(e.path());
  auto r = check_dataset(d.string());
  bool named = false;
  for (auto& i : r.issues) named |= i.message.find("'train' has no images") != std::string::npos;
  CHECK(named);
}
