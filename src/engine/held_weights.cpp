#include "omnidist/engine/held_weights.hpp"

#include <fmt/format.h>

#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/weights_import.hpp"

namespace omnidist::engine {

namespace {

// The fine-tune case: every tensor came from a trained checkpoint and only
// extra head rows (outputs the file's head lacks) are at init.
bool only_extra_rows_new(const model::ImportReport& rep) {
  return rep.from_checkpoint && rep.complete() && rep.class_count_change.empty() && !rep.partially_loaded.empty();
}

// Model tensors (parameters, then buffers) by key.
std::map<std::string, torch::Tensor> model_tensors(torch::nn::Module& model) {
  std::map<std::string, torch::Tensor> t;
  for (auto& p : model.named_parameters()) t[p.key()] = p.value();
  for (auto& b : model.named_buffers()) t[b.key()] = b.value();
  return t;
}

}  // namespace

Trainable resolve_trainable(const std::string& asked, const model::ImportReport* rep) {
  if (asked == "all") return Trainable::kAll;
  if (asked == "auto") return rep && only_extra_rows_new(*rep) ? Trainable::kNew : Trainable::kAll;
  if (asked != "new") throw ConfigError("train.trainable", "unknown value '" + asked + "' (auto | all | new)");
  if (!rep || (rep->loaded.empty() && rep->partially_loaded.empty()))
    throw ConfigError("train.trainable", "'new' holds what model.weights set, and no weights were loaded");
  if (rep->complete() && rep->partially_loaded.empty())
    throw ConfigError("train.trainable", "'new': model.weights set every weight, so nothing would train");
  return Trainable::kNew;
}

const char* trainable_name(Trainable t) { return t == Trainable::kNew ? "new" : "all"; }

HeldWeights::HeldWeights(const model::ImportReport& rep) {
  for (const auto& k : rep.loaded) masks_[k] = torch::Tensor();
  for (const auto& [k, m] : rep.partial_masks) masks_[k] = m;
}

void HeldWeights::capture(torch::nn::Module& model) {
  torch::NoGradGuard ng;
  const auto tensors = model_tensors(model);
  for (const auto& [k, m] : masks_) {
    auto it = tensors.find(k);
    if (it == tensors.end()) throw Error("train.trainable=new: the model has no tensor '" + k + "'");
    values_[k] = it->second.detach().clone();
    if (m.defined()) masks_[k] = m.to(it->second.device());
  }
}

void HeldWeights::set_modes(torch::nn::Module& model) const {
  for (auto& item : model.named_modules("", /*include_self=*/false)) {
    auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(item.value().get());
    if (!bn) continue;
    auto whole = [&](const char* name) {
      auto it = masks_.find(item.key() + "." + name);
      return it != masks_.end() && !it->second.defined();
    };
    if (whole("weight") && whole("bias")) bn->eval();
  }
}

void HeldWeights::restore(torch::nn::Module& model) const {
  torch::NoGradGuard ng;
  const auto tensors = model_tensors(model);
  for (const auto& [k, v] : values_) {
    torch::Tensor dst = tensors.at(k);
    const torch::Tensor& m = masks_.at(k);
    if (m.defined())
      dst.copy_(torch::where(m, v, dst));
    else
      dst.copy_(v);
  }
}

namespace {
constexpr const char* kHeldPrefix = "held_weights/";  // a 0-dim tensor: held whole
}  // namespace

void HeldWeights::save(model::Checkpoint& c) const {
  for (const auto& [k, m] : masks_)
    c.tensors[kHeldPrefix + k] = m.defined() ? m.cpu() : torch::ones({}, torch::kBool);
}

std::unique_ptr<HeldWeights> HeldWeights::from_checkpoint(const model::Checkpoint& c) {
  std::unique_ptr<HeldWeights> h;
  const std::string prefix = kHeldPrefix;
  for (const auto& [k, t] : c.tensors) {
    if (k.compare(0, prefix.size(), prefix) != 0) continue;
    if (!h) h = std::make_unique<HeldWeights>();
    h->masks_[k.substr(prefix.size())] = t.dim() == 0 ? torch::Tensor() : t.to(torch::kBool);
  }
  return h;
}

std::string HeldWeights::summary(torch::nn::Module& model) const {
  int64_t held = 0, total = 0, in_part = 0;
  for (auto& p : model.named_parameters()) {
    total += p.value().numel();
    auto it = masks_.find(p.key());
    if (it == masks_.end()) continue;
    if (it->second.defined()) {
      held += it->second.sum().item<int64_t>();
      ++in_part;
    } else {
      held += p.value().numel();
    }
  }
  return fmt::format("held {} of {} weights at model.weights' values ({} tensors in part), training {}", held, total,
                     in_part, total - held);
}

}  // namespace omnidist::engine
