#include "omnidist/engine/model_command.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "omnidist/core/error.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/weights_import.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::engine {

namespace {
model::YoloOptions options_of(const ModelSpec& m) {
  return model::YoloOptions(m.cfg).nc(m.nc).distance(m.distance).camera_height(m.camera_height);
}
}  // namespace

std::string model_info(const ModelSpec& spec, bool fuse) {
  model::Yolo m(options_of(spec));
  if (fuse) m->fuse();
  return m->summary() + fmt::format("parameters: {}\n", static_cast<long long>(m->num_parameters())) +
         fmt::format("gflops@640: {:.2f}\n", m->gflops(640));
}

std::string run_raw(const RawRequest& r) {
  const model::YoloOptions opts = options_of(r.model);
  model::Yolo m(opts);
  const model::ImportReport rep = model::import_weights(*m, r.weights, r.weights_nc);
  spdlog::info("weights {}: {}", r.weights, rep.summary());
  if (!rep.complete() || !rep.unexpected.empty())
    throw Error("weights '" + r.weights + "' do not fit --model " + opts.cfg() + ": " + rep.summary());
  if (!rep.partially_loaded.empty())
    spdlog::warn("{} head tensors took only the official rows; the extra outputs are at their init",
                 rep.partially_loaded.size());
  m->eval();
  if (r.fuse) m->fuse();
  torch::Tensor x = model::load_tensor_file(r.input);
  OD_CHECK(x.dim() == 4 && x.size(1) == 3, "--input ", r.input, ": expected a B×3×H×W tensor, got ", x.sizes());
  x = x.to(torch::kFloat);
  model::compat::InferenceGuard guard;
  auto y = m->forward(x);
  model::save_tensor_file(r.out, y.decoded);
  return fmt::format("input {} -> output [{}, {}, {}] -> {}", r.input, static_cast<long long>(y.decoded.size(0)),
                     static_cast<long long>(y.decoded.size(1)), static_cast<long long>(y.decoded.size(2)), r.out);
}

}  // namespace omnidist::engine
