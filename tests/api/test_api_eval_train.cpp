// The public C++ API's evaluation and training against the command line
// (tests/api/make_fixture.sh): evaluate() and evaluate_predictions() give
// `omnidist eval`'s metrics.json; train() runs an experiment file with paths
// relative to it, applies the overrides and calls back once per epoch, and a
// false answer stops the run.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "api/api_fixture.hpp"
#include "omnidist/omnidist.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using omnidist::test::ApiFixture;

namespace {

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return nlohmann::json::parse(ss.str());
}

void check_same_overall(const omnidist::Evaluation& e, const nlohmann::json& cli) {
  const auto& overall = cli.at("overall");
  size_t numbers = 0;
  for (const auto& [key, value] : overall.items()) {
    if (!value.is_number()) continue;
    INFO(key);
    REQUIRE(e.overall.count(key));
    CHECK(e.overall.at(key) == value.get<double>());
    ++numbers;
  }
  CHECK(numbers == e.overall.size());
  CHECK(e.overall.count("map50"));
  // The tiny model's objects: counted, none matched (abs_err is null, so absent).
  CHECK(e.overall.at("n_pred") > 0);
  CHECK(e.overall.count("abs_err") == (overall.at("abs_err").is_number() ? 1u : 0u));
  const auto mine = nlohmann::json::parse(e.metrics_json);
  CHECK(mine.at("overall") == overall);
  CHECK(mine.at("per_class") == cli.at("per_class"));
}

}  // namespace

TEST_CASE("api: evaluate and evaluate_predictions give omnidist eval's metrics", "[api]") {
  const ApiFixture f = ApiFixture::open();
  REQUIRE(f.ready());
  const fs::path out = omnidist::test::temp_dir("api_eval");
  omnidist::EvaluateOptions o;
  o.split = "test";
  o.out = (out / "weights").string();
  o.overrides = {"precision=" + f.get("PRECISION")};
  const omnidist::Evaluation e = omnidist::evaluate(f.get("WEIGHTS"), o);
  CHECK(e.metrics_path == (out / "weights" / "metrics.json").string());
  CHECK(fs::exists(e.metrics_path));
  check_same_overall(e, read_json(f.dir / "cli/eval/metrics.json"));

  omnidist::EvaluateOptions p;
  p.data = f.get("DATA");
  p.split = "test";
  p.out = (out / "predictions").string();
  const omnidist::Evaluation ep =
      omnidist::evaluate_predictions((f.dir / "cli/detect/detections.jsonl").string(), p);
  check_same_overall(ep, read_json(f.dir / "cli/eval_pred/metrics.json"));
  fs::remove_all(out);
}

TEST_CASE("api: train runs a config with overrides and calls back each epoch", "[api]") {
  const ApiFixture f = ApiFixture::open();
  REQUIRE(f.ready());
  const fs::path dir = omnidist::test::temp_dir("api_train");
  // The data path relative to the experiment file, as `omnidist train --config` reads it.
  fs::create_directories(dir / "exp");
  const std::string rel = fs::relative(f.get("DATA"), dir / "exp").string();
  omnidist::test::write_text(dir / "exp/tiny.yaml",
                             "data:\n  dataset: " + rel + "\n  imgsz: 64\n  workers: 1\n"
                             "model:\n  cfg: yolov7-tiny\ntrain:\n  batch: 4\n  nbs: 4\n  epochs: 3\n  max_iters: 1\n"
                             "  plots: false\nhyp:\n  warmup_epochs: 0\n  warmup_min_iters: 0\n  mosaic: 0\n"
                             "eval:\n  batch: 4\n");
  std::vector<omnidist::EpochInfo> seen;
  omnidist::TrainCallbacks cb;
  cb.on_epoch_end = [&](const omnidist::EpochInfo& e) {
    seen.push_back(e);
    return e.epoch < 1;  // stop after the second epoch
  };
  const omnidist::TrainResult r = omnidist::train(
      (dir / "exp/tiny.yaml").string(), {"project=" + (dir / "runs").string(), "name=t", "data.max_images=8"}, cb);
  CHECK(r.run_dir == (dir / "runs" / "t").string());
  CHECK(r.epochs_done == 2);
  CHECK(r.early_stopped);
  REQUIRE(seen.size() == 2);
  for (int k = 0; k < 2; ++k) {
    CHECK(seen[k].epoch == k);
    CHECK(seen[k].epochs == 3);
    CHECK(seen[k].run_dir == r.run_dir);
    bool has_loss = false;
    for (const auto& [key, value] : seen[k].metrics) has_loss |= key == "train/box" && value > 0;
    CHECK(has_loss);
  }
  REQUIRE(fs::exists(r.best_ckpt));
  REQUIRE(fs::exists(r.last_ckpt));
  // The overrides reached the run: its saved config says so.
  std::ifstream cfg(dir / "runs/t/config.yaml");
  std::stringstream ss;
  ss << cfg.rdbuf();
  CHECK(ss.str().find("max_images: 8") != std::string::npos);
  // The checkpoint it wrote loads as a Detector.
  omnidist::Detector det(r.best_ckpt);
  CHECK(det.names() == std::vector<std::string>{"person", "car"});
  CHECK_THROWS_WITH(omnidist::train((dir / "exp/tiny.yaml").string(), {"train.epochz=1"}),
                    Catch::Contains("train.epochz"));
  fs::remove_all(dir);
}
