// --threads and --log-level are plain overrides of the `threads` / `log_level`
// keys: a command that loads a config (here eval, whose config comes from the
// checkpoint with threads: 0 = all cores) must still run with the flag's value.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>

#include "cli_test_util.hpp"

namespace fs = std::filesystem;

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), {}};
}
int threads_in_metrics(const fs::path& metrics_json) {
  std::smatch m;
  const std::string s = slurp(metrics_json);
  REQUIRE(std::regex_search(s, m, std::regex("\"threads\"\\s*:\\s*([0-9]+)")));
  return std::stoi(m[1]);
}
}  // namespace

TEST_CASE("eval --threads 1 runs on one thread although the checkpoint's config says all cores", "[cli][runtime]") {
  auto d = omnidist::test::temp_dir("threads_flag");
  const std::string ds = omnidist::test::write_equal_count_dataset(d / "ds", 2);
  auto [rc, out] = omnidist::test::run_capture(
      exe() + " train --threads 1 seed=0 data.dataset=" + ds + " model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) +
      "/configs/models/yolov7-tiny.yaml data.imgsz=64 data.workers=0 train.batch=2 train.epochs=1 train.plots=false"
      " project=" + (d / "runs").string() + " name=r");
  INFO(out);
  REQUIRE(rc == 0);
  const std::string ckpt = (d / "runs/r/last.ckpt").string();
  // OMP_NUM_THREADS=2 makes "all cores" mean 2 whatever this machine has (and
  // whatever ctest set), so the default and the flag differ.
  const std::string env = "OMP_NUM_THREADS=2 ";
  auto [rc1, out1] = omnidist::test::run_capture(env + exe() + " eval --threads 1 --weights " + ckpt + " --data " +
                                                 ds + " --split train --out " + (d / "e1").string());
  INFO(out1);
  REQUIRE(rc1 == 0);
  CHECK(threads_in_metrics(d / "e1/metrics.json") == 1);
  CHECK(out1.find("runtime: 1 intra-op thread") != std::string::npos);
  CHECK(out1.find("runtime: 2 intra-op threads") == std::string::npos);
  // Without the flag the checkpoint's `threads: 0` means all (here: 2) cores.
  auto [rc2, out2] = omnidist::test::run_capture(env + exe() + " eval --weights " + ckpt + " --data " + ds +
                                                 " --split train --out " + (d / "e2").string());
  INFO(out2);
  REQUIRE(rc2 == 0);
  CHECK(threads_in_metrics(d / "e2/metrics.json") == 2);
  // --log-level is the log_level key: warn hides the info lines.
  auto [rc3, out3] = omnidist::test::run_capture(exe() + " eval --log-level warn --weights " + ckpt + " --data " +
                                                 ds + " --split train --out " + (d / "e3").string());
  REQUIRE(rc3 == 0);
  CHECK(out3.find("runtime:") == std::string::npos);
  // A bad value is a config error naming the key.
  auto [rc4, out4] = omnidist::test::run_capture(exe() + " eval --threads x --weights " + ckpt);
  CHECK(rc4 != 0);
  CHECK(out4.find("threads") != std::string::npos);
}
