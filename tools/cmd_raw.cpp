// `omnidist raw`; `omnidist raw --help` lists the flags declared below, then kMore.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli.hpp"
#include "model_flags.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/weights_import.hpp"

namespace {

int run_raw(omnidist::cli::Args& a) {
  using namespace omnidist::model;
  omnidist::cli::ModelFlags mf;
  mf.declare(a);
  std::string weights, input, out;
  bool fuse = false;
  int weights_nc = -1;
  a.option("--weights", weights, "state dict of official YOLOv7 names (torch.save(dict(state_dict), f))")->required();
  a.option("--input", input, "B x 3 x H x W tensor (torch.save)")->required();
  a.option("--out", out, "where the decoded head output goes")->required();
  a.option("--weights-nc", weights_nc, "class count of the head in --weights when the file does not record it");
  a.flag("--fuse", fuse, "fuse Conv+BN and RepConv first");
  a.parse();
  const YoloOptions opts = mf.options();

  Yolo m(opts);
  const ImportReport rep = import_weights(*m, weights, weights_nc);
  spdlog::info("weights {}: {}", weights, rep.summary());
  if (!rep.complete() || !rep.unexpected.empty())
    throw omnidist::Error("weights '" + weights + "' do not fit --model " + opts.cfg() + ": " + rep.summary());
  if (!rep.partially_loaded.empty())
    spdlog::warn("{} head tensors took only the official rows; the extra outputs are at their init",
                 rep.partially_loaded.size());
  m->eval();
  if (fuse) m->fuse();

  torch::Tensor x = load_tensor_file(input);
  OD_CHECK(x.dim() == 4 && x.size(1) == 3, "--input ", input, ": expected a B×3×H×W tensor, got ", x.sizes());
  x = x.to(torch::kFloat);
  compat::InferenceGuard guard;
  auto y = m->forward(x);
  save_tensor_file(out, y.decoded);
  std::printf("input %s -> output [%lld, %lld, %lld] -> %s\n", input.c_str(),
              static_cast<long long>(y.decoded.size(0)), static_cast<long long>(y.decoded.size(1)),
              static_cast<long long>(y.decoded.size(2)), out.c_str());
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
