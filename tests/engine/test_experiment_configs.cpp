// Every shipped experiment config (configs/experiments/**) as a user runs it,
// scaled down to a tiny dataset, 64 px and one step: trained in each precision
// `train.precision: auto` can pick (fp32 on a CPU without native bf16, bf16
// on one with it; here both, on whichever CPU runs the suite, bf16 emulated
// where it is not native), and each checkpoint evaluated in fp32, bf16 and
// int8 (`eval --precision`), with the low-precision outputs checked against
// the same checkpoint's fp32 outputs. So the default path of either CPU kind
// is a tested path for every head option the configs ship.
#include "catch_torch.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "engine_test_util.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/convert.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/eval_command.hpp"
#include "omnidist/engine/int8_calibration.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/anchor_layout.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/yolo.hpp"

namespace fs = std::filesystem;
using omnidist::Config;

namespace {

// A tiny dataset of `preset` (fisheye), or its equirectangular twin; one per
// process each.
std::string preset_dataset(const std::string& preset, bool equirect) {
  static std::map<std::string, std::string> made;
  const std::string key = preset + (equirect ? "-eq" : "");
  if (auto it = made.find(key); it != made.end()) return it->second;
  std::string path;
  if (!equirect) {
    path = omnidist::test::make_synth_dataset("experiments_" + preset, preset, 12, 96, 11);
  } else {
    const auto dst = omnidist::test::temp_dir("experiments_" + preset + "_eq");
    fs::remove_all(dst);
    omnidist::data::EquirectConvertOptions o;
    omnidist::data::convert_to_equirect(preset_dataset(preset, false), dst.string(), o);
    path = (dst / "dataset.yaml").string();
  }
  return made[key] = path;
}

// The shipped experiment configs of one folder (base.yaml is a shared base,
// not an experiment), sorted.
std::vector<fs::path> experiment_configs(const std::string& folder) {
  std::vector<fs::path> out;
  const fs::path dir = fs::path(OMNIDIST_SOURCE_DIR) / "configs" / "experiments" / folder;
  if (fs::is_regular_file(dir.string() + ".yaml")) return {dir.string() + ".yaml"};
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".yaml" && e.path().filename() != "base.yaml") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// The config as shipped, on the tiny dataset of its preset (the twin where
// the shipped dataset is an equirectangular one), at 64 px for one step.
Config scaled_config(const fs::path& file, const std::string& preset, const std::string& precision,
                     const fs::path& project, const std::vector<std::string>& extra, const std::string& name) {
  const auto shipped = Config::load(file.string());
  const bool equirect = shipped.get<std::string>("data.dataset").find("-eq") != std::string::npos;
  std::vector<std::string> ov{"data.dataset=" + preset_dataset(preset, equirect),
                              "data.imgsz=64", "data.workers=1", "train.batch=2", "train.nbs=2",
                              "train.epochs=1", "train.max_iters=1", "train.precision=" + precision,
                              "quant.calib_images=4", "project=" + project.string(), "name=" + name + "-" + precision};
  ov.insert(ov.end(), extra.begin(), extra.end());
  return Config::load(file.string(), ov);
}

double max_abs(const torch::Tensor& t) { return t.numel() ? t.abs().max().item<double>() : 0.0; }

// One checkpoint in fp32, bf16 and int8 on the same images: every output
// (box centres, scores, distances when the model has them) of the
// low-precision runs within the bands of docs/performance.md's precision
// notes for an fp32 reference, checked on the anchors the fp32 model scores
// highest.
void check_against_fp32(const std::string& ckpt, const std::string& data) {
  auto images = omnidist::engine::calibration_images(data, "val", 2, 64);
  REQUIRE_FALSE(images.empty());
  auto x = torch::cat(images, 0).contiguous(at::MemoryFormat::ChannelsLast);
  omnidist::model::AnchorLayout layout;
  double d_max = 0;
  auto decoded = [&](const std::string& precision) {
    auto lm = omnidist::engine::load_model_checkpoint(ckpt, torch::kCPU, true, {"precision=" + precision});
    layout = lm.model->layout();
    d_max = lm.model->options().distance_head().d_max();
    torch::NoGradGuard ng;
    return lm.model->forward(x).decoded.to(torch::kFloat).reshape({-1, layout.no()});
  };
  const auto ref = decoded("fp32");
  // Score: objectness × best class, the quantity NMS ranks.
  auto score = [&](const torch::Tensor& d) {
    return d.select(-1, layout.kObj) * std::get<0>(d.narrow(-1, layout.kCls, layout.nc()).max(-1));
  };
  const auto top = std::get<1>(score(ref).topk(50));
  const auto a = ref.index_select(0, top);
  for (const std::string p : {"bf16", "int8"}) {
    INFO(ckpt << " in " << p);
    const auto low = decoded(p);
    REQUIRE(low.sizes() == ref.sizes());
    REQUIRE(torch::isfinite(low).all().item<bool>());
    const auto b = low.index_select(0, top);
    const bool bf16 = p == "bf16";
    CHECK(max_abs(a.narrow(-1, 0, 2) - b.narrow(-1, 0, 2)) < (bf16 ? 1.0 : 2.0));  // box centre, px
    CHECK(max_abs(score(a) - score(b)) < (bf16 ? 0.03 : 0.08));
    if (layout.has(omnidist::model::Extra::kDistance)) {
      const auto ch = layout.channel(omnidist::model::Extra::kDistance);
      CHECK(max_abs(a.select(-1, ch) - b.select(-1, ch)) < (bf16 ? 0.02 : 0.05) * d_max);
    }
  }
}

// One config (with `extra` overrides) trained in fp32 and bf16, each
// checkpoint evaluated in fp32, bf16 and int8.
void train_and_evaluate(const fs::path& file, const std::string& preset, const std::vector<std::string>& extra,
                        const std::string& name) {
  omnidist::setup_threads(0);
  const auto project = omnidist::test::temp_dir("experiments_runs_" + preset);
  for (const std::string precision : {"fp32", "bf16"}) {
    INFO(file.string() << " " << name << ", train.precision=" << precision);
    omnidist::engine::Trainer t(scaled_config(file, preset, precision, project, extra, name));
    const auto s = t.train();
    CHECK(t.state().bad_steps == 0);
    for (double v : s.final_train_losses) CHECK(std::isfinite(v));
    REQUIRE(fs::exists(s.best_ckpt));
    const std::string data = t.config().get<std::string>("data.dataset");
    for (const std::string eval_precision : {"fp32", "bf16", "int8"}) {
      INFO("eval --precision " << eval_precision);
      omnidist::engine::EvalRequest r;
      r.weights = s.best_ckpt;
      r.out = s.run_dir + "/eval_" + eval_precision;
      r.overrides = {"precision=" + eval_precision};
      const auto o = omnidist::engine::run_eval(r);
      const auto m = omnidist::read_json_file(o.metrics_path);
      const bool int8_here = omnidist::model::cpu_precision_target().cpu_int8;
      CHECK(m["settings"]["precision"].get<std::string>() ==
            (eval_precision == "int8" && !int8_here ? "fp32" : eval_precision));
      CHECK(std::isfinite(o.report.overall.map50));
    }
    // The precisions against fp32 once per config: on the fp32-trained checkpoint.
    if (precision == "fp32") check_against_fp32(s.best_ckpt, data);
  }
}

void train_and_evaluate_folder(const std::string& folder, const std::string& preset) {
  const auto configs = experiment_configs(folder);
  REQUIRE_FALSE(configs.empty());
  for (const auto& file : configs) train_and_evaluate(file, preset, {}, file.stem().string());
}

}  // namespace

TEST_CASE("experiment configs: quickstart in fp32 and bf16, evaluated in fp32, bf16 and int8",
          "[engine][experiments][precision]") {
  train_and_evaluate_folder("quickstart", "ulm");
}

TEST_CASE("experiment configs: synth-ulm in fp32 and bf16, evaluated in fp32, bf16 and int8",
          "[engine][experiments][precision]") {
  train_and_evaluate_folder("synth-ulm", "ulm");
}

TEST_CASE("experiment configs: synth-boat in fp32 and bf16, evaluated in fp32, bf16 and int8",
          "[engine][experiments][precision]") {
  train_and_evaluate_folder("synth-boat", "boat");
}

TEST_CASE("experiment configs: synth-loaf in fp32 and bf16, evaluated in fp32, bf16 and int8",
          "[engine][experiments][precision]") {
  train_and_evaluate_folder("synth-loaf", "loaf");
}

TEST_CASE("head options the configs do not ship, in fp32 and bf16, evaluated in fp32, bf16 and int8",
          "[engine][experiments][precision]") {
  // The distance-scale head in both families, the log normalisation, and the
  // geometric prior with each of its options.
  const fs::path quickstart = fs::path(OMNIDIST_SOURCE_DIR) / "configs" / "experiments" / "quickstart.yaml";
  const std::vector<std::pair<std::string, std::vector<std::string>>> options{
      {"laplace", {"model.distance_uncertainty=laplace"}},
      {"gaussian-log", {"model.distance_uncertainty=gaussian", "model.dist_norm=log"}},
      {"geo-log-laplace",
       {"model.distance_head=geometric_prior", "model.dist_norm=log", "model.distance_uncertainty=laplace"}},
      {"geo-c-polar",
       {"model.distance_head=geometric_prior", "model.camera_height=true", "model.prior_height=predicted",
        "model.prior_polar=true"}},
  };
  for (const auto& [name, extra] : options) train_and_evaluate(quickstart, "ulm", extra, name);
}
