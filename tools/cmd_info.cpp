// `omnidist info`; `omnidist info --help` lists the flags declared below.
#include <cstdio>

#include "cli.hpp"
#include "model_flags.hpp"
#include "omnidist/model/yolo.hpp"

namespace {

int run_info(omnidist::cli::Args& a) {
  using namespace omnidist::model;
  omnidist::cli::ModelFlags mf;
  mf.declare(a);
  bool fuse = false;
  a.flag("--fuse", fuse, "fuse Conv+BN and RepConv first");
  a.parse();
  Yolo m(mf.options());
  if (fuse) m->fuse();
  std::printf("%s", m->summary().c_str());
  std::printf("parameters: %lld\n", static_cast<long long>(m->num_parameters()));
  std::printf("gflops@640: %.2f\n", m->gflops(640));
  return 0;
}

const char* const kMore = "";
}  // namespace

OD_COMMAND(info, "print a model's layer table, parameter count and GFLOPs at 640", kMore, run_info);
