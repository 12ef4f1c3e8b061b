#include "omnidist/geometry/calibration.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <iomanip>
#include <set>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::geometry {
namespace {

// Image sides beyond this are a typo, not a camera (and must stay an int).
constexpr int kMaxImageSide = 1 << 16;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Reader {
  std::string file;

  [[noreturn]] void fail(const YAML::Node& n, const std::string& key, const std::string& msg) const {
    long line = n.IsDefined() ? long(n.Mark().line) + 1 : 0;
    throw InputError(file, line, "key '" + key + "': " + msg);
  }
  void only_keys(const YAML::Node& map, const std::string& prefix,
                 const std::set<std::string>& allowed) const {
    for (auto it = map.begin(); it != map.end(); ++it) {
      std::string k = it->first.as<std::string>();
      if (!allowed.count(k)) {
        std::string list;
        for (auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(it->first, prefix + k, "unknown key (expected one of: " + list + ")");
      }
    }
  }
  YAML::Node need(const YAML::Node& map, const std::string& k, const std::string& full) const {
    YAML::Node n = map[k];
    if (!n.IsDefined() || n.IsNull()) throw InputError(file, map.Mark().line + 1, "key '" + full + "': missing");
    return n;
  }
  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "expected a number");
    double v;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, key, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(n, key, "not a finite number");
    return v;
  }
  double positive(const YAML::Node& n, const std::string& key) const {
    double v = number(n, key);
    if (!(v > 0)) fail(n, key, "must be positive, got " + n.Scalar());
    return v;
  }
  std::vector<double> numbers(const YAML::Node& n, const std::string& key, size_t expect = 0) const {
    if (!n.IsSequence()) fail(n, key, "expected a list of numbers");
    std::vector<double> v;
    for (size_t i = 0; i < n.size(); ++i) v.push_back(number(n[i], key + "[" + std::to_string(i) + "]"));
    if (expect && v.size() != expect)
      fail(n, key, "expected " + std::to_string(expect) + " numbers, got " + std::to_string(v.size()));
    return v;
  }
};

void put_list(std::ostream& os, const std::vector<double>& v) {
  os << "[";
  for (size_t i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v[i];
  os << "]";
}

}  // namespace

Camera Calibration::camera() const { return camera(camera_height); }

Camera Calibration::camera(double h) const {
  Pose p = pose.value_or(Pose{});
  p.height = h;
  return Camera(lens, cx, cy, width, height, p);
}

Calibration Calibration::scaled(int nw, int nh) const {
  OD_CHECK(width > 0 && height > 0 && nw > 0 && nh > 0, "calibration scale: bad image size ", nw,
           "x", nh);
  double sx = double(nw) / width, sy = double(nh) / height;
  OD_CHECK(std::abs(sx - sy) <= 1e-6 * sx, "calibration scale: ", width, "x", height, " -> ", nw,
           "x", nh, " is not isotropic");
  Calibration c = *this;
  c.lens = lens.scaled(sx);
  c.cx = cx * sx;
  c.cy = cy * sy;
  c.width = nw;
  c.height = nh;
  return c;
}

static Calibration parse_calibration_impl(const std::string& text, const std::string& source);

Calibration parse_calibration(const std::string& text, const std::string& source) {
  try {
    return parse_calibration_impl(text, source);
  } catch (const YAML::Exception& e) {  // e.g. a list where a name belongs
    throw InputError(source, long(e.mark.line) + 1, std::string("invalid calibration: ") + e.msg);
  }
}

static Calibration parse_calibration_impl(const std::string& text, const std::string& source) {
  Reader rd{source};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, long(e.mark.line) + 1, std::string("invalid YAML: ") + e.msg);
  }
  if (!root.IsMap()) throw InputError(source, 0, "expected a mapping of calibration keys");
  rd.only_keys(root, "", {"image_size", "principal_point", "camera_height", "lens", "pose"});

  Calibration c;
  auto size = rd.numbers(rd.need(root, "image_size", "image_size"), "image_size", 2);
  for (double s : size)
    if (!(s >= 1 && s <= kMaxImageSide && s == std::floor(s)))  // an int, not 1e60 (UB in the cast)
      rd.fail(root["image_size"], "image_size", "expected two positive integers up to " + std::to_string(kMaxImageSide));
  c.width = int(size[0]);
  c.height = int(size[1]);
  auto pp = rd.numbers(rd.need(root, "principal_point", "principal_point"), "principal_point", 2);
  c.cx = pp[0];
  c.cy = pp[1];
  c.camera_height = rd.positive(rd.need(root, "camera_height", "camera_height"), "camera_height");

  YAML::Node lens = rd.need(root, "lens", "lens");
  if (!lens.IsMap()) rd.fail(lens, "lens", "expected a mapping");
  YAML::Node model_node = rd.need(lens, "model", "lens.model");
  LensModel model;
  try {
    model = lens_model_from_string(model_node.as<std::string>());
  } catch (const Error& e) {
    rd.fail(model_node, "lens.model", e.what());
  }
  try {
    if (model == LensModel::Table) {
      rd.only_keys(lens, "lens.", {"model", "theta_deg", "r_mm", "pixel_size_mm"});
      auto th = rd.numbers(rd.need(lens, "theta_deg", "lens.theta_deg"), "lens.theta_deg");
      auto r = rd.numbers(rd.need(lens, "r_mm", "lens.r_mm"), "lens.r_mm");
      double px = rd.positive(rd.need(lens, "pixel_size_mm", "lens.pixel_size_mm"), "lens.pixel_size_mm");
      for (double& t : th) t *= kDeg;
      c.lens = Lens::table(th, r, px);
    } else {
      std::set<std::string> keys{"model", "focal_px"};
      if (model == LensModel::KannalaBrandt) keys.insert("k");
      rd.only_keys(lens, "lens.", keys);
      double f = rd.positive(rd.need(lens, "focal_px", "lens.focal_px"), "lens.focal_px");
      switch (model) {
        case LensModel::Equidistant: c.lens = Lens::equidistant(f); break;
        case LensModel::Equisolid: c.lens = Lens::equisolid(f); break;
        case LensModel::Stereographic: c.lens = Lens::stereographic(f); break;
        case LensModel::Orthographic: c.lens = Lens::orthographic(f); break;
        case LensModel::KannalaBrandt: {
          auto k = rd.numbers(rd.need(lens, "k", "lens.k"), "lens.k", 4);
          c.lens = Lens::kannala_brandt(f, {k[0], k[1], k[2], k[3]});
          break;
        }
        case LensModel::Table: break;
      }
    }
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    rd.fail(lens, "lens", e.what());
  }

  if (YAML::Node pose = root["pose"]; pose.IsDefined() && !pose.IsNull()) {
    if (!pose.IsMap()) rd.fail(pose, "pose", "expected a mapping");
    rd.only_keys(pose, "pose.", {"pitch_deg", "roll_deg", "yaw_deg"});
    Pose p;
    p.height = c.camera_height;
    if (pose["pitch_deg"]) p.pitch = rd.number(pose["pitch_deg"], "pose.pitch_deg") * kDeg;
    if (pose["roll_deg"]) p.roll = rd.number(pose["roll_deg"], "pose.roll_deg") * kDeg;
    if (pose["yaw_deg"]) p.yaw = rd.number(pose["yaw_deg"], "pose.yaw_deg") * kDeg;
    c.pose = p;
  }
  return c;
}

Calibration read_calibration(const std::string& path) {
  return parse_calibration(read_file(path), path);
}

std::string format_calibration(const Calibration& c) {
  std::ostringstream os;
  os << std::setprecision(17);
  os << "# OmniDist calibration (docs/geometry.md): what the geometric baseline may know.\n";
  os << "image_size: [" << c.width << ", " << c.height << "]\n";
  os << "principal_point: [" << c.cx << ", " << c.cy << "]\n";
  os << "camera_height: " << c.camera_height << "\n";
  os << "lens:\n  model: " << to_string(c.lens.model()) << "\n";
  if (c.lens.model() == LensModel::Table) {
    std::vector<double> deg = c.lens.table_theta();
    for (double& d : deg) d /= kDeg;
    os << "  theta_deg: ";
    put_list(os, deg);
    os << "\n  r_mm: ";
    put_list(os, c.lens.table_r_mm());
    os << "\n  pixel_size_mm: " << c.lens.pixel_size_mm() << "\n";
  } else {
    os << "  focal_px: " << c.lens.focal() << "\n";
    if (c.lens.model() == LensModel::KannalaBrandt) {
      auto& k = c.lens.kb_coeffs();
      os << "  k: ";
      put_list(os, {k[0], k[1], k[2], k[3]});
      os << "\n";
    }
  }
  if (c.pose) {
    os << "pose:\n  pitch_deg: " << c.pose->pitch / kDeg << "\n  roll_deg: " << c.pose->roll / kDeg
       << "\n  yaw_deg: " << c.pose->yaw / kDeg << "\n";
  }
  return os.str();
}

void write_calibration(const std::string& path, const Calibration& c) {
  write_file_atomic(path, format_calibration(c));
}

}  // namespace omnidist::geometry
