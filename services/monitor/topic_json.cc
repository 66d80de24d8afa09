#include "services/monitor/topic_json.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <type_traits>

namespace mpog::services {

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

namespace {

// Builds {"k":v,...} in order.
class Obj {
 public:
  template <class T>
  Obj& add(const char* key, T v) {
    open(key);
    if constexpr (std::is_same_v<T, bool>) {
      out_ += v ? "true" : "false";
    } else if constexpr (std::is_floating_point_v<T>) {
      out_ += json_number(v);
    } else if constexpr (std::is_signed_v<T>) {
      out_ += std::to_string(static_cast<long long>(v));
    } else {
      out_ += std::to_string(static_cast<unsigned long long>(v));
    }
    return *this;
  }
  Obj& raw(const char* key, const std::string& json) {
    open(key);
    out_ += json;
    return *this;
  }
  template <class Seq>
  Obj& numbers(const char* key, const Seq& values) {
    std::string a = "[";
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (i > 0) a += ',';
      a += json_number(values[i]);
    }
    return raw(key, a + "]");
  }
  std::string str() const { return out_ + "}"; }

 private:
  void open(const char* key) {
    out_ += out_.size() > 1 ? "," : "";
    out_ += '"';
    out_ += key;
    out_ += "\":";
  }
  std::string out_ = "{";
};

std::string plan_point(const msg::PlanPoint& q) {
  return Obj()
      .add("px_m", q.px_m())
      .add("py_m", q.py_m())
      .add("heading_rad", q.heading_rad())
      .add("speed_mps", q.speed_mps())
      .add("steer_rad", q.steer_rad())
      .add("steer_rate_radps", q.steer_rate_radps())
      .add("accel_mps2", q.accel_mps2())
      .str();
}

std::string mode_solution(const msg::ModeSolution& m) {
  return Obj()
      .add("valid", m.valid())
      .add("lq_status", m.lq_status())
      .add("solve_status", m.solve_status())
      .add("order", m.order())
      .add("label", m.label())
      .add("warm", m.warm())
      .add("recovered", m.recovered())
      .add("iterations", m.iterations())
      .add("nominal_x_len", m.nominal_x().size())
      .add("nominal_u_len", m.nominal_u().size())
      .str();
}

}  // namespace

std::string to_json(const msg::LoopStats& l) {
  return Obj()
      .add("period_s", l.period_s())
      .add("rate_hz", l.rate_hz())
      .add("ticks", l.ticks())
      .add("deadline_misses", l.deadline_misses())
      .add("compute_p50_s", l.compute_p50_s())
      .add("compute_p99_s", l.compute_p99_s())
      .add("compute_max_s", l.compute_max_s())
      .str();
}

std::string to_json(const msg::VehicleState& s) {
  return Obj()
      .add("car_id", s.car_id())
      .add("stamp_ns", s.stamp_ns())
      .add("seq", s.seq())
      .add("px_m", s.px_m())
      .add("py_m", s.py_m())
      .add("heading_rad", s.heading_rad())
      .add("speed_mps", s.speed_mps())
      .add("steer_rad", s.steer_rad())
      .add("yaw_rate_radps", s.yaw_rate_radps())
      .add("accel_mps2", s.accel_mps2())
      .add("lane_id", s.lane_id())
      .add("s_m", s.s_m())
      .add("n_m", s.n_m())
      .add("xi_rad", s.xi_rad())
      .add("flags", s.flags())
      .str();
}

std::string to_json(const msg::TrackerStatus& s) {
  return Obj()
      .add("car_id", s.car_id())
      .add("stamp_ns", s.stamp_ns())
      .add("seq", s.seq())
      .add("watchdog", s.watchdog())
      .add("watchdog_stops", s.watchdog_stops())
      .add("last_stop_cause", s.last_stop_cause())
      .add("resumes", s.resumes())
      .add("plan_seq_regressions", s.plan_seq_regressions())
      .add("plan_age_ns", s.plan_age_ns())
      .add("state_age_ns", s.state_age_ns())
      .add("speed_cmd_mps", s.speed_cmd_mps())
      .add("steer_cmd_rad", s.steer_cmd_rad())
      .add("cross_track_error_m", s.cross_track_error_m())
      .add("speed_error_mps", s.speed_error_mps())
      .add("state_to_command_ns", s.state_to_command_ns())
      .add("commands_sent", s.commands_sent())
      .add("command_failures", s.command_failures())
      .add("bad_states", s.bad_states())
      .add("bad_plans", s.bad_plans())
      .add("can_rx_frames", s.can_rx_frames())
      .add("can_tx_frames", s.can_tx_frames())
      .add("can_errors", s.can_errors())
      .add("can_bus_state", s.can_bus_state())
      .add("vesc_status_fresh", s.vesc_status_fresh())
      .add("vesc_speed_mps", s.vesc_speed_mps())
      .raw("loop", to_json(s.loop()))
      .str();
}

std::string to_json(const msg::Belief& b) {
  return Obj()
      .add("car_id", b.car_id())
      .add("stamp_ns", b.stamp_ns())
      .add("seq", b.seq())
      .add("observation_stamp_ns", b.observation_stamp_ns())
      .add("modes_base_stamp_ns", b.modes_base_stamp_ns())
      .add("num_modes", b.num_modes())
      .numbers("probability", b.probability())
      .numbers("order", b.order())
      .add("num_agents", b.num_agents())
      .numbers("estimated_steer_rate_radps", b.estimated_steer_rate_radps())
      .numbers("estimated_accel_mps2", b.estimated_accel_mps2())
      .add("belief_updates", b.belief_updates())
      .add("degenerate_updates", b.degenerate_updates())
      .add("no_evidence_updates", b.no_evidence_updates())
      .add("invalid_observations", b.invalid_observations())
      .raw("loop", to_json(b.loop()))
      .str();
}

std::string to_json(const msg::EgoPlan& p) {
  std::string points = "[";
  for (std::size_t i = 0; i < p.points().size(); ++i) {
    if (i > 0) points += ',';
    points += plan_point(p.points()[i]);
  }
  points += ']';
  return Obj()
      .add("car_id", p.car_id())
      .add("stamp_ns", p.stamp_ns())
      .add("seq", p.seq())
      .add("start_stamp_ns", p.start_stamp_ns())
      .add("dt_s", p.dt_s())
      .add("strategy", p.strategy())
      .add("flags", p.flags())
      .add("mode_used", p.mode_used())
      .raw("points", points)
      .raw("loop", to_json(p.loop()))
      .str();
}

std::string to_json(const msg::GameModes& m) {
  std::string modes = "[";
  for (std::size_t i = 0; i < m.modes().size(); ++i) {
    if (i > 0) modes += ',';
    modes += mode_solution(m.modes()[i]);
  }
  modes += ']';
  return Obj()
      .add("car_id", m.car_id())
      .add("stamp_ns", m.stamp_ns())
      .add("seq", m.seq())
      .add("base_stamp_ns", m.base_stamp_ns())
      .add("solve_duration_ns", m.solve_duration_ns())
      .add("strategy", m.strategy())
      .add("num_agents", m.num_agents())
      .add("state_dim", m.state_dim())
      .add("control_dim", m.control_dim())
      .add("horizon_steps", m.horizon_steps())
      .add("dt_s", m.dt_s())
      .add("beta", m.beta())
      .add("fixed_agents", m.fixed_agents())
      .raw("modes", modes)
      .raw("loop", to_json(m.loop()))
      .str();
}

}  // namespace mpog::services
