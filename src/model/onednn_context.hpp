#pragma once
// What the fused conv + activation path (fused_conv.cpp) and the int8 path
// (int8_conv.cpp) share: their on/off switch from the environment and, with
// oneDNN's headers, the CPU engine, the stream and the activation post-op.
// Private to src/model.
#include <atomic>
#include <cstdlib>
#include <string>

#include "omnidist/model/modules.hpp"

#ifdef OMNIDIST_HAVE_ONEDNN
#include <oneapi/dnnl/dnnl.hpp>
#endif

namespace omnidist::model::onednn {

/// Read once: on unless the environment variable `name` is "0".
inline bool switch_from_env(const char* name) {
  const char* e = std::getenv(name);
  return !(e && std::string(e) == "0");
}

#ifdef OMNIDIST_HAVE_ONEDNN
dnnl::engine& cpu_engine();  ///< one per process
dnnl::stream& cpu_stream();  ///< one per thread
/// `kind` (slope for LeakyReLU) as an eltwise post-op after what `po` holds.
void append_activation(dnnl::post_ops& po, Activation::Kind kind, double slope);
#endif

}  // namespace omnidist::model::onednn
