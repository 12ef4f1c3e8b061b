#pragma once
// The official YOLOv7 model YAML schema, parsed without LibTorch:
//   nc, depth_multiple, width_multiple, anchors, backbone, head
// where backbone/head are lists of [from, number, module, args].
#include <string>
#include <vector>

namespace omnidist::model {

/// One `[from, number, module, args]` row. `args` keep their YAML spelling
/// ("256", "None", "nn.LeakyReLU(0.1)", "nc", "anchors", "'nearest'").
struct LayerSpec {
  std::vector<int> from;  ///< as written: -1 = previous layer, >= 0 absolute
  int number = 1;
  std::string module;
  std::vector<std::string> args;
  int line = 0;  ///< 1-based line in the YAML file (0 when unknown)
};

struct ModelSpec {
  std::string source;  ///< file the spec came from (for error messages)
  int nc = 80;
  double depth_multiple = 1.0;
  double width_multiple = 1.0;
  std::vector<std::vector<double>> anchors;  ///< per level: w0,h0,w1,h1,... in pixels
  std::vector<LayerSpec> layers;             ///< backbone then head
  int backbone_size = 0;                     ///< number of backbone rows
};

/// Parses a model YAML file; errors (omnidist::InputError) name the file and
/// line of the offending row.
ModelSpec load_model_spec(const std::string& path);
/// Same, from YAML text; `source` names it in errors.
ModelSpec parse_model_spec(const std::string& yaml_text, const std::string& source);

/// Finds a model YAML: `cfg` itself if it exists, else `configs/models/<cfg>`
/// and `configs/models/<cfg>.yaml` relative to the working directory and to
/// the source tree. Throws naming every place it looked.
std::string resolve_model_cfg(const std::string& cfg);

}  // namespace omnidist::model
