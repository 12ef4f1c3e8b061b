#pragma once
// Distributed data-parallel training on LibTorch's c10d: Gloo on CPU, NCCL
// when the LibTorch has CUDA, rendezvous through a TCPStore. Every process
// reads the usual variables (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR,
// MASTER_PORT), so torchrun-style launchers, SLURM or Kubernetes can start
// them; `omnidist train --nproc N` starts N on this machine (launcher.hpp).
#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

namespace omnidist::engine {

struct DistEnv {
  int rank = 0, world_size = 1, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool enabled() const { return world_size > 1; }
  bool is_main() const { return rank == 0; }
  /// From RANK/WORLD_SIZE/LOCAL_RANK/MASTER_ADDR/MASTER_PORT (absent = single process).
  static DistEnv from_env();
};

/// A process group (one per training process).
class ProcessGroup {
 public:
  /// backend: auto | gloo | nccl. Blocks until all ranks joined or `timeout`.
  static std::shared_ptr<ProcessGroup> create(const DistEnv& env, const std::string& backend,
                                              std::chrono::seconds timeout);
  ~ProcessGroup();
  int rank() const { return rank_; }
  int world_size() const { return world_; }
  const std::string& backend() const { return backend_; }
  /// In place, from `root` to all ranks.
  void broadcast(std::vector<torch::Tensor> tensors, int root = 0);
  /// In place sum, then divide by the world size (gradient averaging). Tensors
  /// are packed into flat buckets of about `bucket_mb` MiB; all buckets are in
  /// flight at once.
  void allreduce_mean(const std::vector<torch::Tensor>& tensors, double bucket_mb = 25.0);
  void allreduce_sum(torch::Tensor t);
  void barrier();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int rank_ = 0, world_ = 1;
  std::string backend_;
};

/// Broadcast every parameter and buffer of `m` from rank 0.
void broadcast_module(ProcessGroup& pg, torch::nn::Module& m);
/// Average the gradients of `m` over ranks (parameters without grad are skipped
/// consistently on all ranks by using zeros).
void average_gradients(ProcessGroup& pg, torch::nn::Module& m);
/// Average BatchNorm running statistics over ranks (SyncBN-equivalent statistics
/// at the sync points; not a per-batch synchronised normalisation).
void average_bn_stats(ProcessGroup& pg, torch::nn::Module& m);

}  // namespace omnidist::engine
