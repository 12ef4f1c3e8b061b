// `omnidist raw`; its usage text (kUsage, below) is what `omnidist raw --help` prints.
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
  auto opts = omnidist::cli::model_options_from_flags(a);
  const std::string weights = a.require("weights"), input = a.require("input"), out = a.require("out");
  const bool fuse = a.flag("fuse");
  a.finish();

  Yolo m(opts);
  const ImportReport rep = import_weights(*m, weights);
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

const char* const kUsage = R"(omnidist raw --model CFG --nc N [--no-distance] [--camera-height] --weights FILE
             --input X.pt --out Y.pt [--fuse]
Writes the decoded, concatenated head output [B, A, 5 + nc + E] (before NMS)
with torch::pickle_save: the check of converted weights against PyTorch.
)";
}  // namespace

OD_COMMAND(raw, "run a model on a saved tensor and write the decoded head output (check converted weights)", kUsage,
           run_raw);
