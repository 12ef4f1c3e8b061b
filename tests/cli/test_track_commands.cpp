// Tracking through the real binary: `detect --track` is `track` (the same
// tracks from the same checkpoint and frames), the ground filter finds the
// sequence's calibration, and eval-track refuses an IoU that is not one.
#include "catch_torch.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "omnidist/data/synth.hpp"
#include "omnidist/data/synth_sequence.hpp"
#include "cli_test_util.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace

TEST_CASE("detect --track is track and eval-track --iou must be above 0 and at most 1", "[cli][track]") {
  const auto root = test::temp_dir("cli_track");
  data::SynthOptions so;
  so.preset = "ulm", so.n = 24, so.imgsz = 64, so.seed = 3, so.supersample = 1, so.progress = false;
  so.out = (root / "data").string();
  data::generate_synth_dataset(so);
  data::SynthSequenceOptions sq;
  sq.preset = "ulm", sq.frames = 6, sq.imgsz = 64, sq.supersample = 1, sq.workers = 1, sq.progress = false;
  data::write_synth_sequence(sq, (root / "seq").string());
  const std::string cd = "cd " + root.string() + " && ";
  auto [rt, ot] = test::run_capture(cd + exe() +
                      " train name=r project=runs data.dataset=data/dataset.yaml data.imgsz=64 data.workers=1 model.cfg=" +
                      std::string(OMNIDIST_SOURCE_DIR) +
                      "/configs/models/yolov7-tiny.yaml train.batch=4 train.nbs=4 train.epochs=1 train.max_iters=1"
                      " hyp.warmup_epochs=0 hyp.warmup_min_iters=0 hyp.mosaic=0 eval.batch=4 train.plots=false");
  INFO(ot);
  REQUIRE(rt == 0);
  const std::string weights = (root / "runs/r/best.ckpt").string();
  // conf 0.001: an untrained model's boxes still reach the tracker.
  auto [ra, oa] = test::run_capture(cd + exe() + " detect --track --weights " + weights + " --source seq/img1 --out t_alias --conf 0.001");
  INFO(oa);
  REQUIRE(ra == 0);
  CHECK(oa.find("distance filter: ground plane (") != std::string::npos);  // seq/calibration.yaml
  auto [rk, ok] = test::run_capture(cd + exe() + " track --weights " + weights + " --source seq/img1 --out t_track --conf 0.001");
  INFO(ok);
  REQUIRE(rk == 0);
  REQUIRE(fs::exists(root / "t_alias/tracks.jsonl"));
  CHECK(slurp(root / "t_alias/tracks.txt") == slurp(root / "t_track/tracks.txt"));
  CHECK(slurp(root / "t_alias/tracks.jsonl") == slurp(root / "t_track/tracks.jsonl"));
  for (const char* bad : {"1.5", "nan", "-1"}) {
    auto [re, oe] = test::run_capture(cd + exe() + " eval-track --gt seq --tracks t_track --iou " + bad);
    CHECK(re != 0);
    CHECK(oe.find("--iou must be in (0, 1]") != std::string::npos);
  }
  auto [rf, of] = test::run_capture(cd + exe() + " track --weights " + weights + " --source seq/img1 --out t_fps --fps -5");
  CHECK(rf != 0);
  CHECK(of.find("--fps must be a frame rate") != std::string::npos);
}
