#include "omnidist/geometry/lens.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "omnidist/core/error.hpp"

namespace omnidist::geometry {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Solve g(x) = target for an increasing g on [lo, hi] (g(lo) <= target <= g(hi)):
// Newton steps, falling back to bisection whenever a step leaves the bracket.
template <typename G, typename DG>
double solve_increasing(G g, DG dg, double target, double lo, double hi, double x) {
  x = std::clamp(x, lo, hi);
  for (int it = 0; it < 200; ++it) {
    double fx = g(x) - target;
    if (fx == 0.0) return x;
    if (fx > 0) hi = x; else lo = x;
    double d = dg(x);
    double nx = (d > 0 && std::isfinite(d)) ? x - fx / d : 0.5 * (lo + hi);
    if (!(nx > lo && nx < hi)) nx = 0.5 * (lo + hi);
    if (std::abs(nx - x) <= 1e-16 * std::max(1.0, std::abs(x)) || hi - lo <= 1e-300) return nx;
    x = nx;
  }
  return x;
}

}  // namespace

std::string to_string(LensModel m) {
  switch (m) {
    case LensModel::Equidistant: return "equidistant";
    case LensModel::Equisolid: return "equisolid";
    case LensModel::Stereographic: return "stereographic";
    case LensModel::Orthographic: return "orthographic";
    case LensModel::KannalaBrandt: return "kannala_brandt";
    case LensModel::Table: return "table";
  }
  return "?";
}

LensModel lens_model_from_string(const std::string& n) {
  for (auto m : {LensModel::Equidistant, LensModel::Equisolid, LensModel::Stereographic,
                 LensModel::Orthographic, LensModel::KannalaBrandt, LensModel::Table})
    if (to_string(m) == n) return m;
  throw Error("unknown lens model '" + n +
              "' (expected equidistant, equisolid, stereographic, orthographic, "
              "kannala_brandt or table)");
}

Lens::Lens() : model_(LensModel::Equidistant), f_(1.0), max_theta_(kPi), max_r_(kPi) {}

static void check_focal(double f) {
  OD_CHECK(std::isfinite(f) && f > 0, "lens focal length must be positive, got ", f);
}

Lens Lens::equidistant(double f) {
  check_focal(f);
  Lens l;
  l.model_ = LensModel::Equidistant;
  l.f_ = f;
  l.max_theta_ = kPi;
  l.max_r_ = f * kPi;
  return l;
}

Lens Lens::equisolid(double f) {
  check_focal(f);
  Lens l = equidistant(f);
  l.model_ = LensModel::Equisolid;
  l.max_theta_ = kPi;
  l.max_r_ = 2 * f;
  return l;
}

Lens Lens::stereographic(double f) {
  check_focal(f);
  Lens l = equidistant(f);
  l.model_ = LensModel::Stereographic;
  l.max_theta_ = 0.999 * kPi;
  l.max_r_ = 2 * f * std::tan(0.5 * l.max_theta_);
  return l;
}

Lens Lens::orthographic(double f) {
  check_focal(f);
  Lens l = equidistant(f);
  l.model_ = LensModel::Orthographic;
  l.max_theta_ = 0.5 * kPi;
  l.max_r_ = f;
  return l;
}

Lens Lens::kannala_brandt(double f, std::array<double, 4> k) {
  check_focal(f);
  for (double c : k) OD_CHECK(std::isfinite(c), "Kannala-Brandt coefficient is not finite");
  Lens l = equidistant(f);
  l.model_ = LensModel::KannalaBrandt;
  l.k_ = k;
  // Validity ends where the polynomial stops increasing (or at π).
  const int n = 4000;
  double prev = 0.0;
  l.max_theta_ = kPi;
  for (int i = 1; i <= n; ++i) {
    double t = kPi * i / n;
    if (!(l.dradius_unchecked(t) > 0)) {
      double lo = prev, hi = t;
      for (int it = 0; it < 100; ++it) {
        double m = 0.5 * (lo + hi);
        if (l.dradius_unchecked(m) > 0) lo = m; else hi = m;
      }
      l.max_theta_ = lo;
      break;
    }
    prev = t;
  }
  OD_CHECK(l.max_theta_ > 1e-3, "Kannala-Brandt polynomial is not increasing near theta = 0");
  l.max_r_ = l.radius_unchecked(l.max_theta_);
  return l;
}

Lens Lens::table(std::vector<double> th, std::vector<double> r_mm, double pixel_mm) {
  OD_CHECK(th.size() == r_mm.size(), "lens table: ", th.size(), " theta values but ",
           r_mm.size(), " radii");
  OD_CHECK(!th.empty(), "lens table is empty");
  OD_CHECK(std::isfinite(pixel_mm) && pixel_mm > 0, "lens table: pixel size must be positive, got ",
           pixel_mm);
  if (th.front() != 0.0 || r_mm.front() != 0.0) {
    th.insert(th.begin(), 0.0);
    r_mm.insert(r_mm.begin(), 0.0);
  }
  OD_CHECK(th.size() >= 2, "lens table needs at least one entry besides (0, 0)");
  for (size_t i = 1; i < th.size(); ++i) {
    OD_CHECK(std::isfinite(th[i]) && th[i] > th[i - 1], "lens table: theta must be strictly ",
             "increasing (entry ", i, ": ", th[i], " after ", th[i - 1], ")");
    OD_CHECK(std::isfinite(r_mm[i]) && r_mm[i] > r_mm[i - 1], "lens table: r must be strictly ",
             "increasing (entry ", i, ": ", r_mm[i], " after ", r_mm[i - 1], ")");
  }
  OD_CHECK(th.back() <= kPi + 1e-12, "lens table: theta beyond pi (", th.back(), " rad)");
  Lens l;
  l.model_ = LensModel::Table;
  l.tab_theta_ = std::move(th);
  l.tab_r_mm_ = std::move(r_mm);
  l.pixel_mm_ = pixel_mm;
  l.build_table();
  return l;
}

void Lens::build_table() {
  const size_t n = tab_theta_.size();
  tab_r_px_.resize(n);
  for (size_t i = 0; i < n; ++i) tab_r_px_[i] = tab_r_mm_[i] / pixel_mm_;
  std::vector<double> h(n - 1), delta(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) {
    h[i] = tab_theta_[i + 1] - tab_theta_[i];
    delta[i] = (tab_r_px_[i + 1] - tab_r_px_[i]) / h[i];
  }
  tab_slope_.assign(n, 0.0);
  if (n == 2) {
    tab_slope_[0] = tab_slope_[1] = delta[0];
  } else {
    // Fritsch–Carlson weighted harmonic mean inside (all deltas are positive).
    for (size_t k = 1; k + 1 < n; ++k) {
      double w1 = 2 * h[k] + h[k - 1], w2 = h[k] + 2 * h[k - 1];
      tab_slope_[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k]);
    }
    // Shape-preserving three-point end slopes.
    auto end_slope = [](double h0, double h1, double d0, double d1) {
      double d = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
      if (d <= 0) return 0.0;
      if (d > 3 * d0) return 3 * d0;
      return d;
    };
    tab_slope_[0] = end_slope(h[0], h[1], delta[0], delta[1]);
    tab_slope_[n - 1] = end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
  }
  f_ = tab_slope_[0];
  max_theta_ = tab_theta_.back();
  max_r_ = tab_r_px_.back();
}

double Lens::radius_unchecked(double t) const {
  switch (model_) {
    case LensModel::Equidistant: return f_ * t;
    case LensModel::Equisolid: return 2 * f_ * std::sin(0.5 * t);
    case LensModel::Stereographic: return 2 * f_ * std::tan(0.5 * t);
    case LensModel::Orthographic: return f_ * std::sin(t);
    case LensModel::KannalaBrandt: {
      double t2 = t * t;
      return f_ * t * (1 + t2 * (k_[0] + t2 * (k_[1] + t2 * (k_[2] + t2 * k_[3]))));
    }
    case LensModel::Table: {
      size_t n = tab_theta_.size();
      size_t k = std::upper_bound(tab_theta_.begin(), tab_theta_.end(), t) - tab_theta_.begin();
      k = std::clamp<size_t>(k == 0 ? 0 : k - 1, 0, n - 2);
      double h = tab_theta_[k + 1] - tab_theta_[k], s = (t - tab_theta_[k]) / h;
      double s2 = s * s, s3 = s2 * s;
      return (2 * s3 - 3 * s2 + 1) * tab_r_px_[k] + (s3 - 2 * s2 + s) * h * tab_slope_[k] +
             (-2 * s3 + 3 * s2) * tab_r_px_[k + 1] + (s3 - s2) * h * tab_slope_[k + 1];
    }
  }
  return kNaN;
}

double Lens::dradius_unchecked(double t) const {
  switch (model_) {
    case LensModel::Equidistant: return f_;
    case LensModel::Equisolid: return f_ * std::cos(0.5 * t);
    case LensModel::Stereographic: {
      double c = std::cos(0.5 * t);
      return f_ / (c * c);
    }
    case LensModel::Orthographic: return f_ * std::cos(t);
    case LensModel::KannalaBrandt: {
      double t2 = t * t;
      return f_ * (1 + t2 * (3 * k_[0] + t2 * (5 * k_[1] + t2 * (7 * k_[2] + t2 * 9 * k_[3]))));
    }
    case LensModel::Table: {
      size_t n = tab_theta_.size();
      size_t k = std::upper_bound(tab_theta_.begin(), tab_theta_.end(), t) - tab_theta_.begin();
      k = std::clamp<size_t>(k == 0 ? 0 : k - 1, 0, n - 2);
      double h = tab_theta_[k + 1] - tab_theta_[k], s = (t - tab_theta_[k]) / h;
      double s2 = s * s;
      return ((6 * s2 - 6 * s) * tab_r_px_[k] + (3 * s2 - 4 * s + 1) * h * tab_slope_[k] +
              (-6 * s2 + 6 * s) * tab_r_px_[k + 1] + (3 * s2 - 2 * s) * h * tab_slope_[k + 1]) /
             h;
    }
  }
  return kNaN;
}

double Lens::radius(double t) const {
  if (!(t >= 0 && t <= max_theta_ * (1 + 1e-12))) return kNaN;
  return radius_unchecked(std::min(t, max_theta_));
}

double Lens::dradius(double t) const {
  if (!(t >= 0 && t <= max_theta_ * (1 + 1e-12))) return kNaN;
  return dradius_unchecked(std::min(t, max_theta_));
}

double Lens::theta(double r) const {
  if (!(r >= 0 && r <= max_r_ * (1 + 1e-12))) return kNaN;
  r = std::min(r, max_r_);
  switch (model_) {
    case LensModel::Equidistant: return r / f_;
    case LensModel::Equisolid: return 2 * std::asin(std::min(1.0, r / (2 * f_)));
    case LensModel::Stereographic: return 2 * std::atan(r / (2 * f_));
    case LensModel::Orthographic: return std::asin(std::min(1.0, r / f_));
    case LensModel::KannalaBrandt: {
      auto g = [this](double t) { return radius_unchecked(t); };
      auto dg = [this](double t) { return dradius_unchecked(t); };
      return solve_increasing(g, dg, r, 0.0, max_theta_, r / f_);
    }
    case LensModel::Table: {
      size_t n = tab_r_px_.size();
      size_t k = std::upper_bound(tab_r_px_.begin(), tab_r_px_.end(), r) - tab_r_px_.begin();
      k = std::clamp<size_t>(k == 0 ? 0 : k - 1, 0, n - 2);
      double lo = tab_theta_[k], hi = tab_theta_[k + 1];
      double guess = lo + (hi - lo) * (r - tab_r_px_[k]) / (tab_r_px_[k + 1] - tab_r_px_[k]);
      auto g = [this](double t) { return radius_unchecked(t); };
      auto dg = [this](double t) { return dradius_unchecked(t); };
      return solve_increasing(g, dg, r, lo, hi, guess);
    }
  }
  return kNaN;
}

Lens Lens::scaled(double s) const {
  OD_CHECK(std::isfinite(s) && s > 0, "lens scale must be positive, got ", s);
  switch (model_) {
    case LensModel::Equidistant: return equidistant(f_ * s);
    case LensModel::Equisolid: return equisolid(f_ * s);
    case LensModel::Stereographic: return stereographic(f_ * s);
    case LensModel::Orthographic: return orthographic(f_ * s);
    case LensModel::KannalaBrandt: return kannala_brandt(f_ * s, k_);
    case LensModel::Table: return table(tab_theta_, tab_r_mm_, pixel_mm_ / s);
  }
  return *this;
}

}  // namespace omnidist::geometry
