// Evaluation, baselines and speed of the ablation runner (ablation.cpp has
// the plan, datasets, training and manifest).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <tuple>

#include "ablation_internal.hpp"
#include "omnidist/core/atomic_file.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/synth_sequence.hpp"
#include "omnidist/engine/distance_calibration.hpp"
#include "omnidist/engine/predictor_loading.hpp"
#include "omnidist/engine/track_source.hpp"
#include "omnidist/track/track_eval.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/eval/depth_distance.hpp"
#include "omnidist/eval/distance_estimator.hpp"
#include "omnidist/eval/nms.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/eval/report.hpp"
#include "omnidist/model/benchmark.hpp"

namespace omnidist::engine::ablation_detail {

namespace fs = std::filesystem;

namespace {

struct EvalJob {
  std::string dataset_yaml;
  std::string folder;  ///< relative to plan.out
  std::string estimator = "learned";
  std::string weights;
  std::string title;  ///< what the plots are titled with: "Y7-D", "Y7-Geo (geometric distance, boxes of Y7-D)"
};

// One model (or baseline) at every shift; config.yaml in its folder is `cfg`.
void evaluate_at_shifts(const AblationPlan& p, const EvalJob& job, const LoadedModel& lm, const Config& cfg,
                        const std::vector<double>& shifts, bool reeval) {
  auto ds = data::Dataset::open(job.dataset_yaml, p.split);
  const double d_max = ds.config().d_max > 0 ? ds.config().d_max : lm.d_max;
  const std::string group_by = resolve_group_by(p, job.dataset_yaml);
  const eval::DistanceSource source = eval::parse_distance_source(job.estimator, "ablation.baselines.estimator");
  const bool learned = source == eval::DistanceSource::kLearned;
  std::unique_ptr<eval::DistanceEstimator> est;
  if (!learned) est = eval::make_distance_estimator(source, RunInputs::from_config(cfg).estimator_inputs(cfg, ds, d_max));
  const auto calibration = learned ? checkpoint_calibration(lm, job.weights) : std::nullopt;
  for (double s : shifts) {
    const std::string rel = metrics_rel(job.folder, s);
    const std::string path = join(p.out, rel);
    if (!reeval && fs::exists(path)) continue;
    EvalOptions eo = EvalOptions::from_config(cfg);
    eo.shift_pp = s;
    eo.group_by = group_by;
    eo.distance = source;
    eo.progress = false;
    spdlog::info("ablation: evaluating {} ({}) on {} at shift {} px", job.folder, job.estimator, p.split, s);
    Evaluator ev(lm.model, eo, RunInputs::from_config(cfg).torch_device());
    eval::MetricsReport report = ev.run(ds, est.get());
    if (calibration) add_interval_metrics(report, *calibration, eo.interval_level);
    Json settings = settings_json(eo);
    settings["data"] = Json(job.dataset_yaml);
    settings["split"] = Json(p.split);
    settings["weights"] = Json(job.weights);
    settings["config"] = Json(join(p.out, job.folder + "/config.yaml"));
    settings["fused"] = Json(true);
    settings["precision"] = Json(model::inference_precision_name(*lm.model));
    const std::string dir = fs::path(path).parent_path().string();
    eval::write_report(dir, report, settings, /*plots=*/false);
    if (s == 0) eval::write_report_plots(dir, report, job.title);
  }
}

}  // namespace

void evaluate_variant(const AblationPlan& p, const AblationVariant& v, bool reeval) {
  const std::string run = join(p.out, v.folder);
  const std::string weights = join(run, "best.ckpt");
  const auto lm = load_model_checkpoint(weights, device_from_overrides({}), true);
  // The trainer wrote config.yaml (the resolved config) into the run folder.
  EvalJob job{p.dataset_yaml(v.equirect), v.folder, "learned", weights, v.name};
  evaluate_at_shifts(p, job, lm, lm.cfg, shifts_for(p, v.equirect), reeval);
}

std::string evaluate_baseline(const AblationPlan& p, const AblationBaseline& b, bool reeval) {
  if (b.source == eval::DistanceSource::kDepthModel) {
    const std::string file = depth_model_file(b.depth_model);
    if (file.empty()) {
      spdlog::warn("ablation: {} not run: no depth model given (ablation.baselines[].depth_model: arch + weights, or path)",
                   b.name);
      return "not run: no depth model given";
    }
    if (!fs::exists(file)) return "not run: depth model " + file + " not found";
  }
  const AblationVariant* v = p.variant(b.boxes_of);
  const std::string weights = join(join(p.out, v->folder), "best.ckpt");
  if (!fs::exists(weights)) return "not run: " + v->name + " is not trained";
  std::vector<std::string> ov{"eval.distance=" + b.estimator};
  auto lm = load_model_checkpoint(weights, device_from_overrides({}), true, ov);
  Config cfg = lm.cfg;
  if (b.depth_model) cfg.set("eval.depth_model", b.depth_model);
  const std::string dir = join(p.out, b.folder);
  make_dirs(dir);
  write_file_atomic(join(dir, "config.yaml"), "# " + b.name + ": distances from the " + b.estimator +
                                                  " estimator on the boxes of " + v->name + " (" + weights + ")\n" +
                                                  cfg.dump());
  EvalJob job{p.dataset_yaml(false), b.folder, b.estimator, weights,
              b.name + " (" + b.estimator + " distance, boxes of " + v->name + ")"};
  evaluate_at_shifts(p, job, lm, cfg, shifts_for(p, false), reeval);
  return "";
}

void time_variant(const AblationPlan& p, const AblationVariant& v, bool reeval) {
  const std::string path = join(join(p.out, v.folder), "speed.json");
  if (!reeval && fs::exists(path)) return;
  const Config cfg = Config::load(join(join(p.out, v.folder), "config.yaml"));
  model::BenchOptions o;
  o.cfg = cfg.get<std::string>("model.cfg");
  o.nc = cfg.get<int>("model.nc");
  o.distance = cfg.get<bool>("model.distance");
  o.imgsz = p.speed_imgsz;
  o.iters = p.speed_iters;
  o.warmup = p.speed_warmup;
  o.fp32_stem = RunInputs::from_config(cfg).fp32_stem;  // the variant's own stems, as its eval uses
  o.int8_fp32_stem = cfg.get<int>("quant.fp32_stem");
  // fused + channels-last (+ bf16 where native under auto): the deployed form
  o.variants = {model::BenchVariant{true, true, model::choose_precision(p.speed_precision, torch::kCPU, "speed test")}};
  const auto nms = eval::NmsOptions().conf_thres(cfg.get<double>("detect.conf"));
  o.postprocess = [&](const torch::Tensor& d) { eval::non_max_suppression(d, o.nc, nms); };
  spdlog::info("ablation: timing {} at {}x{} ({} iterations)", v.name, o.imgsz, o.imgsz, o.iters);
  const auto res = model::run_benchmark(o);
  const auto& r = res.at(0);
  Json j = Json::object();
  j["imgsz"] = Json(o.imgsz);
  j["batch"] = Json(o.batch);
  j["iters"] = Json(o.iters);
  j["warmup"] = Json(o.warmup);
  j["variant"] = Json(r.variant.name());
  j["precision"] = Json(std::string(model::precision_name(r.variant.precision)));
  j["fps"] = Json(r.forward_post.fps(o.batch));
  j["median_ms"] = Json(r.forward_post.median_ms);
  j["min_ms"] = Json(r.forward_post.min_ms);
  j["max_ms"] = Json(r.forward_post.max_ms);
  j["forward_fps"] = Json(r.forward.fps(o.batch));
  j["forward_median_ms"] = Json(r.forward.median_ms);
  j["gflops"] = Json(r.gflops);
  j["device"] = Json(std::string("cpu"));
  j["threads"] = Json(at::get_num_threads());
  j["model_cfg"] = Json(o.cfg);
  j["note"] = Json(std::string("forward + NMS under InferenceMode on random input of the variant's architecture"));
  // A machine busy with other work gives times that say more about it than about the model.
  const std::string load =
      engine::timing_load_note(r.forward_post.min_ms, r.forward_post.max_ms, r.forward.median_ms, r.forward_post.median_ms);
  j["loaded"] = Json(!load.empty());
  if (!load.empty()) {
    j["load_note"] = Json(load);
    spdlog::warn("ablation: {} timed under load ({}): re-run the speed test on an idle machine "
                 "(omnidist ablate --config ... --only {} --force) before quoting it", v.name, load, v.name);
  }
  write_json_file(path, j);
}

void track_variant(const AblationPlan& p, const AblationVariant& v, const AblationSequence& q, bool reeval) {
  const std::string dir = join(join(p.out, v.folder), "track_" + q.name);
  if (!reeval && fs::exists(join(dir, "metrics.json"))) return;
  if (!fs::exists(join(q.path, "seqinfo.ini"))) {
    if (!q.synth) throw InputError(q.path, 0, "tracking sequence missing (and no synth: to generate it)");
    data::SynthSequenceOptions so;
    so.preset = q.synth["preset"] ? q.synth["preset"].as<std::string>() : so.preset;
    if (q.synth["frames"]) so.frames = q.synth["frames"].as<int>();
    if (q.synth["fps"]) so.fps = q.synth["fps"].as<double>();
    if (q.synth["imgsz"]) so.imgsz = q.synth["imgsz"].as<int>();
    if (q.synth["seed"]) so.seed = q.synth["seed"].as<uint64_t>();
    if (q.synth["camera_motion"]) so.camera_motion = q.synth["camera_motion"].as<double>();
    spdlog::info("ablation: generating tracking sequence {} ({} frames, preset {})", q.path, so.frames, so.preset);
    data::write_synth_sequence(so, q.path);
  }
  auto lp = load_predictor(join(join(p.out, v.folder), "best.ckpt"), {"detect.conf=0.1"}, "");
  TrackRunOptions o;
  o.save_video = false;
  spdlog::info("ablation: tracking {} with {}", q.name, v.name);
  track_source(*lp.predictor, lp.cfg, join(q.path, "img1"), dir, o);
  const auto r = track::evaluate_track_files(q.path, dir, p.tracking_bins);
  Json j = r.to_json(), seq = Json::object();
  seq["name"] = Json(q.name);
  seq["path"] = Json(q.path);
  seq["condition"] = Json(sequence_condition(q.path));
  j["sequence"] = seq;
  write_json_file(join(dir, "metrics.json"), j);
}

std::string depth_model_file(const YAML::Node& dm) {
  if (!dm || !dm.IsMap()) return "";
  for (const char* key : {"path", "weights"})
    if (dm[key] && dm[key].IsScalar() && !dm[key].as<std::string>().empty()) return dm[key].as<std::string>();
  return "";
}

std::string time_depth_baseline(const AblationPlan& p, const AblationBaseline& b, bool reeval) {
  const std::string path = join(join(p.out, b.folder), "speed.json");
  if (!reeval && fs::exists(path)) return "";
  const auto opt = eval::DepthModelOptions::from_yaml(b.depth_model);
  if (!opt.native()) return "not timed: a TorchScript depth model (the native arch is timed)";
  const AblationVariant* v = p.variant(b.boxes_of);
  const std::string det_path = join(join(p.out, v->folder), "speed.json");
  if (!fs::exists(det_path)) return "not timed: " + v->name + " has no speed.json";
  Json j = read_json_file(det_path);
  model::DepthBenchOptions o;
  o.arch = opt.arch;
  o.weights = opt.weights;
  std::tie(o.width, o.height) = eval::depth_anything_input_size(p.speed_imgsz, p.speed_imgsz, opt.input_size);
  o.iters = p.speed_iters;
  o.warmup = p.speed_warmup;
  auto dp = model::choose_precision(p.speed_precision, torch::kCPU, "speed test");
  if (dp == model::Precision::kINT8) dp = model::Precision::kFP32;  // int8 is the detector's; the depth model runs fp32
  o.precisions = {dp};
  spdlog::info("ablation: timing {}: Depth-Anything-V2 {} at {}x{} ({} iterations) + {}", b.name, o.arch, o.width,
               o.height, o.iters, v->name);
  const auto r = model::run_depth_benchmark(o).at(0);
  auto num = [&](const char* k) { return j.contains(k) ? j[k].get<double>() : 0.0; };
  const double det_ms = num("median_ms");
  j["detector_median_ms"] = Json(det_ms);
  j["depth_model_median_ms"] = Json(r.forward.median_ms);
  j["median_ms"] = Json(det_ms + r.forward.median_ms);
  j["min_ms"] = Json(num("min_ms") + r.forward.min_ms);
  j["max_ms"] = Json(num("max_ms") + r.forward.max_ms);
  j["fps"] = Json(1000.0 / (det_ms + r.forward.median_ms));
  j["gflops"] = Json(num("gflops") + r.gflops);
  j["depth_model"] = Json(fmt::format("Depth-Anything-V2 {} at {}x{}, {}", o.arch, o.width, o.height,
                                      model::precision_name(r.precision)));
  j["depth_model_precision"] = Json(std::string(model::precision_name(r.precision)));
  j["note"] = Json(std::string("the detector's forward + NMS (") + v->name +
                   ") plus the depth model's forward on the whole image, medians added");
  make_dirs(join(p.out, b.folder));
  write_json_file(path, j);
  return "";
}

}  // namespace omnidist::engine::ablation_detail

namespace omnidist::engine {

// Forward + NMS contains the forward pass: timed alone, it cannot be slower on an idle machine.
std::string timing_load_note(double min_ms, double max_ms, double forward_median_ms, double forward_post_median_ms) {
  std::string why;
  if (min_ms > 0 && max_ms > 2 * min_ms)
    why = fmt::format("runs spread {:.1f}-{:.1f} ms (slowest over twice the fastest)", min_ms, max_ms);
  if (forward_median_ms > forward_post_median_ms)
    why += fmt::format("{}forward alone ({:.1f} ms) slower than forward + NMS ({:.1f} ms)", why.empty() ? "" : "; ",
                       forward_median_ms, forward_post_median_ms);
  return why;
}

}  // namespace omnidist::engine
