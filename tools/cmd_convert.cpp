// `omnidist convert`; `omnidist convert --help` lists the flags declared below, then kMore.
#include <cstdio>
#include <map>
#include <optional>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/convert_command.hpp"

namespace {

using namespace omnidist;

void print_problems(const data::Diagnostics& diag) {
  if (diag.count())
    std::fprintf(stderr, "%zu problem(s) in the input, their samples skipped "
                         "(run `omnidist dataset check` on the source for the list)\n",
                 diag.count());
}

const char* const kEquirect = "--to equirect";
const char* const kImport = "--from FORMAT (imports)";

int run_equirect(cli::Args& a, data::EquirectConvertOptions o) {
  a.reject_group(kImport, "is a flag of --from");
  o.threads = a.threads() > 0 ? a.threads() : hardware_threads();
  const auto& pos = a.positionals();
  if (pos.size() != 2) throw Error("usage: omnidist convert --to equirect SRC DST");
  data::Diagnostics diag;
  auto cfg = engine::convert_to_equirect(pos[0], pos[1], o, &diag);
  print_problems(diag);
  std::printf("wrote %s (projection equirect, %s x %s)\n", pos[1].c_str(),
              cfg.info["equirect_width"].c_str(), cfg.info["equirect_height"].c_str());
  return 0;
}

struct ImportFlags {
  std::map<std::string, std::pair<std::optional<std::string>, std::optional<std::string>>> splits;  // ann, images
  engine::ImportRequest r;
};

int run_import(cli::Args& a, const std::string& format, ImportFlags& f) {
  a.reject_group(kEquirect, "is a flag of --to equirect");
  for (const auto& [s, ann_imgs] : f.splits) {
    const auto& [ann, imgs] = ann_imgs;
    if (!ann && !imgs) continue;
    if (!ann || !imgs) throw Error("--" + s + " and --" + s + "-images go together");
    f.r.splits[s] = {*ann, *imgs};
  }
  const auto& pos = a.positionals();
  if (pos.size() != 1 || f.r.splits.empty())
    throw Error("usage: omnidist convert --from " + format + " DST --d-max M --train ANN.json "
                "--train-images DIR [--val ...]");
  f.r.dst = pos[0];
  data::Diagnostics diag;
  auto cfg = engine::import_dataset(format, f.r, &diag);
  print_problems(diag);
  std::printf("wrote %s (%d classes)\n", pos[0].c_str(), cfg.nc());
  return 0;
}

std::string formats() {
  std::string s;
  for (const auto& f : engine::dataset_formats()) s += (s.empty() ? "" : " | ") + std::string(f.name);
  return s;
}

int run_convert(cli::Args& a) {
  std::string to, from;
  a.option("--to", to, "equirect: the equirectangular twin of a fisheye dataset SRC, written to DST");
  a.option("--from", from, formats() + ": import annotations into the dataset folder DST");
  data::EquirectConvertOptions eq;
  bool quiet = false;
  a.option("--width", eq.width, "output width (0: twice the fisheye width)")->group(kEquirect);
  a.option("--height", eq.height, "output height (0: half the fisheye height)")->group(kEquirect);
  a.option("--theta-min", eq.theta_min_deg, "smallest polar angle, degrees")->group(kEquirect);
  a.option("--theta-max", eq.theta_max_deg, "largest polar angle, degrees (0: the lens' maximum angle)")
      ->group(kEquirect);
  a.flag("--quiet", quiet, "no progress bar")->group(kEquirect);
  ImportFlags imp;
  for (const char* s : {"train", "val", "test"}) {
    auto& [ann, imgs] = imp.splits[s];
    a.option(std::string("--") + s, ann, std::string("the ") + s + " split's annotation file (ANN.json)")
        ->group(kImport);
    a.option(std::string("--") + s + "-images", imgs, std::string("the ") + s + " split's image folder")
        ->group(kImport);
  }
  a.option("--d-max", imp.r.base.d_max, "the dataset's d_max, metres (required)")->group(kImport);
  a.option("--projection", imp.r.base.projection, "fisheye | equirect")->group(kImport);
  a.option("--calibration", imp.r.calibration, "calibration.yaml to copy into the dataset")->group(kImport);
  a.option("--distance-key", imp.r.distance_key, "the annotation key holding the distance")->group(kImport);
  a.operands("paths", "SRC DST (--to equirect) or DST (--from FORMAT)");
  a.parse();
  eq.progress = !quiet;
  if (to == "equirect") return run_equirect(a, eq);
  if (!from.empty()) return run_import(a, from, imp);
  throw Error("usage: omnidist convert --to equirect SRC DST | --from " + formats() + " DST ...");
}

const char* const kMore = R"(
omnidist convert --to equirect SRC DST: the equirectangular twin of a fisheye
dataset, labels included (--threads: worker threads).
omnidist convert --from coco DST --d-max M --train ANN.json --train-images DIR
[--val ... --val-images ...] [--test ...]: import COCO-style JSON.
)";
}  // namespace

OD_COMMAND(convert, "convert datasets: --to equirect SRC DST, --from coco DST", kMore, run_convert);
