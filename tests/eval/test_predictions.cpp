// Predictions file reader and report files.
#include <catch2/catch.hpp>

#include <filesystem>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/eval/predictions.hpp"
#include "omnidist/eval/report.hpp"
#include "test_support.hpp"

using namespace omnidist;
using namespace omnidist::eval;

namespace {

long error_line(const std::string& text, const std::string& expect_in_message) {
  try {
    parse_predictions(text, "p.jsonl", {"a", "b"}, 2);
  } catch (const InputError& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(expect_in_message) != std::string::npos);
    CHECK(e.file() == "p.jsonl");
    return e.line();
  }
  FAIL("no error for: " << text);
  return -1;
}

const std::string kGood = R"({"image": "a", "class": 0, "score": 0.91, "bbox": [1, 2, 30, 40], "distance": 12.3})";

}  // namespace

TEST_CASE("Predictions file: good lines") {
  const std::string text = kGood + "\n\n" +
                           R"({"image": "b.jpg", "class": 1, "score": 0.5, "bbox": [0, 0, 1, 1], "distance": null, "id": 7})" +
                           "\r\n" + R"({"image": "a", "class": 1, "score": 0.2, "bbox": [5, 5, 6, 6]})" + "\n";
  auto p = parse_predictions(text, "p.jsonl", {"a", "b"}, 2);
  REQUIRE(p.size() == 2);
  REQUIRE(p["a"].size() == 2);
  CHECK(p["a"][0].x2 == 30);
  CHECK(p["a"][0].score == Approx(0.91));
  CHECK(p["a"][0].distance == Approx(12.3));
  CHECK(p["a"][1].distance < 0);
  CHECK(p["b"][0].cls == 1);  // "b.jpg" resolved to stem b
  CHECK(p["b"][0].distance < 0);
  // Round trip of the writer.
  auto back = parse_predictions(format_prediction("a", p["a"][0]), "x", {}, 0);
  CHECK(back["a"][0].distance == Approx(12.3));
  CHECK(back["a"][0].y2 == 40);
}

TEST_CASE("Predictions file: every bad line is named by its number") {
  CHECK(error_line(kGood + "\n{\"image\": \"a\", \"class\": 0,\n", "not a JSON object") == 2);
  CHECK(error_line(kGood + "\n" + kGood + "\n" +
                       R"({"image": "zz", "class": 0, "score": 0.5, "bbox": [1, 2, 3, 4]})",
                   "unknown image \"zz\"") == 3);
  CHECK(error_line(R"({"image": "a", "class": 2, "score": 0.5, "bbox": [1, 2, 3, 4]})", "class 2 out of range") == 1);
  CHECK(error_line(R"({"image": "a", "class": -1, "score": 0.5, "bbox": [1, 2, 3, 4]})", "out of range") == 1);
  // Fuzzer finding: a class beyond every integer type was cast (UB) before the check.
  CHECK(error_line(R"({"image": "a", "class": 7e111, "score": 0.5, "bbox": [1, 2, 3, 4]})", "out of range") == 1);
  CHECK(error_line(R"({"image": "a", "class": -7e111, "score": 0.5, "bbox": [1, 2, 3, 4]})", "out of range") == 1);
  CHECK(error_line(kGood + "\n" + R"({"image": "a", "class": 0, "score": NaN, "bbox": [1, 2, 3, 4]})", "NaN") == 2);
  CHECK(error_line(R"({"image": "a", "class": 0, "score": 0.5, "bbox": [1, 2, 3, 4], "distance": NaN})", "NaN") == 1);
  CHECK(error_line(R"({"image": "a", "class": 0.5, "score": 0.5, "bbox": [1, 2, 3, 4]})", "integer") == 1);
  CHECK(error_line(R"({"image": "a", "class": 0, "bbox": [1, 2, 3, 4]})", "missing key \"score\"") == 1);
  CHECK(error_line(R"({"image": "a", "class": 0, "score": 0.5, "bbox": [1, 2, 3]})", "bbox") == 1);
  CHECK(error_line(R"({"image": "a", "class": 0, "score": 0.5, "bbox": [5, 2, 3, 4]})", "x2 < x1") == 1);
  CHECK(error_line(R"({"image": "a", "class": 0, "score": 0.5, "bbox": [1, 2, 3, 4], "distance": -3})", "distance") == 1);
  CHECK(error_line(R"([1, 2])", "not a JSON object") == 1);
  CHECK(error_line(R"({"image": 3, "class": 0, "score": 0.5, "bbox": [1, 2, 3, 4]})", "image") == 1);
}

TEST_CASE("Report files: metrics.json, per_image.csv and plots") {
  MetricsOptions o;
  o.names = {"person", "car"};
  o.distance_bins = {0, 10, 20};
  o.grouped = true;
  MetricsEvaluator ev(o);
  ev.process({"i0", "steady", {{0, 0, 10, 10, .9f, 0, 11}, {50, 50, 60, 60, .4f, 1, 3}}, {{0, 0, 0, 10, 10, 10}}});
  ev.process({"i1", "dynamic", {{0, 0, 10, 10, .8f, 1, 18}}, {{1, 0, 0, 10, 10, 15}, {0, 30, 30, 40, 40, -1}}});
  auto r = ev.evaluate();
  const auto dir = test::temp_dir("eval_report");
  Json settings = {{"split", "val"}};
  const std::string path = write_report(dir.string(), r, settings, true);
  auto j = read_json_file(path);
  CHECK(j.at("settings").at("split").get<std::string>() == "val");
  CHECK(j.at("settings").at("match_iou").get<double>() == Approx(0.5));
  CHECK(j.at("overall").at("n_matched").get<double>() == 2);
  CHECK(j.at("overall").at("abs_err").get<double>() == Approx(2));
  CHECK(j.at("per_class").size() == 2);
  CHECK(j.at("per_class")[1].at("name").get<std::string>() == "car");
  CHECK(j.at("per_bin").size() == 2);
  CHECK(j.at("per_bin")[0].at("n_matched").get<double>() == 0);
  CHECK(j.at("per_bin")[0].at("abs_err").is_null());  // no pair: null, not NaN
  CHECK(j.at("per_group").at("dynamic").at("overall").at("abs_err").get<double>() == Approx(3));
  const std::string csv = read_file((dir / "per_image.csv").string());
  CHECK(csv.rfind("image,group,class,name,score,iou,d,d_hat\n", 0) == 0);
  CHECK(csv.find("i0,steady,0,person,0.9,1,10,11\n") != std::string::npos);
  CHECK(csv.find("i1,dynamic,1,car,0.8,1,15,18\n") != std::string::npos);
  for (const char* f : {"pr_curve.png", "distance_scatter.png", "distance_bins.png", "confusion_matrix.png",
                        "confusion_matrix_counts.png"}) {
    INFO(f);
    CHECK(std::filesystem::file_size(dir / f) > 1000);
  }
  std::filesystem::remove_all(dir);
}
