// `omnidist info`; its usage text (kUsage, below) is what `omnidist info --help` prints.
#include <cstdio>

#include "cli.hpp"
#include "model_flags.hpp"
#include "omnidist/model/yolo.hpp"

namespace {

int run_info(omnidist::cli::Args& a) {
  using namespace omnidist::model;
  auto opts = omnidist::cli::model_options_from_flags(a);
  const bool fuse = a.flag("fuse");
  a.finish();
  Yolo m(opts);
  if (fuse) m->fuse();
  std::printf("%s", m->summary().c_str());
  std::printf("parameters: %lld\n", static_cast<long long>(m->num_parameters()));
  std::printf("gflops@640: %.2f\n", m->gflops(640));
  return 0;
}

const char* const kUsage = R"(omnidist info --model CFG --nc N [--no-distance] [--camera-height] [--fuse]
)";
}  // namespace

OD_COMMAND(info, "print a model's layer table, parameter count and GFLOPs at 640", kUsage, run_info);
