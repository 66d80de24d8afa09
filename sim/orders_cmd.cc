// mpog-sim orders: the modes of a game of N cars (common/car_problem.h) from a scenario's start,
// as a table, JSON, or an SVG of every mode's predicted paths.
#include "sim/orders_cmd.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli/app.h"
#include "common/car_problem.h"
#include "common/car_setup.h"
#include "common/merge_scenario.h"
#include "common/thread_pool.h"
#include "sim/cli.h"

namespace mpog {
namespace {

constexpr const char* kProgram = "mpog-sim";

struct OrdersOptions {
  std::string scenario = "merge3";
  uint64_t seed = 0;
  int threads = 2;
  bool json = false;
  std::string svg;
};

// One mode's figures, whatever N.
struct ModeRow {
  std::string order;
  std::string status;
  std::string lq_status;
  int iterations = 0;
  bool valid = false;
  bool relabelled = false;
  int duplicate_of = -1;
  std::string realised;  // the order its solution realises ("" none)
  double min_sep_m = 0.0;
  std::vector<double> J, V;
  double prior = 0.0;
  std::vector<std::vector<std::array<double, 2>>> paths;  // [car][t] = (x, y)
};

template <int N>
std::vector<ModeRow> solve_orders(const CarsSetup& setup, const OrdersOptions& o,
                                  double* solve_ms) {
  using D = CarDims<N>;
  const CarProblem<N> problem(setup.params);
  ThreadPool pool(o.threads);
  const ModeOptions mo = problem.mode_options(setup.beta);
  MultiModeSolver<D> solver(&problem.game(), &problem.initializer(), mo, &pool);
  const typename D::State x0 = joint_state<N>(car_starts(setup, o.seed));
  const auto t0 = std::chrono::steady_clock::now();
  solver.solve(x0, 0);
  *solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> sums;
  std::vector<int> valid;
  for (int z = 0; z < solver.num_modes(); ++z) {
    if (!solver.mode(z).valid) continue;
    valid.push_back(z);
    sums.push_back(value_sum(solver.mode(z).lq, 0, x0));
  }
  std::vector<double> prior(valid.size(), 0.0);
  if (!valid.empty()) {
    prior_from_values(sums.data(), static_cast<int>(valid.size()), setup.beta, prior.data());
  }
  std::vector<ModeRow> rows;
  for (int z = 0; z < solver.num_modes(); ++z) {
    const ModeResult<D>& m = solver.mode(z);
    const Trajectory<D>& n = m.lq.nominal;
    ModeRow r;
    r.order = problem.table().key(z);
    r.status = to_string(m.report.status);
    r.lq_status = to_string(m.lq_status);
    r.iterations = m.report.iterations;
    r.valid = m.valid;
    r.relabelled = m.relabelled;
    r.duplicate_of = m.duplicate_of;
    const int realised = problem.initializer().realised_order(n);
    r.realised = realised >= 0 ? problem.table().key(realised) : "";
    r.min_sep_m = OrderInitializer<N>::min_separation(n);
    for (int i = 0; i < N; ++i) {
      r.J.push_back(player_cost(problem.game(), i, n));
      r.V.push_back(m.lq.c[i][0]);
    }
    const auto it = std::find(valid.begin(), valid.end(), z);
    r.prior = it == valid.end() ? 0.0 : prior[static_cast<std::size_t>(it - valid.begin())];
    r.paths.resize(N);
    for (const typename D::State& x : n.x) {
      for (int i = 0; i < N; ++i) {
        r.paths[static_cast<std::size_t>(i)].push_back(
            {x[D::state_offset(i) + car::kPx], x[D::state_offset(i) + car::kPy]});
      }
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string json_list(const std::vector<double>& v) {
  std::ostringstream out;
  out << '[';
  for (std::size_t k = 0; k < v.size(); ++k) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%s%.8g", k == 0 ? "" : ",", v[k]);
    out << buf;
  }
  out << ']';
  return out.str();
}

// Every car's predicted positions, one [x, y] per step: [[[x, y], ...], ...].
std::string json_paths(const std::vector<std::vector<std::array<double, 2>>>& paths) {
  std::ostringstream out;
  out << '[';
  for (std::size_t i = 0; i < paths.size(); ++i) {
    out << (i == 0 ? "[" : ",[");
    for (std::size_t t = 0; t < paths[i].size(); ++t) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%s[%.6g,%.6g]", t == 0 ? "" : ",", paths[i][t][0],
                    paths[i][t][1]);
      out << buf;
    }
    out << ']';
  }
  out << ']';
  return out.str();
}

std::string xml_escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '&') {
      out += "&amp;";
    } else {
      out += c;
    }
  }
  return out;
}

// Every mode in a panel of its own: the lanes (centreline and edges), each car's predicted path
// (a dot every 0.5 s, its start ringed), the mode's order and whether it is valid.
void write_svg(const std::string& path, const CarsSetup& setup, const std::vector<ModeRow>& rows) {
  static const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd"};
  // The view: the cars' starts and predictions, with a margin.
  double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
  for (const ModeRow& r : rows) {
    for (const auto& car : r.paths) {
      for (const auto& p : car) {
        x_lo = std::min(x_lo, p[0]);
        x_hi = std::max(x_hi, p[0]);
        y_lo = std::min(y_lo, p[1]);
        y_hi = std::max(y_hi, p[1]);
      }
    }
  }
  const double margin = 1.0;
  x_lo -= margin;
  x_hi += margin;
  y_lo -= margin;
  y_hi += margin;
  const double scale = 60.0;  // px per m
  const double w = (x_hi - x_lo) * scale, h = (y_hi - y_lo) * scale + 40.0;
  const int cols = std::min<int>(3, static_cast<int>(rows.size()));
  const int panels_rows = (static_cast<int>(rows.size()) + cols - 1) / cols;
  std::ofstream out(path);
  if (!out) cli::usage_error(kProgram, "--svg: cannot write '" + path + "'");
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w * cols << "\" height=\""
      << h * panels_rows << "\" font-family=\"sans-serif\" font-size=\"14\">\n";
  out << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  const double dt = setup.scenario.dt_s;
  const int every = std::max(1, static_cast<int>(std::lround(0.5 / dt)));
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const ModeRow& r = rows[k];
    const double ox = w * static_cast<double>(static_cast<int>(k) % cols);
    const double oy = h * static_cast<double>(static_cast<int>(k) / cols);
    auto X = [&](double x) { return ox + (x - x_lo) * scale; };
    auto Y = [&](double y) { return oy + 40.0 + (y_hi - y) * scale; };
    out << "<g>\n<rect x=\"" << ox << "\" y=\"" << oy << "\" width=\"" << w << "\" height=\"" << h
        << "\" fill=\"none\" stroke=\"#ccc\"/>\n";
    char title[256];
    std::snprintf(title, sizeof(title), "mode %zu %s: %s%s, closest %.2f m", k, r.order.c_str(),
                  r.valid ? "valid" : "invalid",
                  r.realised.empty() || r.realised == r.order
                      ? ""
                      : (" (reaches " + r.realised + ")").c_str(),
                  r.min_sep_m);
    out << "<text x=\"" << ox + 8 << "\" y=\"" << oy + 24 << "\">" << xml_escape(title)
        << "</text>\n";
    for (const ScenarioLane& lane : setup.scenario.lanes) {
      for (const double n : {-0.5 * lane.width_m, 0.0, 0.5 * lane.width_m}) {
        out << "<polyline fill=\"none\" stroke=\"" << (n == 0.0 ? "#bbb" : "#888")
            << "\" stroke-width=\"1\"" << (n == 0.0 ? " stroke-dasharray=\"4,4\"" : "")
            << " points=\"";
        for (double s = 0.0; s <= lane.lane.length_m(); s += 0.1) {
          const LanePoint p = lane.lane.at(s);
          const double x = p.x_m - n * std::sin(p.heading_rad);
          const double y = p.y_m + n * std::cos(p.heading_rad);
          if (x < x_lo || x > x_hi || y < y_lo || y > y_hi) continue;
          out << X(x) << ',' << Y(y) << ' ';
        }
        out << "\"/>\n";
      }
    }
    for (std::size_t i = 0; i < r.paths.size(); ++i) {
      const char* c = kColours[i % 4];
      const auto& p = r.paths[i];
      out << "<polyline fill=\"none\" stroke=\"" << c << "\" stroke-width=\"2\""
          << (r.valid ? "" : " stroke-opacity=\"0.4\"") << " points=\"";
      for (const auto& q : p) out << X(q[0]) << ',' << Y(q[1]) << ' ';
      out << "\"/>\n";
      for (std::size_t t = 0; t < p.size(); t += static_cast<std::size_t>(every)) {
        out << "<circle cx=\"" << X(p[t][0]) << "\" cy=\"" << Y(p[t][1]) << "\" r=\""
            << (t == 0 ? 6 : 3) << "\" fill=\"" << (t == 0 ? "white" : c) << "\" stroke=\"" << c
            << "\"/>\n";
      }
      out << "<text x=\"" << X(p[0][0]) + 8 << "\" y=\"" << Y(p[0][1]) - 8 << "\" fill=\"" << c
          << "\">car " << i << "</text>\n";
    }
    out << "</g>\n";
  }
  out << "</svg>\n";
}

template <int N>
int run(const CarsSetup& setup, const OrdersOptions& o) {
  double solve_ms = 0.0;
  const std::vector<ModeRow> rows = solve_orders<N>(setup, o, &solve_ms);
  int valid = 0;
  for (const ModeRow& r : rows) valid += r.valid ? 1 : 0;
  if (!o.svg.empty()) write_svg(o.svg, setup, rows);
  if (o.json) {
    std::printf(
        "{\"scenario\":\"%s\",\"cars\":%d,\"seed\":%llu,\"threads\":%d,\"Z\":%d,"
        "\"valid\":%d,\"solve_ms\":%.4f,\"modes\":[",
        setup.scenario.name.c_str(), N, static_cast<unsigned long long>(o.seed), o.threads,
        static_cast<int>(rows.size()), valid, solve_ms);
    for (std::size_t z = 0; z < rows.size(); ++z) {
      const ModeRow& r = rows[z];
      std::printf(
          "%s{\"mode\":%zu,\"order\":\"%s\",\"status\":\"%s\",\"lq_status\":\"%s\","
          "\"iterations\":%d,\"valid\":%s,\"relabelled\":%s,\"duplicate_of\":%d,"
          "\"realised\":\"%s\",\"min_separation_m\":%.6g,\"J\":%s,\"V\":%s,\"prior\":%.6g,"
          "\"paths\":%s}",
          z == 0 ? "" : ",", z, r.order.c_str(), r.status.c_str(), r.lq_status.c_str(),
          r.iterations, r.valid ? "true" : "false", r.relabelled ? "true" : "false", r.duplicate_of,
          r.realised.c_str(), r.min_sep_m, json_list(r.J).c_str(), json_list(r.V).c_str(), r.prior,
          json_paths(r.paths).c_str());
    }
    std::printf("]}\n");
  } else {
    std::printf("%s: %d cars, %zu passing orders, %d valid; solved on %d thread(s) in %.1f ms\n\n",
                setup.scenario.name.c_str(), N, rows.size(), valid, o.threads, solve_ms);
    std::printf("%-4s %-22s %-10s %5s %-5s %-22s %8s %7s", "mode", "order", "status", "iters",
                "valid", "realised", "dmin_m", "prior");
    for (int i = 0; i < N; ++i) std::printf("   V_%d   ", i);
    std::printf("\n");
    for (std::size_t z = 0; z < rows.size(); ++z) {
      const ModeRow& r = rows[z];
      std::printf("%-4zu %-22s %-10s %5d %-5s %-22s %8.3f %7.4f", z, r.order.c_str(),
                  r.status.c_str(), r.iterations, r.valid ? "yes" : "no",
                  r.realised.empty() ? "-" : r.realised.c_str(), r.min_sep_m, r.prior);
      for (double v : r.V) std::printf(" %9.3f", v);
      std::printf("\n");
    }
    std::printf(
        "\norder: the mode (CONFLICT:first<second<...); realised: the order its solution\n"
        "reaches (ModeTable::classify); a mode is valid when it converged, realises its own\n"
        "order, keeps the cars out of contact and is no earlier mode's equilibrium. dmin_m:\n"
        "the closest two cars come along its prediction; V_i: car i's MaxEnt value at the\n"
        "start; prior ∝ exp(-beta sum_i V_i) over the valid modes.\n");
  }
  return valid > 0 ? 0 : 1;
}

}  // namespace

int main_orders(int argc, char** argv) {
  OrdersOptions o;
  auto app = cli::make_app("mpog-sim orders", kOrdersUsage);
  cli::flag(*app, "--json", "one JSON object instead of the table", [&] { o.json = true; });
  cli::value(*app, "--scenario", "NAME|PATH", "the scenario (default merge3)",
             [&](const std::string&, const char* next) { o.scenario = next; });
  cli::value(*app, "--seed", "S",
             "S > 0: the start jittered as the study does (default 0: the scenario's start)",
             [&](const std::string&, const char* next) {
               const long s = cli::to_int(next);
               if (s < 0)
                 cli::usage_error(kProgram, "--seed must be >= 0, got " + std::string(next));
               o.seed = static_cast<uint64_t>(s);
             });
  cli::value(*app, "--threads", "N", "thread-pool size (default 2)",
             [&](const std::string&, const char* next) {
               o.threads = static_cast<int>(cli::to_int(next, 1, 64));
             });
  cli::value(*app, "--svg", "FILE", "draw the passing orders' trajectories",
             [&](const std::string&, const char* next) { o.svg = next; });
  if (auto rc = cli::parse(*app, argc - 1, argv + 1)) return *rc;
  const CarsSetup setup = load_cars_setup(o.scenario);
  const int n = static_cast<int>(setup.scenario.cars.size());
  if (n < 2) {
    cli::usage_error(kProgram, "'orders' plays 2 to " + std::to_string(kMaxPlayers) + " cars; " +
                                   o.scenario + " has " + std::to_string(n));
  }
  return with_num_cars(n, [&](auto cars) { return run<decltype(cars)::value>(setup, o); });
}

}  // namespace mpog
