// `omnidist convert`; its usage text (kUsage, below) is what `omnidist convert --help` prints.
#include <cstdio>
#include <filesystem>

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

int run_equirect(cli::Args& a) {
  data::EquirectConvertOptions o;
  o.width = a.get_int("width", 0);
  o.height = a.get_int("height", 0);
  o.theta_min_deg = a.get_double("theta-min", 0);
  o.theta_max_deg = a.get_double("theta-max", 0);
  o.threads = a.get_int("threads", 0);
  o.progress = !a.flag("quiet");
  a.finish();
  if (o.threads <= 0) o.threads = hardware_threads();
  const auto& pos = a.positionals();
  if (pos.size() != 2) throw Error("usage: omnidist convert --to equirect SRC DST");
  data::Diagnostics diag;
  auto cfg = data::convert_to_equirect(pos[0], pos[1], o, &diag);
  print_problems(diag);
  std::printf("wrote %s (projection equirect, %s x %s)\n", pos[1].c_str(),
              cfg.info["equirect_width"].c_str(), cfg.info["equirect_height"].c_str());
  return 0;
}

int run_coco(cli::Args& a) {
  std::map<std::string, data::CocoSplit> splits;
  for (const char* s : {"train", "val", "test"}) {
    auto ann = a.opt(s);
    auto imgs = a.opt(std::string(s) + "-images");
    if (!ann && !imgs) continue;
    if (!ann || !imgs)
      throw Error(std::string("--") + s + " and --" + s + "-images go together");
    splits[s] = {*ann, *imgs};
  }
  data::DatasetConfig base;
  base.d_max = float(a.get_double("d-max", 0));
  base.projection = a.get("projection", "fisheye");
  std::string calib = a.get("calibration", "");
  data::CocoOptions co;
  co.distance_key = a.get("distance-key", "distance");
  a.finish();
  const auto& pos = a.positionals();
  if (pos.size() != 1 || splits.empty())
    throw Error("usage: omnidist convert --from coco DST --d-max M --train ANN.json "
                "--train-images DIR [--val ...]");
  if (!(base.d_max > 0)) throw Error("--d-max (metres, > 0) is required");
  if (!calib.empty()) {
    fs::create_directories(pos[0]);
    fs::copy_file(calib, fs::path(pos[0]) / "calibration.yaml",
                  fs::copy_options::overwrite_existing);
    base.calibration = "calibration.yaml";
  }
  data::Diagnostics diag;
  auto cfg = data::import_coco(splits, pos[0], base, co, &diag);
  print_problems(diag);
  std::printf("wrote %s (%d classes)\n", pos[0].c_str(), cfg.nc());
  return 0;
}

int run_convert(cli::Args& a) {
  auto to = a.opt("to");
  auto from = a.opt("from");
  if (to && *to == "equirect") return run_equirect(a);
  if (from && *from == "coco") return run_coco(a);
  throw Error("usage: omnidist convert --to equirect SRC DST | --from coco DST ...");
}

const char* const kUsage = R"(omnidist convert --to equirect SRC DST [--width W] [--height H]
                 [--theta-min DEG] [--theta-max DEG] [--threads N]
  the equirectangular twin of a fisheye dataset (labels included).
omnidist convert --from coco DST --d-max M [--train ANN.json --train-images DIR]
                 [--val ... --val-images ...] [--test ... --test-images ...]
                 [--projection fisheye] [--calibration FILE] [--distance-key distance]
  import COCO-style JSON (LOAF's rotated_box) into a dataset folder.
)";
}  // namespace

OD_COMMAND(convert, "convert datasets: --to equirect SRC DST, --from coco DST", kUsage, run_convert);
