#include "omnidist/engine/distributed.hpp"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef USE_C10D_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

#include <cstdlib>

#include "omnidist/core/error.hpp"

namespace omnidist::engine {

namespace {
int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  try {
    return std::stoi(v);
  } catch (...) {
    throw Error(std::string("environment variable ") + name + "='" + v + "' is not an integer");
  }
}
}  // namespace

DistEnv DistEnv::from_env() {
  DistEnv e;
  e.world_size = env_int("WORLD_SIZE", 1);
  e.rank = env_int("RANK", 0);
  e.local_rank = env_int("LOCAL_RANK", e.rank);
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a) e.master_addr = a;
  e.master_port = env_int("MASTER_PORT", 29500);
  OD_CHECK(e.world_size >= 1 && e.rank >= 0 && e.rank < e.world_size, "bad RANK=", e.rank,
           " / WORLD_SIZE=", e.world_size);
  return e;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
#ifdef USE_C10D_NCCL
  c10::intrusive_ptr<c10d::ProcessGroupNCCL> nccl;
#endif
  template <typename F>
  auto call(F&& f) {
#ifdef USE_C10D_NCCL
    if (nccl) return f(*nccl);
#endif
    return f(*gloo);
  }
};

ProcessGroup::~ProcessGroup() = default;

std::shared_ptr<ProcessGroup> ProcessGroup::create(const DistEnv& env, const std::string& backend_in,
                                                   std::chrono::seconds timeout) {
  auto pg = std::shared_ptr<ProcessGroup>(new ProcessGroup());
  pg->impl_ = std::make_unique<Impl>();
  pg->rank_ = env.rank;
  pg->world_ = env.world_size;
  std::string backend = backend_in;
  if (backend == "auto") backend = torch::cuda::is_available() ? "nccl" : "gloo";
  pg->backend_ = backend;
  c10d::TCPStoreOptions so;
  so.port = static_cast<uint16_t>(env.master_port);
  so.isServer = env.rank == 0;
  so.numWorkers = env.world_size;
  so.waitWorkers = true;
  so.timeout = std::chrono::duration_cast<std::chrono::milliseconds>(timeout);
  try {
    pg->impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
  } catch (const std::exception& e) {
    throw Error("distributed rendezvous at " + env.master_addr + ":" + std::to_string(env.master_port) +
                " failed for rank " + std::to_string(env.rank) + " within " + std::to_string(timeout.count()) +
                " s: " + e.what());
  }
  auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(timeout);
  if (backend == "gloo") {
    auto opts = c10d::ProcessGroupGloo::Options::create(ms);
    opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(env.master_addr));
    opts->threads = 2;
    try {
      pg->impl_->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(pg->impl_->store, env.rank, env.world_size, opts);
    } catch (const c10::Error& e) {
      throw Error("distributed rendezvous (gloo, rank " + std::to_string(env.rank) + " of " +
                  std::to_string(env.world_size) + " at " + env.master_addr + ":" + std::to_string(env.master_port) +
                  ") did not complete within " + std::to_string(timeout.count()) +
                  " s: " + e.what_without_backtrace());
    }
  } else if (backend == "nccl") {
#ifdef USE_C10D_NCCL
    auto opts = c10d::ProcessGroupNCCL::Options::create();
    opts->timeout = ms;
    pg->impl_->nccl = c10::make_intrusive<c10d::ProcessGroupNCCL>(pg->impl_->store, env.rank, env.world_size, opts);
#else
    throw ConfigError("distributed.backend", "nccl requested but this LibTorch was built without NCCL");
#endif
  } else {
    throw ConfigError("distributed.backend", "unknown backend '" + backend + "' (auto|gloo|nccl)");
  }
  return pg;
}

void ProcessGroup::broadcast(std::vector<torch::Tensor> tensors, int root) {
  for (auto& t : tensors) {
    std::vector<at::Tensor> v{t};
    c10d::BroadcastOptions o;
    o.rootRank = root;
    impl_->call([&](auto& g) { return g.broadcast(v, o); })->wait();
  }
}

void ProcessGroup::allreduce_sum(torch::Tensor t) {
  std::vector<at::Tensor> v{t};
  impl_->call([&](auto& g) { return g.allreduce(v); })->wait();
}

void ProcessGroup::allreduce_mean(const std::vector<torch::Tensor>& tensors, double bucket_mb) {
  if (tensors.empty()) return;
  const int64_t cap = std::max<int64_t>(1, static_cast<int64_t>(bucket_mb * 1024 * 1024 / 4));
  // Bucket by order and dtype/device; flatten each bucket into one buffer.
  struct Bucket {
    std::vector<torch::Tensor> parts;
    torch::Tensor flat;
    c10::intrusive_ptr<c10d::Work> work;
  };
  std::vector<Bucket> buckets;
  int64_t cur = 0;
  for (auto& t : tensors) {
    if (buckets.empty() || cur + t.numel() > cap || buckets.back().parts.front().scalar_type() != t.scalar_type() ||
        buckets.back().parts.front().device() != t.device()) {
      buckets.emplace_back();
      cur = 0;
    }
    buckets.back().parts.push_back(t);
    cur += t.numel();
  }
  for (auto& b : buckets) {
    std::vector<torch::Tensor> flat;
    for (auto& p : b.parts) flat.push_back(p.reshape({-1}));
    b.flat = torch::cat(flat);
    std::vector<at::Tensor> v{b.flat};
    b.work = impl_->call([&](auto& g) { return g.allreduce(v); });  // all in flight together
  }
  for (auto& b : buckets) {
    b.work->wait();
    b.flat.div_(world_);
    int64_t off = 0;
    for (auto& p : b.parts) {
      p.copy_(b.flat.narrow(0, off, p.numel()).view_as(p));
      off += p.numel();
    }
  }
}

void ProcessGroup::barrier() {
  impl_->call([&](auto& g) { return g.barrier(); })->wait();
}

void broadcast_module(ProcessGroup& pg, torch::nn::Module& m) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> ts;
  for (auto& p : m.parameters(true)) ts.push_back(p.data());
  for (auto& b : m.buffers(true)) ts.push_back(b);
  // Pack into buckets with a sum-allreduce trick would change values; broadcast each.
  pg.broadcast(ts, 0);
}

void average_gradients(ProcessGroup& pg, torch::nn::Module& m) {
  std::vector<torch::Tensor> grads;
  for (auto& p : m.parameters(true)) {
    if (!p.requires_grad()) continue;
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.mutable_grad());
  }
  pg.allreduce_mean(grads);
}

void average_bn_stats(ProcessGroup& pg, torch::nn::Module& m) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> stats;
  for (auto& item : m.named_buffers(true)) {
    const auto& k = item.key();
    if (k.find("running_mean") != std::string::npos || k.find("running_var") != std::string::npos)
      stats.push_back(item.value());
  }
  pg.allreduce_mean(stats);
}

}  // namespace omnidist::engine
