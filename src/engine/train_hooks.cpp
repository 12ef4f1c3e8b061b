#include "omnidist/engine/train_hooks.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/engine/distributed.hpp"
#include "omnidist/engine/optimizer.hpp"
#include "omnidist/engine/results_plot.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/eval/console_table.hpp"

namespace fs = std::filesystem;

namespace omnidist::engine {

namespace {

class ScheduleHook : public HookBase {
 public:
  void before_epoch(Trainer& t) override { apply(t); }
  void before_step(Trainer& t) override { apply(t); }

 private:
  static void apply(Trainer& t) {
    auto s = t.schedule->at(t.epoch, t.global_iter);
    set_lr_momentum(*t.optimizer, s.lr, s.momentum);
    t.accumulate = s.accumulate;
  }
};

class ValidationHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    const int every = std::max(1, t.cfg.get<int>("train.val_interval"));
    const bool last = t.epoch + 1 == t.epochs;
    t.row.clear();
    t.row.emplace_back("epoch", t.epoch);
    auto mean = t.epoch_steps ? t.epoch_loss_sum / double(t.epoch_steps) : t.epoch_loss_sum.clone();
    if (t.pg) {
      t.pg->allreduce_sum(mean);
      mean /= double(t.dist.world_size);
    }
    double total = 0;
    for (int k = 0; k < 5; ++k) {
      total += mean[k].item<double>();
      t.row.emplace_back("train/" + loss::LossResult::names()[k], mean[k].item<double>());
    }
    t.row.emplace_back("train/total", total);
    for (int j = 0; j < 3; ++j) t.row.emplace_back("lr" + std::to_string(j), get_lr(*t.optimizer, j));
    if (t.pg && t.cfg.get<bool>("distributed.sync_bn")) average_bn_stats(*t.pg, *t.model);
    if (((t.epoch + 1) % every == 0 || last) && t.is_main()) {
      t.last_val = t.run_validation();
      t.last_val.values.emplace_back("fitness", t.last_val.fitness);
      // Only a validated epoch has val/metrics cells (no stale copies).
      for (auto& kv : t.last_val.values) t.row.push_back(kv);
    }
    t.row.emplace_back("time_s", t.epoch_seconds);
    static const char* kPhase[] = {"time/data", "time/forward", "time/loss", "time/backward", "time/step"};
    for (size_t k = 0; k < t.phase_seconds.size() && k < 5; ++k) t.row.emplace_back(kPhase[k], t.phase_seconds[k]);
    // All ranks together (each rank sees its shard of the global batch).
    t.row.emplace_back("images_per_s",
                       t.epoch_seconds > 0 ? double(t.epoch_images) * t.dist.world_size / t.epoch_seconds : 0.0);
    const bool better = t.last_val.fitness > t.best_fitness;
    if (better) {
      t.best_fitness = t.last_val.fitness;
      t.best_epoch = t.epoch;
      t.epochs_without_improvement = 0;
    } else {
      ++t.epochs_without_improvement;
    }
    improved_ = better;
    // Fixed columns (eval/console_table.hpp); "–" where this epoch computed nothing.
    spdlog::info("\n{}\n{}", eval::epoch_header(),
                 eval::epoch_row(t.row, std::to_string(t.epoch + 1) + "/" + std::to_string(t.epochs)));
  }
  bool improved_ = false;
};

// results.csv: one row per epoch. Its columns are the union of the rows'
// keys in first-seen order, so an epoch without validation (val_interval > 1)
// leaves the val/metrics cells empty; when a row brings a new column the file
// is rewritten with the wider header (atomically, like every append).
class CsvHook : public HookBase {
 public:
  // On resume, rows of epochs the checkpoint does not hold (written before a
  // kill that came ahead of the checkpoint) are dropped, so no epoch repeats.
  void before_train(Trainer& t) override {
    const std::string path = t.run_dir + "/results.csv";
    if (!t.is_main() || !fs::exists(path)) return;
    std::istringstream in(read_file(path));
    std::string line, out, header;
    size_t dropped = 0;
    long epoch_col = -1;
    for (bool first = true; std::getline(in, line); first = false) {
      auto cells = split(line);
      if (first) {
        auto it = std::find(cells.begin(), cells.end(), std::string("epoch"));
        epoch_col = it == cells.end() ? -1 : long(it - cells.begin());
        out += line + "\n";
        continue;
      }
      const bool keep = epoch_col >= 0 && size_t(epoch_col) < cells.size() &&
                        std::atol(cells[size_t(epoch_col)].c_str()) < t.start_epoch;
      if (keep)
        out += line + "\n";
      else
        ++dropped;
    }
    if (dropped) {
      spdlog::info("results.csv: dropped {} row(s) of epochs after the checkpoint (epoch {})", dropped, t.start_epoch);
      write_file_atomic(path, out);
    }
  }
  void after_epoch(Trainer& t) override {
    if (!t.is_main()) return;
    const std::string path = t.run_dir + "/results.csv";
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;  // old rows, cells by the old header
    if (fs::exists(path)) {
      std::istringstream in(read_file(path));
      std::string line;
      for (bool first = true; std::getline(in, line); first = false) {
        auto cells = split(line);
        (first ? header : rows.emplace_back()) = std::move(cells);
      }
    }
    const std::vector<std::string> old_header = header;
    size_t pos = 0;  // insert new keys after the row's previous key
    for (auto& kv : t.row) {
      auto it = std::find(header.begin(), header.end(), kv.first);
      if (it == header.end()) it = header.insert(header.begin() + long(pos), kv.first);
      pos = size_t(it - header.begin()) + 1;
    }
    std::ostringstream os;
    auto write_row = [&](const std::map<std::string, std::string>& cell) {
      for (size_t k = 0; k < header.size(); ++k) {
        auto c = cell.find(header[k]);
        os << (k ? "," : "") << (c == cell.end() ? "" : c->second);
      }
      os << "\n";
    };
    for (size_t k = 0; k < header.size(); ++k) os << (k ? "," : "") << header[k];
    os << "\n";
    for (auto& r : rows) {
      std::map<std::string, std::string> cell;
      for (size_t k = 0; k < r.size() && k < old_header.size(); ++k) cell[old_header[k]] = r[k];
      write_row(cell);
    }
    std::map<std::string, std::string> cell;
    for (auto& kv : t.row) {
      std::ostringstream v;
      if (kv.first == "epoch")
        v << static_cast<long>(kv.second);
      else
        v << kv.second;
      cell[kv.first] = v.str();
    }
    write_row(cell);
    write_file_atomic(path, os.str());
  }

 private:
  static std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out(1);
    for (char c : line) c == ',' ? (void)out.emplace_back() : out.back().push_back(c);
    return out;
  }
};

class CheckpointHook : public HookBase {
 public:
  explicit CheckpointHook(std::shared_ptr<ValidationHook> v) : val_(std::move(v)) {}
  void after_epoch(Trainer& t) override {
    t.start_epoch = t.epoch + 1;  // what a resume continues with
    if (!t.is_main()) return;
    // best before last: last.ckpt is the commit point. A kill before its
    // rename re-runs this epoch on resume, which improves again (bit-exact)
    // and rewrites best.ckpt; once last is committed, best already is.
    // best.ckpt is inference-only (EMA weights, config, names, calibration);
    // last.ckpt keeps the full training state.
    if (val_->improved_) save_inference_checkpoint(t, t.run_dir + "/best.ckpt");
    t.save_checkpoint(t.run_dir + "/last.ckpt");
    const int period = t.cfg.get<int>("train.save_period");
    if (period > 0 && (t.epoch + 1) % period == 0)
      write_atomic_via(t.run_dir + "/epoch_" + std::to_string(t.epoch + 1) + ".ckpt", [&](const std::string& tmp) {
        fs::copy_file(t.run_dir + "/last.ckpt", tmp, fs::copy_options::overwrite_existing);
      });
  }

 private:
  std::shared_ptr<ValidationHook> val_;
};

class PlotHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    if (!t.is_main() || !t.cfg.get<bool>("train.plots")) return;
    plot_results(t.run_dir + "/results.csv", t.run_dir + "/results.png");
  }
};

class EarlyStopHook : public HookBase {
 public:
  void after_epoch(Trainer& t) override {
    const int patience = t.cfg.get<int>("train.patience");
    if (patience > 0 && t.epochs_without_improvement >= patience) {
      spdlog::info("early stop: no better fitness for {} epochs (best epoch {})", patience, t.best_epoch + 1);
      t.stop = t.early_stopped = true;
    }
    if (t.pg) {  // rank 0 decides (it alone validates); everyone follows
      auto flag = torch::tensor({t.is_main() && t.stop ? 1.0f : 0.0f});
      t.pg->allreduce_sum(flag);
      t.stop = t.early_stopped = flag.item<float>() > 0;
    }
  }
};

}  // namespace

void add_default_hooks(Trainer& t, std::vector<std::shared_ptr<HookBase>>& hooks) {
  auto val = std::make_shared<ValidationHook>();
  std::vector<std::shared_ptr<HookBase>> std_hooks{std::make_shared<ScheduleHook>(), val, std::make_shared<CsvHook>(),
                                                   std::make_shared<CheckpointHook>(val), std::make_shared<PlotHook>(),
                                                   std::make_shared<EarlyStopHook>()};
  // Standard hooks first, so that user hooks see this epoch's row and checkpoint.
  hooks.insert(hooks.begin(), std_hooks.begin(), std_hooks.end());
}

}  // namespace omnidist::engine
