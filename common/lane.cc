#include "common/lane.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

#include "common/check.h"

namespace mpog {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// Guard against absurd knot counts (length_m / ds_m) before allocating.
constexpr double kMaxIntervals = 1e7;
// Projection: half-width of the search window around a finite hint, Newton iteration cap and
// step tolerance.
constexpr double kHintWindowM = 1.0;
constexpr int kMaxNewtonIterations = 30;
constexpr double kNewtonStepTolM = 1e-13;

// Wraps to (-pi, pi].
double wrap_angle(double a) {
  double w = std::remainder(a, kTwoPi);
  if (w <= -kPi) w += kTwoPi;
  return w;
}

// Number of knot intervals of a lane (length = intervals * ds).
std::size_t interval_count(double length_m, double ds_m) {
  return static_cast<std::size_t>(std::lround(length_m / ds_m));
}

// One RK4 step of psi' = kappa(s), x' = cos(psi), y' = sin(psi) over h, given the curvature at the
// start, midpoint and end of the step.
void rk4_step(double h, double k_begin, double k_mid, double k_end, double* x, double* y,
              double* psi) {
  const double psi1 = *psi;
  const double psi2 = psi1 + 0.5 * h * k_begin;
  const double psi3 = psi1 + 0.5 * h * k_mid;
  const double psi4 = psi1 + h * k_mid;
  *x += h / 6.0 * (std::cos(psi1) + 2.0 * std::cos(psi2) + 2.0 * std::cos(psi3) + std::cos(psi4));
  *y += h / 6.0 * (std::sin(psi1) + 2.0 * std::sin(psi2) + 2.0 * std::sin(psi3) + std::sin(psi4));
  *psi += h / 6.0 * (k_begin + 4.0 * k_mid + k_end);
}

// Centreline of a lane as a function of s, including the straight extensions beyond [0, length]:
// position, tangent angle (from the heading spline) and, on request, the derivatives needed by
// Newton's method. Allocation-free; all pointers optional except the position.
struct CurvePoint {
  double x = 0.0;
  double y = 0.0;
  double psi = 0.0;
  double dx = 0.0;    // d x / ds
  double dy = 0.0;    // d y / ds
  double dpsi = 0.0;  // d psi / ds
};

CurvePoint curve_at(const CubicSpline& xs, const CubicSpline& ys, const CubicSpline& hs,
                    double length_m, double s, bool with_derivatives) {
  CurvePoint c;
  if (s < 0.0 || s > length_m) {
    const double end = s < 0.0 ? 0.0 : length_m;
    c.psi = hs.value(end);
    const double ct = std::cos(c.psi);
    const double st = std::sin(c.psi);
    c.x = xs.value(end) + ct * (s - end);
    c.y = ys.value(end) + st * (s - end);
    c.dx = ct;
    c.dy = st;
    c.dpsi = 0.0;
    return c;
  }
  if (with_derivatives) {
    xs.evaluate(s, &c.x, &c.dx, nullptr);
    ys.evaluate(s, &c.y, &c.dy, nullptr);
    hs.evaluate(s, &c.psi, &c.dpsi, nullptr);
  } else {
    c.x = xs.value(s);
    c.y = ys.value(s);
    c.psi = hs.value(s);
  }
  return c;
}

double squared_distance(double x, double y, const CurvePoint& c) {
  const double dx = x - c.x;
  const double dy = y - c.y;
  return dx * dx + dy * dy;
}

// from_points: consecutive points closer than this are duplicates.
constexpr double kMinPointSpacingM = 1e-6;
// Arclength inversion: Newton step tolerance and iteration cap.
constexpr double kArclengthTolM = 1e-13;
constexpr int kMaxArclengthIterations = 50;

// An interpolating cubic spline on strictly increasing, non-uniform knots t_0 < ... < t_n with
// not-a-knot end conditions (the third derivative is continuous at t_1 and t_(n-1), so any cubic,
// a straight line in particular, is reproduced exactly); through 3 points it is their parabola.
// Only from_points uses it, to fit x(t) and y(t) on the chord arclength.
class KnotSpline {
 public:
  KnotSpline(const std::vector<double>& t, const std::vector<double>& y) : t_(t), y_(y) {
    const std::size_t n = t_.size() - 1;  // intervals, >= 2
    std::vector<double> h(n);
    for (std::size_t i = 0; i < n; ++i) h[i] = t_[i + 1] - t_[i];
    m_.assign(n + 1, 0.0);
    auto rhs = [&](std::size_t i) {  // interior knot i
      return 6.0 * ((y_[i + 1] - y_[i]) / h[i] - (y_[i] - y_[i - 1]) / h[i - 1]);
    };
    if (n == 2) {
      const double m = rhs(1) / (3.0 * (h[0] + h[1]));  // 2 * the second divided difference
      m_.assign(3, m);
      return;
    }
    // Interior equations h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = rhs(i), i = 1..n-1,
    // with M[0] = M[1] (1 + h0/h1) - M[2] h0/h1 and M[n] likewise eliminated (not-a-knot): a
    // diagonally dominant tridiagonal system in M[1..n-1], solved by the Thomas algorithm.
    std::vector<double> sub(n, 0.0), diag(n, 0.0), sup(n, 0.0), r(n, 0.0);
    for (std::size_t i = 1; i < n; ++i) {
      sub[i] = h[i - 1];
      diag[i] = 2.0 * (h[i - 1] + h[i]);
      sup[i] = h[i];
      r[i] = rhs(i);
    }
    diag[1] = 3.0 * h[0] + 2.0 * h[1] + h[0] * h[0] / h[1];
    sup[1] = h[1] - h[0] * h[0] / h[1];
    sub[1] = 0.0;
    diag[n - 1] = 2.0 * h[n - 2] + 3.0 * h[n - 1] + h[n - 1] * h[n - 1] / h[n - 2];
    sub[n - 1] = h[n - 2] - h[n - 1] * h[n - 1] / h[n - 2];
    sup[n - 1] = 0.0;
    for (std::size_t i = 2; i < n; ++i) {
      const double w = sub[i] / diag[i - 1];
      diag[i] -= w * sup[i - 1];
      r[i] -= w * r[i - 1];
    }
    m_[n - 1] = r[n - 1] / diag[n - 1];
    for (std::size_t i = n - 2; i >= 1; --i) m_[i] = (r[i] - sup[i] * m_[i + 1]) / diag[i];
    m_[0] = m_[1] * (1.0 + h[0] / h[1]) - m_[2] * h[0] / h[1];
    m_[n] = m_[n - 1] * (1.0 + h[n - 1] / h[n - 2]) - m_[n - 2] * h[n - 1] / h[n - 2];
  }

  // Value and first two derivatives at t on interval i (t in [t_i, t_(i+1)]); any may be null.
  void evaluate(std::size_t i, double t, double* v, double* d, double* dd) const {
    const double h = t_[i + 1] - t_[i];
    const double b = (t - t_[i]) / h;
    const double a = 1.0 - b;
    if (v != nullptr) {
      *v = a * y_[i] + b * y_[i + 1] +
           ((a * a * a - a) * m_[i] + (b * b * b - b) * m_[i + 1]) * (h * h / 6.0);
    }
    if (d != nullptr) {
      *d = (y_[i + 1] - y_[i]) / h +
           ((1.0 - 3.0 * a * a) * m_[i] + (3.0 * b * b - 1.0) * m_[i + 1]) * (h / 6.0);
    }
    if (dd != nullptr) *dd = a * m_[i] + b * m_[i + 1];
  }

 private:
  std::vector<double> t_, y_, m_;
};

// |r'(t)| of the planar curve (x(t), y(t)) on interval i.
double curve_speed(const KnotSpline& xs, const KnotSpline& ys, std::size_t i, double t) {
  double dx = 0.0, dy = 0.0;
  xs.evaluate(i, t, nullptr, &dx, nullptr);
  ys.evaluate(i, t, nullptr, &dy, nullptr);
  return std::hypot(dx, dy);
}

// Arclength of the curve over [a, b] inside interval i: 5-point Gauss-Legendre (the speed is a
// smooth function close to 1 on a chord-parametrised spline, so this is exact to rounding).
double curve_arclength(const KnotSpline& xs, const KnotSpline& ys, std::size_t i, double a,
                       double b) {
  static constexpr double kNodes[5] = {0.0, -0.5384693101056831, 0.5384693101056831,
                                       -0.9061798459386640, 0.9061798459386640};
  static constexpr double kWeights[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665,
                                         0.2369268850561891, 0.2369268850561891};
  const double mid = 0.5 * (a + b);
  const double half = 0.5 * (b - a);
  double sum = 0.0;
  for (int q = 0; q < 5; ++q) sum += kWeights[q] * curve_speed(xs, ys, i, mid + half * kNodes[q]);
  return half * sum;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// CubicSpline

CubicSpline::CubicSpline(double s0, double ds, std::vector<double> values)
    : s0_(s0), ds_(ds), values_(std::move(values)) {
  MPOG_THROW_UNLESS(std::isfinite(s0), "spline s0 must be finite, got " << s0);
  MPOG_THROW_UNLESS(ds > 0.0, "spline ds must be > 0, got " << ds);
  MPOG_THROW_UNLESS(std::isfinite(ds), "spline ds must be finite, got " << ds);
  MPOG_THROW_UNLESS(values_.size() >= 2, "spline needs at least 2 values, got " << values_.size());
  for (std::size_t k = 0; k < values_.size(); ++k) {
    MPOG_THROW_UNLESS(std::isfinite(values_[k]),
                      "spline value[" << k << "] must be finite, got " << values_[k]);
  }

  // Natural spline on uniform knots: M[i-1] + 4 M[i] + M[i+1] = 6 (y[i+1] - 2 y[i] + y[i-1]) / ds^2
  // for the interior knots, M[0] = M[n-1] = 0. Thomas algorithm: the forward sweep stores the
  // modified right-hand side in second_, the modified super-diagonal in `upper`.
  const std::size_t n = values_.size();
  second_.assign(n, 0.0);
  if (n < 3) {
    set_segments();
    return;
  }
  std::vector<double> upper(n, 0.0);
  const double scale = 6.0 / (ds_ * ds_);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double rhs = scale * (values_[i + 1] - 2.0 * values_[i] + values_[i - 1]);
    const double pivot = 4.0 - upper[i - 1];  // upper[0] = 0 (M[0] is known)
    upper[i] = 1.0 / pivot;
    second_[i] = (rhs - second_[i - 1]) / pivot;
  }
  for (std::size_t i = n - 2; i >= 1; --i) {
    second_[i] -= upper[i] * second_[i + 1];  // second_[n-1] = 0
  }
  set_segments();
}

// With a = 1 - b: a y0 + b y1 + ((a^3 - a) m0 + (b^3 - b) m1) ds^2 / 6 = y0 + b ((y1 - y0) -
// ds^2 (2 m0 + m1) / 6) + b^2 ds^2 m0 / 2 + b^3 ds^2 (m1 - m0) / 6.
void CubicSpline::set_segments() {
  inv_ds_ = 1.0 / ds_;
  const std::size_t n = values_.size();
  segments_.resize(n - 1);
  const double h2 = ds_ * ds_;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double y0 = values_[i], y1 = values_[i + 1];
    const double m0 = second_[i], m1 = second_[i + 1];
    segments_[i] = {y0, (y1 - y0) - h2 * (2.0 * m0 + m1) / 6.0, 0.5 * h2 * m0,
                    h2 * (m1 - m0) / 6.0};
  }
}

void CubicSpline::evaluate(double s, double* value, double* derivative,
                           double* second_derivative) const {
  const std::size_t n = values_.size();
  if (n < 2) {  // default-constructed: identically zero
    if (value != nullptr) *value = 0.0;
    if (derivative != nullptr) *derivative = 0.0;
    if (second_derivative != nullptr) *second_derivative = 0.0;
    return;
  }
  const double t = (s - s0_) * inv_ds_;
  const double last = static_cast<double>(n - 1);
  if (t < 0.0 || t > last) {
    // Linear extension with the end value and end slope.
    double y_end = 0.0;
    double slope = 0.0;
    double s_edge = 0.0;
    if (t < 0.0) {
      y_end = values_[0];
      slope = (values_[1] - values_[0]) / ds_ - (2.0 * second_[0] + second_[1]) * ds_ / 6.0;
      s_edge = s0_;
    } else {
      y_end = values_[n - 1];
      slope = (values_[n - 1] - values_[n - 2]) / ds_ +
              (second_[n - 2] + 2.0 * second_[n - 1]) * ds_ / 6.0;
      s_edge = s_end();
    }
    if (value != nullptr) *value = y_end + slope * (s - s_edge);
    if (derivative != nullptr) *derivative = slope;
    if (second_derivative != nullptr) *second_derivative = 0.0;
    return;
  }
  // Inside (or NaN, which falls through to segment 0 and propagates): t in [0, last].
  std::size_t i = 0;
  if (t >= last - 1.0) {
    i = n - 2;
  } else if (t >= 1.0) {
    i = static_cast<std::size_t>(t);  // truncation is floor for t >= 0
  }
  const double b = t - static_cast<double>(i);  // in [0, 1]
  const std::array<double, 4>& c = segments_[i];
  if (value != nullptr) *value = c[0] + b * (c[1] + b * (c[2] + b * c[3]));
  if (derivative != nullptr) *derivative = (c[1] + b * (2.0 * c[2] + 3.0 * b * c[3])) * inv_ds_;
  if (second_derivative != nullptr) {
    *second_derivative = (2.0 * c[2] + 6.0 * b * c[3]) * (inv_ds_ * inv_ds_);
  }
}

double CubicSpline::value(double s) const {
  double v = 0.0;
  evaluate(s, &v, nullptr, nullptr);
  return v;
}

double CubicSpline::derivative(double s) const {
  double d = 0.0;
  evaluate(s, nullptr, &d, nullptr);
  return d;
}

double CubicSpline::second_derivative(double s) const {
  double dd = 0.0;
  evaluate(s, nullptr, nullptr, &dd);
  return dd;
}

// ---------------------------------------------------------------------------------------------
// Lane

Lane Lane::from_curvature(double x0_m, double y0_m, double heading0_rad, double length_m,
                          double ds_m, const std::function<double(double)>& curvature_of_s,
                          double width_m) {
  MPOG_THROW_UNLESS(std::isfinite(length_m), "lane length_m must be finite, got " << length_m);
  MPOG_THROW_UNLESS(length_m > 0.0, "lane length_m must be > 0, got " << length_m);
  MPOG_THROW_UNLESS(std::isfinite(ds_m), "lane ds_m must be finite, got " << ds_m);
  MPOG_THROW_UNLESS(ds_m > 0.0, "lane ds_m must be > 0, got " << ds_m);
  MPOG_THROW_UNLESS(ds_m <= length_m / 4.0,
                    "lane ds_m must be <= length_m / 4 = " << length_m / 4.0 << ", got " << ds_m);
  MPOG_THROW_UNLESS(
      length_m / ds_m <= kMaxIntervals,
      "lane length_m / ds_m must be <= " << kMaxIntervals << ", got " << length_m / ds_m);
  MPOG_THROW_UNLESS(std::isfinite(width_m), "lane width_m must be finite, got " << width_m);
  MPOG_THROW_UNLESS(width_m > 0.0, "lane width_m must be > 0, got " << width_m);
  MPOG_THROW_UNLESS(std::isfinite(x0_m), "lane x0_m must be finite, got " << x0_m);
  MPOG_THROW_UNLESS(std::isfinite(y0_m), "lane y0_m must be finite, got " << y0_m);
  MPOG_THROW_UNLESS(std::isfinite(heading0_rad),
                    "lane heading0_rad must be finite, got " << heading0_rad);
  MPOG_THROW_UNLESS(static_cast<bool>(curvature_of_s), "lane curvature_of_s must be callable");

  const std::size_t intervals = interval_count(length_m, ds_m);  // >= 4 by the checks above
  const double h = length_m / static_cast<double>(intervals);
  auto sample = [&](double s) {
    const double k = curvature_of_s(s);
    MPOG_THROW_UNLESS(std::isfinite(k),
                      "lane curvature_of_s(" << s << ") must be finite, got " << k);
    return k;
  };
  auto knot_s = [&](std::size_t k) {
    return k == intervals ? length_m : static_cast<double>(k) * h;
  };

  std::vector<double> xs(intervals + 1), ys(intervals + 1), psis(intervals + 1),
      kappas(intervals + 1);
  double x = x0_m;
  double y = y0_m;
  double psi = heading0_rad;
  kappas[0] = sample(0.0);
  for (std::size_t k = 0;; ++k) {
    xs[k] = x;
    ys[k] = y;
    psis[k] = psi;
    if (k == intervals) break;
    const double s = knot_s(k);
    const double k_mid = sample(s + 0.5 * h);
    kappas[k + 1] = sample(knot_s(k + 1));
    rk4_step(h, kappas[k], k_mid, kappas[k + 1], &x, &y, &psi);
  }

  return from_knots(length_m, width_m, h, std::move(xs), std::move(ys), std::move(psis),
                    std::move(kappas));
}

Lane Lane::from_knots(double length_m, double width_m, double ds_m, std::vector<double> x,
                      std::vector<double> y, std::vector<double> heading,
                      std::vector<double> curvature) {
  Lane lane;
  lane.length_m_ = length_m;
  lane.width_m_ = width_m;
  lane.ds_m_ = ds_m;
  lane.x_ = CubicSpline(0.0, ds_m, std::move(x));
  lane.y_ = CubicSpline(0.0, ds_m, std::move(y));
  lane.heading_ = CubicSpline(0.0, ds_m, std::move(heading));
  lane.curvature_ = CubicSpline(0.0, ds_m, std::move(curvature));
  return lane;
}

Lane Lane::from_points(const std::vector<Point>& points, double width_m, double ds_m) {
  MPOG_THROW_UNLESS(points.size() >= 3,
                    "lane needs at least 3 centreline points, got " << points.size());
  MPOG_THROW_UNLESS(std::isfinite(width_m), "lane width_m must be finite, got " << width_m);
  MPOG_THROW_UNLESS(width_m > 0.0, "lane width_m must be > 0, got " << width_m);
  MPOG_THROW_UNLESS(std::isfinite(ds_m), "lane ds_m must be finite, got " << ds_m);
  MPOG_THROW_UNLESS(ds_m > 0.0, "lane ds_m must be > 0, got " << ds_m);
  const std::size_t n = points.size() - 1;  // intervals
  for (std::size_t i = 0; i <= n; ++i) {
    MPOG_THROW_UNLESS(std::isfinite(points[i].x_m) && std::isfinite(points[i].y_m),
                      "lane point[" << i << "] must be finite, got (" << points[i].x_m << ", "
                                    << points[i].y_m << ")");
  }
  // Chord arclength, duplicates and reversals.
  std::vector<double> t(n + 1, 0.0), xv(n + 1), yv(n + 1);
  for (std::size_t i = 0; i <= n; ++i) {
    xv[i] = points[i].x_m;
    yv[i] = points[i].y_m;
  }
  for (std::size_t i = 1; i <= n; ++i) {
    const double cx = xv[i] - xv[i - 1];
    const double cy = yv[i] - yv[i - 1];
    const double chord = std::hypot(cx, cy);
    MPOG_THROW_UNLESS(chord > kMinPointSpacingM,
                      "lane point[" << i << "] (" << xv[i] << ", " << yv[i] << ") is within "
                                    << kMinPointSpacingM << " m of point[" << i - 1
                                    << "]: consecutive points must be distinct");
    t[i] = t[i - 1] + chord;
    if (i >= 2) {
      const double px = xv[i - 1] - xv[i - 2];
      const double py = yv[i - 1] - yv[i - 2];
      const double turn = std::abs(std::atan2(px * cy - py * cx, px * cx + py * cy));
      MPOG_THROW_UNLESS(turn < 0.5 * kPi, "lane point[" << i << "] (" << xv[i] << ", " << yv[i]
                                                        << ") turns the centreline by " << turn
                                                        << " rad at point[" << i - 1
                                                        << "]: a sharp reversal (must be < pi/2)");
    }
  }
  const KnotSpline xs(t, xv);
  const KnotSpline ys(t, yv);

  // True arclength at the points.
  std::vector<double> s_at(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    s_at[i + 1] = s_at[i] + curve_arclength(xs, ys, i, t[i], t[i + 1]);
  const double length = s_at[n];
  MPOG_THROW_UNLESS(ds_m <= length / 4.0,
                    "lane ds_m must be <= length_m / 4 = " << length / 4.0 << ", got " << ds_m);
  MPOG_THROW_UNLESS(
      length / ds_m <= kMaxIntervals,
      "lane length_m / ds_m must be <= " << kMaxIntervals << ", got " << length / ds_m);

  // Resample on uniform knots in s: t(s) by safeguarded Newton on the arclength in each interval.
  const std::size_t intervals = interval_count(length, ds_m);
  const double h = length / static_cast<double>(intervals);
  std::vector<double> kx(intervals + 1), ky(intervals + 1), kpsi(intervals + 1),
      kkappa(intervals + 1);
  std::size_t seg = 0;
  for (std::size_t k = 0; k <= intervals; ++k) {
    const double s = k == intervals ? length : static_cast<double>(k) * h;
    while (seg + 1 < n && s > s_at[seg + 1]) ++seg;
    double lo = t[seg];
    double hi = t[seg + 1];
    double tk =
        lo + (hi - lo) * std::clamp((s - s_at[seg]) / (s_at[seg + 1] - s_at[seg]), 0.0, 1.0);
    if (k == intervals) {
      tk = t[n];
    } else {
      for (int iter = 0; iter < kMaxArclengthIterations; ++iter) {
        const double f = s_at[seg] + curve_arclength(xs, ys, seg, t[seg], tk) - s;
        if (f == 0.0) break;
        if (f < 0.0) {
          lo = tk;
        } else {
          hi = tk;
        }
        double next = tk - f / curve_speed(xs, ys, seg, tk);
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
        const double step = next - tk;
        tk = next;
        if (std::abs(step) < kArclengthTolM) break;
      }
    }
    double dx = 0.0, dy = 0.0, ddx = 0.0, ddy = 0.0;
    xs.evaluate(seg, tk, &kx[k], &dx, &ddx);
    ys.evaluate(seg, tk, &ky[k], &dy, &ddy);
    const double speed = std::hypot(dx, dy);
    MPOG_THROW_UNLESS(speed > 1e-3, "lane points: the fitted centreline stalls near point["
                                        << seg << "] (" << xv[seg] << ", " << yv[seg]
                                        << "); space the points more evenly");
    const double psi = std::atan2(dy, dx);
    kpsi[k] = k == 0 ? psi : kpsi[k - 1] + wrap_angle(psi - kpsi[k - 1]);
    kkappa[k] = (dx * ddy - dy * ddx) / (speed * speed * speed);
  }

  return from_knots(length, width_m, h, std::move(kx), std::move(ky), std::move(kpsi),
                    std::move(kkappa));
}

LanePoint Lane::at(double s_m) const {
  LanePoint p;
  if (s_m < 0.0 || s_m > length_m_) {
    const double end = s_m < 0.0 ? 0.0 : length_m_;
    p.heading_rad = heading_.value(end);
    p.x_m = x_.value(end) + std::cos(p.heading_rad) * (s_m - end);
    p.y_m = y_.value(end) + std::sin(p.heading_rad) * (s_m - end);
    return p;  // curvature and its derivative are zero on the straight extensions
  }
  p.x_m = x_.value(s_m);
  p.y_m = y_.value(s_m);
  p.heading_rad = heading_.value(s_m);
  curvature_.evaluate(s_m, &p.curvature_per_m, &p.dcurvature_ds_per_m2, nullptr);
  return p;
}

double Lane::curvature(double s_m, double* dcurvature_ds) const {
  if (s_m < 0.0 || s_m > length_m_) {
    if (dcurvature_ds != nullptr) *dcurvature_ds = 0.0;
    return 0.0;
  }
  double k = 0.0;
  curvature_.evaluate(s_m, &k, dcurvature_ds, nullptr);
  return k;
}

// The projection inverts the lane's Frenet map (s, n) -> c(s) + n * normal(psi(s)): it solves
// g(s) = (c(s) - p) . t(psi(s)) = 0 with the tangent t = (cos psi, sin psi) of the heading spline,
// g'(s) = c'(s) . t + (c(s) - p) . normal * psi'(s). For an arclength-parametrised centreline
// t = c' / |c'|, so this is the closest-point condition (c - p) . c' = 0; using the heading
// spline's tangent instead of the position splines' derivative makes the round trip
// (s, n, xi) -> pose -> (s, n, xi) exact up to the Newton tolerance (the two tangents differ by
// the spline interpolation error, ~1e-6 rad at ds = 0.05 m in a turn, which times n would show
// up directly in s).
FrenetPose Lane::project(double x_m, double y_m, double heading_rad, double s_hint_m) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!(length_m_ > 0.0)) return FrenetPose{nan, nan, nan};  // default-constructed lane

  const std::size_t intervals = interval_count(length_m_, ds_m_);
  auto knot_s = [&](std::size_t k) {
    return k == intervals ? length_m_ : static_cast<double>(k) * ds_m_;
  };
  auto knot_distance = [&](std::size_t k) {  // knots lie on the splines: no extension needed
    const double s = knot_s(k);
    const double dx = x_m - x_.value(s);
    const double dy = y_m - y_.value(s);
    return dx * dx + dy * dy;
  };

  // 1. Coarse search on the knot grid.
  std::size_t k_lo = 0;
  std::size_t k_hi = intervals;
  if (std::isfinite(s_hint_m)) {
    const double last = static_cast<double>(intervals);
    k_lo = static_cast<std::size_t>(
        std::clamp(std::floor((s_hint_m - kHintWindowM) / ds_m_), 0.0, last));
    k_hi = static_cast<std::size_t>(
        std::clamp(std::ceil((s_hint_m + kHintWindowM) / ds_m_), 0.0, last));
  }
  std::size_t best = k_lo;
  double best_d2 = knot_distance(k_lo);
  for (std::size_t k = k_lo + 1; k <= k_hi; ++k) {
    const double d2 = knot_distance(k);
    if (d2 < best_d2) {
      best = k;
      best_d2 = d2;
    }
  }
  // With a hint, follow the distance downhill if the minimum sits on the window's edge.
  while (best == k_lo && k_lo > 0) {
    const double d2 = knot_distance(k_lo - 1);
    if (!(d2 < best_d2)) break;
    --k_lo;
    best = k_lo;
    best_d2 = d2;
  }
  while (best == k_hi && k_hi < intervals) {
    const double d2 = knot_distance(k_hi + 1);
    if (!(d2 < best_d2)) break;
    ++k_hi;
    best = k_hi;
    best_d2 = d2;
  }

  // 2. Safeguarded Newton on g(s) inside the bracket around the best knot.
  auto g_of = [&](double s, double* dg) {
    const CurvePoint c = curve_at(x_, y_, heading_, length_m_, s, dg != nullptr);
    const double ct = std::cos(c.psi);
    const double st = std::sin(c.psi);
    const double ex = c.x - x_m;
    const double ey = c.y - y_m;
    if (dg != nullptr) *dg = c.dx * ct + c.dy * st + (-ex * st + ey * ct) * c.dpsi;
    return ex * ct + ey * st;
  };
  const double s_best = knot_s(best);
  double lo = std::max(0.0, s_best - ds_m_);
  double hi = std::min(length_m_, s_best + ds_m_);
  double s = s_best;
  if (g_of(lo, nullptr) >= 0.0) {
    s = lo;
  } else if (g_of(hi, nullptr) <= 0.0) {
    s = hi;
  } else {
    for (int iter = 0; iter < kMaxNewtonIterations; ++iter) {
      double dg = 0.0;
      const double g = g_of(s, &dg);
      if (g == 0.0) break;
      if (g < 0.0) {
        lo = s;
      } else {
        hi = s;
      }
      double next = 0.5 * (lo + hi);
      if (dg > 0.0) {
        const double newton = s - g / dg;
        if (newton > lo && newton < hi) next = newton;
      }
      const double step = next - s;
      s = next;
      if (std::abs(step) < kNewtonStepTolM) break;
    }
  }
  double s_answer = s;
  double answer_d2 = squared_distance(x_m, y_m, curve_at(x_, y_, heading_, length_m_, s, false));

  // 3. The straight extensions, in closed form, when the search reached an end of the lane.
  auto consider_extension = [&](double end) {
    const double psi = heading_.value(end);
    const double ex = x_m - x_.value(end);
    const double ey = y_m - y_.value(end);
    const double along = ex * std::cos(psi) + ey * std::sin(psi);
    if ((end == 0.0 && along < 0.0) || (end > 0.0 && along > 0.0)) {
      const double d2 = std::max(0.0, ex * ex + ey * ey - along * along);
      if (d2 < answer_d2) {
        answer_d2 = d2;
        s_answer = end + along;
      }
    }
  };
  if (k_lo == 0) consider_extension(0.0);
  if (k_hi == intervals) consider_extension(length_m_);

  const CurvePoint c = curve_at(x_, y_, heading_, length_m_, s_answer, false);
  FrenetPose pose;
  pose.s_m = s_answer;
  pose.n_m = -(x_m - c.x) * std::sin(c.psi) + (y_m - c.y) * std::cos(c.psi);
  pose.xi_rad = wrap_angle(heading_rad - c.psi);
  return pose;
}

// ---------------------------------------------------------------------------------------------
// MergeScenario

MergeScenario MergeScenario::make(const MergeGeometry& geometry) {
  const MergeGeometry& g = geometry;
  MPOG_THROW_UNLESS(g.approach_angle_rad > 0.0 && g.approach_angle_rad < 0.5 * kPi,
                    "merge approach_angle_rad must be in (0, pi/2), got " << g.approach_angle_rad);
  auto positive = [](double v, const char* key) {
    MPOG_THROW_UNLESS(std::isfinite(v) && v > 0.0,
                      "merge " << key << " must be > 0 and finite, got " << v);
  };
  positive(g.straight_before_m, "straight_before_m");
  positive(g.turn_length_m, "turn_length_m");
  positive(g.merged_length_m, "merged_length_m");
  positive(g.lane_width_m, "lane_width_m");
  positive(g.ds_m, "ds_m");

  const double s1 = g.straight_before_m;
  const double turn = g.turn_length_m;
  const double merge_s = s1 + turn;
  const double total = merge_s + g.merged_length_m;
  const double k0 = 2.0 * g.approach_angle_rad / turn;
  // Raised-cosine curvature on the turn; integrates to +approach_angle over [s1, s1 + turn].
  auto kappa_left = [s1, turn, k0](double s) {
    if (s < s1 || s > s1 + turn) return 0.0;
    return k0 * 0.5 * (1.0 - std::cos(kTwoPi * (s - s1) / turn));
  };
  auto kappa_right = [kappa_left](double s) { return -kappa_left(s); };

  // Integrate once from the origin to find the merge point, then shift the start so that it lands
  // on the origin. The integration is translation-equivariant, so the shifted lane's merge point is
  // the origin up to rounding.
  const Lane trial = Lane::from_curvature(0.0, 0.0, -g.approach_angle_rad, total, g.ds_m,
                                          kappa_left, g.lane_width_m);
  const LanePoint end_of_turn = trial.at(merge_s);
  const double x0 = -end_of_turn.x_m;
  const double y0 = -end_of_turn.y_m;

  MergeScenario scenario;
  scenario.geometry = g;
  scenario.merge_s_m = merge_s;
  scenario.lanes[0] = Lane::from_curvature(x0, y0, -g.approach_angle_rad, total, g.ds_m, kappa_left,
                                           g.lane_width_m);
  scenario.lanes[1] = Lane::from_curvature(x0, -y0, g.approach_angle_rad, total, g.ds_m,
                                           kappa_right, g.lane_width_m);
  return scenario;
}

Road Road::of(const MergeScenario& merge) {
  Road r;
  r.lanes = {merge.lanes[0], merge.lanes[1]};
  r.conflict_s_m = {merge.merge_s_m, merge.merge_s_m};
  return r;
}

}  // namespace mpog
