// Checkpoint loader (model/checkpoint.cpp): arbitrary bytes as a .ckpt file.
// Accepted files must pass the content checksum, so only bytes the saver
// wrote (or a preimage of the hash) get past it.
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "fuzz_common.hpp"
#include "omnidist/model/checkpoint.hpp"

// OMNIDIST_FUZZ_WRITE_SEED=<file>: write a small valid checkpoint there and
// exit (bench/fuzz.sh makes the seed corpus this way).
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* out = std::getenv("OMNIDIST_FUZZ_WRITE_SEED")) {
    omnidist::model::Checkpoint c;
    c.model["m.0.weight"] = torch::arange(6, torch::kFloat32).reshape({2, 3});
    c.model["m.0.bias"] = torch::zeros({2});
    c.epoch = 1;
    c.config_yaml = "train: {epochs: 2}\n";
    c.tensors["rng"] = torch::zeros({4}, torch::kUInt8);
    c.strings["scheduler"] = "cosine";
    c.scalars["best_fitness"] = 0.5;
    omnidist::model::save_checkpoint(out, c);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace omnidist;
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("omnidist_fuzz_ckpt." + std::to_string(::getpid()))).string();
  { std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), size); }
  return fuzz::run_guarded([&] { model::load_checkpoint(path); });
}
