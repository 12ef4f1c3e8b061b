#pragma once
// Numeric precision of a model's forward/backward pass (`train.precision`,
// `precision`, `--precision`): fp32, bf16 (CPU with native bf16 or CUDA
// Ampere+), fp16 (CUDA only), int8 (CPU inference through oneDNN's int8
// convolutions, model/int8_model.hpp), or `auto`, which picks bf16 where the
// hardware runs it natively and fp32 elsewhere. No torch here: the choice is made from
// plain facts about the machine so that it can be tested with made-up ones.
#include <string>

namespace omnidist::model {

enum class Precision { kFP32, kBF16, kFP16, kINT8 };

/// "fp32" | "bf16" | "fp16" | "int8" (also "float32", "bfloat16", "float16"); throws on
/// anything else ("auto" is resolved by resolve_precision, not here).
Precision parse_precision(const std::string& s);
const char* precision_name(Precision p);

/// What the CPU offers for bf16, detected at run time.
struct CpuBf16Support {
  bool avx512_bf16 = false;  ///< AVX512-BF16 (vdpbf16ps): oneDNN's native bf16 convolutions
  bool amx_bf16 = false;     ///< AMX tiles (Sapphire Rapids and later)
  std::string onednn_isa;    ///< oneDNN's effective ISA ("avx512_core_bf16", ...), "" if unknown
  bool claimed = false;      ///< OMNIDIST_CPU_BF16=1: native whatever the rest says
  /// The CPU has bf16 instructions and oneDNN may use them: an ISA capped
  /// below them (ONEDNN_MAX_CPU_ISA=AVX2) computes bf16 emulated, as a CPU
  /// without them does.
  bool native() const { return claimed || ((avx512_bf16 || amx_bf16) && !onednn_isa_lacks_bf16(onednn_isa)); }
  /// oneDNN at this ISA has no native bf16 (sse41, avx, avx2, avx2_vnni,
  /// avx512_core); "" (unknown: a LibTorch that links oneDNN statically) is not known to lack it.
  static bool onednn_isa_lacks_bf16(const std::string& isa);
};

/// Reads CPUID (and oneDNN's effective ISA when the library is loaded).
/// `OMNIDIST_CPU_BF16=0` makes the CPU look as if it had no native bf16 (to
/// test and to force fp32 under `auto`); `=1` claims it.
CpuBf16Support detect_cpu_bf16();

/// The device a precision is resolved for.
struct PrecisionTarget {
  bool cuda = false;
  bool cuda_bf16 = false;  ///< the GPU runs bf16 natively (compute capability >= 8.0)
  CpuBf16Support cpu;
  bool cpu_int8 = false;    ///< oneDNN runs int8 convolutions here (model/int8_conv.hpp int8_available)
  std::string int8_reason;  ///< why not, when cpu_int8 is false
};

struct PrecisionChoice {
  Precision precision = Precision::kFP32;
  std::string reason;  ///< one line for the log: what was chosen and why
};

/// `setting`: "auto" | "fp32" | "bf16" | "fp16". Explicit settings are taken
/// as given except fp16 on a CPU (an error: no fast fp16 kernels there) and
/// bf16 on a CPU without native bf16 (allowed, but the reason says it is slow).
/// int8 is for inference on the CPU: an error on CUDA (GPUs run int8 through
/// TensorRT from the QDQ ONNX export), fp32 with the reason where oneDNN has
/// no int8 kernels for this CPU.
PrecisionChoice resolve_precision(const std::string& setting, const PrecisionTarget& target);

}  // namespace omnidist::model
