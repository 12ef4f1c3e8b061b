// `omnidist info`; `omnidist info --help` lists the flags declared below.
#include <cstdio>

#include "cli.hpp"
#include "model_flags.hpp"

namespace {

int run_info(omnidist::cli::Args& a) {
  omnidist::cli::ModelFlags mf;
  mf.declare(a);
  bool fuse = false;
  a.flag("--fuse", fuse, "fuse Conv+BN and RepConv first");
  a.parse();
  std::fputs(omnidist::engine::model_info(mf.spec(), fuse).c_str(), stdout);
  return 0;
}

const char* const kMore = "";
}  // namespace

OD_COMMAND(info, "print a model's layer table, parameter count and GFLOPs at 640", kMore, run_info);
