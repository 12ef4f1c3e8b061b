#include "omnidist/model/precision.hpp"

#include <fmt/format.h>

#include <dlfcn.h>

#include <cstdlib>

#include "omnidist/core/error.hpp"

namespace omnidist::model {

Precision parse_precision(const std::string& s) {
  if (s == "fp32" || s == "float32" || s == "float") return Precision::kFP32;
  if (s == "bf16" || s == "bfloat16") return Precision::kBF16;
  if (s == "fp16" || s == "float16" || s == "half") return Precision::kFP16;
  if (s == "int8") return Precision::kINT8;
  throw Error("unknown precision '" + s + "' (use auto, fp32, bf16, fp16 or int8)");
}

const char* precision_name(Precision p) {
  switch (p) {
    case Precision::kFP32: return "fp32";
    case Precision::kBF16: return "bf16";
    case Precision::kFP16: return "fp16";
    case Precision::kINT8: return "int8";
  }
  return "?";
}

namespace {

// oneDNN's dnnl_cpu_isa_t values (oneDNN 2.x, dnnl_types.h); the library
// ships without headers on Debian, so the symbol is looked up at run time.
std::string onednn_isa_name(int isa) {
  switch (isa) {
    case 0x1: return "sse41";
    case 0x3: return "avx";
    case 0x7: return "avx2";
    case 0x407: return "avx2_vnni";
    case 0x27: return "avx512_core";
    case 0x67: return "avx512_core_vnni";
    case 0xe7: return "avx512_core_bf16";
    case 0x3e7: return "avx512_core_amx";
    default: return fmt::format("isa 0x{:x}", isa);
  }
}

std::string onednn_effective_isa() {
  // Already loaded by LibTorch (libdnnl.so.2) in a CPU build; RTLD_DEFAULT
  // finds it without linking against it.
  using Fn = int (*)();
  auto fn = reinterpret_cast<Fn>(dlsym(RTLD_DEFAULT, "dnnl_get_effective_cpu_isa"));
  return fn ? onednn_isa_name(fn()) : std::string();
}

}  // namespace

bool CpuBf16Support::onednn_isa_lacks_bf16(const std::string& isa) {
  return isa == "sse41" || isa == "avx" || isa == "avx2" || isa == "avx2_vnni" || isa == "avx512_core" ||
         isa == "avx512_core_vnni";
}

CpuBf16Support detect_cpu_bf16() {
  CpuBf16Support s;
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  s.avx512_bf16 = __builtin_cpu_supports("avx512bf16");
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11
  s.amx_bf16 = __builtin_cpu_supports("amx-bf16");
#endif
#endif
  s.onednn_isa = onednn_effective_isa();
  if (const char* e = std::getenv("OMNIDIST_CPU_BF16")) {
    const std::string v = e;
    if (v == "0") s.avx512_bf16 = s.amx_bf16 = false;
    if (v == "1") s.avx512_bf16 = s.claimed = true;
  }
  return s;
}

PrecisionChoice resolve_precision(const std::string& setting, const PrecisionTarget& t) {
  PrecisionChoice c;
  const std::string isa = t.cpu.onednn_isa.empty() ? "" : " (oneDNN ISA " + t.cpu.onednn_isa + ")";
  if (setting == "auto") {
    if (t.cuda) {
      c.precision = t.cuda_bf16 ? Precision::kBF16 : Precision::kFP32;
      c.reason = t.cuda_bf16 ? "auto: bf16, the GPU supports bf16 natively"
                             : "auto: fp32, the GPU lacks native bf16 (use fp16 explicitly if wanted)";
    } else {
      c.precision = t.cpu.native() ? Precision::kBF16 : Precision::kFP32;
      const bool capped = (t.cpu.avx512_bf16 || t.cpu.amx_bf16) && !t.cpu.native();
      c.reason = t.cpu.native() ? std::string("auto: bf16, the CPU has ") +
                                      (t.cpu.amx_bf16 ? "AMX-BF16" : "AVX512-BF16") + isa
                 : capped ? "auto: fp32, oneDNN is capped below the CPU's bf16 instructions (ONEDNN_MAX_CPU_ISA)" + isa
                          : "auto: fp32, the CPU has no native bf16" + isa;
    }
    return c;
  }
  c.precision = parse_precision(setting);
  if (c.precision == Precision::kINT8) {
    if (t.cuda) throw Error("precision int8 is for the CPU; on a GPU run the int8 ONNX export through TensorRT");
    if (!t.cpu_int8) {
      c.precision = Precision::kFP32;
      c.reason = "int8 requested, but " + t.int8_reason + ": running fp32" + isa;
    } else {
      c.reason = "int8: as configured (oneDNN int8 convolutions)" + isa;
    }
    return c;
  }
  if (c.precision == Precision::kFP16 && !t.cuda)
    throw Error("precision fp16 is for CUDA only; on the CPU use bf16 (or auto)");
  c.reason = std::string(precision_name(c.precision)) + ": as configured";
  if (c.precision == Precision::kBF16 && !t.cuda && !t.cpu.native())
    c.reason += ", but this CPU has no native bf16: emulated, slower than fp32" + isa;
  else if (!t.cuda)
    c.reason += isa;
  return c;
}

}  // namespace omnidist::model
