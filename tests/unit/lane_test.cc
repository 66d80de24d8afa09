#include "common/lane.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/support/alloc_counter.h"

namespace mpog {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTol = 1e-9;             // closed forms, exact constructions
constexpr double kRoundTripTol = 1e-7;    // projection round trip
constexpr double kFiniteDiffStep = 1e-5;  // central differences
constexpr double kFiniteDiffTol = 1e-7;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Expects `fn` to throw std::invalid_argument whose message contains `needle`.
template <typename Fn>
void ExpectInvalidArgument(Fn&& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected std::invalid_argument containing '" << needle << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not contain '" << needle << "'";
  }
}

CubicSpline SineSpline(double ds, int intervals) {
  std::vector<double> values;
  for (int k = 0; k <= intervals; ++k) values.push_back(std::sin(k * ds));
  return CubicSpline(0.0, ds, values);
}

// ---------------------------------------------------------------------------------------------
// CubicSpline

TEST(CubicSplineTest, ReproducesSineToInterpolationAccuracy) {
  // sin on [0, pi] has zero second derivative at both ends, so the natural end conditions are
  // exact and the error is the interior O(h^4) bound 5/384 h^4 max|f''''| (value), O(h^3) for the
  // derivative and O(h^2) for the second derivative.
  constexpr int kIntervals = 40;
  const double ds = kPi / kIntervals;
  const CubicSpline spline = SineSpline(ds, kIntervals);
  const double value_tol = 2.0 * 5.0 / 384.0 * std::pow(ds, 4);
  const double derivative_tol = std::pow(ds, 3) / 12.0;
  const double second_tol = std::pow(ds, 2) / 6.0;
  for (double s = 0.0; s <= kPi; s += 0.0123) {
    double v = 0.0, d = 0.0, dd = 0.0;
    spline.evaluate(s, &v, &d, &dd);
    EXPECT_NEAR(v, std::sin(s), value_tol) << "s=" << s;
    EXPECT_NEAR(d, std::cos(s), derivative_tol) << "s=" << s;
    EXPECT_NEAR(dd, -std::sin(s), second_tol) << "s=" << s;
    EXPECT_EQ(v, spline.value(s));
    EXPECT_EQ(d, spline.derivative(s));
    EXPECT_EQ(dd, spline.second_derivative(s));
  }
  EXPECT_DOUBLE_EQ(spline.s_begin(), 0.0);
  EXPECT_NEAR(spline.s_end(), kPi, kTol);
}

TEST(CubicSplineTest, InterpolatesKnotsExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> value(-3.0, 3.0);
  std::vector<double> values(23);
  for (double& v : values) v = value(rng);
  const double s0 = -1.25;
  const double ds = 0.3;
  const CubicSpline spline(s0, ds, values);
  for (std::size_t k = 0; k < values.size(); ++k) {
    EXPECT_NEAR(spline.value(s0 + ds * static_cast<double>(k)), values[k], kTol) << "k=" << k;
  }
  // Natural end conditions.
  EXPECT_NEAR(spline.second_derivative(spline.s_begin()), 0.0, kTol);
  EXPECT_NEAR(spline.second_derivative(spline.s_end()), 0.0, kTol);
}

TEST(CubicSplineTest, DerivativesMatchCentralFiniteDifferences) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<double> values(15);
  for (double& v : values) v = value(rng);
  const CubicSpline spline(0.5, 0.2, values);
  std::uniform_real_distribution<double> where(spline.s_begin() + 0.01, spline.s_end() - 0.01);
  const double h = kFiniteDiffStep;
  for (int trial = 0; trial < 200; ++trial) {
    const double s = where(rng);
    const double fd1 = (spline.value(s + h) - spline.value(s - h)) / (2.0 * h);
    const double fd2 = (spline.derivative(s + h) - spline.derivative(s - h)) / (2.0 * h);
    // The second derivative is only C0 at the knots; its finite difference straddling a knot is
    // still exact to O(h) of the third-derivative jump.
    EXPECT_NEAR(spline.derivative(s), fd1, 1e-6) << "s=" << s;
    EXPECT_NEAR(spline.second_derivative(s), fd2, 1e-3) << "s=" << s;
  }
  // C2 continuity across the interior knots: the one-sided limits agree (the offset is small
  // enough that the change along the curve, ~|third derivative| * 2e-12, is negligible).
  constexpr double kSide = 1e-12;
  constexpr double kContinuityTol = 1e-8;
  for (std::size_t k = 1; k + 1 < values.size(); ++k) {
    const double s = 0.5 + 0.2 * static_cast<double>(k);
    EXPECT_NEAR(spline.value(s - kSide), spline.value(s + kSide), kContinuityTol);
    EXPECT_NEAR(spline.derivative(s - kSide), spline.derivative(s + kSide), kContinuityTol);
    EXPECT_NEAR(spline.second_derivative(s - kSide), spline.second_derivative(s + kSide),
                kContinuityTol);
  }
}

// The oracle: the natural spline's second derivatives from its tridiagonal system, solved here by
// dense Gaussian elimination, and the textbook form a y0 + b y1 + ((a^3 - a) m0 + (b^3 - b) m1)
// ds^2 / 6 with its derivatives; the spline's Horner segments agree to rounding.
TEST(CubicSplineTest, SegmentsAreTheTextbookNaturalSplineToRounding) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> value(-2.0, 2.0);
  const int n = 12;
  const double s0 = -0.7, ds = 0.35;
  std::vector<double> y(n);
  for (double& v : y) v = value(rng);
  const CubicSpline spline(s0, ds, y);
  // M[0] = M[n-1] = 0; M[i-1] + 4 M[i] + M[i+1] = 6 (y[i+1] - 2 y[i] + y[i-1]) / ds^2.
  const int m = n - 2;
  std::vector<std::vector<double>> a(m, std::vector<double>(m + 1, 0.0));
  for (int i = 0; i < m; ++i) {
    a[i][i] = 4.0;
    if (i > 0) a[i][i - 1] = 1.0;
    if (i + 1 < m) a[i][i + 1] = 1.0;
    a[i][m] = 6.0 * (y[i + 2] - 2.0 * y[i + 1] + y[i]) / (ds * ds);
  }
  for (int c = 0; c < m; ++c) {
    for (int r = c + 1; r < m; ++r) {
      const double f = a[r][c] / a[c][c];
      for (int k = c; k <= m; ++k) a[r][k] -= f * a[c][k];
    }
  }
  std::vector<double> M(n, 0.0);
  for (int r = m - 1; r >= 0; --r) {
    double sum = a[r][m];
    for (int k = r + 1; k < m; ++k) sum -= a[r][k] * M[k + 1];
    M[r + 1] = sum / a[r][r];
  }
  std::uniform_real_distribution<double> where(spline.s_begin(), spline.s_end());
  for (int trial = 0; trial < 500; ++trial) {
    const double s = trial == 0 ? spline.s_end() : where(rng);
    const int i = std::min(n - 2, static_cast<int>(std::floor((s - s0) / ds)));
    const double b = (s - s0) / ds - i, aa = 1.0 - b;
    const double v = aa * y[i] + b * y[i + 1] +
                     ((aa * aa * aa - aa) * M[i] + (b * b * b - b) * M[i + 1]) * ds * ds / 6.0;
    const double d = (y[i + 1] - y[i]) / ds +
                     ((1.0 - 3.0 * aa * aa) * M[i] + (3.0 * b * b - 1.0) * M[i + 1]) * ds / 6.0;
    const double dd = aa * M[i] + b * M[i + 1];
    double gv = 0.0, gd = 0.0, gdd = 0.0;
    spline.evaluate(s, &gv, &gd, &gdd);
    EXPECT_NEAR(gv, v, 1e-13 * (1.0 + std::abs(v))) << "s=" << s;
    EXPECT_NEAR(gd, d, 1e-12 * (1.0 + std::abs(d))) << "s=" << s;
    EXPECT_NEAR(gdd, dd, 1e-11 * (1.0 + std::abs(dd))) << "s=" << s;
  }
}

TEST(CubicSplineTest, ExtendsLinearlyOutsideTheRange) {
  const CubicSpline spline = SineSpline(0.1, 20);
  for (const double edge : {spline.s_begin(), spline.s_end()}) {
    const double v = spline.value(edge);
    const double d = spline.derivative(edge);
    const double sign = edge == spline.s_begin() ? -1.0 : 1.0;
    for (const double distance : {1e-6, 0.5, 3.0, 100.0}) {
      const double s = edge + sign * distance;
      EXPECT_NEAR(spline.value(s), v + d * (s - edge), kTol * (1.0 + distance)) << "s=" << s;
      EXPECT_NEAR(spline.derivative(s), d, kTol) << "s=" << s;
      EXPECT_EQ(spline.second_derivative(s), 0.0) << "s=" << s;
    }
  }
}

TEST(CubicSplineTest, TwoKnotsIsLinear) {
  const CubicSpline spline(1.0, 2.0, {3.0, 7.0});
  for (const double s : {-1.0, 1.0, 1.7, 3.0, 5.0}) {
    EXPECT_NEAR(spline.value(s), 3.0 + 2.0 * (s - 1.0), kTol);
    EXPECT_NEAR(spline.derivative(s), 2.0, kTol);
    EXPECT_EQ(spline.second_derivative(s), 0.0);
  }
}

TEST(CubicSplineTest, NullOutputsAreAllowed) {
  const CubicSpline spline = SineSpline(0.1, 10);
  double d = 0.0;
  spline.evaluate(0.55, nullptr, &d, nullptr);
  EXPECT_EQ(d, spline.derivative(0.55));
  spline.evaluate(0.55, nullptr, nullptr, nullptr);
}

TEST(CubicSplineTest, RejectsBadInput) {
  ExpectInvalidArgument([] { CubicSpline(0.0, 0.0, {1.0, 2.0}); }, "got 0");
  ExpectInvalidArgument([] { CubicSpline(0.0, -0.5, {1.0, 2.0}); }, "got -0.5");
  ExpectInvalidArgument([] { CubicSpline(0.0, kNaN, {1.0, 2.0}); }, "got nan");
  ExpectInvalidArgument([] { CubicSpline(0.0, 0.1, {1.0}); }, "got 1");
  ExpectInvalidArgument([] { CubicSpline(0.0, 0.1, {}); }, "got 0");
  ExpectInvalidArgument([] { CubicSpline(0.0, 0.1, {1.0, kNaN, 2.0}); }, "value[1]");
  ExpectInvalidArgument([] { CubicSpline(0.0, 0.1, {1.0, 2.0, kInf}); }, "got inf");
  ExpectInvalidArgument([] { CubicSpline(kInf, 0.1, {1.0, 2.0}); }, "s0");
}

// ---------------------------------------------------------------------------------------------
// Lane

TEST(LaneTest, StraightLaneMatchesClosedForm) {
  const double x0 = 1.5, y0 = -2.0, heading = 0.7, length = 8.0;
  const Lane lane = Lane::from_curvature(
      x0, y0, heading, length, 0.1, [](double) { return 0.0; }, 0.9);
  EXPECT_EQ(lane.length_m(), length);
  EXPECT_EQ(lane.width_m(), 0.9);
  for (double s = -2.0; s <= length + 2.0; s += 0.037) {
    const LanePoint p = lane.at(s);
    EXPECT_NEAR(p.x_m, x0 + s * std::cos(heading), kTol) << "s=" << s;
    EXPECT_NEAR(p.y_m, y0 + s * std::sin(heading), kTol) << "s=" << s;
    EXPECT_NEAR(p.heading_rad, heading, kTol) << "s=" << s;
    EXPECT_EQ(p.curvature_per_m, 0.0);
    EXPECT_EQ(p.dcurvature_ds_per_m2, 0.0);
  }
}

TEST(LaneTest, CircularLaneMatchesClosedForm) {
  const double radius = 2.5, kappa = 1.0 / radius;
  const double x0 = -1.0, y0 = 0.5, heading0 = 0.3, length = 10.0, ds = 0.05;
  const Lane lane = Lane::from_curvature(
      x0, y0, heading0, length, ds, [kappa](double) { return kappa; }, 1.0);
  auto x_of = [&](double s) {
    return x0 + radius * (std::sin(heading0 + kappa * s) - std::sin(heading0));
  };
  auto y_of = [&](double s) {
    return y0 - radius * (std::cos(heading0 + kappa * s) - std::cos(heading0));
  };

  // At the knots the positions are the RK4 samples; between knots the natural end conditions
  // (the circle's x'' is not zero at the ends) add an O(h^2) error that decays within a few knots,
  // so the interior is checked with the O(h^4) interpolation tolerance.
  const int intervals = static_cast<int>(std::lround(length / ds));
  for (int k = 0; k <= intervals; ++k) {
    const double s = k * ds;
    const LanePoint p = lane.at(s);
    EXPECT_NEAR(p.x_m, x_of(s), kTol) << "s=" << s;
    EXPECT_NEAR(p.y_m, y_of(s), kTol) << "s=" << s;
  }
  constexpr double kInteriorTol = 1e-7;
  for (double s = 0.0; s <= length; s += 0.0173) {
    const LanePoint p = lane.at(s);
    // Heading is linear and curvature constant: splined exactly.
    EXPECT_NEAR(p.heading_rad, heading0 + kappa * s, kTol) << "s=" << s;
    EXPECT_NEAR(p.curvature_per_m, kappa, kTol) << "s=" << s;
    EXPECT_NEAR(p.dcurvature_ds_per_m2, 0.0, kTol) << "s=" << s;
    double dk = 1.0;
    EXPECT_NEAR(lane.curvature(s, &dk), kappa, kTol);
    EXPECT_NEAR(dk, 0.0, kTol);
    EXPECT_NEAR(lane.curvature(s, nullptr), kappa, kTol);
    if (s > 0.5 && s < length - 0.5) {
      EXPECT_NEAR(p.x_m, x_of(s), kInteriorTol) << "s=" << s;
      EXPECT_NEAR(p.y_m, y_of(s), kInteriorTol) << "s=" << s;
    }
  }
}

TEST(LaneTest, ContinuesStraightBeyondBothEnds) {
  const double kappa = 0.2;
  const Lane lane = Lane::from_curvature(
      0.0, 0.0, 0.0, 5.0, 0.05, [kappa](double) { return kappa; }, 1.0);
  const LanePoint begin = lane.at(0.0);
  const LanePoint end = lane.at(lane.length_m());
  EXPECT_NEAR(end.heading_rad, kappa * 5.0, kTol);
  for (const double d : {0.01, 1.0, 7.5}) {
    const LanePoint before = lane.at(-d);
    EXPECT_NEAR(before.x_m, begin.x_m - d * std::cos(begin.heading_rad), kTol);
    EXPECT_NEAR(before.y_m, begin.y_m - d * std::sin(begin.heading_rad), kTol);
    EXPECT_EQ(before.heading_rad, begin.heading_rad);
    EXPECT_EQ(before.curvature_per_m, 0.0);
    EXPECT_EQ(before.dcurvature_ds_per_m2, 0.0);
    const LanePoint after = lane.at(lane.length_m() + d);
    EXPECT_NEAR(after.x_m, end.x_m + d * std::cos(end.heading_rad), kTol);
    EXPECT_NEAR(after.y_m, end.y_m + d * std::sin(end.heading_rad), kTol);
    EXPECT_EQ(after.heading_rad, end.heading_rad);
    EXPECT_EQ(after.curvature_per_m, 0.0);
    double dk = 1.0;
    EXPECT_EQ(lane.curvature(-d, &dk), 0.0);
    EXPECT_EQ(dk, 0.0);
    dk = 1.0;
    EXPECT_EQ(lane.curvature(lane.length_m() + d, &dk), 0.0);
    EXPECT_EQ(dk, 0.0);
  }
}

TEST(LaneTest, AdjustsKnotSpacingToTheLength) {
  // 1.0 / 0.3 = 3.33 intervals would violate ds <= length / 4; 10 / 0.3 -> 33 intervals.
  const Lane lane = Lane::from_curvature(
      0.0, 0.0, 0.0, 10.0, 0.3, [](double s) { return 0.01 * s; }, 1.0);
  // Heading = 0.005 s^2 exactly at the end (Simpson integrates the linear curvature exactly).
  EXPECT_NEAR(lane.at(10.0).heading_rad, 0.5, kTol);
  EXPECT_NEAR(lane.at(10.0).curvature_per_m, 0.1, kTol);
}

TEST(LaneTest, SamplesCurvatureAtKnotsAndMidpoints) {
  std::vector<double> queried;
  Lane::from_curvature(
      0.0, 0.0, 0.0, 1.0, 0.25,
      [&queried](double s) {
        queried.push_back(s);
        return 0.0;
      },
      1.0);
  std::vector<double> expected;
  for (int k = 0; k <= 8; ++k) expected.push_back(0.125 * k);
  std::sort(queried.begin(), queried.end());
  ASSERT_EQ(queried.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_NEAR(queried[i], expected[i], kTol);
}

TEST(LaneTest, RejectsBadInput) {
  const auto zero = [](double) { return 0.0; };
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, -1.0, 0.1, zero, 1.0); },
                        "lane length_m must be > 0, got -1");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 0.0, 0.1, zero, 1.0); },
                        "length_m must be > 0, got 0");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, kNaN, 0.1, zero, 1.0); },
                        "length_m must be finite, got nan");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 10.0, 0.0, zero, 1.0); },
                        "ds_m must be > 0, got 0");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 10.0, -0.2, zero, 1.0); },
                        "ds_m must be > 0, got -0.2");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 10.0, 3.0, zero, 1.0); },
                        "ds_m must be <= length_m / 4 = 2.5, got 3");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 10.0, 0.1, zero, 0.0); },
                        "width_m must be > 0, got 0");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 10.0, 0.1, zero, -0.8); },
                        "width_m must be > 0, got -0.8");
  ExpectInvalidArgument([&] { Lane::from_curvature(kNaN, 0, 0, 10.0, 0.1, zero, 1.0); },
                        "x0_m must be finite, got nan");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, kInf, 0, 10.0, 0.1, zero, 1.0); },
                        "y0_m must be finite, got inf");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, -kInf, 10.0, 0.1, zero, 1.0); },
                        "heading0_rad must be finite, got -inf");
  ExpectInvalidArgument(
      [&] {
        Lane::from_curvature(
            0, 0, 0, 10.0, 0.5, [](double s) { return s > 5.1 ? kNaN : 0.0; }, 1.0);
      },
      "got nan");
  ExpectInvalidArgument([&] { Lane::from_curvature(0, 0, 0, 10.0, 0.1, nullptr, 1.0); },
                        "curvature_of_s");
}

TEST(LaneTest, DefaultLaneIsHarmless) {
  const Lane lane;
  EXPECT_EQ(lane.length_m(), 0.0);
  const LanePoint p = lane.at(0.0);
  EXPECT_EQ(p.x_m, 0.0);
  EXPECT_EQ(lane.curvature(0.0, nullptr), 0.0);
  EXPECT_TRUE(std::isnan(lane.project(1.0, 2.0, 0.0).s_m));
}

// ---------------------------------------------------------------------------------------------
// Lane::from_points

// Points every ~`spacing` m along `lane` (uniform in s, both ends included).
std::vector<Lane::Point> SamplePoints(const Lane& lane, double spacing) {
  const int intervals = static_cast<int>(std::lround(lane.length_m() / spacing));
  std::vector<Lane::Point> points;
  for (int k = 0; k <= intervals; ++k) {
    const LanePoint p = lane.at(lane.length_m() * k / intervals);
    points.push_back({p.x_m, p.y_m});
  }
  return points;
}

struct FitErrors {
  double position_m = 0.0;
  double heading_rad = 0.0;
  double curvature_per_m = 0.0;
  double length_m = 0.0;
};

FitErrors CompareLanes(const Lane& fitted, const Lane& reference) {
  FitErrors e;
  e.length_m = std::abs(fitted.length_m() - reference.length_m());
  for (double s = 0.0; s <= reference.length_m(); s += 0.0071) {
    const LanePoint a = fitted.at(s);
    const LanePoint b = reference.at(s);
    e.position_m = std::max(e.position_m, std::hypot(a.x_m - b.x_m, a.y_m - b.y_m));
    e.heading_rad = std::max(e.heading_rad, std::abs(a.heading_rad - b.heading_rad));
    e.curvature_per_m =
        std::max(e.curvature_per_m, std::abs(a.curvature_per_m - b.curvature_per_m));
  }
  return e;
}

TEST(LaneFromPointsTest, ReproducesTheMergeLanes) {
  // The oracle: today's merge lanes, sampled every h = 0.1 to 0.25 m and refitted, compared at
  // the same s over the whole lane. The errors of a cubic interpolant are O(h^4) in position,
  // O(h^3) in heading and O(h^2) in curvature (a spline's second derivative): measured maxima
  // (both lanes alike)
  //   h = 0.10 m: position 3.0e-7 m, heading 7.9e-6 rad, curvature 6.1e-4 /m
  //   h = 0.15 m: position 1.5e-6 m, heading 3.0e-5 rad, curvature 1.1e-3 /m
  //   h = 0.20 m: position 3.2e-6 m, heading 4.8e-5 rad, curvature 1.3e-3 /m
  //   h = 0.25 m: position 1.2e-5 m, heading 1.4e-4 rad, curvature 3.6e-3 /m
  // The curvature error is ~0.06 h^2 /m^3, largest at the turn's peak (s = 3 m, curvature
  // 0.3 /m, |kappa''| = 0.66 /m^3: 1.2 % of the peak at h = 0.25 m, 0.2 % at h = 0.1 m) and at
  // the raised cosine's ends, where kappa'' jumps. The tolerances are those maxima with a margin
  // of about 2; the 2 mm / 0.01 rad requirements are met by orders of magnitude.
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  struct Case {
    double spacing, position, heading, curvature;
  };
  for (const Case c : {Case{0.1, 1e-6, 2e-5, 1.2e-3}, Case{0.15, 3e-6, 6e-5, 2e-3},
                       Case{0.2, 7e-6, 1e-4, 2.5e-3}, Case{0.25, 2.5e-5, 3e-4, 6e-3}}) {
    for (const Lane& reference : scenario.lanes) {
      const Lane fitted = Lane::from_points(SamplePoints(reference, c.spacing), 0.8, 0.05);
      const FitErrors e = CompareLanes(fitted, reference);
      std::printf(
          "from_points spacing %.2f m: position %.2e m, heading %.2e rad, curvature %.2e /m,"
          " length %.2e m\n",
          c.spacing, e.position_m, e.heading_rad, e.curvature_per_m, e.length_m);
      EXPECT_LT(e.position_m, c.position) << "spacing " << c.spacing;
      EXPECT_LT(e.position_m, 2e-3) << "spacing " << c.spacing;
      EXPECT_LT(e.heading_rad, c.heading) << "spacing " << c.spacing;
      EXPECT_LT(e.heading_rad, 0.01) << "spacing " << c.spacing;
      EXPECT_LT(e.curvature_per_m, c.curvature) << "spacing " << c.spacing;
      EXPECT_LT(e.length_m, 1e-5) << "spacing " << c.spacing;
      EXPECT_EQ(fitted.width_m(), 0.8);
    }
  }
}

TEST(LaneFromPointsTest, CircleHasCurvatureOneOverR) {
  // 3/4 of a circle of radius 2 m, counter-clockwise (left turn, +1/R) and clockwise (-1/R),
  // points h = 0.1 m apart. The interior curvature error is the O(h^2) h^2 / (12 R^3) = 1e-4 /m
  // (measured 1.0e-4); the not-a-knot ends are O(h^2) too with a larger constant (measured
  // 8.8e-4 /m at the end points, decaying inwards over ~1 m). Both scale as h^2 (at h = 0.2 m:
  // 4.2e-4 and 3.5e-3 /m).
  const double radius = 2.0;
  for (const double sign : {1.0, -1.0}) {
    std::vector<Lane::Point> points;
    const int count = static_cast<int>(std::lround(1.5 * kPi * radius / 0.1));
    for (int k = 0; k <= count; ++k) {
      const double a = 1.5 * kPi * k / count;
      points.push_back({3.0 + radius * std::sin(a), -1.0 + sign * radius * (1.0 - std::cos(a))});
    }
    const Lane lane = Lane::from_points(points, 1.0, 0.05);
    EXPECT_NEAR(lane.length_m(), 1.5 * kPi * radius, 1e-4);
    for (double s = 0.0; s <= lane.length_m(); s += 0.013) {
      const LanePoint p = lane.at(s);
      const bool interior = s > 1.0 && s < lane.length_m() - 1.0;
      EXPECT_NEAR(p.curvature_per_m, sign / radius, interior ? 1.5e-4 : 1.5e-3) << "s=" << s;
      EXPECT_NEAR(p.heading_rad, sign * s / radius, 1e-4) << "s=" << s;
      // The resampled splines (ds 0.05 m) have natural ends, like from_curvature's: an O(ds^2)
      // ripple between the first and last few knots on a curve that starts in a turn.
      const double position_tol = s > 0.5 && s < lane.length_m() - 0.5 ? 1e-6 : 1e-4;
      EXPECT_NEAR(p.x_m, 3.0 + radius * std::sin(s / radius), position_tol) << "s=" << s;
      EXPECT_NEAR(p.y_m, -1.0 + sign * radius * (1.0 - std::cos(s / radius)), position_tol)
          << "s=" << s;
    }
    // project() works unchanged on the fitted lane.
    const LanePoint mid = lane.at(2.0);
    const FrenetPose f = lane.project(mid.x_m - 0.1 * std::sin(mid.heading_rad),
                                      mid.y_m + 0.1 * std::cos(mid.heading_rad), mid.heading_rad);
    EXPECT_NEAR(f.s_m, 2.0, 1e-7);
    EXPECT_NEAR(f.n_m, 0.1, 1e-7);
    EXPECT_NEAR(f.xi_rad, 0.0, 1e-7);
  }
}

TEST(LaneFromPointsTest, StraightLineWithUnevenSpacingIsExact) {
  const std::vector<Lane::Point> points = {
      {1.0, 1.0}, {1.3, 1.4}, {2.5, 3.0}, {2.8, 3.4}, {7.0, 9.0}};
  const Lane lane = Lane::from_points(points, 0.5, 0.1);
  const double heading = std::atan2(0.8, 0.6);
  EXPECT_NEAR(lane.length_m(), 10.0, kTol);
  for (double s = -1.0; s <= 11.0; s += 0.037) {
    const LanePoint p = lane.at(s);
    EXPECT_NEAR(p.x_m, 1.0 + 0.6 * s, kTol) << "s=" << s;
    EXPECT_NEAR(p.y_m, 1.0 + 0.8 * s, kTol) << "s=" << s;
    EXPECT_NEAR(p.heading_rad, heading, kTol) << "s=" << s;
    EXPECT_NEAR(p.curvature_per_m, 0.0, kTol) << "s=" << s;
  }
}

TEST(LaneFromPointsTest, ThreePointsGiveTheirParabola) {
  const Lane lane = Lane::from_points({{0.0, 0.0}, {1.0, 0.1}, {2.0, 0.0}}, 0.5, 0.05);
  EXPECT_GT(lane.length_m(), 2.0);
  EXPECT_NEAR(lane.at(0.5 * lane.length_m()).y_m, 0.1, 1e-6);
  EXPECT_LT(lane.at(0.5 * lane.length_m()).curvature_per_m, 0.0);  // a right turn
}

TEST(LaneFromPointsTest, HeadingIsContinuousAcrossPi) {
  // A loop through heading pi: the heading spline keeps increasing instead of wrapping.
  std::vector<Lane::Point> points;
  for (int k = 0; k <= 40; ++k) {
    const double a = 1.8 * kPi * k / 40;
    points.push_back({std::sin(a), 1.0 - std::cos(a)});
  }
  const Lane lane = Lane::from_points(points, 0.5, 0.05);
  EXPECT_NEAR(lane.at(lane.length_m()).heading_rad, 1.8 * kPi, 1e-3);
}

TEST(LaneFromPointsTest, RejectsBadInput) {
  const std::vector<Lane::Point> ok = {{0.0, 0.0}, {1.0, 0.0}, {2.0, 0.0}};
  ExpectInvalidArgument(
      [] {
        Lane::from_points({{0.0, 0.0}, {1.0, 0.0}}, 0.8, 0.05);
      },
      "at least 3 centreline points, got 2");
  ExpectInvalidArgument(
      [] {
        Lane::from_points({{0.0, 0.0}, {1.0, kNaN}, {2.0, 0.0}}, 0.8, 0.05);
      },
      "point[1] must be finite, got (1, nan)");
  ExpectInvalidArgument(
      [] {
        Lane::from_points({{0.0, 0.0}, {0.0, 0.0}, {2.0, 0.0}}, 0.8, 0.05);
      },
      "point[1] (0, 0) is within 1e-06 m of point[0]");
  ExpectInvalidArgument(
      [] {
        Lane::from_points({{0.0, 0.0}, {1.0, 0.0}, {0.5, 0.1}}, 0.8, 0.05);
      },
      "point[2] (0.5, 0.1) turns the centreline by");
  ExpectInvalidArgument([&] { Lane::from_points(ok, -0.8, 0.05); },
                        "width_m must be > 0, got -0.8");
  ExpectInvalidArgument([&] { Lane::from_points(ok, kInf, 0.05); },
                        "width_m must be finite, got inf");
  ExpectInvalidArgument([&] { Lane::from_points(ok, 0.8, 0.0); }, "ds_m must be > 0, got 0");
  ExpectInvalidArgument([&] { Lane::from_points(ok, 0.8, 1.0); },
                        "ds_m must be <= length_m / 4 = 0.5, got 1");
}

// ---------------------------------------------------------------------------------------------
// Projection

// Cartesian pose of the curvilinear coordinates (s, n, xi).
struct Pose {
  double x, y, heading;
};
Pose ToCartesian(const Lane& lane, double s, double n, double xi) {
  const LanePoint c = lane.at(s);
  return {c.x_m - n * std::sin(c.heading_rad), c.y_m + n * std::cos(c.heading_rad),
          c.heading_rad + xi};
}

void ExpectRoundTrip(const Lane& lane, double s, double n, double xi, double hint) {
  const Pose p = ToCartesian(lane, s, n, xi);
  const FrenetPose f = lane.project(p.x, p.y, p.heading, hint);
  EXPECT_NEAR(f.s_m, s, kRoundTripTol) << "s=" << s << " n=" << n << " hint=" << hint;
  EXPECT_NEAR(f.n_m, n, kRoundTripTol) << "s=" << s << " n=" << n << " hint=" << hint;
  EXPECT_NEAR(f.xi_rad, xi, kRoundTripTol) << "s=" << s << " xi=" << xi << " hint=" << hint;
}

TEST(LaneProjectionTest, RoundTripOnMergeLanes) {
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  std::mt19937 rng(42);
  for (const Lane& lane : scenario.lanes) {
    const double half = 0.5 * lane.width_m();
    std::uniform_real_distribution<double> s_dist(0.0, lane.length_m());
    std::uniform_real_distribution<double> n_dist(-0.999 * half, 0.999 * half);
    std::uniform_real_distribution<double> xi_dist(-3.1, 3.1);
    std::uniform_real_distribution<double> hint_offset(-0.9, 0.9);
    for (int trial = 0; trial < 500; ++trial) {
      const double s = s_dist(rng), n = n_dist(rng), xi = xi_dist(rng);
      ExpectRoundTrip(lane, s, n, xi, kNaN);
      ExpectRoundTrip(lane, s, n, xi, s + hint_offset(rng));
    }
    // Knots and the ends themselves.
    for (const double s : {0.0, 1e-12, scenario.merge_s_m, lane.length_m()}) {
      ExpectRoundTrip(lane, s, 0.3, 0.1, kNaN);
      ExpectRoundTrip(lane, s, -0.3, -0.1, s);
    }
  }
}

TEST(LaneProjectionTest, RoundTripOnCircularLane) {
  const Lane lane = Lane::from_curvature(
      2.0, -1.0, 1.0, 12.0, 0.05, [](double) { return 0.4; }, 1.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> s_dist(0.0, lane.length_m());
  std::uniform_real_distribution<double> n_dist(-0.5, 0.5);
  for (int trial = 0; trial < 300; ++trial) {
    const double s = s_dist(rng), n = n_dist(rng);
    ExpectRoundTrip(lane, s, n, 0.0, kNaN);
    ExpectRoundTrip(lane, s, n, 0.0, s - 0.5);
  }
}

TEST(LaneProjectionTest, RecoversPointsOnTheStraightExtensions) {
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> beyond(0.05, 4.0);
  std::uniform_real_distribution<double> n_dist(-0.39, 0.39);
  std::uniform_real_distribution<double> xi_dist(-1.0, 1.0);
  for (const Lane& lane : scenario.lanes) {
    for (int trial = 0; trial < 100; ++trial) {
      const double before = -beyond(rng);
      const double after = lane.length_m() + beyond(rng);
      const double n = n_dist(rng), xi = xi_dist(rng);
      ExpectRoundTrip(lane, before, n, xi, kNaN);
      ExpectRoundTrip(lane, before, n, xi, before + 0.5);
      ExpectRoundTrip(lane, after, n, xi, kNaN);
      ExpectRoundTrip(lane, after, n, xi, after - 0.5);
      const Pose p = ToCartesian(lane, before, n, xi);
      EXPECT_LT(lane.project(p.x, p.y, p.heading).s_m, 0.0);
      const Pose q = ToCartesian(lane, after, n, xi);
      EXPECT_GT(lane.project(q.x, q.y, q.heading).s_m, lane.length_m());
    }
  }
}

TEST(LaneProjectionTest, HintFollowsTheDistanceBeyondItsWindow) {
  // A hint that is a few metres off still finds the local minimum by walking downhill.
  const Lane lane = Lane::from_curvature(
      0.0, 0.0, 0.0, 20.0, 0.1, [](double) { return 0.0; }, 1.0);
  const FrenetPose f = lane.project(12.0, 0.2, 0.0, 5.0);
  EXPECT_NEAR(f.s_m, 12.0, kTol);
  EXPECT_NEAR(f.n_m, 0.2, kTol);
  const FrenetPose far_end = lane.project(30.0, -0.2, 0.0, 100.0);
  EXPECT_NEAR(far_end.s_m, 30.0, kTol);
  EXPECT_NEAR(far_end.n_m, -0.2, kTol);
}

TEST(LaneProjectionTest, WrapsRelativeHeading) {
  const Lane lane = Lane::from_curvature(
      0.0, 0.0, 0.5, 10.0, 0.1, [](double) { return 0.0; }, 1.0);
  const LanePoint c = lane.at(3.0);
  EXPECT_NEAR(lane.project(c.x_m, c.y_m, 0.5 + 2.0 * kPi + 0.25).xi_rad, 0.25, kTol);
  EXPECT_NEAR(lane.project(c.x_m, c.y_m, 0.5 - 4.0 * kPi - 0.25).xi_rad, -0.25, kTol);
  const double xi = lane.project(c.x_m, c.y_m, 0.5 - kPi).xi_rad;
  EXPECT_GT(xi, 0.0);  // (-pi, pi]: -pi maps to +pi
  EXPECT_NEAR(xi, kPi, kTol);
}

TEST(LaneProjectionTest, EvaluationAndProjectionDoNotAllocate) {
  if (!test::kCountAllocations) GTEST_SKIP() << "allocation counting is off under ASan";
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  const Lane& lane = scenario.lanes[0];
  double sink = 0.0;
  test::CountAllocations counter(test::AllocScope::kAllThreads);
  for (double s = -1.0; s <= lane.length_m() + 1.0; s += 0.1) {
    const LanePoint p = lane.at(s);
    double dk = 0.0;
    sink += p.x_m + lane.curvature(s, &dk) + dk;
    const FrenetPose f = lane.project(p.x_m + 0.1, p.y_m - 0.1, 0.2);
    const FrenetPose g = lane.project(p.x_m - 0.1, p.y_m + 0.1, 0.2, s);
    sink += f.s_m + g.n_m;
  }
  counter.Stop();
  EXPECT_EQ(counter.new_calls(), 0);
  EXPECT_TRUE(std::isfinite(sink));
}

// ---------------------------------------------------------------------------------------------
// MergeScenario

TEST(MergeScenarioTest, LanesMeetAtTheOriginTangentToX) {
  const MergeGeometry geometry;
  const MergeScenario scenario = MergeScenario::make(geometry);
  EXPECT_DOUBLE_EQ(scenario.merge_s_m, geometry.straight_before_m + geometry.turn_length_m);
  for (const Lane& lane : scenario.lanes) {
    EXPECT_NEAR(lane.length_m(),
                geometry.straight_before_m + geometry.turn_length_m + geometry.merged_length_m,
                kTol);
    EXPECT_EQ(lane.width_m(), geometry.lane_width_m);
    const LanePoint m = lane.at(scenario.merge_s_m);
    EXPECT_NEAR(m.x_m, 0.0, kTol);
    EXPECT_NEAR(m.y_m, 0.0, kTol);
    EXPECT_NEAR(m.heading_rad, 0.0, kTol);
    EXPECT_NEAR(m.curvature_per_m, 0.0, kTol);
  }
  EXPECT_GT(scenario.lanes[0].at(0.0).y_m, 0.0);
  EXPECT_LT(scenario.lanes[1].at(0.0).y_m, 0.0);
  EXPECT_NEAR(scenario.lanes[0].at(0.0).heading_rad, -geometry.approach_angle_rad, kTol);
  EXPECT_NEAR(scenario.lanes[1].at(0.0).heading_rad, geometry.approach_angle_rad, kTol);
}

TEST(MergeScenarioTest, LaneOneMirrorsLaneZero) {
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  const Lane& a = scenario.lanes[0];
  const Lane& b = scenario.lanes[1];
  for (double s = -1.0; s <= a.length_m() + 1.0; s += 0.0191) {
    const LanePoint p = a.at(s);
    const LanePoint q = b.at(s);
    EXPECT_NEAR(q.x_m, p.x_m, kTol) << "s=" << s;
    EXPECT_NEAR(q.y_m, -p.y_m, kTol) << "s=" << s;
    EXPECT_NEAR(q.heading_rad, -p.heading_rad, kTol) << "s=" << s;
    EXPECT_NEAR(q.curvature_per_m, -p.curvature_per_m, kTol) << "s=" << s;
    EXPECT_NEAR(q.dcurvature_ds_per_m2, -p.dcurvature_ds_per_m2, kTol) << "s=" << s;
  }
}

TEST(MergeScenarioTest, LanesCoincideAfterTheMerge) {
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  const double ds = scenario.geometry.ds_m;
  // On the knots the samples are exact; between knots just after the merge point the C2 spline
  // rings slightly (~8e-9 m) because the true y(s) has a jump in its fourth derivative there;
  // the interpolation bound is 5/384 ds^4 max(y4) ~ 5e-8 m.
  constexpr double kBetweenKnotsTol = 5e-8;
  for (double s = scenario.merge_s_m; s <= scenario.lanes[0].length_m() + 2.0; s += ds / 7.0) {
    const LanePoint p = scenario.lanes[0].at(s);
    const LanePoint q = scenario.lanes[1].at(s);
    EXPECT_NEAR(p.x_m, q.x_m, kTol) << "s=" << s;
    EXPECT_NEAR(p.y_m, q.y_m, kBetweenKnotsTol) << "s=" << s;
    EXPECT_NEAR(p.x_m, s - scenario.merge_s_m, kBetweenKnotsTol) << "s=" << s;
    EXPECT_NEAR(p.y_m, 0.0, kBetweenKnotsTol) << "s=" << s;
    EXPECT_NEAR(p.heading_rad, 0.0, kBetweenKnotsTol) << "s=" << s;
  }
  for (double s = scenario.merge_s_m; s <= scenario.lanes[0].length_m() + 1e-12; s += ds) {
    const LanePoint p = scenario.lanes[0].at(s);
    const LanePoint q = scenario.lanes[1].at(s);
    EXPECT_NEAR(p.y_m, q.y_m, kTol) << "s=" << s;
    EXPECT_NEAR(p.y_m, 0.0, kTol) << "s=" << s;
    EXPECT_NEAR(p.x_m, s - scenario.merge_s_m, kTol) << "s=" << s;
  }
  // Before the merge the lanes are apart.
  const double before = scenario.merge_s_m - 0.5 * scenario.geometry.turn_length_m;
  EXPECT_GT(scenario.lanes[0].at(before).y_m - scenario.lanes[1].at(before).y_m, 0.1);
}

TEST(MergeScenarioTest, CurvatureProfileIsTheRaisedCosine) {
  const MergeGeometry g;
  const MergeScenario scenario = MergeScenario::make(g);
  const double k0 = 2.0 * g.approach_angle_rad / g.turn_length_m;
  constexpr double kSplineTol = 1e-3;  // curvature spline across the raised cosine's C1 joints
  for (double s = 0.0; s <= scenario.lanes[0].length_m(); s += 0.0217) {
    const double u = s - g.straight_before_m;
    const double expected = u < 0.0 || u > g.turn_length_m
                                ? 0.0
                                : k0 * 0.5 * (1.0 - std::cos(2.0 * kPi * u / g.turn_length_m));
    EXPECT_NEAR(scenario.lanes[0].curvature(s, nullptr), expected, kSplineTol) << "s=" << s;
  }
}

TEST(MergeScenarioTest, HeadingIntegratesCurvatureAndArclengthIsUnitSpeed) {
  const MergeScenario scenario = MergeScenario::make(MergeGeometry{});
  constexpr double kHeadingRateTol = 1e-4;  // heading spline derivative vs curvature spline
  constexpr double kUnitSpeedTol = 1e-5;
  const double h = kFiniteDiffStep;
  for (const Lane& lane : scenario.lanes) {
    for (double s = 2 * h; s <= lane.length_m() - 2 * h; s += 0.0173) {
      const LanePoint minus = lane.at(s - h);
      const LanePoint plus = lane.at(s + h);
      const LanePoint here = lane.at(s);
      EXPECT_NEAR((plus.heading_rad - minus.heading_rad) / (2.0 * h), here.curvature_per_m,
                  kHeadingRateTol)
          << "s=" << s;
      const double dx = (plus.x_m - minus.x_m) / (2.0 * h);
      const double dy = (plus.y_m - minus.y_m) / (2.0 * h);
      EXPECT_NEAR(dx * dx + dy * dy, 1.0, kUnitSpeedTol) << "s=" << s;
      EXPECT_NEAR(std::atan2(dy, dx), here.heading_rad, kUnitSpeedTol) << "s=" << s;
      EXPECT_NEAR((plus.curvature_per_m - minus.curvature_per_m) / (2.0 * h),
                  here.dcurvature_ds_per_m2, kFiniteDiffTol * 1e3)
          << "s=" << s;
    }
  }
}

TEST(MergeScenarioTest, PositionsConvergeWithKnotSpacing) {
  // RK4 + knot interpolation: halving ds changes the knot positions by far less than a micrometre.
  MergeGeometry fine;
  fine.ds_m = 0.05 / 8.0;
  const MergeScenario coarse_scenario = MergeScenario::make(MergeGeometry{});
  const MergeScenario fine_scenario = MergeScenario::make(fine);
  constexpr double kConvergenceTol = 1e-7;
  for (double s = 0.0; s <= coarse_scenario.lanes[0].length_m() + 1e-12; s += 0.05) {
    const LanePoint a = coarse_scenario.lanes[0].at(s);
    const LanePoint b = fine_scenario.lanes[0].at(s);
    EXPECT_NEAR(a.x_m, b.x_m, kConvergenceTol) << "s=" << s;
    EXPECT_NEAR(a.y_m, b.y_m, kConvergenceTol) << "s=" << s;
  }
}

TEST(MergeScenarioTest, RejectsBadGeometry) {
  auto with = [](auto mutate) {
    MergeGeometry g;
    mutate(g);
    return g;
  };
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.approach_angle_rad = 0.0; })); },
      "approach_angle_rad must be in (0, pi/2), got 0");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.approach_angle_rad = 2.0; })); },
      "got 2");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.approach_angle_rad = -0.3; })); },
      "got -0.3");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.straight_before_m = 0.0; })); },
      "straight_before_m must be > 0 and finite, got 0");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.turn_length_m = -3.0; })); },
      "turn_length_m must be > 0 and finite, got -3");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.merged_length_m = kNaN; })); },
      "merged_length_m must be > 0 and finite, got nan");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.lane_width_m = 0.0; })); },
      "lane_width_m must be > 0 and finite, got 0");
  ExpectInvalidArgument(
      [&] { MergeScenario::make(with([](MergeGeometry& g) { g.ds_m = -0.05; })); },
      "ds_m must be > 0 and finite, got -0.05");
}

TEST(MergeScenarioTest, CustomGeometry) {
  MergeGeometry g;
  g.approach_angle_rad = 1.2;
  g.straight_before_m = 2.0;
  g.turn_length_m = 4.0;
  g.merged_length_m = 6.0;
  g.lane_width_m = 1.0;
  g.ds_m = 0.04;
  const MergeScenario scenario = MergeScenario::make(g);
  EXPECT_DOUBLE_EQ(scenario.merge_s_m, 6.0);
  for (const Lane& lane : scenario.lanes) {
    const LanePoint m = lane.at(scenario.merge_s_m);
    EXPECT_NEAR(m.x_m, 0.0, kTol);
    EXPECT_NEAR(m.y_m, 0.0, kTol);
    EXPECT_NEAR(m.heading_rad, 0.0, kTol);
    EXPECT_NEAR(lane.at(lane.length_m()).x_m, g.merged_length_m, kTol);
  }
}

}  // namespace
}  // namespace mpog
