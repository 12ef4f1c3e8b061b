// run_depth_benchmark (model/benchmark.hpp): the Depth-Anything-V2 baseline's forward.
#include <chrono>

#include "omnidist/core/error.hpp"
#include "omnidist/model/benchmark.hpp"
#include "omnidist/model/depth_anything.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::model {

std::vector<DepthBenchResult> run_depth_benchmark(const DepthBenchOptions& o) {
  OD_CHECK(o.width % 14 == 0 && o.height % 14 == 0 && o.width > 0 && o.height > 0,
           "depth bench: input ", o.width, "x", o.height, " is not a multiple of 14");
  OD_CHECK(!o.precisions.empty(), "depth bench: no precision to time");
  DepthAnything base(DepthAnythingOptions::preset(o.arch, "--depth-model"));
  if (!o.weights.empty()) load_depth_anything_weights(*base, o.weights);
  base->eval();
  struct Run {
    DepthAnything net{nullptr};
    torch::Tensor x;
    std::vector<double> ms;
  };
  std::vector<Run> runs;
  for (Precision p : o.precisions) {
    Run r;
    r.net = DepthAnything(std::dynamic_pointer_cast<DepthAnythingImpl>(base->clone()));
    r.net->to(o.device, to_dtype(p));
    r.x = torch::randn({o.batch, 3, o.height, o.width}).to(o.device, to_dtype(p));
    runs.push_back(std::move(r));
  }
  compat::InferenceGuard guard;
  auto once = [&](Run& r) {
    const auto t0 = std::chrono::steady_clock::now();
    r.net->forward(r.x);
    synchronize(o.device);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  for (int i = 0; i < o.warmup; ++i)
    for (auto& r : runs) once(r);
  for (int i = 0; i < o.iters; ++i)  // interleaved, as run_benchmark
    for (auto& r : runs) r.ms.push_back(once(r));
  std::vector<DepthBenchResult> out;
  for (size_t k = 0; k < runs.size(); ++k) {
    DepthBenchResult res;
    res.precision = o.precisions[k];
    res.gflops = base->gflops(o.height, o.width) * o.batch;
    res.forward = summarize(runs[k].ms);
    out.push_back(res);
  }
  return out;
}

}  // namespace omnidist::model
