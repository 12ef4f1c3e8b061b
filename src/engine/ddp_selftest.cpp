#include "omnidist/engine/ddp_selftest.hpp"

#include <signal.h>
#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <fstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/distributed.hpp"

namespace omnidist::engine {

namespace {

torch::Tensor flat_weights(torch::nn::Sequential& net) {
  std::vector<torch::Tensor> flat;
  for (auto& p : net->parameters()) flat.push_back(p.detach().reshape({-1}));
  return torch::cat(flat);
}

// The training as rank `rank` of `world` (pg null: alone). Returns the final
// weights; `init` gets the weights every rank starts from (after broadcast).
torch::Tensor train(const DdpSelftestOptions& o, int rank, int world, ProcessGroup* pg, torch::Tensor* init) {
  // Ranks start from different weights on purpose: the broadcast must fix that.
  torch::manual_seed(o.seed + 1000 * rank);
  torch::nn::Sequential net(torch::nn::Linear(8, 16), torch::nn::Tanh(), torch::nn::Linear(16, 1));
  if (pg) broadcast_module(*pg, *net);
  if (init) *init = flat_weights(net).clone();
  torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(0.05).momentum(0.9).nesterov(true));
  const int local = o.global_batch / world;
  auto gen_w = torch::linspace(-1, 1, 8).view({8, 1});
  for (int step = 0; step < o.steps; ++step) {
    if (pg && rank == o.kill_rank && step == o.kill_after) {
      spdlog::warn("ddp-check: rank {} kills itself before step {}", rank, step);
      ::kill(::getpid(), SIGKILL);
    }
    torch::manual_seed(o.seed * 7919 + step);  // the same global batch on every rank
    auto x = torch::randn({o.global_batch, 8});
    auto y = torch::sin(x.mm(gen_w));
    auto xl = x.narrow(0, rank * local, local), yl = y.narrow(0, rank * local, local);
    opt.zero_grad();
    auto loss = torch::mse_loss(net->forward(xl), yl);
    loss.backward();
    if (pg) average_gradients(*pg, *net);
    opt.step();
  }
  if (pg) pg->barrier();
  return flat_weights(net);
}

}  // namespace

std::string DdpSelftestResult::summary() const {
  if (!checked)
    return world_size == 1 ? "ddp-check: 1 process, nothing to compare (run it with --nproc N or under a launcher)"
                           : "";
  return fmt::format("ddp-check {}: {} processes {} 1 (max |w_N - w_1| = {:.3g}; the training moved the weights by "
                     "up to {:.3g})",
                     pass ? "PASS" : "FAIL", world_size, pass ? "match" : "do NOT match", max_diff, moved);
}

DdpSelftestResult run_ddp_selftest(const DdpSelftestOptions& o) {
  auto env = DistEnv::from_env();
  OD_CHECK(o.global_batch % env.world_size == 0, "ddp-check: global batch ", o.global_batch,
           " is not divisible by the world size ", env.world_size);
  std::shared_ptr<ProcessGroup> pg;
  if (env.enabled()) pg = ProcessGroup::create(env, o.backend, std::chrono::seconds(o.timeout_s));
  DdpSelftestResult r;
  r.world_size = env.world_size;
  const torch::Tensor w = train(o, env.rank, env.world_size, pg.get(), nullptr);
  if (env.is_main() && !o.out.empty()) {
    auto bytes = torch::pickle_save(w);
    write_file_atomic(o.out, std::string(bytes.begin(), bytes.end()));
  }
  if (env.is_main() && env.world_size > 1) {
    torch::Tensor init;
    const torch::Tensor w1 = train(o, 0, 1, nullptr, &init);
    r.checked = true;
    r.max_diff = (w - w1).abs().max().item<double>();
    r.moved = (w1 - init).abs().max().item<double>();
    r.pass = torch::allclose(w, w1, 1e-5, 1e-6) && (o.steps == 0 || r.moved > 1e-4);
  }
  return r;
}

}  // namespace omnidist::engine
