// `omnidist raw`; `omnidist raw --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "model_flags.hpp"

namespace {

int run_raw(omnidist::cli::Args& a) {
  omnidist::cli::ModelFlags mf;
  mf.declare(a);
  omnidist::engine::RawRequest r;
  a.option("--weights", r.weights, "state dict of official YOLOv7 names (torch.save(dict(state_dict), f))")->required();
  a.option("--input", r.input, "B x 3 x H x W tensor (torch.save)")->required();
  a.option("--out", r.out, "where the decoded head output goes")->required();
  a.option("--weights-nc", r.weights_nc, "class count of the head in --weights when the file does not record it");
  a.flag("--fuse", r.fuse, "fuse Conv+BN and RepConv first");
  a.parse();
  r.model = mf.spec();
  std::printf("%s\n", omnidist::engine::run_raw(r).c_str());
  return 0;
}

const char* const kMore = R"(
Writes the decoded, concatenated head output [B, A, no] (before NMS; rows as
model/anchor_layout.hpp: box, obj, classes, extras)
with torch::pickle_save: the check of converted weights against PyTorch.
)";
}  // namespace

OD_COMMAND(raw, "run a model on a saved tensor and write the decoded head output (check converted weights)", kMore,
           run_raw);
