// The standard hooks, one job each, each built with its settings; build_hooks
// at the end puts them, the user's and the output hooks in order and says
// why each comes where it does. The metrics hooks put into Trainer::metrics
// in that order, which is the order of results.csv's columns.
#include "omnidist/engine/train_hooks.hpp"
#include "omnidist/engine/distance_calibration.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/distributed.hpp"
#include "omnidist/engine/optimizer.hpp"
#include "omnidist/engine/results_plot.hpp"
#include "omnidist/engine/run_outputs.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/eval/console_table.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

namespace {

// Sets lr, momentum and gradient accumulation from the schedule at each epoch
// and step. Reads epoch, global_iter; calls set_lr_momentum, set_accumulate.
class ScheduleHook : public HookBase {
 public:
  void before_epoch(Trainer& t) override { apply(t); }
  void before_step(Trainer& t) override { apply(t); }

 private:
  static void apply(Trainer& t) {
    auto s = t.modules().schedule->at(t.state().epoch, t.state().global_iter);
    t.set_lr_momentum(s.lr, s.momentum);
    t.set_accumulate(s.accumulate);
  }
};

// Puts the epoch's training record: epoch, the mean of each loss term over
// the epoch's steps (averaged over ranks), train/total, and each group's lr.
// Reads epoch_loss, epoch_steps, the optimizer; records metrics.
class TrainLossHook : public HookBase {
 public:
  explicit TrainLossHook(std::string precision) : precision_(std::move(precision)) {}
  void after_epoch(Trainer& t) override {
    t.record_metric("epoch", t.state().epoch + 1);  // from 1, as the terminal, status.json and "best epoch"
    loss::LossItems mean{t.state().epoch_steps ? t.state().epoch_loss.values / double(t.state().epoch_steps) : t.state().epoch_loss.values.clone()};
    if (t.run().pg) {  // the mean of the ranks' means, over the ranks that trained a step
      auto both = torch::cat({mean.values.to(torch::kFloat), torch::ones({1}) * (t.state().epoch_steps > 0 ? 1.0f : 0.0f)});
      if (t.state().epoch_steps == 0) both.zero_();
      t.run().pg->allreduce_sum(both);
      const int64_t k = loss::LossItems::kCount;
      mean.values = both.slice(0, 0, k) / std::max(1.0f, both[k].item<float>());
    }
    t.record_metrics(mean.named("train/"));
    t.record_text("precision", precision_);  // resolved: what ran
    for (int j = 0; j < kParamGroups; ++j) t.record_metric("lr" + std::to_string(j), get_lr(*t.modules().optimizer, j));
  }

 private:
  std::string precision_;
};

// Under DDP with distributed.sync_bn: averages the BatchNorm running
// statistics over ranks before rank 0 validates and saves: average_batchnorm.
class BatchNormSyncHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    t.average_batchnorm();
  }
};

// Refuses an epoch that learned nothing or diverged, before anything is
// validated or saved: no rank trained a step (every sample was skipped), or
// a weight of the model or its EMA is not finite. Reads epoch_steps, the
// model's and the EMA's tensors.
class TrainingHealthHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    const double bad = double(non_finite_tensors(*t.modules().model) + (t.modules().ema ? non_finite_tensors(*t.modules().ema->module()) : 0));
    auto counts = torch::tensor({float(t.state().epoch_steps), float(bad)});
    if (t.run().pg) t.run().pg->allreduce_sum(counts);
    const std::string epoch = "epoch " + std::to_string(t.state().epoch + 1);
    if (counts[0].item<float>() == 0)
      throw Error(epoch + " trained no step: every training sample was skipped (undecodable images or rejected "
                          "labels: see the warnings above); nothing was saved");
    if (counts[1].item<float>() > 0)
      throw Error(epoch + ": " + std::to_string(int(counts[1].item<float>())) +
                  " tensor(s) of the model or its EMA are not finite: the run diverged (lower hyp.lr0, or set "
                  "train.grad_clip); nothing was saved, last.ckpt holds the last good epoch");
  }

 private:
  static int non_finite_tensors(const torch::nn::Module& m) {
    int n = 0;
    for (const auto& p : m.parameters()) n += !torch::isfinite(p.detach()).all().item<bool>();
    for (const auto& b : m.buffers())
      if (b.is_floating_point()) n += !torch::isfinite(b).all().item<bool>();
    return n;
  }
};

// Under DDP: every rank's parameters must be bit-identical after an epoch
// (the same averaged gradients, the same optimizer). An exact integer
// checksum of their bits is compared with rank 0's; a difference is an error
// naming the ranks, not a silent drift. Reads the model's parameters.
class RankAgreementHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    if (!t.run().pg) return;
    int64_t sum = 0;
    for (const auto& p : t.modules().model->parameters()) {
      const auto bits = p.detach().contiguous().cpu();
      sum += bits.view({-1}).view(torch::kInt32).to(torch::kLong).sum().item<int64_t>();
    }
    auto mine = torch::tensor({sum}, torch::kLong), root = mine.clone();
    t.run().pg->broadcast({root}, 0);
    auto differ = torch::tensor({root.item<int64_t>() == sum ? 0.0f : 1.0f});
    t.run().pg->allreduce_sum(differ);
    if (differ.item<float>() > 0)
      throw Error("data-parallel ranks hold different weights after epoch " + std::to_string(t.state().epoch + 1) + " (" +
                  std::to_string(int(differ.item<float>())) + " of " + std::to_string(t.run().dist.world_size) +
                  " ranks differ from rank 0)");
    checked_ = t.state().epoch + 1;
  }
  void after_train(Trainer& t) override {
    if (t.run().pg && checked_ > 0)
      spdlog::info("weights identical on all {} ranks (checked after each of {} epoch(s))", t.run().dist.world_size, checked_);
  }

 private:
  int checked_ = 0;
};

// Runs the validator on validated epochs (every train.val_interval, and the
// last) on rank 0: record_validation (last_val, its values and fitness in the
// metrics; absent on other epochs, so results.csv leaves their cells empty).
class ValidationHook : public HookBase {
 public:
  explicit ValidationHook(int val_interval) : every_(std::max(1, val_interval)) {}
  void after_epoch(Trainer& t) override {
    const bool last = t.state().epoch + 1 == t.state().epochs;
    if (!((t.state().epoch + 1) % every_ == 0 || last) || !t.is_main()) return;
    t.record_validation(t.run_validation());
  }

 private:
  int every_;
};

// Puts the epoch's time, the time of each step phase and the throughput of
// all ranks together. Reads epoch_seconds, phase_seconds, epoch_images; records metrics.
class ThroughputHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    t.record_metric("time_s", t.state().epoch_seconds);
    for (size_t k = 0; k < t.state().phase_seconds.size() && k < size_t(kPhaseCount); ++k)
      t.record_metric(kPhaseNames[k], t.state().phase_seconds[k]);
    // Each rank sees its shard of the global batch.
    t.record_metric("images_per_s",
                  t.state().epoch_seconds > 0 ? double(t.state().epoch_images) * t.run().dist.world_size / t.state().epoch_seconds : 0.0);
  }
};

// Updates the best-fitness tracker with this epoch's fitness (the latest
// validation's, its total loss breaking a tie): update_best_fitness.
class BestFitnessHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override { t.update_best_fitness(); }
};

// Logs the epoch's fixed-column row (eval/console_table.hpp; "–" where this
// epoch computed nothing). Reads metrics.
class EpochTableHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    spdlog::info("\n{}\n{}", eval::epoch_header(),
                 eval::epoch_row(t.record().metrics.values(), std::to_string(t.state().epoch + 1) + "/" + std::to_string(t.state().epochs)));
  }
};

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out(1);
  for (char c : line) c == ',' ? (void)out.emplace_back() : out.back().push_back(c);
  return out;
}

// Appends metrics as a row of results.csv (rank 0). Its columns are the union
// of the rows' keys in first-seen order, so an epoch without validation
// (val_interval > 1) leaves the val/metrics cells empty; when a row brings a
// new column the file is rewritten with the wider header (atomically, like
// every append). On resume it first drops the rows of epochs the checkpoint
// does not hold (written before a kill that came ahead of the checkpoint), so
// no epoch repeats. Reads metrics, start_epoch; writes results.csv.
class CsvHook : public HookBase {
 public:
  void before_train(Trainer& t) override {
    const std::string path = t.run().dir + "/results.csv";
    if (!t.is_main() || !fs::exists(path)) return;
    std::istringstream in(read_file(path));
    std::string line, out;
    size_t dropped = 0;
    long epoch_col = -1;
    for (bool first = true; std::getline(in, line); first = false) {
      auto cells = split_csv_line(line);
      if (first) {
        auto it = std::find(cells.begin(), cells.end(), std::string("epoch"));
        epoch_col = it == cells.end() ? -1 : long(it - cells.begin());
        out += line + "\n";
        continue;
      }
      const bool keep = epoch_col >= 0 && size_t(epoch_col) < cells.size() &&
                        std::atol(cells[size_t(epoch_col)].c_str()) <= t.state().start_epoch;  // epochs count from 1
      if (keep)
        out += line + "\n";
      else
        ++dropped;
    }
    if (dropped) {
      spdlog::info("results.csv: dropped {} row(s) of epochs after the checkpoint ({} epoch(s) done)", dropped,
                   t.state().start_epoch);
      write_file_atomic(path, out);
    }
  }
  void after_epoch(Trainer& t) override {
    if (!t.is_main()) return;
    const std::string path = t.run().dir + "/results.csv";
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;  // old rows, cells by the old header
    if (fs::exists(path)) {
      std::istringstream in(read_file(path));
      std::string line;
      for (bool first = true; std::getline(in, line); first = false)
        (first ? header : rows.emplace_back()) = split_csv_line(line);
    }
    const std::vector<std::string> old_header = header;
    size_t pos = 0;  // insert new keys after the row's previous key
    std::vector<std::string> keys;
    for (const auto& kv : t.record().metrics.values()) keys.push_back(kv.first);
    for (const auto& kv : t.record().metrics.texts()) keys.push_back(kv.first);
    for (const auto& key : keys) {
      auto it = std::find(header.begin(), header.end(), key);
      if (it == header.end()) it = header.insert(header.begin() + long(pos), key);
      pos = size_t(it - header.begin()) + 1;
    }
    std::ostringstream os;
    for (size_t k = 0; k < header.size(); ++k) os << (k ? "," : "") << header[k];
    os << "\n";
    for (auto& r : rows) {
      std::map<std::string, std::string> cell;
      for (size_t k = 0; k < r.size() && k < old_header.size(); ++k) cell[old_header[k]] = r[k];
      write_row(os, header, cell);
    }
    write_row(os, header, cells_of(t.record().metrics));
    write_file_atomic(path, os.str());
  }

 private:
  static std::map<std::string, std::string> cells_of(const EpochMetrics& m) {
    std::map<std::string, std::string> cell;
    for (auto& kv : m.values()) {
      std::ostringstream v;
      if (kv.first == "epoch")
        v << static_cast<long>(kv.second);
      else
        v << kv.second;
      cell[kv.first] = v.str();
    }
    for (const auto& [k, text] : m.texts()) cell[k] = text;
    return cell;
  }
  static void write_row(std::ostringstream& os, const std::vector<std::string>& header,
                        const std::map<std::string, std::string>& cell) {
    for (size_t k = 0; k < header.size(); ++k) {
      auto c = cell.find(header[k]);
      os << (k ? "," : "") << (c == cell.end() ? "" : c->second);
    }
    os << "\n";
  }
};

// Saves best.ckpt (inference-only) when the fitness improved, then last.ckpt
// (the full training state), and epoch_N.ckpt every train.save_period epochs;
// rank 0 only. Reads best.improved() and state.start_epoch (what a resume
// continues with, the trainer's); writes the checkpoint files.
class CheckpointHook : public HookBase {
 public:
  CheckpointHook(int save_period, bool best_fp16) : period_(save_period), best_fp16_(best_fp16) {}
  void after_epoch(Trainer& t) override {
    if (!t.is_main()) return;
    // best before last: last.ckpt is the commit point. A kill before its
    // rename re-runs this epoch on resume, which improves again (bit-exact)
    // and rewrites best.ckpt; once last is committed, best already is.
    if (t.record().best.improved()) save_inference_checkpoint(t, t.run().dir + "/best.ckpt", best_fp16_);
    t.save_checkpoint(t.run().dir + "/last.ckpt");
    if (period_ > 0 && (t.state().epoch + 1) % period_ == 0)
      write_atomic_via(t.run().dir + "/epoch_" + std::to_string(t.state().epoch + 1) + ".ckpt", [&](const std::string& tmp) {
        fs::copy_file(t.run().dir + "/last.ckpt", tmp, fs::copy_options::overwrite_existing);
      });
  }

 private:
  int period_;
  bool best_fp16_;
};

// Redraws results.png from results.csv (rank 0). Reads results.csv.
class PlotHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    if (t.is_main()) plot_results(t.run().dir + "/results.csv", t.run().dir + "/results.png");
  }
};

// Stops the run after train.patience epochs without a better fitness; under
// DDP rank 0 decides (it alone validates) and every rank follows. Reads
// best; calls request_stop.
class EarlyStopHook : public HookBase {
 public:
  explicit EarlyStopHook(int patience) : patience_(patience) {}
  void after_epoch(Trainer& t) override {
    bool stop = patience_ > 0 && t.record().best.epochs_without_improvement() >= patience_;
    std::string reason = stop ? fmt::format("early stop: no better fitness for {} epochs (best epoch {})", patience_,
                                            t.record().best.epoch() + 1)
                              : std::string();
    if (t.run().pg) {  // rank 0's decision, on every rank
      auto flag = torch::tensor({t.is_main() && stop ? 1.0f : 0.0f});
      t.run().pg->allreduce_sum(flag);
      stop = flag.item<float>() > 0;
      if (!t.is_main()) reason = "early stop: rank 0 found no better fitness";
    }
    if (stop) t.request_stop(reason);
  }

 private:
  int patience_;
};

}  // namespace

std::vector<std::shared_ptr<HookBase>> build_hooks(const TrainSettings& s,
                                                   const std::vector<std::shared_ptr<HookBase>>& user) {
  std::vector<std::shared_ptr<HookBase>> h;
  auto add = [&h](std::shared_ptr<HookBase> hook) { h.push_back(std::move(hook)); };
  add(std::make_shared<ScheduleHook>());            // first: every step, and every later hook, sees this epoch's lr
  add(std::make_shared<TrainLossHook>(s.precision));  // the row starts with the epoch and its train/ means
  if (s.sync_bn) add(std::make_shared<BatchNormSyncHook>());  // before anything validates or saves the BN statistics
  add(std::make_shared<TrainingHealthHook>());      // refuse a dead or diverged epoch before it is validated or saved
  add(std::make_shared<RankAgreementHook>());       // likewise for ranks that drifted apart
  add(std::make_shared<ValidationHook>(s.val_interval));  // val/ and metrics/ columns, and the fitness
  add(std::make_shared<ThroughputHook>());          // time/ columns after the validation's
  add(std::make_shared<BestFitnessHook>());         // needs this epoch's fitness
  add(std::make_shared<EpochTableHook>());          // the terminal row: every column is in by now
  add(std::make_shared<CsvHook>());                 // results.csv: the same row
  add(std::make_shared<CheckpointHook>(s.save_period, s.best_fp16));  // after best; last.ckpt commits the epoch
  if (s.plots) add(std::make_shared<PlotHook>());   // results.png from the row just written
  add(std::make_shared<EarlyStopHook>(s.patience)); // last of the epoch's decisions
  // The user's hooks see all of the above for this epoch; what they put into
  // the metrics still reaches TensorBoard.
  h.insert(h.end(), user.begin(), user.end());
  add(make_train_batch_hook(s.plots));              // outputs for the user to look at, last
  add(make_tensorboard_hook(s.tensorboard));
  add(make_calibration_hook());                     // distance intervals of best.ckpt, before the summary names it
  add(make_final_outputs_hook(s.plots, s.run_name));
  return h;
}

}  // namespace omnidist::engine
