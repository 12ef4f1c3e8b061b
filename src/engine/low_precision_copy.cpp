#include "omnidist/engine/low_precision_copy.hpp"

#include <spdlog/spdlog.h>

#include <string>
#include <unordered_set>

#include "omnidist/core/error.hpp"
#include "omnidist/model/device_precision.hpp"

namespace omnidist::engine {

LowPrecisionCopy::LowPrecisionCopy(model::Yolo master, LowPrecisionCopyOptions o) : master_(std::move(master)), o_(o) {
  OD_CHECK(o_.dtype == torch::kBFloat16 || o_.dtype == torch::kHalf, "LowPrecisionCopy: bf16 or fp16 only");
  if (o_.dtype == torch::kBFloat16 && master_->parameters().front().is_cpu()) model::ensure_cpu_bf16_kernels();
  torch::NoGradGuard ng;
  // clone() keeps device, memory format (channels-last), train/eval flags and
  // the module order, so masters and copy pair up by position.
  copy_ = model::Yolo(std::dynamic_pointer_cast<model::YoloImpl>(master_->clone()));
  const auto mm = master_->modules(/*include_self=*/false);
  const auto cm = copy_->modules(/*include_self=*/false);
  OD_CHECK(mm.size() == cm.size(), "LowPrecisionCopy: clone has another structure");
  std::unordered_set<const c10::TensorImpl*> bn_params;
  for (std::size_t i = 0; i < cm.size(); ++i) {
    auto* cb = dynamic_cast<torch::nn::BatchNorm2dImpl*>(cm[i].get());
    if (!cb) continue;
    auto* mb = dynamic_cast<torch::nn::BatchNorm2dImpl*>(mm[i].get());
    OD_CHECK(mb, "LowPrecisionCopy: clone has another structure");
    for (auto* t : {&cb->weight, &cb->bias})
      if (t->defined()) bn_params.insert(t->unsafeGetTensorImpl());
    const std::pair<torch::Tensor*, torch::Tensor*> stats[] = {{&mb->running_mean, &cb->running_mean},
                                                               {&mb->running_var, &cb->running_var},
                                                               {&mb->num_batches_tracked, &cb->num_batches_tracked}};
    for (auto [m, c] : stats) {
      if (!c->defined()) continue;
      if (o_.batchnorm_fp32) {
        // The copy's buffer becomes a view of the master's storage (set_data
        // changes the tensor both the member and the buffer table hold): the
        // forward's in-place update lands on the masters directly.
        c->set_data(*m);
      } else {
        if (c->is_floating_point()) c->set_data(c->to(o_.dtype));
        bn_buffers_.push_back({*m, *c, m->_version()});
      }
    }
  }
  // Every other buffer (anchors, the geometric prior's tables) stays fp32:
  // the decode and the prior run on the fp32 head outputs.
  const auto mp = master_->named_parameters();
  const auto cp = copy_->named_parameters();
  OD_CHECK(mp.size() == cp.size(), "LowPrecisionCopy: clone has another structure");
  for (std::size_t i = 0; i < cp.size(); ++i) {
    auto c = cp[i].value();
    OD_CHECK(cp[i].key() == mp[i].key(), "LowPrecisionCopy: parameter ", cp[i].key(), " pairs with ", mp[i].key());
    const bool keep = o_.batchnorm_fp32 && bn_params.count(c.unsafeGetTensorImpl());
    if (c.is_floating_point() && !keep) c.set_data(c.data().to(o_.dtype));
    c.set_requires_grad(mp[i].value().requires_grad());  // frozen masters stay frozen
    params_.push_back({mp[i].value(), c, mp[i].value()._version()});
  }
  sync_modes();
}

void LowPrecisionCopy::accumulate_grads() {
  torch::NoGradGuard ng;
  for (auto& p : params_) {
    auto& g = p.copy.mutable_grad();
    if (!g.defined()) continue;
    auto& mg = p.master.mutable_grad();
    if (mg.defined())
      mg.add_(g);  // fp32 += bf16: the sum is formed in fp32
    else
      mg = g.to(torch::kFloat);  // an fp32 BN gradient moves over as is (no copy)
    g = torch::Tensor();  // the next backward allocates a fresh one
  }
  for (auto& b : bn_buffers_) {
    b.master.copy_(b.copy);
    b.synced = b.master._version();  // the copy already holds these values
  }
}

void LowPrecisionCopy::pull_weights() {
  torch::NoGradGuard ng;
  for (auto* pairs : {&params_, &bn_buffers_})
    for (auto& p : *pairs) {
      p.copy.copy_(p.master);  // fp32 → bf16: round to nearest even
      p.synced = p.master._version();
    }
}

void LowPrecisionCopy::sync_weights() {
  torch::NoGradGuard ng;
  for (auto* pairs : {&params_, &bn_buffers_})
    for (auto& p : *pairs) {
      const int64_t v = p.master._version();
      if (v == p.synced) continue;
      p.copy.copy_(p.master);
      p.synced = v;
    }
}

void LowPrecisionCopy::sync_modes() {
  // Pre-order: a parent's train() sets its children, which then get their own flag.
  const auto mm = master_->modules(/*include_self=*/true);
  const auto cm = copy_->modules(/*include_self=*/true);
  for (std::size_t i = 0; i < cm.size() && i < mm.size(); ++i) cm[i]->train(mm[i]->is_training());
}

std::unique_ptr<LowPrecisionCopy> make_low_precision_copy(model::Precision precision, PrecisionMode mode,
                                                          model::Yolo master, const torch::Device& device,
                                                          bool announce) {
  if (precision == model::Precision::kFP32) return nullptr;
  // CUDA keeps autocast under auto: the well-trodden path there (and the one
  // tested on a GPU); the copy is what makes bf16 pay on the CPU.
  const bool copy = mode == PrecisionMode::kCopy || (mode == PrecisionMode::kAuto && !device.is_cuda());
  spdlog::log(announce ? spdlog::level::info : spdlog::level::debug,
              "train precision {}: {}", model::precision_name(precision),
              copy ? "forward/backward on a low-precision copy of the fp32 master weights (BatchNorm in fp32)"
                   : "forward under autocast on the fp32 weights");
  if (!copy) return nullptr;
  LowPrecisionCopyOptions o;
  o.dtype = model::to_dtype(precision);
  return std::make_unique<LowPrecisionCopy>(std::move(master), o);
}

}  // namespace omnidist::engine
