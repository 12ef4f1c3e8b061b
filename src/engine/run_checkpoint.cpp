#include "omnidist/engine/run_checkpoint.hpp"

#include <spdlog/spdlog.h>

#include <signal.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset_config.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint_slim.hpp"

namespace omnidist::engine {
namespace fs = std::filesystem;

namespace {
std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream os;
  os << f.rdbuf();
  return os.str();
}
}  // namespace

void add_run_info(model::Checkpoint& c, const std::string& ds, const std::vector<std::string>& names, bool training) {
  c.strings[model::kKindKey] = training ? "training" : "inference";
  if (!names.empty()) c.strings[model::kNamesKey] = model::join_names(names);
  // The calibration travels with the weights: a deployed model needs the
  // principal point it was trained with even where the dataset is absent.
  if (ds.empty()) return;
  try {
    const std::string yaml = fs::is_directory(ds) ? (fs::path(ds) / "dataset.yaml").string() : ds;
    const auto dc = data::read_dataset_config(yaml);
    if (!dc.calibration.empty() && fs::exists(dc.calibration_path())) {
      c.strings[model::kCalibrationKey] = read_text(dc.calibration_path());
      c.strings[model::kCalibrationFileKey] = fs::absolute(dc.calibration_path()).lexically_normal().string();
    }
  } catch (const std::exception& e) {  // the weights are still worth saving
    spdlog::warn("checkpoint: dataset calibration not stored: {}", e.what());
  }
}

void save_inference_checkpoint(Trainer& t, const std::string& path, bool fp16) {
  model::Checkpoint c;
  c.model = model::state_dict(*t.eval_model());  // the EMA when on: what was validated
  c.epoch = t.state().epoch + 1;
  c.config_yaml = t.config().dump();
  c.scalars["best_fitness"] = t.record().best.fitness();
  c.scalars["best_epoch"] = t.record().best.epoch();
  add_run_info(c, t.inputs().dataset, t.class_names(), /*training=*/false);
  model::save_checkpoint(path, model::inference_checkpoint(c, fp16));
}

int remove_dead_temp_copies(const std::string& path) {
  const fs::path p(path);
  const std::string prefix = p.filename().string() + ".tmp.";
  std::error_code ec;
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  int removed = 0;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string pid = n.substr(prefix.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos || pid.size() > 9) continue;
    // kill(pid, 0): ESRCH is a process that no longer exists; EPERM is alive (another user's).
    if (::kill(static_cast<pid_t>(std::stol(pid)), 0) == 0 || errno != ESRCH) continue;
    spdlog::info("removing {} (left by an interrupted rewrite of {})", e.path().string(), p.filename().string());
    if (fs::remove(e.path(), ec)) ++removed;
  }
  return removed;
}

}  // namespace omnidist::engine
