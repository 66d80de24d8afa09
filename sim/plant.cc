#include "sim/plant.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "common/check.h"
#include "common/merge.h"

namespace mpog::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * kPi);  // [-pi, pi]
  return a <= -kPi ? a + 2.0 * kPi : a;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

SpeedProfile::SpeedProfile(std::vector<ScriptPoint> points) : points_(std::move(points)) {
  MPOG_THROW_UNLESS(!points_.empty(), "a speed profile needs at least one point");
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const ScriptPoint& p = points_[i];
    MPOG_THROW_UNLESS(
        std::isfinite(p.t_s) && std::isfinite(p.speed_mps) && std::isfinite(p.steer_rad),
        "profile point " << i << " is not finite: t=" << p.t_s << " speed=" << p.speed_mps
                         << " steer=" << p.steer_rad);
    MPOG_THROW_UNLESS(p.t_s >= 0.0, "profile point " << i << ": time must be >= 0, got " << p.t_s);
    MPOG_THROW_UNLESS(i == 0 || p.t_s > points_[i - 1].t_s,
                      "profile point " << i << ": times must increase, got " << p.t_s << " after "
                                       << points_[i - 1].t_s);
    MPOG_THROW_UNLESS(std::fabs(p.steer_rad) <= kMaxSteerRad,
                      "profile point " << i << ": |steer| must be <= " << kMaxSteerRad
                                       << " rad, got " << p.steer_rad);
  }
}

SpeedProfile SpeedProfile::parse(const std::string& text) {
  std::vector<ScriptPoint> points;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item)) {
    // A line may hold several ';'-separated points.
    std::istringstream line(item.substr(0, item.find('#')));
    std::string point;
    while (std::getline(line, point, ';')) {
      point = trim(point);
      if (point.empty()) continue;
      std::string fields[3];
      std::istringstream ps(point);
      int n = 0;
      std::string field;
      while (std::getline(ps, field, ',')) {
        MPOG_THROW_UNLESS(n < 3, "profile point '" << point << "': expected T,SPEED,STEER");
        fields[n++] = trim(field);
      }
      MPOG_THROW_UNLESS(n == 3, "profile point '" << point << "': expected T,SPEED,STEER");
      double v[3];
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        v[k] = std::strtod(fields[k].c_str(), &end);
        MPOG_THROW_UNLESS(!fields[k].empty() && end != nullptr && *end == '\0',
                          "profile point '" << point << "': '" << fields[k] << "' is not a number");
      }
      points.push_back(ScriptPoint{v[0], v[1], v[2]});
    }
  }
  return SpeedProfile(std::move(points));
}

SpeedProfile SpeedProfile::load(const std::string& path) {
  std::ifstream in(path);
  MPOG_THROW_UNLESS(in.good(), "cannot read the profile file '" << path << "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  try {
    return parse(buffer.str());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

ScriptPoint SpeedProfile::at(double t_s) const {
  if (points_.empty()) return ScriptPoint{t_s, 0.0, 0.0};
  if (t_s <= points_.front().t_s)
    return ScriptPoint{t_s, points_.front().speed_mps, points_.front().steer_rad};
  if (t_s >= points_.back().t_s)
    return ScriptPoint{t_s, points_.back().speed_mps, points_.back().steer_rad};
  std::size_t i = 1;
  while (points_[i].t_s < t_s) ++i;
  const ScriptPoint& a = points_[i - 1];
  const ScriptPoint& b = points_[i];
  const double w = (t_s - a.t_s) / (b.t_s - a.t_s);
  return ScriptPoint{t_s, a.speed_mps + w * (b.speed_mps - a.speed_mps),
                     a.steer_rad + w * (b.steer_rad - a.steer_rad)};
}

const char* to_string(PlantEventKind kind) {
  switch (kind) {
    case PlantEventKind::kTimeoutEngaged:
      return "timeout_engaged";
    case PlantEventKind::kTimeoutCleared:
      return "timeout_cleared";
    case PlantEventKind::kPassedMerge:
      return "passed_merge";
    case PlantEventKind::kCollision:
      return "collision";
    case PlantEventKind::kCollisionCleared:
      return "collision_cleared";
  }
  return "unknown";
}

void validate(const PlantConfig& c) {
  MPOG_THROW_UNLESS(
      std::isfinite(c.rate_hz) && c.rate_hz >= PlantConfig::kMinRateHz && c.rate_hz <= 20000.0,
      "rate_hz must be in [" << PlantConfig::kMinRateHz << ", 20000], got " << c.rate_hz);
  MPOG_THROW_UNLESS(std::isfinite(c.car_radius_m) && c.car_radius_m >= 0.0,
                    "car_radius_m must be >= 0, got " << c.car_radius_m);
  MPOG_THROW_UNLESS(std::isfinite(c.wheelbase_m) && c.wheelbase_m > 0.0,
                    "wheelbase_m must be > 0, got " << c.wheelbase_m);
  MPOG_THROW_UNLESS(!c.road.lanes.empty() && c.road.conflict_s_m.size() == c.road.lanes.size(),
                    "the road needs lanes and one conflict arclength per lane, got "
                        << c.road.lanes.size() << " lanes and " << c.road.conflict_s_m.size()
                        << " arclengths");
  MPOG_THROW_UNLESS(!c.cars.empty(), "the plant needs at least one car");
  MPOG_THROW_UNLESS(static_cast<int>(c.cars.size()) <= PlantConfig::kMaxCars,
                    "at most " << PlantConfig::kMaxCars << " cars, got " << c.cars.size());
  for (std::size_t i = 0; i < c.cars.size(); ++i) {
    const PlantCarConfig& car = c.cars[i];
    MPOG_THROW_UNLESS(car.car_id < PlantConfig::kMaxCars,
                      "car_id must be 0.." << PlantConfig::kMaxCars - 1 << ", got "
                                           << static_cast<int>(car.car_id));
    MPOG_THROW_UNLESS(car.lane >= 0 && car.lane < static_cast<int>(c.road.lanes.size()),
                      "car " << static_cast<int>(car.car_id) << ": lane must be in [0, "
                             << c.road.lanes.size() << "), got " << car.lane);
    MPOG_THROW_UNLESS(std::isfinite(car.start_s_m) && std::isfinite(car.start_n_m) &&
                          std::isfinite(car.start_speed_mps),
                      "car " << static_cast<int>(car.car_id) << ": start s=" << car.start_s_m
                             << " n=" << car.start_n_m << " speed=" << car.start_speed_mps
                             << " must be finite");
    if (car.has_vesc) validate(car.vesc);
    for (std::size_t j = 0; j < i; ++j) {
      MPOG_THROW_UNLESS(c.cars[j].car_id != car.car_id,
                        "car_id " << static_cast<int>(car.car_id) << " is used twice");
      MPOG_THROW_UNLESS(!car.has_vesc || !c.cars[j].has_vesc ||
                            c.cars[j].vesc.controller_id != car.vesc.controller_id,
                        "VESC controller id " << static_cast<int>(car.vesc.controller_id)
                                              << " is used by cars "
                                              << static_cast<int>(c.cars[j].car_id) << " and "
                                              << static_cast<int>(car.car_id));
    }
  }
}

Plant::Plant(const PlantConfig& config, int64_t start_ns)
    : config_(config), start_ns_(start_ns), t_ns_(start_ns) {
  validate(config);
  step_ns_ = static_cast<int64_t>(std::llround(1e9 / config.rate_hz));
  dt_s_ = static_cast<double>(step_ns_) * 1e-9;
  BicycleParams bp;
  bp.wheelbase_m = config.wheelbase_m;
  bp.dt_s = dt_s_;
  cars_.resize(config.cars.size());
  for (std::size_t i = 0; i < cars_.size(); ++i) {
    Car& car = cars_[i];
    car.config = config.cars[i];
    const Lane& lane = config_.road.lanes[static_cast<std::size_t>(car.config.lane)];
    car.bicycle = std::make_unique<Bicycle>(bp, &lane);
    car.x = car_state_on_lane(lane, car.config.start_s_m, car.config.start_n_m,
                              car.config.start_speed_mps);
    car.passed_merge = car.config.start_s_m >=
                       config_.road.conflict_s_m[static_cast<std::size_t>(car.config.lane)];
    if (car.config.has_vesc) {
      car.vesc =
          std::make_unique<VescEmulator>(car.config.vesc, car.config.start_speed_mps, start_ns);
      car.x[car::kV] = car.vesc->speed_mps();
      car.x[car::kZeta] = car.vesc->steering_angle_rad();
    } else if (!car.config.script.empty()) {
      const ScriptPoint p = car.config.script.at(0.0);
      car.x[car::kV] = p.speed_mps;
      car.x[car::kZeta] = p.steer_rad + (car.config.follow_lane ? lane_keeping_steer(car) : 0.0);
    } else if (car.config.follow_lane) {
      car.x[car::kZeta] = lane_keeping_steer(car);
    }
  }
  contact_.assign(cars_.size() * cars_.size(), 0);
}

double Plant::lane_keeping_steer(const Car& car) const {
  const double kappa = car.bicycle->lane().curvature(car.x[car::kS], nullptr);
  const double zeta = std::atan(config_.wheelbase_m * kappa) -
                      PlantCarConfig::kLaneGainN * car.x[car::kN] -
                      PlantCarConfig::kLaneGainXi * wrap_angle(car.x[car::kXi]);
  return std::fmin(std::fmax(zeta, -SpeedProfile::kMaxSteerRad), SpeedProfile::kMaxSteerRad);
}

void Plant::restart_at(int64_t now_ns) {
  if (steps_ != 0) throw std::logic_error("Plant::restart_at after the first step");
  if (now_ns < t_ns_) throw std::logic_error("Plant::restart_at before the plant's start");
  start_ns_ = now_ns;
  t_ns_ = now_ns;
}

int Plant::advance_to(int64_t now_ns) {
  int n = 0;
  while (t_ns_ + step_ns_ <= now_ns) {
    step();
    ++n;
  }
  return n;
}

void Plant::step() {
  const int64_t t_next = t_ns_ + step_ns_;
  for (int i = 0; i < num_cars(); ++i) {
    Car& car = cars_[i];
    double v_target = car.x[car::kV];
    double zeta_target = car.x[car::kZeta];
    if (car.vesc) {
      if (car.vesc->step(t_next, dt_s_).timeout_engaged) {
        push(PlantEvent{PlantEventKind::kTimeoutEngaged, t_next, i, -1, car.vesc->speed_mps()});
      }
      v_target = car.vesc->speed_mps();
      zeta_target = car.vesc->steering_angle_rad();
    } else if (!car.config.script.empty()) {
      const ScriptPoint p = car.config.script.at(static_cast<double>(t_next - start_ns_) * 1e-9);
      v_target = p.speed_mps;
      zeta_target = p.steer_rad;
      if (car.config.follow_lane) zeta_target += lane_keeping_steer(car);
    } else if (car.config.follow_lane) {
      zeta_target = lane_keeping_steer(car);
    }
    // v and zeta have constant derivatives within the step, so RK4 lands on the targets exactly.
    CarControl u;
    u[car::kAccel] = (v_target - car.x[car::kV]) / dt_s_;
    u[car::kDzeta] = (zeta_target - car.x[car::kZeta]) / dt_s_;
    CarState next;
    car.bicycle->integrate(car.x, u, dt_s_, &next);
    next[car::kV] = v_target;  // exact (removes rounding)
    next[car::kZeta] = zeta_target;
    car.x = next;
    car.accel_mps2 = u[car::kAccel];
    if (!car.passed_merge &&
        car.x[car::kS] >= config_.road.conflict_s_m[static_cast<std::size_t>(car.config.lane)]) {
      car.passed_merge = true;
      push(PlantEvent{PlantEventKind::kPassedMerge, t_next, i, -1, car.x[car::kV]});
    }
  }
  t_ns_ = t_next;
  ++steps_;
  check_collisions();
}

void Plant::check_collisions() {
  const int n = num_cars();
  const double limit = config_.contact_distance_m();
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const double d = std::hypot(cars_[a].x[car::kPx] - cars_[b].x[car::kPx],
                                  cars_[a].x[car::kPy] - cars_[b].x[car::kPy]);
      uint8_t& contact = contact_[static_cast<std::size_t>(a * n + b)];
      const bool now = d < limit;
      if (now && contact == 0) {
        ++collisions_;
        push(PlantEvent{PlantEventKind::kCollision, t_ns_, a, b, d});
      } else if (!now && contact != 0) {
        push(PlantEvent{PlantEventKind::kCollisionCleared, t_ns_, a, b, d});
      }
      contact = now ? 1 : 0;
    }
  }
}

bool Plant::in_collision(int a, int b) const {
  if (a > b) std::swap(a, b);
  return contact_[static_cast<std::size_t>(a * num_cars() + b)] != 0;
}

VescEmulator::FrameResult Plant::handle_frame(int car, const hw::CanFrame& frame, int64_t now_ns) {
  Car& c = cars_[car];
  if (!c.vesc) return VescEmulator::FrameResult{};
  const auto r = c.vesc->handle_frame(frame, now_ns);
  if (r.timeout_cleared) {
    push(PlantEvent{PlantEventKind::kTimeoutCleared, now_ns, car, -1, c.vesc->speed_mps()});
  }
  return r;
}

nodes::VehicleState Plant::output(int car) const {
  const Car& c = cars_[car];
  nodes::VehicleState o;
  o.car_id = c.config.car_id;
  o.px_m = c.x[car::kPx];
  o.py_m = c.x[car::kPy];
  o.heading_rad = wrap_angle(c.x[car::kTheta]);
  o.speed_mps = c.x[car::kV];
  o.steer_rad = c.x[car::kZeta];
  o.yaw_rate_radps = c.x[car::kV] * std::tan(c.x[car::kZeta]) / config_.wheelbase_m;
  o.accel_mps2 = c.accel_mps2;
  o.lane_id = static_cast<uint8_t>(c.config.lane);
  o.s_m = c.x[car::kS];
  o.n_m = c.x[car::kN];
  o.xi_rad = wrap_angle(c.x[car::kXi]);
  return o;
}

void Plant::push(const PlantEvent& e) {
  if (event_count_ == kEventCapacity) {
    ++events_dropped_;
    return;
  }
  events_[static_cast<std::size_t>((event_head_ + event_count_) % kEventCapacity)] = e;
  ++event_count_;
}

int Plant::take_events(PlantEvent* out, int max) {
  int n = 0;
  while (n < max && event_count_ > 0) {
    out[n++] = events_[static_cast<std::size_t>(event_head_)];
    event_head_ = (event_head_ + 1) % kEventCapacity;
    --event_count_;
  }
  return n;
}

}  // namespace mpog::sim
