// `omnidist convert`; `omnidist convert --help` lists the flags declared below, then kMore.
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/coco.hpp"
#include "omnidist/data/convert.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

void print_problems(const data::Diagnostics& diag) {
  if (diag.count())
    std::fprintf(stderr, "%zu problem(s) in the input, their samples skipped "
                         "(run `omnidist dataset check` on the source for the list)\n",
                 diag.count());
}

const char* const kEquirect = "--to equirect";
const char* const kCoco = "--from coco";

int run_equirect(cli::Args& a, data::EquirectConvertOptions o) {
  a.reject_group(kCoco, "is a flag of --from coco");
  o.threads = a.threads() > 0 ? a.threads() : hardware_threads();
  const auto& pos = a.positionals();
  if (pos.size() != 2) throw Error("usage: omnidist convert --to equirect SRC DST");
  data::Diagnostics diag;
  auto cfg = data::convert_to_equirect(pos[0], pos[1], o, &diag);
  print_problems(diag);
  std::printf("wrote %s (projection equirect, %s x %s)\n", pos[1].c_str(),
              cfg.info["equirect_width"].c_str(), cfg.info["equirect_height"].c_str());
  return 0;
}

struct CocoFlags {
  std::map<std::string, std::pair<std::optional<std::string>, std::optional<std::string>>> splits;  // ann, images
  data::DatasetConfig base;
  std::string calib;
  data::CocoOptions co;
};

int run_coco(cli::Args& a, CocoFlags& f) {
  a.reject_group(kEquirect, "is a flag of --to equirect");
  std::map<std::string, data::CocoSplit> splits;
  for (const auto& [s, ann_imgs] : f.splits) {
    const auto& [ann, imgs] = ann_imgs;
    if (!ann && !imgs) continue;
    if (!ann || !imgs) throw Error("--" + s + " and --" + s + "-images go together");
    splits[s] = {*ann, *imgs};
  }
  const auto& pos = a.positionals();
  if (pos.size() != 1 || splits.empty())
    throw Error("usage: omnidist convert --from coco DST --d-max M --train ANN.json "
                "--train-images DIR [--val ...]");
  data::DatasetConfig& base = f.base;
  if (!(base.d_max > 0)) throw Error("--d-max (metres, > 0) is required");
  if (!f.calib.empty()) {
    fs::create_directories(pos[0]);
    fs::copy_file(f.calib, fs::path(pos[0]) / "calibration.yaml",
                  fs::copy_options::overwrite_existing);
    base.calibration = "calibration.yaml";
  }
  data::Diagnostics diag;
  auto cfg = data::import_coco(splits, pos[0], base, f.co, &diag);
  print_problems(diag);
  std::printf("wrote %s (%d classes)\n", pos[0].c_str(), cfg.nc());
  return 0;
}

int run_convert(cli::Args& a) {
  std::string to, from;
  a.option("--to", to, "equirect: the equirectangular twin of a fisheye dataset SRC, written to DST");
  a.option("--from", from, "coco: import COCO-style JSON (LOAF's rotated_box) into the dataset folder DST");
  data::EquirectConvertOptions eq;
  bool quiet = false;
  a.option("--width", eq.width, "output width (0: twice the fisheye width)")->group(kEquirect);
  a.option("--height", eq.height, "output height (0: half the fisheye height)")->group(kEquirect);
  a.option("--theta-min", eq.theta_min_deg, "smallest polar angle, degrees")->group(kEquirect);
  a.option("--theta-max", eq.theta_max_deg, "largest polar angle, degrees (0: the lens' maximum angle)")
      ->group(kEquirect);
  a.flag("--quiet", quiet, "no progress bar")->group(kEquirect);
  CocoFlags coco;
  for (const char* s : {"train", "val", "test"}) {
    auto& [ann, imgs] = coco.splits[s];
    a.option(std::string("--") + s, ann, std::string("the ") + s + " split's annotation file (ANN.json)")
        ->group(kCoco);
    a.option(std::string("--") + s + "-images", imgs, std::string("the ") + s + " split's image folder")
        ->group(kCoco);
  }
  a.option("--d-max", coco.base.d_max, "the dataset's d_max, metres (required)")->group(kCoco);
  a.option("--projection", coco.base.projection, "fisheye | equirect")->group(kCoco);
  a.option("--calibration", coco.calib, "calibration.yaml to copy into the dataset")->group(kCoco);
  a.option("--distance-key", coco.co.distance_key, "the annotation key holding the distance")->group(kCoco);
  a.operands("paths", "SRC DST (--to equirect) or DST (--from coco)");
  a.parse();
  eq.progress = !quiet;
  if (to == "equirect") return run_equirect(a, eq);
  if (from == "coco") return run_coco(a, coco);
  throw Error("usage: omnidist convert --to equirect SRC DST | --from coco DST ...");
}

const char* const kMore = R"(
omnidist convert --to equirect SRC DST: the equirectangular twin of a fisheye
dataset, labels included (--threads: worker threads).
omnidist convert --from coco DST --d-max M --train ANN.json --train-images DIR
[--val ... --val-images ...] [--test ...]: import COCO-style JSON.
)";
}  // namespace

OD_COMMAND(convert, "convert datasets: --to equirect SRC DST, --from coco DST", kMore, run_convert);
