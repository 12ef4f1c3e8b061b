// Kills, signals, full disks and a second run on one folder. These
// drive the real binary (build/omnidist) and stop it at exact moments through
// the test-only fault points of core/fault.hpp ($OMNIDIST_FAULT).
#include "catch_torch.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/engine/resume.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/weights_import.hpp"
#include "engine_test_util.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using omnidist::Config;
using omnidist::engine::Trainer;

namespace {

const std::string& dataset() {
  static const std::string path = omnidist::test::make_synth_dataset("robust_train_ds", "loaf", 16, 64, 5);
  return path;
}

std::vector<std::string> overrides(const std::string& name, const fs::path& project, const std::string& ds,
                                   std::vector<std::string> extra = {}) {
  std::vector<std::string> ov{"name=" + name, "project=" + project.string(), "data.dataset=" + ds,
                              "data.imgsz=64", "data.workers=0",
                              "model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml",
                              "train.batch=2", "train.nbs=2", "train.epochs=3", "train.max_iters=3",
                              "train.plots=false", "hyp.warmup_epochs=0", "hyp.warmup_min_iters=0", "threads=1",
                              // the same folder again, not name2 (these tests restart and lock *that* folder)
                              "train.exist_ok=true"};
  for (auto& e : extra) ov.push_back(e);
  return ov;
}

struct Run {
  int exit_code = -1;  ///< -1: killed by a signal, or exited with 128 + signal (an interrupt after its save)
  int signal = 0;
  std::string log;
};

std::string quote(const std::string& s) { return "'" + s + "'"; }

std::string command_line(const std::vector<std::string>& ov, bool resume) {
  std::string cmd = quote((fs::path(OMNIDIST_BINARY_DIR) / "omnidist").string()) + " train";
  for (auto& o : ov) cmd += " " + quote(o);
  if (resume) cmd += " --resume";
  return cmd;
}

// Runs `omnidist train` through the shell with `fault` in $OMNIDIST_FAULT.
Run train_bin(const std::vector<std::string>& ov, const std::string& fault = "", bool resume = false) {
  static int n = 0;
  const std::string log = (fs::temp_directory_path() / ("omnidist_robust_" + std::to_string(::getpid()) + "_" +
                                                         std::to_string(n++) + ".log"))
                              .string();
  const std::string env = fault.empty() ? "env -u OMNIDIST_FAULT " : "env OMNIDIST_FAULT=" + quote(fault) + " ";
  // `exec` keeps the shell out, so a SIGKILL shows as the shell's 128 + 9.
  const int status = std::system(("sh -c " + quote("exec " + env + command_line(ov, resume)) + " > " + quote(log) +
                                  " 2>&1")
                                     .c_str());
  Run r;
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code > 128) {
    r.signal = code - 128;
  } else {
    r.exit_code = code;
  }
  r.log = fs::exists(log) ? omnidist::read_file(log) : "";
  return r;
}

std::vector<long> csv_epochs(const fs::path& csv) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  std::vector<long> out;
  while (std::getline(f, line)) out.push_back(std::stol(line.substr(0, line.find(','))));
  return out;
}

std::vector<std::string> temp_files(const fs::path& dir) {
  std::vector<std::string> out;
  for (auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos) out.push_back(e.path().filename().string());
  return out;
}

size_t differing_tensors(const omnidist::model::StateDict& a, const omnidist::model::StateDict& b) {
  size_t n = a.size() == b.size() ? 0 : 1;
  for (auto& [k, v] : a)
    if (!b.count(k) || !torch::equal(v, b.at(k))) ++n;
  return n;
}

}  // namespace

TEST_CASE("kill -9 right after last.ckpt is renamed still leaves best.ckpt", "[engine][robust][kill]") {
  auto proj = omnidist::test::temp_dir("robust_kill_last");
  auto ov = overrides("r", proj, dataset());
  auto r = train_bin(ov, "after_rename:last.ckpt:1");
  INFO(r.log);
  REQUIRE(r.signal == SIGKILL);
  // The first epoch is the best so far: best.ckpt is committed before last.
  CHECK(fs::exists(proj / "r" / "best.ckpt"));
  auto res = train_bin(ov, "", /*resume=*/true);
  INFO(res.log);
  REQUIRE(res.exit_code == 0);
  CHECK(fs::exists(proj / "r" / "best.ckpt"));
  CHECK(omnidist::model::load_checkpoint((proj / "r" / "last.ckpt").string()).epoch == 3);
  CHECK(csv_epochs(proj / "r" / "results.csv") == std::vector<long>{1, 2, 3});
}

TEST_CASE("kill -9 or a full disk while best.ckpt is written: resume writes it, no temp file stays",
          "[engine][robust][kill]") {
  auto proj = omnidist::test::temp_dir("robust_kill_best");
  SECTION("kill -9 before best.ckpt's rename") {
    auto ov = overrides("k", proj, dataset());
    auto r = train_bin(ov, "before_rename:best.ckpt:1");
    INFO(r.log);
    REQUIRE(r.signal == SIGKILL);
    CHECK_FALSE(fs::exists(proj / "k" / "best.ckpt"));
    CHECK(temp_files(proj / "k").size() == 1);  // the torn write
    auto res = train_bin(ov, "", true);
    INFO(res.log);
    // No last.ckpt was committed: the run starts over (a fresh run, not --resume).
    CHECK(res.exit_code != 0);
    CHECK(res.log.find("--resume: no last.ckpt to resume from") != std::string::npos);
    CHECK(res.log.find("start the run again") != std::string::npos);  // what to do, not only what is missing
    auto again = train_bin(ov);
    INFO(again.log);
    REQUIRE(again.exit_code == 0);
    CHECK(fs::exists(proj / "k" / "best.ckpt"));
    CHECK(temp_files(proj / "k").empty());
    CHECK(csv_epochs(proj / "k" / "results.csv") == std::vector<long>{1, 2, 3});
  }
  SECTION("a full disk while best.ckpt is written") {
    auto ov = overrides("f", proj, dataset(), {"train.epochs=2"});
    // The disk fills on the first best.ckpt write (epoch 1, before last.ckpt).
    auto r = train_bin(ov, "disk_full:best.ckpt:1");
    INFO(r.log);
    CHECK(r.exit_code != 0);
    CHECK(r.log.find("No space left on device") != std::string::npos);
    CHECK(temp_files(proj / "f").empty());  // the failed write removed its temporary file
    CHECK_FALSE(fs::exists(proj / "f" / "last.ckpt"));  // best comes first: nothing half-committed
    auto again = train_bin(ov);
    INFO(again.log);
    REQUIRE(again.exit_code == 0);
    CHECK(fs::exists(proj / "f" / "best.ckpt"));
  }
}

TEST_CASE("kill -9 between the results.csv row and the checkpoint: no repeated epoch, no stale temp file",
          "[engine][robust][kill]") {
  auto proj = omnidist::test::temp_dir("robust_kill_csv");
  for (const char* fault : {"after_rename:results.csv:2", "before_rename:last.ckpt:2"}) {
    const std::string name = std::string(fault).substr(0, 5);
    auto ov = overrides(name, proj, dataset());
    auto r = train_bin(ov, fault);
    INFO(fault << "\n" << r.log);
    REQUIRE(r.signal == SIGKILL);
    CHECK(csv_epochs(proj / name / "results.csv") == std::vector<long>{1, 2});  // epoch 2's row, not its checkpoint
    auto res = train_bin(ov, "", true);
    INFO(res.log);
    REQUIRE(res.exit_code == 0);
    CHECK(csv_epochs(proj / name / "results.csv") == std::vector<long>{1, 2, 3});
    CHECK(temp_files(proj / name).empty());
  }
}

TEST_CASE("a second training on a folder in use is refused, naming the other process", "[engine][robust][lock]") {
  auto proj = omnidist::test::temp_dir("robust_lock");
  auto ov = overrides("l", proj, dataset(), {"train.epochs=200"});
  const fs::path pidfile = proj / "first.pid";
  REQUIRE(std::system((command_line(ov, false) + " > /dev/null 2>&1 & echo $! > " + quote(pidfile.string())).c_str()) ==
          0);
  const pid_t first = pid_t(std::stol(omnidist::read_file(pidfile.string())));
  const fs::path lock = proj / "l" / "train.lock";
  for (int k = 0; k < 600 && !(fs::exists(lock) && fs::file_size(lock) > 0); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  REQUIRE(fs::exists(lock));
  auto second = train_bin(ov);
  INFO(second.log);
  CHECK(second.exit_code != 0);
  CHECK(second.log.find("in use by another training (pid " + std::to_string(first)) != std::string::npos);
  auto resumed = train_bin(ov, "", true);
  INFO(resumed.log);
  CHECK(resumed.exit_code != 0);
  CHECK(resumed.log.find("in use by another training") != std::string::npos);
  ::kill(first, SIGKILL);
  for (int k = 0; k < 100 && ::kill(first, 0) == 0; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  // kill -9 released the lock: the next run gets past it (and stops at the
  // config check: hyp.lr0 differs from the saved run, or no checkpoint yet).
  auto ov2 = ov;
  ov2.push_back("hyp.lr0=0.02");
  auto after = train_bin(ov2, "", true);
  CHECK(after.exit_code != 0);
  CHECK(after.log.find("in use by another training") == std::string::npos);
}

TEST_CASE("SIGINT finishes the step, saves last.ckpt, exits non-zero and resumes exactly", "[engine][robust][signal]") {
  auto proj = omnidist::test::temp_dir("robust_sigint");
  auto straight = train_bin(overrides("straight", proj, dataset()));
  INFO(straight.log);
  REQUIRE(straight.exit_code == 0);
  auto ov = overrides("cut", proj, dataset());
  auto r = train_bin(ov, "sigint:step_4");  // epoch 2, its second batch
  INFO(r.log);
  CHECK(r.signal == SIGINT);  // exit status 128 + 2, after the save (not a kill: the log says so)
  CHECK(r.log.find("interrupted by signal 2") != std::string::npos);
  CHECK(r.log.find("last.ckpt saved; continue with: omnidist train --resume") != std::string::npos);
  auto mid = omnidist::model::load_checkpoint((proj / "cut" / "last.ckpt").string());
  CHECK(mid.epoch == 1);
  CHECK(mid.scalars.at("epoch_batch") == 2);
  // train.log has the stop too; status.json says interrupted after 1 epoch; epochs count from 1.
  const std::string log = omnidist::read_file((proj / "cut" / "train.log").string());
  CHECK(log.find("interrupted by signal 2 at epoch 2/3 batch 2") != std::string::npos);
  const auto status = omnidist::read_json_file((proj / "cut" / "status.json").string());
  CHECK(status.at("status") == "interrupted");
  CHECK(status.at("epoch").get<int>() == 1);
  // A copy whose CPU random state is another one: the weights do not depend on it.
  fs::copy(proj / "cut", proj / "rng", fs::copy_options::recursive);
  fs::remove(proj / "rng" / "train.lock");
  {
    auto c = omnidist::model::load_checkpoint((proj / "rng" / "last.ckpt").string());
    REQUIRE(c.tensors.count("rng_cpu"));
    auto gen = at::detail::createCPUGenerator(12345);
    c.tensors["rng_cpu"] = gen.get_state();
    CHECK_FALSE(torch::equal(c.tensors["rng_cpu"], mid.tensors.at("rng_cpu")));
    omnidist::model::save_checkpoint((proj / "rng" / "last.ckpt").string(), c);
  }
  auto res = train_bin(ov, "", true);
  INFO(res.log);
  REQUIRE(res.exit_code == 0);
  CHECK(res.log.find("1 epoch(s) done, continuing with epoch 2/3 at batch 3") != std::string::npos);
  CHECK(res.log.find("epoch 2/3 from batch 3") != std::string::npos);
  // The resumed epoch's rate counts only the batches it trains (the skipped ones took no time).
  const std::regex rate(R"(([0-9.]+) it/s)");
  for (auto it = std::sregex_iterator(res.log.begin(), res.log.end(), rate); it != std::sregex_iterator(); ++it) {
    INFO((*it)[0]);
    CHECK(std::stod((*it)[1]) < 1000);  // tiny steps on a 64 px model: tens per second at most here
  }
  auto a = omnidist::model::load_checkpoint((proj / "straight" / "last.ckpt").string());
  auto b = omnidist::model::load_checkpoint((proj / "cut" / "last.ckpt").string());
  CHECK(b.epoch == 3);
  CHECK(differing_tensors(a.model, b.model) == 0);
  CHECK(differing_tensors(a.ema, b.ema) == 0);
  CHECK(a.scalars.at("best_fitness") == b.scalars.at("best_fitness"));
  CHECK(csv_epochs(proj / "cut" / "results.csv") == std::vector<long>{1, 2, 3});
  auto other = train_bin({(proj / "rng").string()}, "", true);
  INFO(other.log);
  REQUIRE(other.exit_code == 0);
  auto c = omnidist::model::load_checkpoint((proj / "rng" / "last.ckpt").string());
  CHECK(differing_tensors(a.model, c.model) == 0);
  CHECK(differing_tensors(a.ema, c.ema) == 0);
}

TEST_CASE("empty train or val split is an error before training", "[engine][robust]") {
  omnidist::setup_threads(0);
  auto src = fs::path(dataset()).parent_path();
  for (const char* split : {"train", "val"}) {
    auto d = omnidist::test::temp_dir(std::string("robust_empty_") + split);
    fs::copy(src, d, fs::copy_options::recursive);
    for (auto& e : fs::directory_iterator(d / "images" / split)) fs::remove(e.path());
    auto proj = omnidist::test::temp_dir(std::string("robust_empty_run_") + split);
    Trainer t(Config::defaults(overrides("e", proj, (d / "dataset.yaml").string())));
    CHECK_THROWS_WITH(t.train(), Catch::Contains("split '" + std::string(split) + "' has no images"));
    CHECK_FALSE(fs::exists(proj / "e" / "best.ckpt"));
  }
}

TEST_CASE("weights missing tensors are an error unless model.weights_partial", "[engine][robust]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("robust_weights");
  omnidist::model::Yolo src(omnidist::model::YoloOptions(std::string(OMNIDIST_SOURCE_DIR) +
                                                         "/configs/models/yolov7-tiny.yaml")
                                .nc(1)
                                .distance(false));
  auto sd = omnidist::model::state_dict(*src);
  sd.erase("model.0.conv.weight");
  sd.erase("model.1.conv.weight");
  const std::string w = (proj / "partial.pt").string();
  omnidist::model::save_state_dict_file(w, sd, omnidist::model::head_layout(*src));
  Trainer bad(Config::defaults(overrides("w", proj, dataset(), {"model.weights=" + w})));
  CHECK_THROWS_WITH(bad.train(), Catch::Contains("'model.weights'") && Catch::Contains("2 model tensors") &&
                                     Catch::Contains("weights_partial"));
  Trainer ok(Config::defaults(
      overrides("w2", proj, dataset(), {"model.weights=" + w, "model.weights_partial=true", "train.epochs=1"})));
  CHECK(ok.train().epochs_done == 1);
}

namespace {
// NaN weights for one step at the given iterations, restored before the next.
struct PoisonOnce : omnidist::engine::HookBase {
  std::set<long> at{1, 4};
  omnidist::model::StateDict saved;
  void before_step(Trainer& t) override {
    torch::NoGradGuard ng;
    if (!saved.empty()) {
      for (auto& p : t.modules().model->named_parameters()) p.value().copy_(saved.at(p.key()));
      saved.clear();
    }
    if (at.count(t.state().global_iter)) {
      for (auto& p : t.modules().model->named_parameters()) saved[p.key()] = p.value().clone();
      t.modules().model->parameters().front().fill_(std::numeric_limits<float>::quiet_NaN());
    }
  }
};
}  // namespace

TEST_CASE("isolated non-finite steps do not add up across epochs", "[engine][robust]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("robust_badsteps");
  // Two single bad steps in different epochs with max_bad_steps=1: only
  // consecutive ones count, so the run finishes.
  Trainer t(Config::defaults(overrides("b", proj, dataset(), {"train.max_bad_steps=1", "train.epochs=2"})));
  t.register_hook(std::make_shared<PoisonOnce>());
  CHECK(t.train().epochs_done == 2);
  CHECK(t.state().bad_steps == 0);
}

namespace {
// A weight of the model becomes infinite after the given step: a diverged run.
struct Diverge : omnidist::engine::HookBase {
  long at = 2;
  void after_step(Trainer& t) override {
    torch::NoGradGuard ng;
    if (t.state().global_iter == at) t.modules().model->parameters().front().fill_(std::numeric_limits<float>::infinity());
  }
};

// A copy of the test dataset whose training images are all text.
fs::path undecodable_train_copy(const std::string& name) {
  auto d = omnidist::test::temp_dir(name);
  fs::copy(fs::path(dataset()).parent_path(), d, fs::copy_options::recursive);
  for (auto& e : fs::directory_iterator(d / "images" / "train")) omnidist::test::write_text(e.path(), "not an image\n");
  return d;
}
}  // namespace

TEST_CASE("a run that learned nothing or diverged is an error and saves nothing as best", "[engine][robust]") {
  omnidist::setup_threads(0);
  {  // every training image undecodable: 0 steps
    const auto d = undecodable_train_copy("robust_nothing_ds");
    auto proj = omnidist::test::temp_dir("robust_nothing");
    Trainer t(Config::defaults(overrides("n", proj, (d / "dataset.yaml").string(), {"train.epochs=2"})));
    CHECK_THROWS_WITH(t.train(), Catch::Contains("epoch 1 trained no step: every training sample was skipped"));
    CHECK_FALSE(fs::exists(proj / "n" / "best.ckpt"));
    CHECK_FALSE(fs::exists(proj / "n" / "last.ckpt"));
    CHECK(omnidist::engine::run_status((proj / "n").string()) == "failed");
  }
  {  // a weight turns infinite in epoch 1
    auto proj = omnidist::test::temp_dir("robust_diverged");
    Trainer t(Config::defaults(overrides("v", proj, dataset(), {"train.epochs=2"})));
    t.register_hook(std::make_shared<Diverge>());
    CHECK_THROWS_WITH(t.train(), Catch::Contains("epoch 1: ") && Catch::Contains("not finite: the run diverged"));
    CHECK_FALSE(fs::exists(proj / "v" / "best.ckpt"));
    CHECK_FALSE(fs::exists(proj / "v" / "last.ckpt"));
  }
  {  // a val split whose images are all undecodable
    auto d = omnidist::test::temp_dir("robust_noval_ds");
    fs::copy(fs::path(dataset()).parent_path(), d, fs::copy_options::recursive);
    for (auto& e : fs::directory_iterator(d / "images" / "val")) omnidist::test::write_text(e.path(), "not an image\n");
    auto proj = omnidist::test::temp_dir("robust_noval");
    Trainer t(Config::defaults(overrides("x", proj, (d / "dataset.yaml").string(), {"train.epochs=1"})));
    CHECK_THROWS_WITH(t.train(), Catch::Contains("validation read no image of the val split"));
    CHECK_FALSE(fs::exists(proj / "x" / "best.ckpt"));
  }
}

TEST_CASE("a setup that fails leaves no numbered run folder behind", "[engine][robust]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("robust_setup_fail");
  fs::create_directories(proj / "s");
  omnidist::test::write_text(proj / "s" / "keep.txt", "an earlier run\n");  // s is taken: the run would go to s2
  auto ov = overrides("s", proj, (proj / "missing" / "dataset.yaml").string());
  ov.push_back("train.exist_ok=false");
  Trainer t(Config::defaults(ov));
  CHECK_THROWS(t.train());
  CHECK(fs::exists(proj / "s" / "keep.txt"));
  CHECK_FALSE(fs::exists(proj / "s2"));
}

TEST_CASE("resume picks exactly the named run, or the newest unfinished one, and names key, values and folder of a difference",
          "[engine][robust][resume]") {
  using omnidist::engine::plan_resume_at;
  using omnidist::engine::plan_resume_latest;
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("robust_resume_pick");
  auto ov = overrides("r", proj, dataset(), {"train.epochs=1", "train.exist_ok=false"});
  ov.push_back("data.imgsz=64");
  // r: finished. r2: stopped by SIGINT in its first epoch (started at 64 px with 2 epochs).
  REQUIRE(train_bin(ov).exit_code == 0);
  auto ov2 = ov;
  ov2.push_back("train.epochs=2");
  auto cut = train_bin(ov2, "sigint:step_1");
  INFO(cut.log);
  REQUIRE(cut.signal == SIGINT);  // exit status 128 + 2 after saving
  CHECK(cut.log.find("continue with: omnidist train --resume " + (proj / "r2").string()) != std::string::npos);
  CHECK(omnidist::engine::run_status((proj / "r").string()) == "finished");
  CHECK(omnidist::engine::run_status((proj / "r2").string()) == "interrupted");

  // No folder named: the newest unfinished run of <project>/r, never the finished r.
  const Config asked = Config::defaults(ov2);
  auto latest = plan_resume_latest(asked, {});
  CHECK(latest.run_dir == fs::absolute(proj / "r2").string());
  CHECK(latest.cfg.get<int>("train.epochs") == 2);  // the saved value
  // The experiment disagrees with that run's saved config: key, both values and the folder.
  auto differs = ov2;
  differs.push_back("hyp.lr0=0.02");
  CHECK_THROWS_WITH(plan_resume_latest(Config::defaults(differs), {}),
                    Catch::Contains("hyp.lr0: saved 0.01, now 0.02") && Catch::Contains((proj / "r2").string()));
  // Named: that run from its saved config, no overrides repeated; only resumable keys may change.
  auto at = plan_resume_at((proj / "r2" / "last.ckpt").string(), {"threads=1"});
  CHECK(at.cfg.get<int>("data.imgsz") == 64);
  CHECK(at.cfg.get<std::string>("name") == "r2");
  CHECK_THROWS_WITH(plan_resume_at((proj / "r2").string(), {"data.imgsz=96"}),
                    Catch::Contains("data.imgsz: saved 64, now 96") && Catch::Contains("only train.epochs"));
  // A finished run: only toward more epochs.
  CHECK_THROWS_WITH(plan_resume_at((proj / "r").string(), {}), Catch::Contains("the run finished (1/1 epochs)"));
  CHECK(plan_resume_at((proj / "r").string(), {"train.epochs=2"}).cfg.get<int>("train.epochs") == 2);
  // Only finished runs left: the error names the way to extend one.
  fs::remove_all(proj / "r2");
  CHECK_THROWS_WITH(plan_resume_latest(asked, {}), Catch::Contains("no unfinished run of 'r'"));
  // The command itself: `train --resume RUN_DIR` continues and finishes it.
  auto cut2 = train_bin(ov2, "sigint:step_1");
  REQUIRE(cut2.signal == SIGINT);
  const std::string cmd = quote((fs::path(OMNIDIST_BINARY_DIR) / "omnidist").string()) + " train --resume " +
                          quote((proj / "r2").string()) + " > /dev/null 2>&1";
  CHECK(std::system(cmd.c_str()) == 0);
  CHECK(omnidist::engine::run_status((proj / "r2").string()) == "finished");
}

TEST_CASE("a run in a relative project folder resumes by its folder and by its config", "[engine][robust][resume]") {
  // README's way: `project` left at its relative default, the command run
  // from the folder that holds runs/. The saved config says `project: runs`;
  // the resumed run's folder is absolute: the two name the same run.
  const auto work = omnidist::test::temp_dir("robust_resume_relative");
  auto ov = overrides("rel", "runs", dataset(), {"train.epochs=2", "data.imgsz=64"});
  auto in_work = [&](const std::string& fault, const std::string& args) {
    const std::string env = fault.empty() ? "env -u OMNIDIST_FAULT " : "env OMNIDIST_FAULT=" + quote(fault) + " ";
    const std::string log = (work / "log.txt").string();
    const int status = std::system(("cd " + quote(work.string()) + " && " + env + args + " > " + quote(log) + " 2>&1").c_str());
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, omnidist::read_file(log));
  };
  const auto [cut_code, cut_log] = in_work("sigint:step_1", command_line(ov, false));
  INFO(cut_log);
  REQUIRE(cut_code == 128 + SIGINT);
  CHECK(omnidist::engine::run_status((work / "runs" / "rel").string()) == "interrupted");
  const std::string bin = quote((fs::path(OMNIDIST_BINARY_DIR) / "omnidist").string());
  {  // by its folder, relative to the working directory
    const auto [code, log] = in_work("sigint:step_4", bin + " train --resume runs/rel");
    INFO(log);
    CHECK(code == 128 + SIGINT);  // resumed and trained on to the second cut
    CHECK(log.find("resumed") != std::string::npos);
  }
  {  // by the experiment's config: the newest unfinished run of that name
    const auto [code, log] = in_work("", command_line(ov, true));
    INFO(log);
    CHECK(code == 0);
  }
  CHECK(omnidist::engine::run_status((work / "runs" / "rel").string()) == "finished");
}

TEST_CASE("resume before the first checkpoint says what to do with the folder", "[engine][robust][resume]") {
  auto d = omnidist::test::temp_dir("robust_resume_nothing");
  omnidist::test::write_text(d / "r" / "config.yaml", "train:\n  epochs: 3\n");
  CHECK_THROWS_WITH(omnidist::engine::plan_resume_at((d / "r").string(), {}),
                    Catch::Contains("no last.ckpt to resume from") && Catch::Contains("start the run again"));
  omnidist::test::write_text(d / "r" / "best.ckpt", "x");  // a best.ckpt without a last.ckpt
  CHECK_THROWS_WITH(omnidist::engine::plan_resume_at((d / "r").string(), {}),
                    Catch::Contains("holds best.ckpt") &&
                        Catch::Contains("model.weights=" + (d / "r" / "best.ckpt").string()));
}
