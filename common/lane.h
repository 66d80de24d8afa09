// Lane geometry: a centreline as cubic splines in arclength (position, heading, signed curvature),
// constant width, and the projection of a Cartesian pose to curvilinear coordinates (s, n, xi).
// Pure geometry: no I/O, no clocks.
#pragma once

#include <array>
#include <functional>
#include <limits>
#include <vector>

namespace mpog {

// A natural cubic spline on uniformly spaced knots s_k = s0 + k * ds. Evaluation is O(1) and
// allocation-free. Outside [s0, s_end] it extends linearly (value and slope of the end point;
// zero second derivative), so callers never read garbage past the ends.
class CubicSpline {
 public:
  CubicSpline() = default;
  // Throws std::invalid_argument if ds <= 0, fewer than 2 values, or a value is not finite.
  CubicSpline(double s0, double ds, std::vector<double> values);

  double value(double s) const;
  double derivative(double s) const;
  double second_derivative(double s) const;
  // All three at once; any pointer may be null.
  void evaluate(double s, double* value, double* derivative, double* second_derivative) const;

  double s_begin() const { return s0_; }
  double s_end() const { return s0_ + ds_ * static_cast<double>(values_.size() - 1); }

 private:
  void set_segments();  // inv_ds_ and segments_ from values_ and second_
  double s0_ = 0.0;
  double ds_ = 1.0;
  double inv_ds_ = 1.0;
  std::vector<double> values_;
  std::vector<double> second_;  // second derivatives at the knots (natural: zero at both ends)
  // Segment i's cubic in b = (s - s_i) / ds in [0, 1]: c[0] + b (c[1] + b (c[2] + b c[3])), the
  // spline's own polynomial (from values_ and second_) in Horner form: one contiguous read and
  // three fused steps per evaluation, the hot path of the dynamics (the lane's curvature at each
  // RK4 stage).
  std::vector<std::array<double, 4>> segments_;
};

// A point of the centreline.
struct LanePoint {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;
  double curvature_per_m = 0.0;       // signed, positive = turning left
  double dcurvature_ds_per_m2 = 0.0;  // d(curvature)/ds
};

// Curvilinear coordinates of a pose relative to a lane.
struct FrenetPose {
  double s_m = 0.0;     // arclength of the closest centreline point
  double n_m = 0.0;     // signed lateral offset, positive to the left of the centreline
  double xi_rad = 0.0;  // heading relative to the centreline, wrapped to (-pi, pi]
};

class Lane {
 public:
  Lane() = default;

  // Integrates heading and position from a start pose along the curvature profile `curvature_of_s`
  // (1/m, sampled every ds_m over [0, length_m]), then fits cubic splines in s to x, y, heading and
  // curvature. Throws std::invalid_argument naming the value for length_m <= 0, ds_m <= 0,
  // ds_m > length_m / 4, width_m <= 0, or a non-finite start pose or curvature sample.
  static Lane from_curvature(double x0_m, double y0_m, double heading0_rad, double length_m,
                             double ds_m, const std::function<double(double)>& curvature_of_s,
                             double width_m);

  // A lane through centreline points (x, y), in driving order: at least 3 finite points,
  // consecutive points distinct (more than 1e-6 m apart), no sharp reversal (consecutive chords
  // turn by less than 90 degrees). Interpolating cubic splines x(t), y(t) (not-a-knot ends) are fit
  // on the chord arclength t, the true arclength s(t) of that curve is integrated, and x, y,
  // heading = atan2(y', x') (continuous, starting in (-pi, pi]) and the signed curvature
  // (x' y'' - y' x'') / |r'|^3 are resampled on uniform knots in s (spacing ds_m, adjusted to
  // divide the length) into the same splines from_curvature builds. s = 0 at the first point,
  // length_m() = the arclength to the last. Throws std::invalid_argument naming the value for a
  // bad point, width_m <= 0, ds_m <= 0 or ds_m > length_m / 4.
  struct Point {
    double x_m = 0.0;
    double y_m = 0.0;
  };
  static Lane from_points(const std::vector<Point>& points, double width_m, double ds_m);

  double length_m() const { return length_m_; }
  double width_m() const { return width_m_; }

  // Centreline at s. Beyond [0, length] the lane continues straight with the end heading and zero
  // curvature (so the dynamics stay defined for predictions that run past the end).
  LanePoint at(double s_m) const;
  // Curvature and its derivative only (the dynamics' hot path); dcurvature may be null.
  double curvature(double s_m, double* dcurvature_ds) const;

  // Closest-point projection of a pose. `s_hint_m`, when finite, starts the search near a previous
  // answer; otherwise the whole lane (plus the straight extensions) is searched. Allocation-free.
  FrenetPose project(double x_m, double y_m, double heading_rad,
                     double s_hint_m = std::numeric_limits<double>::quiet_NaN()) const;

 private:
  // The lane from its knots every ds_m from s = 0: both constructors end here.
  static Lane from_knots(double length_m, double width_m, double ds_m, std::vector<double> x,
                         std::vector<double> y, std::vector<double> heading,
                         std::vector<double> curvature);

  double length_m_ = 0.0;
  double width_m_ = 0.0;
  double ds_m_ = 0.0;
  CubicSpline x_, y_, heading_, curvature_;
};

// The paper's Fig. 4 setting: two lanes that join into one. The merged lane runs along +x from the
// merge point at the origin. Lane 0 (the ego's, "left") arrives from y > 0, lane 1 mirrored from
// y < 0; each is a straight approach at -/+approach_angle, a smooth turn (raised-cosine curvature)
// ending tangent to the x axis exactly at the merge point, then the shared straight lane.
struct MergeGeometry {
  double approach_angle_rad = 0.45;
  double straight_before_m = 1.5;  // straight approach before the turn
  double turn_length_m = 3.0;      // arclength of the turn, ending at the merge point
  double merged_length_m = 10.0;   // shared lane after the merge point
  double lane_width_m = 0.8;
  double ds_m = 0.05;  // spline knot spacing
};

struct MergeScenario {
  MergeGeometry geometry;  // what make() built it from (a scenario file's lanes: unused)
  Lane lanes[2];
  double merge_s_m = 0.0;  // arclength of the merge point on either lane (the same on both)

  // Throws std::invalid_argument naming the value for non-positive lengths, width, or an approach
  // angle outside (0, pi/2).
  static MergeScenario make(const MergeGeometry& geometry);
};

// A road of lanes meeting at one conflict point: a merge (two lanes joining into one) or an
// intersection box (lanes crossing). Every lane, and the conflict point's arclength on each; what
// the plant, the recorder and the trackers' safety layer drive on.
struct Road {
  std::vector<Lane> lanes;
  std::vector<double> conflict_s_m;  // one per lane
  // The merge's two lanes, the merge point on both.
  static Road of(const MergeScenario& merge);
};

}  // namespace mpog
