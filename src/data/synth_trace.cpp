// Ray tests of the synthetic renderer: the scene's primitives in world
// coordinates relative to the camera, culled by the pixels their bounding
// spheres can cover.
#include <algorithm>
#include <cmath>
#include <limits>
#include <Eigen/Geometry>

#include "synth_trace.hpp"

namespace omnidist::data::synth_detail {
namespace {
using Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// Conservative pixel box of an item: its bounding sphere's cone of directions,
// 48 cone-boundary rays projected through the lens, plus a margin. Returns
// false when the cone cannot be projected (then every pixel is tested).
bool cull_box(const geometry::Camera& cam, Item& it) {
  double dist = it.bc.norm(), rho = std::sqrt(it.br2);
  if (dist <= rho * 1.0001) return false;
  Vector3d c = cam.rotation().transpose() * (it.bc / dist);
  double alpha = std::asin(rho / dist);
  Vector3d e1 = c.unitOrthogonal(), e2 = c.cross(e1);
  double x0 = kInf, y0 = kInf, x1 = -kInf, y1 = -kInf;
  auto add = [&](const Vector3d& d) {
    auto p = cam.ray_camera_to_pixel(d);
    if (!p) return false;
    x0 = std::min(x0, p->x()), y0 = std::min(y0, p->y());
    x1 = std::max(x1, p->x()), y1 = std::max(y1, p->y());
    return true;
  };
  for (int k = 0; k < 48; ++k) {
    double b = 2 * kPi * k / 48;
    if (!add(std::cos(alpha) * c + std::sin(alpha) * (std::cos(b) * e1 + std::sin(b) * e2))) return false;
  }
  if (std::acos(std::clamp(c.z(), -1.0, 1.0)) <= alpha) {  // cone holds the optical axis
    x0 = std::min(x0, cam.cx()), y0 = std::min(y0, cam.cy());
    x1 = std::max(x1, cam.cx()), y1 = std::max(y1, cam.cy());
  }
  double m = 2.0 + 0.02 * std::max(x1 - x0, y1 - y0);  // sagitta between samples
  it.px0 = int(std::floor(x0 - m)), it.py0 = int(std::floor(y0 - m));
  it.px1 = int(std::ceil(x1 + m)), it.py1 = int(std::ceil(y1 + m));
  return true;
}

Part make_part(const SynthPart& p, double h) {
  Part q;
  q.shape = p.shape;
  q.rgb = p.rgb;
  q.r = p.radius;
  q.r2 = p.radius * p.radius;
  if (p.shape == SynthShape::Sphere) {
    q.c = Vector3d(p.centre.x(), p.centre.y(), h - p.z0);
  } else {
    q.zt = h - p.z1;
    q.zb = h - p.z0;
    q.c = Vector3d(p.centre.x(), p.centre.y(), 0.5 * (q.zt + q.zb));
    q.cy = std::cos(p.yaw);
    q.sy = std::sin(p.yaw);
    q.hl = p.half_length;
    q.hw = p.half_width;
    q.hh = 0.5 * (q.zb - q.zt);
  }
  return q;
}

Item make_item(const std::vector<SynthPart>& parts, int label, double h) {
  Item it;
  it.label = label;
  Eigen::Vector2d c(0, 0);
  for (auto& p : parts) c += p.centre;
  c /= double(parts.size());
  double rb = 0, top = 0;
  for (auto& p : parts) {
    it.parts.push_back(make_part(p, h));
    double e = p.shape == SynthShape::Box ? std::hypot(p.half_length, p.half_width) : p.radius;
    rb = std::max(rb, (p.centre - c).norm() + e);
    top = std::max(top, p.shape == SynthShape::Sphere ? p.z0 + p.radius : p.z1);
  }
  it.bc = Vector3d(c.x(), c.y(), h - 0.5 * top);
  it.br2 = rb * rb + 0.25 * top * top + 1e-6;
  it.bc2 = it.bc.squaredNorm();
  it.ground_c = c;
  it.ground_r = rb;
  it.top = top;
  return it;
}

// Each returns the entry distance along d (from the origin) and the normal.
bool hit_cylinder(const Part& p, const Vector3d& d, double& t, Vector3d& n) {
  double a = d.x() * d.x() + d.y() * d.y();
  double best = kInf;
  if (a > 1e-14) {
    double b = d.x() * p.c.x() + d.y() * p.c.y();
    double c = p.c.x() * p.c.x() + p.c.y() * p.c.y() - p.r2;
    double disc = b * b - a * c;
    if (disc < 0) return false;
    double t0 = (b - std::sqrt(disc)) / a;
    double z = t0 * d.z();
    if (t0 > 0 && z >= p.zt && z <= p.zb) {
      best = t0;
      n = Vector3d((t0 * d.x() - p.c.x()) / p.r, (t0 * d.y() - p.c.y()) / p.r, 0);
    }
  }
  if (best == kInf && d.z() != 0) {  // top cap
    double tc = p.zt / d.z();
    double x = tc * d.x() - p.c.x(), y = tc * d.y() - p.c.y();
    if (tc > 0 && x * x + y * y <= p.r2) {
      best = tc;
      n = Vector3d(0, 0, -1);
    }
  }
  if (best == kInf) return false;
  t = best;
  return true;
}

bool hit_sphere(const Part& p, const Vector3d& d, double& t, Vector3d& n) {
  double b = d.dot(p.c), c = p.c.squaredNorm() - p.r2, disc = b * b - c;
  if (disc < 0) return false;
  double t0 = b - std::sqrt(disc);
  if (t0 <= 0) return false;
  t = t0;
  n = (t0 * d - p.c) / p.r;
  return true;
}

bool hit_box(const Part& p, const Vector3d& d, double& t, Vector3d& n) {
  // Ray origin (the camera) and direction in the box frame.
  Vector3d o(-p.c.x(), -p.c.y(), -p.c.z());
  double ox = p.cy * o.x() + p.sy * o.y(), oy = -p.sy * o.x() + p.cy * o.y(), oz = o.z();
  double dx = p.cy * d.x() + p.sy * d.y(), dy = -p.sy * d.x() + p.cy * d.y(), dz = d.z();
  double lo = 0, hi = kInf;
  int axis = -1;
  double sign = 0;
  const double e[3] = {p.hl, p.hw, p.hh}, oo[3] = {ox, oy, oz}, dd[3] = {dx, dy, dz};
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dd[k]) < 1e-15) {
      if (std::abs(oo[k]) > e[k]) return false;
      continue;
    }
    double t1 = (-e[k] - oo[k]) / dd[k], t2 = (e[k] - oo[k]) / dd[k];
    double s = -1;
    if (t1 > t2) std::swap(t1, t2), s = 1;
    if (t1 > lo) lo = t1, axis = k, sign = s;
    hi = std::min(hi, t2);
    if (lo > hi) return false;
  }
  if (axis < 0) return false;  // camera inside the box
  t = lo;
  Vector3d ln(0, 0, 0);
  ln[axis] = sign;
  n = Vector3d(p.cy * ln.x() - p.sy * ln.y(), p.sy * ln.x() + p.cy * ln.y(), ln.z());
  return true;
}

}  // namespace

std::vector<Item> scene_items(const SynthScene& s, const geometry::Camera& cam, double h) {
  std::vector<Item> items;
  for (size_t k = 0; k < s.objects.size(); ++k) items.push_back(make_item(s.objects[k].parts, int(k), h));
  if (!s.props.empty()) items.push_back(make_item(s.props, -1, h));
  for (auto& it : items)
    if (!cull_box(cam, it)) it.px0 = 0, it.py0 = 0, it.px1 = cam.width(), it.py1 = cam.height();
  return items;
}

Hit trace(const std::vector<Item>& items, const int* active, int n_active, const Vector3d& d,
          std::vector<ItemHit>& met) {
  Hit h;
  met.clear();
  for (int a = 0; a < n_active; ++a) {
    const int i = active[a];
    const Item& it = items[i];
    double b = d.dot(it.bc), c = it.bc2 - it.br2;
    if (c > 0 && (b < 0 || b * b < c)) continue;  // misses the bounding sphere
    double t_item = kInf;
    for (size_t k = 0; k < it.parts.size(); ++k) {
      const Part& p = it.parts[k];
      double t;
      Vector3d n;
      bool ok = p.shape == SynthShape::Cylinder ? hit_cylinder(p, d, t, n)
                : p.shape == SynthShape::Sphere ? hit_sphere(p, d, t, n)
                                                : hit_box(p, d, t, n);
      if (!ok) continue;
      t_item = std::min(t_item, t);
      if (t < h.t) {
        h.t = t;
        h.n = n;
        h.item = i;
        h.part = int(k);
      }
    }
    if (it.label >= 0 && t_item < kInf) met.push_back({it.label, t_item});
  }
  return h;
}

}  // namespace omnidist::data::synth_detail
