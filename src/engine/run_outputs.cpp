#include "omnidist/engine/run_outputs.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/tb_events.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/batch_plots.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/eval_options.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/eval/console_table.hpp"
#include "omnidist/eval/metrics.hpp"
#include "omnidist/eval/report.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

void remove_stale_temp_files(const std::string& dir) {
  // Left by a kill during an atomic write (<file>.tmp.<pid>, or .tmp of older
  // versions). Only called under the run lock: no live writer owns them.
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    const auto p = n.rfind(".tmp");
    if (p == std::string::npos || p == 0) continue;
    const std::string tail = n.substr(p + 4);
    const bool ours = tail.empty() || (tail[0] == '.' && tail.size() > 1 &&
                                       tail.find_first_not_of("0123456789", 1) == std::string::npos);
    if (!ours || !e.is_regular_file(ec)) continue;
    spdlog::info("removing {} (left by an interrupted write)", e.path().string());
    fs::remove(e.path(), ec);
  }
}

std::string resolve_run_dir(const std::string& project, std::string& name, bool exist_ok, bool resume) {
  auto busy = [](const fs::path& p) { return fs::exists(p) && !(fs::is_directory(p) && fs::is_empty(p)); };
  fs::path dir = fs::path(project) / name;
  if (resume || exist_ok || !busy(dir)) return dir.string();
  for (int n = 2;; ++n) {
    const fs::path cand = fs::path(project) / (name + std::to_string(n));
    if (!busy(cand)) {
      name += std::to_string(n);
      return cand.string();
    }
  }
}

namespace {

// TensorBoard: every results.csv cell of the epoch as a scalar (step = the
// 0-based epoch, TensorBoard's habit; results.csv's epoch is step + 1), and
// the pictures as images when they are (re)drawn.
class TensorBoardHook : public HookBase {
 public:
  explicit TensorBoardHook(bool enabled) : enabled_(enabled) {}
  void before_train(Trainer& t) override {
    if (t.is_main() && enabled_) tb_ = std::make_unique<TbWriter>(t.run().dir);
  }
  void after_epoch(Trainer& t) override {
    if (!tb_) return;
    for (const auto& [k, v] : t.record().metrics.values())
      if (k != "epoch") tb_->scalar(k, v, t.state().epoch);
    for (const char* name : {"val_batch0_labels.jpg", "val_batch0_pred.jpg", "train_batch0.jpg", "labels.jpg"})
      image(t, name);
    tb_->flush();
  }
  void after_train(Trainer&) override { tb_.reset(); }

 private:
  void image(Trainer& t, const std::string& name) {
    const fs::path p = fs::path(t.run().dir) / name;
    if (!fs::exists(p)) return;
    const auto mtime = fs::last_write_time(p);
    auto& seen = sent_[name];
    if (seen == mtime) return;  // unchanged since the last epoch: don't store it again
    seen = mtime;
    const std::string bytes = read_file(p.string());
    const cv::Mat img = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_COLOR);
    if (img.empty()) return;
    tb_->image(fs::path(name).stem().string(), bytes, img.rows, img.cols, t.state().epoch);
  }
  bool enabled_;
  std::unique_ptr<TbWriter> tb_;
  std::map<std::string, fs::file_time_type> sent_;
};

// train_batch0..2.jpg: the first batches this process trains, after augmentation.
class TrainBatchHook : public HookBase {
 public:
  explicit TrainBatchHook(bool plots) : plots_(plots) {}
  void before_train(Trainer& t) override {
    done_ = !t.is_main() || !plots_;
    if (done_) return;
    try {
      const auto& ds = t.loaders().train->dataset();
      save_jpg(t.run().dir + "/labels.jpg", label_statistics(ds, t.d_max()));
    } catch (const std::exception& e) {
      spdlog::warn("labels.jpg not written: {}", e.what());
    }
  }
  void after_step(Trainer& t) override {
    if (done_ || !t.state().current_batch) return;
    save_jpg(t.run().dir + "/train_batch" + std::to_string(n_) + ".jpg", batch_mosaic(*t.state().current_batch, t.class_names()));
    done_ = ++n_ >= 3;
  }

 private:
  bool plots_;
  bool done_ = true;
  int n_ = 0;
};

// best.ckpt evaluated on the val loader as the validator does (the learned
// head, plain images): the run's final validation, as Ultralytics validates best.pt.
std::shared_ptr<const eval::MetricsReport> validate_best(Trainer& t, const std::string& best) {
  const LoadedModel lm = load_model_checkpoint(best, t.run().device, /*fuse=*/true);
  EvalOptions o = t.settings().eval;
  o.shift_pp = 0;
  o.distance = eval::DistanceSource::kLearned;
  Evaluator ev(lm.model, o, t.run().device);
  return std::make_shared<const eval::MetricsReport>(ev.run(*t.loaders().val, nullptr));
}

// After the last epoch: best.ckpt's validation (the final one; the last
// epoch's when there is no best.ckpt), its plots and the summary.
class FinalOutputsHook : public HookBase {
 public:
  FinalOutputsHook(bool plots, std::string run_name) : plots_(plots), run_name_(std::move(run_name)) {}
  void after_train(Trainer& t) override {
    if (!t.is_main()) return;
    const std::string best = t.run().dir + "/best.ckpt";
    final_validation(t, best);
    const auto& report = t.record().final_val.report;
    if (plots_ && report) {
      spdlog::info("writing the plots of {} (confusion matrix, P/R/F1/PR curves, distance) to {}",
                   t.record().final_source, t.run().dir);
      eval::write_report_plots(t.run().dir, *report, run_name_ + " " + t.record().final_source);
    }
    const std::string msg = fmt::format("training finished: {} epoch(s), best epoch {} (fitness {:.4f}){}", t.state().epoch,
                      t.record().best.epoch() >= 0 ? std::to_string(t.record().best.epoch() + 1) : std::string("\xE2\x80\x93"),
                      t.record().best.fitness() > BestFitness::kNone ? t.record().best.fitness() : 0.0, t.state().early_stopped ? ", stopped early" : "");
    spdlog::info("{}", msg);
    if (report) spdlog::info("final validation ({}):\n{}", t.record().final_source, eval::class_table(report->overall));
    summary_lines(t, best);
  }

 private:
  // set_final_validation: best.ckpt's validation, else the last epoch's.
  static void final_validation(Trainer& t, const std::string& best) {
    ValMetrics v = t.record().last_val;
    std::string source = "the last epoch";
    if (fs::exists(best) && t.loaders().val) {
      const int epoch = t.record().best.epoch();
      spdlog::info("validating best.ckpt{} on the {} split", epoch >= 0 ? fmt::format(" (epoch {})", epoch + 1) : "",
                   t.loaders().val->dataset().split());
      try {
        v.report = validate_best(t, best);
        source = epoch >= 0 ? fmt::format("best.ckpt, epoch {}", epoch + 1) : "best.ckpt";
      } catch (const Error& e) {
        spdlog::warn("best.ckpt could not be validated ({}); the final validation is the last epoch's", e.what());
      }
    }
    t.set_final_validation(std::move(v), std::move(source));
  }
  static void summary_lines(Trainer& t, const std::string& best) {
    auto line = [&](const char* what, const std::string& path) {
      if (fs::exists(path)) spdlog::info("  {:<12} {}", what, path);
    };
    line("best", best);
    line("last", t.run().dir + "/last.ckpt");
    line("results", t.run().dir + "/results.csv");
    line("curves", t.run().dir + "/results.png");
    line("log", t.run().dir + "/train.log");
    spdlog::info("  {:<12} tensorboard --logdir {}", "tensorboard", fs::path(t.run().dir).parent_path().string());
    spdlog::info("  {:<12} omnidist eval --weights {}   (metrics.json and plots)", "next", best);
    spdlog::info("  {:<12} omnidist report <ablation folder>   (index.html, tables.tex)", "report");
  }

 private:
  bool plots_;
  std::string run_name_;
};

}  // namespace

std::shared_ptr<HookBase> make_train_batch_hook(bool plots) { return std::make_shared<TrainBatchHook>(plots); }
std::shared_ptr<HookBase> make_tensorboard_hook(bool enabled) { return std::make_shared<TensorBoardHook>(enabled); }
std::shared_ptr<HookBase> make_final_outputs_hook(bool plots, std::string run_name) {
  return std::make_shared<FinalOutputsHook>(plots, std::move(run_name));
}

}  // namespace omnidist::engine
