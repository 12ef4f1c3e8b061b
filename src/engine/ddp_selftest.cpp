#include "omnidist/engine/ddp_selftest.hpp"

#include <signal.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <fstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/distributed.hpp"

namespace omnidist::engine {

void run_ddp_selftest(const DdpSelftestOptions& o) {
  auto env = DistEnv::from_env();
  OD_CHECK(o.global_batch % env.world_size == 0, "ddp-check: global batch ", o.global_batch,
           " is not divisible by the world size ", env.world_size);
  std::shared_ptr<ProcessGroup> pg;
  if (env.enabled()) pg = ProcessGroup::create(env, o.backend, std::chrono::seconds(o.timeout_s));
  // Ranks start from different weights on purpose: the broadcast must fix that.
  torch::manual_seed(o.seed + 1000 * env.rank);
  torch::nn::Sequential net(torch::nn::Linear(8, 16), torch::nn::Tanh(), torch::nn::Linear(16, 1));
  if (pg) broadcast_module(*pg, *net);
  torch::optim::SGD opt(net->parameters(), torch::optim::SGDOptions(0.05).momentum(0.9).nesterov(true));
  const int local = o.global_batch / env.world_size;
  auto gen_w = torch::linspace(-1, 1, 8).view({8, 1});
  for (int step = 0; step < o.steps; ++step) {
    if (env.rank == o.kill_rank && step == o.kill_after) {
      spdlog::warn("ddp-check: rank {} kills itself before step {}", env.rank, step);
      ::kill(::getpid(), SIGKILL);
    }
    torch::manual_seed(o.seed * 7919 + step);  // the same global batch on every rank
    auto x = torch::randn({o.global_batch, 8});
    auto y = torch::sin(x.mm(gen_w));
    auto xl = x.narrow(0, env.rank * local, local), yl = y.narrow(0, env.rank * local, local);
    opt.zero_grad();
    auto loss = torch::mse_loss(net->forward(xl), yl);
    loss.backward();
    if (pg) average_gradients(*pg, *net);
    opt.step();
  }
  if (pg) pg->barrier();
  if (env.is_main() && !o.out.empty()) {
    std::vector<torch::Tensor> flat;
    for (auto& p : net->parameters()) flat.push_back(p.detach().reshape({-1}));
    auto bytes = torch::pickle_save(torch::cat(flat));
    write_file_atomic(o.out, std::string(bytes.begin(), bytes.end()));
  }
}

}  // namespace omnidist::engine
