// A micro-ablation end to end (configs/ablations/micro.yaml: 30 synthetic
// 64 px boat images, yolov7-tiny at 64 px, one epoch of two batches): dataset
// generation and its equirect twin, training, evaluation at every shift, the
// baselines, the speed test, the manifest; then `omnidist report` and a check
// of its CSV tables against the metrics files they name. Also: plan parsing
// errors, skipping finished variants, resuming after a kill.
#include "catch_torch.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/engine/ablation.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/depth_anything.hpp"
#include "omnidist/model/int8_conv.hpp"
#include "omnidist/model/weights_import.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

namespace {

struct Cwd {  // experiment files name configs/... relative to the repository
  fs::path old = fs::current_path();
  Cwd() { fs::current_path(OMNIDIST_SOURCE_DIR); }
  ~Cwd() { fs::current_path(old); }
};

std::vector<std::string> micro_overrides(const fs::path& d) {
  return {"ablation.out=" + (d / "runs").string(), "ablation.dataset.path=" + (d / "ds").string(),
          "ablation.dataset.equirect=" + (d / "ds-eq").string()};
}

std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  std::ifstream in(p);
  REQUIRE(in.good());
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      else if (c == ',' && !quoted) { cells.push_back(cell); cell.clear(); }
      else cell += c;
    }
    cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

double num_at(const Json& j, std::initializer_list<const char*> path) {
  const Json* cur = &j;
  for (const char* k : path) {
    cur = json_find(*cur, k);
    if (!cur) return NAN;
  }
  return cur->is_number() ? cur->get<double>() : NAN;
}

void check_cell(const std::string& cell, double expected) {
  if (!std::isfinite(expected)) {
    CHECK(cell.empty());
  } else {
    REQUIRE_FALSE(cell.empty());
    CHECK(std::stod(cell) == Approx(expected).epsilon(1e-6).margin(1e-9));
  }
}

}  // namespace

TEST_CASE("ablation plan: parsing and errors", "[ablation]") {
  Cwd cwd;
  const Config c = Config::load("configs/ablations/synth-loaf.yaml");
  const auto p = engine::AblationPlan::from_config(c, {"train.epochs=1"});
  CHECK(p.name == "synth-loaf");
  CHECK(p.out == "runs/ablation-synth-loaf");
  REQUIRE(p.variants.size() == 6);
  CHECK(p.variant("Y7-D-Eq")->equirect);
  CHECK(p.variant("y7-d-geo")->name == "Y7-D-Geo");
  CHECK(p.variant("y7-dc")->name == "Y7-D+C");
  CHECK(p.train_overrides.back() == "train.epochs=1");
  REQUIRE(p.baselines.size() == 2);
  CHECK(p.baselines[0].boxes_of == "Y7-D");
  CHECK(p.shift_pp == std::vector<double>{0, 1, 5});
  // The equirectangular twin is named from the dataset it is converted from.
  CHECK(p.dataset_yaml(true) == "datasets/abl-synth-loaf-512-n600-equirect/dataset.yaml");
  {
    auto other = Config::load("configs/ablations/synth-loaf.yaml", {"ablation.dataset.path=datasets/mine"});
    CHECK(engine::AblationPlan::from_config(other).dataset_yaml(true) == "datasets/mine-equirect/dataset.yaml");
  }
  // Every shipped ablation file parses into a plan.
  int shipped = 0;
  for (const auto& e : std::filesystem::directory_iterator("configs/ablations")) {
    if (e.path().extension() != ".yaml") continue;
    INFO(e.path().string());
    CHECK_NOTHROW(engine::AblationPlan::from_config(Config::load(e.path().string())));
    ++shipped;
  }
  CHECK(shipped >= 12);
  // A comma in an unquoted flow-mapping name splits it: the stray key is named.
  const char* comma = R"(ablation:
  name: x
  dataset: {path: ds}
  variants: [{name: Y7-D (Laplace, beta), config: c.yaml}])";
  CHECK_THROWS_WITH(engine::AblationPlan::from_config(Config::from_string(comma)),
                    Catch::Contains("unknown key 'beta)'") && Catch::Contains("ablation.variants"));
  const char* typo = R"(ablation:
  name: x
  dataset: {path: ds}
  variants: [{name: Y7-D, config: c.yaml}]
  baselines: [{name: Y7-Geo, estimator: geometric, boxes-of: Y7-D}])";
  CHECK_THROWS_WITH(engine::AblationPlan::from_config(Config::from_string(typo)), Catch::Contains("'boxes-of'"));
  const char* bad = R"(ablation:
  name: x
  dataset: {path: ds}
  variants: [{name: Y7-D, config: c.yaml}]
  baselines: [{name: Y7-Geo, estimator: geometric, boxes_of: Y7-X}])";
  CHECK_THROWS_WITH(engine::AblationPlan::from_config(Config::from_string(bad)), Catch::Contains("boxes_of"));
  CHECK_THROWS_WITH(engine::AblationPlan::from_config(Config::defaults()), Catch::Contains("ablation"));
}

TEST_CASE("micro-ablation end to end: tables match their metrics files", "[ablation][slow]") {
  Cwd cwd;
  const fs::path d = test::temp_dir("ablation_micro");
  const Config c = Config::load("configs/ablations/micro.yaml", micro_overrides(d));
  auto plan = engine::AblationPlan::from_config(c);
  REQUIRE(plan.sequences.size() == 2);
  plan.sequences[0].path = (d / "seq").string();  // generated there
  plan.sequences[1].path = (d / "seq-steady").string();
  auto res = engine::run_ablation(plan, {});
  for (const auto& f : res.failed) FAIL_CHECK(f);
  CHECK(res.trained.size() == 3);
  const fs::path out = d / "runs";
  for (const char* f : {"y7-d", "y7-wodist", "y7-d-eq"}) {
    CHECK(fs::exists(out / f / "train.done"));
    CHECK(fs::exists(out / f / "config.yaml"));
    CHECK(fs::exists(out / f / "metrics.json"));
    CHECK(fs::exists(out / f / "speed.json"));
  }
  CHECK(fs::exists(out / "y7-d/shift_1/metrics.json"));
  CHECK(fs::exists(out / "y7-d/shift_5/metrics.json"));
  CHECK_FALSE(fs::exists(out / "y7-d-eq/shift_1"));  // equirect input: no rig shift to apply
  CHECK(fs::exists(out / "y7-geo/shift_5/metrics.json"));
  CHECK(fs::exists(out / "y7-geo/config.yaml"));
  CHECK_FALSE(fs::exists(out / "y7-da2/metrics.json"));
  // Tracking: the sequence was generated, each fisheye variant tracked and scored it.
  CHECK(fs::exists(d / "seq/gt/gt.txt"));
  CHECK(fs::exists(out / "y7-d/track_boat-seq/tracks.txt"));
  CHECK(fs::exists(out / "y7-d/track_boat-seq/metrics.json"));
  CHECK(fs::exists(out / "y7-wodist/track_boat-seq/metrics.json"));
  CHECK_FALSE(fs::exists(out / "y7-d-eq/track_boat-seq"));

  const Json man = read_json_file((out / "ablation.json").string());
  CHECK_FALSE(man.at("machine").at("libtorch").get<std::string>().empty());
  CHECK(man.at("machine").at("cores").get<double>() >= 1);
  const auto& models = man.at("models");
  REQUIRE(models.size() == 5);
  CHECK(models[4].at("status").get<std::string>() == "not run: no depth model given");
  const Json geo_m = read_json_file((out / "y7-geo/metrics.json").string());
  CHECK(geo_m.at("settings").at("distance").get<std::string>() == "geometric");
  CHECK(geo_m.at("settings").at("group_by").get<std::string>() == "condition");  // boat: steady and dynamic

  // A second run trains nothing and keeps every file.
  const auto mtime = fs::last_write_time(out / "y7-d/metrics.json");
  res = engine::run_ablation(plan, {});
  CHECK(res.trained.empty());
  CHECK(res.skipped.size() == 3);
  CHECK(fs::last_write_time(out / "y7-d/metrics.json") == mtime);

  // The report, through the CLI, and its CSVs against the metrics files.
  const fs::path bin = fs::path(OMNIDIST_BINARY_DIR) / "omnidist";
  REQUIRE(fs::exists(bin));
  const std::string cmd = bin.string() + " report " + out.string() + " --format md,tex,csv > /dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  for (const char* f : {"tables.md", "tables.tex", "overall.csv", "bins.csv", "shift.csv", "speed.csv", "tracking.csv",
                        "index.html"})
    CHECK(fs::exists(out / "report" / f));

  const auto overall = read_csv(out / "report/overall.csv");
  REQUIRE(overall.size() == 1 + 5);
  REQUIRE(overall[0].back() == "source");
  int checked = 0;
  for (size_t i = 1; i < overall.size(); ++i) {
    const auto& row = overall[i];
    const std::string src = row.back();
    if (src.empty()) {
      CHECK(row[0] == "Y7-DA2");
      continue;
    }
    const std::string rel = src.substr(0, src.find(' '));
    const Json m = read_json_file((out / rel).string());
    const char* keys[] = {"w_err", "abs_err", "precision", "recall", "map50", "map50_95"};
    for (int k = 0; k < 6; ++k) check_cell(row[1 + k], num_at(m, {"overall", keys[k]}));
    check_cell(row[7], num_at(m, {"overall", "n_matched"}));
    ++checked;
  }
  CHECK(checked == 4);

  const auto shift = read_csv(out / "report/shift.csv");
  REQUIRE(shift.size() >= 3);  // Y7-D, Y7-Geo (+ DA2 not run)
  for (size_t i = 1; i < shift.size(); ++i) {
    if (shift[i].back().empty()) continue;
    std::stringstream ss(shift[i].back());
    std::string f0, f1, f5;
    ss >> f0 >> f1 >> f5;
    const double a0 = num_at(read_json_file((out / f0).string()), {"overall", "abs_err"});
    const double a1 = num_at(read_json_file((out / f1).string()), {"overall", "abs_err"});
    check_cell(shift[i][1], a0);
    check_cell(shift[i][3], a1);
    if (std::isfinite(a0) && std::isfinite(a1)) check_cell(shift[i][4], a1 - a0);
  }
  const auto tracking = read_csv(out / "report/tracking.csv");
  REQUIRE(tracking.size() == 1 + 4);  // Y7-w/oDist and Y7-D on the two sequences
  const Json tm = read_json_file((out / "y7-d/track_boat-seq/metrics.json").string());
  for (const auto& row : tracking)
    if (row[0] == "Y7-D" && row[1] == "boat-seq") {
      check_cell(row[2], tm.at("mot").at("mota").get<double>());
      check_cell(row[4], tm.at("mot").at("hota").get<double>());
    }
  // The condition table: the steady and the dynamic sequence give Y7-D's tracked row.
  CHECK(read_file((d / "seq-steady/seqinfo.ini").string()).find("condition=steady") != std::string::npos);
  CHECK(read_file((d / "seq/seqinfo.ini").string()).find("condition=dynamic") != std::string::npos);
  bool tracked_row = false;
  for (const auto& row : read_csv(out / "report/condition.csv"))
    tracked_row = tracked_row || row[0] == "Y7-D (tracked)";
  CHECK(tracked_row);
  const auto speed = read_csv(out / "report/speed.csv");
  const Json sp = read_json_file((out / "y7-d/speed.json").string());
  bool found = false;
  for (const auto& row : speed)
    if (row[0] == "Y7-D") {
      check_cell(row[2], sp.at("fps").get<double>());
      found = true;
    }
  CHECK(found);

  // Y7-DA2 with the native Depth-Anything-V2 (vits, its initial weights in
  // an official-format state dict; the metric head, so that no disparity fit
  // needs the few validation boxes; input_size 28: 2 × 2 patches, fast): the
  // baseline is scored on Y7-D's boxes and its speed row is the detector's
  // time plus the depth model's.
  {
    model::DepthAnything da(model::DepthAnythingOptions::preset("vits"));
    model::save_state_dict_file((d / "da2.pth").string(), model::state_dict(*da));
  }
  auto da2_plan = plan;
  for (auto& b : da2_plan.baselines)
    if (b.name == "Y7-DA2") b.depth_model = YAML::Load("{arch: vits, weights: " + (d / "da2.pth").string() + ", input_size: 28, output: metric, max_depth: 80}");
  engine::AblationOptions only;
  only.only = "Y7-DA2";
  res = engine::run_ablation(da2_plan, only);
  for (const auto& f : res.failed) FAIL_CHECK(f);
  CHECK(fs::exists(out / "y7-da2/metrics.json"));
  const Json da2_m = read_json_file((out / "y7-da2/metrics.json").string());
  CHECK(da2_m.at("settings").at("distance").get<std::string>() == "depth-model");
  const Json da2_sp = read_json_file((out / "y7-da2/speed.json").string());
  // speed.precision auto: fp32 here, bf16 on a CPU with native bf16.
  const std::string prec = da2_sp.at("depth_model_precision").get<std::string>();
  CHECK((prec == "fp32" || prec == "bf16"));
  CHECK(da2_sp.at("depth_model").get<std::string>() == "Depth-Anything-V2 vits at 28x28, " + prec);
  CHECK(prec == da2_sp.at("precision").get<std::string>());  // the detector was timed in the same precision
  const double det = da2_sp.at("detector_median_ms").get<double>(), dm = da2_sp.at("depth_model_median_ms").get<double>();
  CHECK(det == Approx(sp.at("median_ms").get<double>()));
  CHECK(dm > 0);
  CHECK(da2_sp.at("median_ms").get<double>() == Approx(det + dm));
  CHECK(da2_sp.at("fps").get<double>() == Approx(1000.0 / (det + dm)));
  REQUIRE(std::system(cmd.c_str()) == 0);
  found = false;
  for (const auto& row : read_csv(out / "report/speed.csv"))
    if (row[0] == "Y7-DA2") {
      check_cell(row[2], da2_sp.at("fps").get<double>());
      found = true;
    }
  CHECK(found);

  // The speed row in int8 (speed.precision: int8): Y7-D calibrated and timed
  // through the int8 convolutions where oneDNN has them, fp32 otherwise; the
  // report says which. Only the missing speed.json is redone.
  auto i8_plan = plan;
  i8_plan.speed_precision = "int8";
  fs::remove(out / "y7-d/speed.json");
  const auto metrics_mtime = fs::last_write_time(out / "y7-d/metrics.json");
  engine::AblationOptions y7d;
  y7d.only = "Y7-D";
  res = engine::run_ablation(i8_plan, y7d);
  for (const auto& f : res.failed) FAIL_CHECK(f);
  CHECK(fs::last_write_time(out / "y7-d/metrics.json") == metrics_mtime);
  const Json i8_sp = read_json_file((out / "y7-d/speed.json").string());
  const std::string want = model::int8_available() ? "int8" : "fp32";
  CHECK(i8_sp.at("precision").get<std::string>() == want);
  CHECK(i8_sp.at("fps").get<double>() > 0);
  REQUIRE(std::system(cmd.c_str()) == 0);
  found = false;
  for (const auto& row : read_csv(out / "report/speed.csv"))
    if (row[0] == "Y7-D") {
      check_cell(row[2], i8_sp.at("fps").get<double>());
      CHECK(row[8] == want);
      found = true;
    }
  CHECK(found);
}

TEST_CASE("ablation resumes a variant killed mid-training", "[ablation][slow]") {
  Cwd cwd;
  const fs::path d = test::temp_dir("ablation_resume");
  auto ov = micro_overrides(d);
  ov.push_back("ablation.speed.enabled=false");
  // First a 1-epoch run of Y7-D alone, then pretend it was killed (no marker)
  // and ask for 2 epochs: the runner must resume from last.ckpt, not restart.
  const Config c = Config::load("configs/ablations/micro.yaml", ov);
  auto plan = engine::AblationPlan::from_config(c);
  engine::AblationOptions o;
  o.only = "Y7-D";
  auto res = engine::run_ablation(plan, o);
  REQUIRE(res.failed.empty());
  const fs::path run = d / "runs/y7-d";
  fs::remove(run / "train.done");
  plan = engine::AblationPlan::from_config(c, {"train.epochs=2"});
  res = engine::run_ablation(plan, o);
  REQUIRE(res.failed.empty());
  CHECK(res.trained == std::vector<std::string>{"Y7-D"});
  std::ifstream in(run / "results.csv");
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  CHECK(rows == 1 + 2);  // header + epoch 1 (first run) + epoch 2 (resumed)
  CHECK_THROWS_WITH(engine::run_ablation(plan, {"Y7-X"}), Catch::Contains("Y7-X"));
}
