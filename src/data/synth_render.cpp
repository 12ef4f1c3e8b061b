// Ray casting of synthetic fisheye scenes: per supersample a ray through the
// lens, tested against the objects' primitives (synth_trace.cpp) and the ground plane.
#include <algorithm>
#include <cmath>
#include <limits>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "omnidist/core/error.hpp"
#include "omnidist/data/synth.hpp"
#include "synth_internal.hpp"
#include "synth_trace.hpp"

namespace omnidist::data {
namespace {
using Eigen::Vector3d;
using synth_detail::Item;
using synth_detail::ItemHit;
using synth_detail::Hit;
using synth_detail::Part;
using synth_detail::scene_items;
using synth_detail::trace;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// ---- procedural textures -------------------------------------------------

inline uint32_t hash2(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = seed ^ (uint32_t(x) * 0x8da6b343u) ^ (uint32_t(y) * 0xd8163841u);
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return h;
}
inline double lattice(int32_t x, int32_t y, uint32_t s) { return (hash2(x, y, s) & 0xffffff) / 16777215.0; }

double value_noise(double x, double y, uint32_t s) {
  double fx = std::floor(x), fy = std::floor(y);
  int32_t ix = int32_t(fx), iy = int32_t(fy);
  double u = x - fx, v = y - fy;
  u = u * u * (3 - 2 * u);
  v = v * v * (3 - 2 * v);
  double a = lattice(ix, iy, s), b = lattice(ix + 1, iy, s), c = lattice(ix, iy + 1, s),
         d = lattice(ix + 1, iy + 1, s);
  return a + (b - a) * u + (c - a) * v + (a - b - c + d) * u * v;
}

// Fractal noise in [-0.5, 0.5] around 0; octaves finer than the ray footprint
// `fp` (same units as x, y) fade out instead of aliasing.
double fbm(double x, double y, uint32_t s, int octaves, double fp) {
  double sum = 0, amp = 0.5, freq = 1;
  for (int o = 0; o < octaves; ++o) {
    double q = fp * freq, w = std::clamp(2.0 - 4.0 * q, 0.0, 1.0);
    if (w <= 0) break;
    sum += w * amp * (value_noise(x * freq, y * freq, s + 977u * o) - 0.5);
    amp *= 0.5;
    freq *= 2;
  }
  return sum;
}

inline cv::Vec3f mix(const cv::Vec3f& a, const cv::Vec3f& b, double t) {
  float f = float(std::clamp(t, 0.0, 1.0));
  return a * (1 - f) + b * f;
}
inline double smoothstep(double a, double b, double x) {
  double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// ---- what each object covers ----------------------------------------------------

// Per scene object: the supersample box of the rays that meet it before the
// ground, their count, and how many of them see it first.
struct ExtentAccumulator {
  std::vector<int> x0, y0, x1, y1, full, visible;
  explicit ExtentAccumulator(size_t n)
      : x0(n, std::numeric_limits<int>::max()), y0(x0), x1(n, -1), y1(n, -1), full(n, 0), visible(n, 0) {}
  void add(int k, int x, int y) {
    x0[k] = std::min(x0[k], x), y0[k] = std::min(y0[k], y);
    x1[k] = std::max(x1[k], x), y1[k] = std::max(y1[k], y);
    ++full[k];
  }
  std::vector<SynthObjectExtent> extents(int ss) const {
    std::vector<SynthObjectExtent> out(full.size());
    const double inv = 1.0 / ss;
    for (size_t k = 0; k < out.size(); ++k) {
      out[k].full_samples = full[k];
      out[k].visible_samples = visible[k];
      if (full[k] > 0) out[k].full_box = {x0[k] * inv, y0[k] * inv, (x1[k] + 1) * inv, (y1[k] + 1) * inv};
    }
    return out;
  }
};

// ---- shading -------------------------------------------------------------------

struct Shader {
  const SynthScene& s;
  uint32_t seed;
  cv::Vec3f horizon, zenith, sun_rgb{1.0f, 0.96f, 0.88f};
  double ambient = 0.42;

  cv::Vec3f sky(const Vector3d& d) const {
    double up = std::max(0.0, -d.z());
    cv::Vec3f c = mix(horizon, zenith, std::sqrt(up));
    double sd = std::max(0.0, d.dot(s.sun));
    double s4 = sd * sd * sd * sd, s12 = s4 * s4 * s4;
    double disc = sd > 0.98 ? std::pow(sd, 400) : 0.0;  // 0.98^400 < 1e-3
    return c + sun_rgb * float(0.6 * disc + 0.15 * s12);
  }

  double shadow(const std::vector<Item>& items, double x, double y) const {
    // Soft blob shadow stretched away from the sun.
    double light = 1.0;
    double k = 1.0 / std::max(0.2, -s.sun.z());
    for (auto& it : items) {
      double ex = -s.sun.x() * k * 0.5 * it.top, ey = -s.sun.y() * k * 0.5 * it.top;
      double px = x - it.ground_c.x(), py = y - it.ground_c.y();
      double len2 = ex * ex + ey * ey;
      double qx = px - 0.5 * ex, qy = py - 0.5 * ey, reach = 0.5 * std::sqrt(len2) + 1.2 * it.ground_r;
      if (qx * qx + qy * qy > reach * reach) continue;
      double u = len2 > 0 ? std::clamp((px * ex + py * ey) / len2, 0.0, 1.0) : 0.0;
      double dist = std::hypot(px - u * ex, py - u * ey);
      double r = it.ground_r;
      if (dist < 1.2 * r) light *= 1 - 0.55 * (1 - smoothstep(0.5 * r, 1.2 * r, dist));
    }
    return light;
  }

  cv::Vec3f ground(const std::vector<Item>& items, const Vector3d& d, double t, double fp) const {
    double x = t * d.x(), y = t * d.y();
    double dist = std::hypot(x, y);
    cv::Vec3f c;
    auto grass = [&]() {
      double n1 = fbm(x / 3, y / 3, seed, 3, fp / 3), n2 = fbm(x * 6, y * 6, seed + 11, 3, fp * 6);
      cv::Vec3f g = mix({0.20f, 0.36f, 0.11f}, {0.36f, 0.50f, 0.17f}, 0.5 + 1.6 * n1);
      double dirt = smoothstep(0.12, 0.25, fbm(x / 9, y / 9, seed + 5, 2, fp / 9));
      g = mix(g, {0.42f, 0.35f, 0.22f}, 0.8 * dirt);
      return g * float(1 + 0.6 * n2);
    };
    auto asphalt = [&](float base) {
      double n1 = fbm(x / 2, y / 2, seed + 21, 3, fp / 2), n2 = fbm(x * 25, y * 25, seed + 23, 2, fp * 25);
      float v = float(base * (1 + 0.35 * n1 + 0.5 * n2));
      return cv::Vec3f(v, v, v * 1.03f);
    };
    switch (s.ground) {
      case SynthGround::Grass: c = grass(); break;
      case SynthGround::Asphalt: c = asphalt(0.36f); break;
      case SynthGround::Road: {
        // Two lanes centred at y = 0 and y = 3.5, sidewalks, then grass.
        if (y > -1.75 && y < 5.25) {
          c = asphalt(0.30f);
          double w = 0.07 + 0.5 * fp;  // widen thin markings with the footprint
          bool edge = std::abs(y + 1.6) < w || std::abs(y - 5.1) < w;
          bool centre = std::abs(y - 1.75) < w && std::fmod(std::abs(x), 6.0) < 3.0;
          if (edge || centre) c = mix(c, {0.85f, 0.85f, 0.82f}, 0.14 / (2 * w) + 0.3);
        } else if (y > -4.0 && y < 7.5) {
          c = asphalt(0.55f);
          double gx = std::abs(std::remainder(x, 0.5)), gy = std::abs(std::remainder(y, 0.5));
          if (fp < 0.05 && (gx < 0.015 || gy < 0.015)) c *= 0.8f;
        } else {
          c = grass();
        }
        break;
      }
      case SynthGround::Water: {
        double w = fbm(x / 7 + 0.3 * y / 7, y / 3, seed + 31, 4, fp / 3);
        cv::Vec3f water = mix({0.05f, 0.16f, 0.23f}, {0.10f, 0.26f, 0.33f}, 0.5 + 2 * w);
        double cosi = std::max(0.0, d.z());
        double m = 1 - cosi, fres = 0.02 + 0.98 * m * m * m * m * m;
        Vector3d refl(d.x(), d.y(), -d.z());
        cv::Vec3f lit_water = water * float(ambient + (1 - ambient) * -s.sun.z());
        cv::Vec3f cw = mix(lit_water, sky(refl), fres) * float(0.7 + 0.3 * shadow(items, x, y));
        return mix(cw, horizon, 1 - std::exp(-dist / s.haze_m));
      }
    }
    double lit = ambient + (1 - ambient) * (-s.sun.z()) * shadow(items, x, y);
    c *= float(lit);
    return mix(c, horizon, 1 - std::exp(-dist / s.haze_m));
  }

  cv::Vec3f object(const Part& p, const Vector3d& n) const {
    double lambert = std::max(0.0, n.dot(s.sun));
    double l2 = lambert * lambert, l8 = l2 * l2 * l2 * l2;
    return p.rgb * float(ambient + (1 - ambient) * lambert) + sun_rgb * float(0.08 * l8);
  }
};

// θ(r) look-up: sinθ/r and cosθ every 1/8 px (linear interpolation error
// ~1e-6 rad, far below a pixel; tested against Camera::world_to_pixel).
struct RadialLut {
  double r_fov = 0;  ///< radius of the image circle (pixels)
  double step = 0.125;
  int n = 0;
  std::vector<double> s, c, fp;  ///< sinθ/r, cosθ, radians per pixel (radial)
};

RadialLut make_radial_lut(const geometry::Lens& lens, double fov_deg) {
  RadialLut lut;
  const double theta_fov = std::min(0.5 * fov_deg * kPi / 180, lens.max_theta());
  lut.r_fov = lens.radius(theta_fov);
  lut.n = int(lut.r_fov / lut.step) + 3;
  lut.s.resize(size_t(lut.n));
  lut.c.resize(size_t(lut.n));
  lut.fp.resize(size_t(lut.n));
  for (int i = 0; i < lut.n; ++i) {
    double r = std::min(i * lut.step, lens.max_radius());
    double t = lens.theta(r);
    lut.s[i] = r > 0 ? std::sin(t) / r : 1.0 / lens.dradius(0.0);
    lut.c[i] = std::cos(t);
    lut.fp[i] = 1.0 / lens.dradius(t);
  }
  return lut;
}

// Casts the ss×ss sample rays of each pixel; labelled hits are written to `ids` (one entry per
// sample).
struct ImageTracer {
  const std::vector<Item>& items;
  const Shader& sh;
  const RadialLut& lut;
  const Eigen::Matrix3d& R;
  double cx, cy, h;  ///< principal point, camera height
  int ss;

  // Mean colour of pixel (i, j); `active` holds the items whose pixel box covers it.
  cv::Vec3f pixel(int i, int j, const std::vector<int>& active, cv::Mat1s& ids, ExtentAccumulator& ext,
                  std::vector<ItemHit>& met) const {
    const double inv = 1.0 / ss;
    cv::Vec3f sum(0, 0, 0);
    bool have_ground = false;
    cv::Vec3f ground_rgb;
    for (int b = 0; b < ss; ++b)
      for (int a = 0; a < ss; ++a) {
        double dx = i + (a + 0.5) * inv - cx, dy = j + (b + 0.5) * inv - cy;
        double r = std::sqrt(dx * dx + dy * dy);
        if (r > lut.r_fov) continue;  // outside the image circle: black
        double fi = r / lut.step;
        int k = std::min(int(fi), lut.n - 2);
        double w = fi - k;
        double sc = lut.s[k] + w * (lut.s[k + 1] - lut.s[k]);
        double cz = lut.c[k] + w * (lut.c[k + 1] - lut.c[k]);
        Vector3d d = R * Vector3d(dx * sc, dy * sc, cz);
        Hit hit = trace(items, active.data(), int(active.size()), d, met);
        double tg = d.z() > 1e-9 ? h / d.z() : kInf;
        for (const ItemHit& m : met)
          if (m.t < tg) ext.add(m.label, i * ss + a, j * ss + b);
        if (hit.t < tg) {
          const Item& it = items[hit.item];
          sum += sh.object(it.parts[hit.part], hit.n);
          if (it.label >= 0) ids(j * ss + b, i * ss + a) = int16_t(it.label), ++ext.visible[it.label];
        } else if (tg < 5e4) {
          if (!have_ground) {  // texture once per pixel; geometry per sample
            double fp = tg * (lut.fp[k] / ss) / std::max(d.z(), 0.05);
            ground_rgb = sh.ground(items, d, tg, fp);
            have_ground = true;
          }
          sum += ground_rgb;
        } else {
          sum += sh.sky(d);
        }
      }
    return sum * float(inv * inv);
  }

  // Linear colours of a W×H image; only items whose pixel box covers a pixel are traced there.
  cv::Mat3f image(int W, int H, cv::Mat1s& ids, ExtentAccumulator& ext) const {
    cv::Mat3f acc(H, W, cv::Vec3f(0, 0, 0));
    std::vector<int> row_items, active;
    std::vector<ItemHit> met;
    for (int j = 0; j < H; ++j) {
      row_items.clear();
      for (int k = 0; k < int(items.size()); ++k)
        if (j >= items[k].py0 && j <= items[k].py1) row_items.push_back(k);
      for (int i = 0; i < W; ++i) {
        active.clear();
        for (int k : row_items)
          if (i >= items[k].px0 && i <= items[k].px1) active.push_back(k);
        acc(j, i) = pixel(i, j, active, ids, ext, met);
      }
    }
    return acc;
  }
};

// Gentle vignetting and sensor noise (hash-based, deterministic), then RGB float -> BGR uint8.
void develop_image(const cv::Mat3f& acc, double cx, double cy, double r_fov, uint64_t texture_seed,
                   cv::Mat& image) {
  const int H = acc.rows, W = acc.cols;
  image.create(H, W, CV_8UC3);
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      double ux = i + 0.5 - cx, uy = j + 0.5 - cy;
      double r2 = std::min((ux * ux + uy * uy) / (r_fov * r_fov), 1.0);
      float vig = float(1 - 0.25 * r2 * r2);
      cv::Vec3f c = acc(j, i) * vig;
      cv::Vec3b& o = image.at<cv::Vec3b>(j, i);
      for (int ch = 0; ch < 3; ++ch) {
        double noise = ((hash2(i, j * 3 + ch, uint32_t(texture_seed >> 32)) & 0xffff) / 65535.0 - 0.5) * 4.0;
        o[2 - ch] = cv::saturate_cast<uint8_t>(c[ch] * 255.0 + noise);  // RGB -> BGR
      }
    }
}

}  // namespace

SynthRendered render_synth_scene(const SynthScene& s, int ss, bool keep_masks, int min_samples) {
  OD_CHECK(ss >= 1 && ss <= 8, "synth: supersample must be in 1..8, got ", ss);
  const geometry::Camera& cam = s.camera;
  const int W = cam.width(), H = cam.height();
  const double h = cam.pose().height;
  const Eigen::Matrix3d R = cam.rotation();
  const double cx = cam.cx(), cy = cam.cy();

  const std::vector<Item> items = scene_items(s, cam, h);
  const RadialLut lut = make_radial_lut(cam.lens(), s.fov_deg);
  Shader sh{s, uint32_t(s.texture_seed), {}, {}};
  sh.horizon = cv::Vec3f(0.78f, 0.83f, 0.88f);
  sh.zenith = cv::Vec3f(0.30f, 0.50f, 0.82f);

  cv::Mat1s ids(H * ss, W * ss, int16_t(-1));
  const ImageTracer tracer{items, sh, lut, R, cx, cy, h, ss};
  ExtentAccumulator ext(s.objects.size());
  const cv::Mat3f acc = tracer.image(W, H, ids, ext);

  SynthRendered out;
  develop_image(acc, cx, cy, lut.r_fov, s.texture_seed, out.image);
  out.objects = synth_detail::extract_silhouettes(s, ids, ss, keep_masks, min_samples);
  out.extents = ext.extents(ss);
  return out;
}

}  // namespace omnidist::data
