#pragma once
// The CPU a run ran on, for the files that report figures (metrics.json, the
// ablation manifest and report header): figures depend on it (docs/performance.md).
#include <string>

namespace omnidist {

/// "AMD EPYC 7B13" (/proc/cpuinfo's model name), "unknown" where not readable.
std::string cpu_model_name();
/// The widest vector ISA the CPU has, as the speed and bf16 paths care:
/// "amx" (AMX-BF16), "avx512_bf16", "avx512", "avx2", or "baseline".
std::string cpu_isa();

}  // namespace omnidist
