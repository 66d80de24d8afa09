#include "common/scenario.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <random>
#include <sstream>
#include <utility>

#include "common/check.h"
#include "common/limits.h"
#include "common/vehicle.h"

namespace mpog {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Sanity bounds of the numeric keys (docs/scenarios.md lists them).
constexpr int kMaxHorizon = 10000;
constexpr double kMaxDtS = 1.0;
constexpr double kMaxRateHz = 20000.0;
constexpr double kMaxSpeedMps = 10.0;
constexpr double kMaxLengthM = 100.0;  // widths, wheelbase, radius, knot spacing
constexpr double kMaxKnotSpacingM = 1.0;
constexpr int kMaxVescId = 254;
// A rendered value longer than this is cut ("...").
constexpr std::size_t kMaxRenderedChars = 60;

std::string format_double(double v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, result.ptr);
}

// A derived quantity (a distance, a length) in a message: a few significant digits.
std::string format_measure(double v, int digits = 4) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", digits, v);
  return buffer;
}

std::string join(const std::vector<std::string>& items) {
  if (items.empty()) return "(none)";
  std::string out;
  for (const std::string& item : items) {
    if (!out.empty()) out += ", ";
    out += item;
  }
  return out;
}

// The value of a node as written (close enough: TOML's own spelling of numbers and strings).
std::string render(const toml::node& node) {
  std::string out;
  switch (node.type()) {
    case toml::node_type::string: {
      out = "\"";
      for (const char c : node.as_string()->get()) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
      }
      out += '"';
      break;
    }
    case toml::node_type::integer:
      out = std::to_string(node.as_integer()->get());
      break;
    case toml::node_type::floating_point:
      out = format_double(node.as_floating_point()->get());
      if (out.find_first_of(".ein") == std::string::npos) out += ".0";  // 1.0, not 1
      break;
    case toml::node_type::boolean:
      out = node.as_boolean()->get() ? "true" : "false";
      break;
    case toml::node_type::array: {
      out = "[";
      const toml::array& array = *node.as_array();
      for (std::size_t i = 0; i < array.size() && out.size() <= kMaxRenderedChars; ++i) {
        if (i > 0) out += ", ";
        out += render(*array.get(i));
      }
      out += "]";
      break;
    }
    case toml::node_type::table:
      out = "{...}";
      break;
    default:  // date, time, date-time: not used by scenarios
      out = "(date/time)";
      break;
  }
  if (out.size() > kMaxRenderedChars) out = out.substr(0, kMaxRenderedChars) + "...";
  return out;
}

std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "a date/time";
  }
}

int line_of(const toml::node& node) {
  return static_cast<int>(node.source().begin.line);
}

// One table of the document with its dotted path ("" for the root, "cars[1]", "vehicle"): typed,
// checked access to its keys, every failure a ScenarioError at the offending node.
class Table {
 public:
  Table(const std::string* file, const toml::table* table, std::string path)
      : file_(file), table_(table), path_(std::move(path)) {}

  const std::string& path() const { return path_; }
  int line() const { return line_of(*table_); }
  std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }

  [[noreturn]] void fail_at(const toml::node& node, const std::string& key,
                            const std::string& reason) const {
    throw ScenarioError(*file_, line_of(node), key, render(node), reason);
  }
  [[noreturn]] void fail(std::string_view key, const std::string& reason) const {
    const toml::node* node = table_->get(key);
    if (node == nullptr) throw ScenarioError(*file_, line(), key_path(key), "", reason);
    fail_at(*node, key_path(key), reason);
  }

  // Every key must be one of `allowed`.
  void allow_only(std::initializer_list<const char*> allowed) const {
    for (auto&& entry : *table_) {
      // Not a structured binding: clang 14 (the fuzz preset) refuses one captured by a lambda.
      const auto& key = entry.first;
      const auto& node = entry.second;
      const bool known = std::any_of(allowed.begin(), allowed.end(),
                                     [&](const char* a) { return key.str() == a; });
      if (known) continue;
      std::vector<std::string> names(allowed.begin(), allowed.end());
      throw ScenarioError(*file_, static_cast<int>(key.source().begin.line), key_path(key.str()),
                          render(node), "unknown key (allowed here: " + join(names) + ")");
    }
  }

  const toml::node* find(std::string_view key) const { return table_->get(key); }

  const toml::node& required(std::string_view key) const {
    const toml::node* node = find(key);
    if (node == nullptr) fail(key, "missing (required)");
    return *node;
  }

  // A number (integer or float), finite; `fallback` when absent (required when nullopt).
  double number(std::string_view key, std::optional<double> fallback) const {
    const toml::node* node = find(key);
    if (node == nullptr) {
      if (!fallback) fail(key, "missing (required)");
      return *fallback;
    }
    double v = 0.0;
    if (node->is_integer()) {
      v = static_cast<double>(node->as_integer()->get());
    } else if (node->is_floating_point()) {
      v = node->as_floating_point()->get();
    } else {
      fail_at(*node, key_path(key), "wrong type: expected a number, got " + type_name(*node));
    }
    if (!std::isfinite(v)) fail_at(*node, key_path(key), "not a finite number");
    return v;
  }

  // A number in [lo, hi] (open at either end when asked).
  double number_in(std::string_view key, std::optional<double> fallback, double lo, double hi,
                   bool lo_open = false, bool hi_open = false) const {
    const double v = number(key, fallback);
    const bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok) {
      fail(key, "out of range: must be in " + std::string(lo_open ? "(" : "[") + format_double(lo) +
                    ", " + format_double(hi) + (hi_open ? ")" : "]"));
    }
    return v;
  }

  int integer_in(std::string_view key, std::optional<int> fallback, int lo, int hi) const {
    const toml::node* node = find(key);
    if (node == nullptr) {
      if (!fallback) fail(key, "missing (required)");
      return *fallback;
    }
    if (!node->is_integer()) {
      fail_at(*node, key_path(key), "wrong type: expected an integer, got " + type_name(*node));
    }
    const int64_t v = node->as_integer()->get();
    if (v < lo || v > hi) {
      fail_at(*node, key_path(key),
              "out of range: must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return static_cast<int>(v);
  }

  bool boolean(std::string_view key, bool fallback) const {
    const toml::node* node = find(key);
    if (node == nullptr) return fallback;
    if (!node->is_boolean()) {
      fail_at(*node, key_path(key), "wrong type: expected true or false, got " + type_name(*node));
    }
    return node->as_boolean()->get();
  }

  std::string string(std::string_view key, std::optional<std::string> fallback) const {
    const toml::node* node = find(key);
    if (node == nullptr) {
      if (!fallback) fail(key, "missing (required)");
      return *fallback;
    }
    if (!node->is_string()) {
      fail_at(*node, key_path(key), "wrong type: expected a string, got " + type_name(*node));
    }
    std::string v = node->as_string()->get();
    if (v.empty()) fail_at(*node, key_path(key), "must not be empty");
    return v;
  }

  // A sub-table ([name]); nullopt when absent.
  std::optional<Table> table(std::string_view key) const {
    const toml::node* node = find(key);
    if (node == nullptr) return std::nullopt;
    if (!node->is_table()) {
      fail_at(*node, key_path(key),
              "wrong type: expected a table ([" + std::string(key) + "]), got " + type_name(*node));
    }
    return Table(file_, node->as_table(), key_path(key));
  }

  // An array of tables ([[name]]), each element's path "name[i]"; empty when absent and not
  // required.
  std::vector<Table> tables(std::string_view key, bool is_required) const {
    const toml::node* node = find(key);
    if (node == nullptr) {
      if (is_required) fail(key, "missing (required: at least one [[" + std::string(key) + "]])");
      return {};
    }
    const std::string wrong = "wrong type: expected an array of tables ([[" + std::string(key) +
                              "]]), got " + type_name(*node);
    if (!node->is_array()) fail_at(*node, key_path(key), wrong);
    const toml::array& array = *node->as_array();
    std::vector<Table> out;
    for (std::size_t i = 0; i < array.size(); ++i) {
      const toml::node& element = *array.get(i);
      const std::string path = key_path(key) + "[" + std::to_string(i) + "]";
      if (!element.is_table()) {
        fail_at(element, path, "wrong type: expected a table, got " + type_name(element));
      }
      out.emplace_back(file_, element.as_table(), path);
    }
    if (is_required && out.empty()) fail(key, "must not be empty");
    return out;
  }

 private:
  const std::string* file_;
  const toml::table* table_;
  std::string path_;
};

// A finite number element of an array (a point's coordinate).
double element_number(const Table& owner, const toml::node& node, const std::string& path) {
  double v = 0.0;
  if (node.is_integer()) {
    v = static_cast<double>(node.as_integer()->get());
  } else if (node.is_floating_point()) {
    v = node.as_floating_point()->get();
  } else {
    owner.fail_at(node, path, "wrong type: expected a number, got " + type_name(node));
  }
  if (!std::isfinite(v)) owner.fail_at(node, path, "not a finite number");
  return v;
}

ScenarioLane read_lane(const Table& t) {
  t.allow_only({"name", "width_m", "ds_m", "points"});
  ScenarioLane lane;
  lane.name = t.string("name", std::nullopt);
  lane.width_m = t.number_in("width_m", 0.8, 0.0, kMaxLengthM, true);
  lane.ds_m = t.number_in("ds_m", 0.05, 0.0, kMaxKnotSpacingM, true);
  const toml::node& points = t.required("points");
  const std::string points_path = t.key_path("points");
  if (!points.is_array()) {
    t.fail_at(points, points_path,
              "wrong type: expected an array of [x, y] points, got " + type_name(points));
  }
  const toml::array& array = *points.as_array();
  for (std::size_t i = 0; i < array.size(); ++i) {
    const toml::node& p = *array.get(i);
    const std::string path = points_path + "[" + std::to_string(i) + "]";
    if (!p.is_array() || p.as_array()->size() != 2) {
      t.fail_at(p, path, "expected a point [x, y] (metres)");
    }
    const toml::array& xy = *p.as_array();
    lane.points.push_back(
        {element_number(t, *xy.get(0), path + "[0]"), element_number(t, *xy.get(1), path + "[1]")});
  }
  try {
    lane.lane = Lane::from_points(lane.points, lane.width_m, lane.ds_m);
  } catch (const std::invalid_argument& e) {
    t.fail_at(points, points_path, e.what());
  }
  return lane;
}

// The index of the lane called `name` (the node holding it names the error).
int lane_index(const Table& t, const std::vector<ScenarioLane>& lanes, const toml::node& node,
               const std::string& path) {
  if (!node.is_string()) {
    t.fail_at(node, path, "wrong type: expected a lane name, got " + type_name(node));
  }
  const std::string& name = node.as_string()->get();
  for (std::size_t i = 0; i < lanes.size(); ++i) {
    if (lanes[i].name == name) return static_cast<int>(i);
  }
  std::vector<std::string> names;
  for (const ScenarioLane& lane : lanes) names.push_back(lane.name);
  t.fail_at(node, path, "unknown lane (lanes: " + join(names) + ")");
}

ScenarioConflict read_conflict(const Table& t, const std::vector<ScenarioLane>& lanes) {
  t.allow_only({"name", "lanes", "x_m", "y_m"});
  ScenarioConflict c;
  c.name = t.string("name", std::nullopt);
  const toml::node& names = t.required("lanes");
  const std::string names_path = t.key_path("lanes");
  if (!names.is_array() || names.as_array()->size() < 2 ||
      names.as_array()->size() > static_cast<std::size_t>(kMaxLanes)) {
    t.fail_at(names, names_path,
              "expected 2.." + std::to_string(kMaxLanes) + " lane names [\"a\", \"b\", ...]");
  }
  c.x_m = t.number("x_m", std::nullopt);
  c.y_m = t.number("y_m", std::nullopt);
  const toml::array& array = *names.as_array();
  for (std::size_t k = 0; k < array.size(); ++k) {
    const toml::node& node = *array.get(k);
    const std::string path = names_path + "[" + std::to_string(k) + "]";
    const int index = lane_index(t, lanes, node, path);
    const std::string& name = lanes[static_cast<std::size_t>(index)].name;
    for (std::size_t j = 0; j < k; ++j) {
      if (c.lanes[j] == index) {
        t.fail_at(node, path,
                  "lane named twice in one conflict (also " + names_path + "[" + std::to_string(j) +
                      "])");
      }
    }
    // The lane must pass within kConflictToleranceM of the point, inside its length.
    const Lane& lane = lanes[static_cast<std::size_t>(index)].lane;
    const double s = std::clamp(lane.project(c.x_m, c.y_m, 0.0).s_m, 0.0, lane.length_m());
    const LanePoint on = lane.at(s);
    const double distance = std::hypot(on.x_m - c.x_m, on.y_m - c.y_m);
    if (!(distance <= kConflictToleranceM)) {
      t.fail_at(node, path,
                "lane \"" + name + "\" passes " + format_measure(distance) +
                    " m from the conflict point (" + format_double(c.x_m) + ", " +
                    format_double(c.y_m) + "); tolerance " + format_double(kConflictToleranceM) +
                    " m");
    }
    c.lanes.push_back(index);
    c.lane_names.push_back(name);
    c.s_m.push_back(s);
  }
  return c;
}

ScenarioCar read_car(const Table& t, const std::vector<ScenarioLane>& lanes,
                     const ScenarioLimits& limits, int car_count) {
  t.allow_only({"id", "lane", "start_s_m", "start_n_m", "start_speed_mps", "target_speed_mps",
                "vesc_id", "strategy"});
  ScenarioCar car;
  car.id = t.integer_in("id", std::nullopt, 0, car_count - 1);
  car.lane = lane_index(t, lanes, t.required("lane"), t.key_path("lane"));
  const ScenarioLane& lane = lanes[static_cast<std::size_t>(car.lane)];
  car.start_s_m = t.number("start_s_m", std::nullopt);
  if (car.start_s_m < 0.0 || car.start_s_m > lane.lane.length_m()) {
    t.fail("start_s_m", "off its lane: must be in [0, " + format_measure(lane.lane.length_m(), 6) +
                            "] (the length of lane \"" + lane.name + "\")");
  }
  car.start_n_m = t.number("start_n_m", 0.0);
  if (std::abs(car.start_n_m) > 0.5 * lane.width_m) {
    t.fail("start_n_m", "off its lane: |n| must be <= width_m / 2 = " +
                            format_double(0.5 * lane.width_m) + " (lane \"" + lane.name + "\")");
  }
  car.start_speed_mps = t.number_in("start_speed_mps", std::nullopt, 0.0, kMaxSpeedMps);
  car.target_speed_mps = t.number_in("target_speed_mps", 2.0, 0.0, kMaxSpeedMps);
  car.vesc_id = t.integer_in("vesc_id", std::nullopt, 0, kMaxVescId);
  car.strategy = t.string("strategy", std::nullopt);
  if (std::find(limits.strategies.begin(), limits.strategies.end(), car.strategy) ==
      limits.strategies.end()) {
    t.fail("strategy", "unknown strategy (known: " + join(limits.strategies) + ")");
  }
  return car;
}

// Centre of a car's start in the plane.
Lane::Point start_position(const Scenario& scenario, const ScenarioCar& car) {
  const LanePoint c = scenario.lanes[static_cast<std::size_t>(car.lane)].lane.at(car.start_s_m);
  return {c.x_m - car.start_n_m * std::sin(c.heading_rad),
          c.y_m + car.start_n_m * std::cos(c.heading_rad)};
}

}  // namespace

ScenarioError::ScenarioError(std::string file, int line, std::string key, std::string value,
                             std::string reason)
    : std::runtime_error([&] {
        std::string what = file;
        if (line > 0) what += ":" + std::to_string(line);
        what += ": ";
        if (!key.empty()) {
          what += key;
          if (!value.empty()) what += " = " + value;
          what += ": ";
        }
        return what + reason;
      }()),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      value_(std::move(value)),
      reason_(std::move(reason)) {}

Scenario parse_scenario(std::string_view text, const std::string& source,
                        const ScenarioLimits& limits) {
  MPOG_THROW_UNLESS(limits.max_cars >= 1,
                    "scenario limits: max_cars must be >= 1, got " << limits.max_cars);
  toml::table document;
  try {
    document = toml::parse(text, std::string_view(source));
  } catch (const toml::parse_error& e) {
    throw ScenarioError(source, static_cast<int>(e.source().begin.line), "", "",
                        "TOML syntax error: " + std::string(e.description()));
  }
  const Table root(&source, &document, "");
  root.allow_only({"name", "description", "horizon", "dt_s", "beta", "rates", "jitter", "vehicle",
                   "safety", "lanes", "conflicts", "cars"});

  Scenario scenario;
  scenario.source = source;
  scenario.name = root.string("name", std::nullopt);
  if (root.find("description") != nullptr) {
    scenario.description = root.string("description", std::nullopt);
  }
  scenario.horizon = root.integer_in("horizon", 60, 2, kMaxHorizon);
  scenario.dt_s = root.number_in("dt_s", 0.05, 0.0, kMaxDtS, true);
  scenario.beta = root.number_in("beta", 1.0, 0.0, 1e6, true);

  if (const auto t = root.table("rates")) {
    t->allow_only({"plant_hz", "state_hz", "planner_hz", "farm_hz"});
    ScenarioRates& r = scenario.rates;
    r.plant_hz = t->number_in("plant_hz", r.plant_hz, 0.0, kMaxRateHz, true);
    r.state_hz = t->number_in("state_hz", r.state_hz, 0.0, kMaxRateHz, true);
    r.planner_hz = t->number_in("planner_hz", r.planner_hz, 0.0, kMaxRateHz, true);
    r.farm_hz = t->number_in("farm_hz", r.farm_hz, 0.0, kMaxRateHz, true);
  }
  if (const auto t = root.table("jitter")) {
    t->allow_only({"start_s_m", "start_speed_mps"});
    ScenarioJitter& j = scenario.jitter;
    j.start_s_m = t->number_in("start_s_m", j.start_s_m, 0.0, kMaxLengthM);
    j.start_speed_mps = t->number_in("start_speed_mps", j.start_speed_mps, 0.0, kMaxSpeedMps);
  }
  if (const auto t = root.table("vehicle")) {
    t->allow_only({"wheelbase_m", "max_steer_rad", "radius_m", "speed_to_erpm_gain",
                   "speed_to_erpm_offset", "steering_angle_to_servo_gain",
                   "steering_angle_to_servo_offset", "accel_min_bound_mps2", "accel_max_bound_mps2",
                   "steer_rate_bound_radps", "vesc_timeout_s", "vesc_timeout_brake_current_a"});
    ScenarioVehicle& v = scenario.vehicle;
    v.wheelbase_m = t->number_in("wheelbase_m", v.wheelbase_m, 0.0, kMaxLengthM, true);
    v.max_steer_rad = t->number_in("max_steer_rad", v.max_steer_rad, 0.0, 0.5 * kPi, true, true);
    v.radius_m = t->number_in("radius_m", v.radius_m, 0.0, kMaxLengthM, true);
    v.speed_to_erpm_gain = t->number("speed_to_erpm_gain", v.speed_to_erpm_gain);
    if (v.speed_to_erpm_gain == 0.0) t->fail("speed_to_erpm_gain", "must not be 0");
    v.speed_to_erpm_offset = t->number("speed_to_erpm_offset", v.speed_to_erpm_offset);
    v.steering_angle_to_servo_gain =
        t->number("steering_angle_to_servo_gain", v.steering_angle_to_servo_gain);
    if (v.steering_angle_to_servo_gain == 0.0) {
      t->fail("steering_angle_to_servo_gain", "must not be 0");
    }
    v.steering_angle_to_servo_offset =
        t->number("steering_angle_to_servo_offset", v.steering_angle_to_servo_offset);
    v.accel_min_bound_mps2 =
        t->number_in("accel_min_bound_mps2", v.accel_min_bound_mps2, -100.0, 0.0, false, true);
    v.accel_max_bound_mps2 =
        t->number_in("accel_max_bound_mps2", v.accel_max_bound_mps2, 0.0, 100.0, true);
    v.steer_rate_bound_radps =
        t->number_in("steer_rate_bound_radps", v.steer_rate_bound_radps, 0.0, 100.0, true);
    v.vesc_timeout_s = t->number_in("vesc_timeout_s", v.vesc_timeout_s, 0.02, 10.0);
    v.vesc_timeout_brake_current_a =
        t->number_in("vesc_timeout_brake_current_a", v.vesc_timeout_brake_current_a, 0.0, 100.0);
  }

  std::optional<Table> safety_table = root.table("safety");
  if (safety_table) {
    const Table& t = *safety_table;
    t.allow_only({"enabled", "max_decel_mps2", "reaction_time_s", "margin_m"});
    ScenarioSafety& f = scenario.safety;
    f.enabled = t.boolean("enabled", f.enabled);
    f.max_decel_mps2 = t.number_in("max_decel_mps2", f.max_decel_mps2, 0.0, 20.0, true);
    f.reaction_time_s = t.number_in("reaction_time_s", f.reaction_time_s, 0.0, 2.0);
    f.margin_m = t.number_in("margin_m", f.margin_m, 0.0, kMaxLengthM);
  }

  // Lanes: at most kMaxLanes, unique names.
  const std::vector<Table> lanes = root.tables("lanes", true);
  if (lanes.size() > static_cast<std::size_t>(kMaxLanes)) {
    root.fail("lanes", std::to_string(lanes.size()) + " lanes, but a scenario has at most " +
                           std::to_string(kMaxLanes));
  }
  for (const Table& t : lanes) {
    ScenarioLane lane = read_lane(t);
    for (const ScenarioLane& other : scenario.lanes) {
      if (other.name == lane.name) t.fail("name", "duplicate lane name");
    }
    scenario.lanes.push_back(std::move(lane));
  }
  if (safety_table) {
    for (const ScenarioLane& lane : scenario.lanes) {
      if (scenario.safety.margin_m >= lane.lane.length_m()) {
        safety_table->fail("margin_m", "larger than lane '" + lane.name + "' (" +
                                           format_double(lane.lane.length_m()) + " m long)");
      }
    }
  }

  // Conflict points, unique names.
  for (const Table& t : root.tables("conflicts", false)) {
    ScenarioConflict conflict = read_conflict(t, scenario.lanes);
    for (const ScenarioConflict& other : scenario.conflicts) {
      if (other.name == conflict.name) t.fail("name", "duplicate conflict name");
    }
    scenario.conflicts.push_back(std::move(conflict));
  }

  // Cars: at most max_cars, ids 0..n-1 and VESC ids unique, starts apart.
  const std::vector<Table> cars = root.tables("cars", true);
  if (cars.size() > static_cast<std::size_t>(limits.max_cars)) {
    root.fail("cars", std::to_string(cars.size()) + " cars, but this build runs at most " +
                          std::to_string(limits.max_cars));
  }
  std::vector<const Table*> car_tables;
  for (const Table& t : cars) {
    const ScenarioCar car = read_car(t, scenario.lanes, limits, static_cast<int>(cars.size()));
    for (std::size_t j = 0; j < scenario.cars.size(); ++j) {
      const ScenarioCar& other = scenario.cars[j];
      if (other.id == car.id) t.fail("id", "duplicate car id (" + car_tables[j]->path() + ")");
      if (other.vesc_id == car.vesc_id) {
        t.fail("vesc_id", "duplicate VESC id (" + car_tables[j]->path() + ")");
      }
      const Lane::Point a = start_position(scenario, other);
      const Lane::Point b = start_position(scenario, car);
      const double distance = std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
      if (distance < vehicle::contact_distance_m(scenario.vehicle.radius_m)) {
        t.fail("start_s_m",
               "overlaps " + car_tables[j]->path() + " at the start: centre distance " +
                   format_measure(distance) + " m < 2 * vehicle.radius_m = " +
                   format_double(vehicle::contact_distance_m(scenario.vehicle.radius_m)) + " m");
      }
    }
    scenario.cars.push_back(car);
    car_tables.push_back(&t);
  }
  std::sort(scenario.cars.begin(), scenario.cars.end(),
            [](const ScenarioCar& a, const ScenarioCar& b) { return a.id < b.id; });
  return scenario;
}

Scenario load_scenario(const std::string& name_or_path, const std::string& search_dir,
                       const ScenarioLimits& limits) {
  const std::string suffix = ".toml";
  const bool has_suffix =
      name_or_path.size() >= suffix.size() &&
      name_or_path.compare(name_or_path.size() - suffix.size(), suffix.size(), suffix) == 0;
  const bool is_name = name_or_path.find('/') == std::string::npos && !has_suffix;
  const std::string path =
      is_name ? (search_dir.empty() ? "" : search_dir + "/") + name_or_path + suffix : name_or_path;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int error = errno;
    std::string reason = std::string("cannot read the scenario file: ") + std::strerror(error);
    if (is_name) {
      // List what there is.
      std::vector<std::string> names;
      std::error_code ec;
      const std::string dir = search_dir.empty() ? "." : search_dir;
      for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
        if (entry.path().extension() == suffix) names.push_back(entry.path().stem().string());
      }
      std::sort(names.begin(), names.end());
      reason += " (scenarios in " + dir + ": " + join(names) + ")";
    }
    throw ScenarioError(path, 0, "", "", reason);
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_scenario(text.str(), path, limits);
}

std::vector<CarStart> jittered_starts(const Scenario& scenario, uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto offset = [&rng](double amplitude) {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;  // [0, 1)
    return (2.0 * u - 1.0) * amplitude;
  };
  std::vector<CarStart> starts;
  for (const ScenarioCar& car : scenario.cars) {
    CarStart start;
    start.car = car.id;
    start.lane = car.lane;
    start.s_m = car.start_s_m;
    start.n_m = car.start_n_m;
    start.speed_mps = car.start_speed_mps;
    if (seed != 0) {
      const double length = scenario.lanes[static_cast<std::size_t>(car.lane)].lane.length_m();
      start.s_m = std::clamp(start.s_m + offset(scenario.jitter.start_s_m), 0.0, length);
      start.speed_mps = std::max(0.0, start.speed_mps + offset(scenario.jitter.start_speed_mps));
    }
    starts.push_back(start);
  }
  return starts;
}

}  // namespace mpog
