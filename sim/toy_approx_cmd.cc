#include "sim/toy_approx_cmd.h"

#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "common/merge1d.h"
#include "common/toy_game.h"
#include "sim/toy_cli.h"

namespace mpog {
namespace {

using toy_cli::gp_quote;
using toy_cli::parse_options;

// The grid (issue 13 part 5).
const std::vector<double> kDefaultEps = {0.01, 0.1, 0.5, 1.0};
const std::vector<double> kDefaultBeta = {0.1, 0.3, 1.0, 3.0, 10.0};
const std::vector<double> kDefaultLeads = {0.0, 0.25, 0.5};

// A list option whose every item must satisfy `ok`; "" or the usage error naming the item.
std::string list_option(const std::map<std::string, std::string>& o, const std::string& key,
                        bool (*ok)(double), const char* what, std::vector<double>* values) {
  const auto it = o.find(key);
  if (it == o.end()) return "";
  std::string bad;
  if (!toy_cli::parse_double_list(it->second, values, &bad)) {
    return key + ": '" + bad + "' is not a finite number";
  }
  for (double v : *values) {
    if (!ok(v)) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%g", v);
      return key + ": " + what + ", got " + buf;
    }
  }
  return "";
}

bool positive(double v) {
  return v > 0;
}
bool any_finite(double) {
  return true;
}

int usage_error(const char* cmd, const std::string& error, const char* usage) {
  std::fprintf(stderr, "mpog-toy %s: %s\nusage: %s\n", cmd, error.c_str(), usage);
  return 2;
}

void print_error_json(const ApproxError& e) {
  std::printf("{\"kl\":%.6g,\"mean_error\":%.6g,\"std_error\":%.6g}", e.kl, e.mean_error,
              e.std_error);
}

// ---- approx --------------------------------------------------------------------------------

const char* kApproxUsage =
    "mpog-toy approx [--eps-values 0.01,0.1,0.5,1] [--beta-values 0.1,0.3,1,3,10] [--json] "
    "[--plot FILE.png]";

bool write_approx_plot(const std::vector<ToyApproxRow>& rows, const std::vector<double>& eps,
                       const std::string& png) {
  namespace fs = std::filesystem;
  const std::string tmp = toy_cli::make_temp_dir("mpog-toy");
  if (tmp.empty()) return false;
  const fs::path dir(tmp);
  // One data block per eps (gnuplot index): beta, then KL and |errors| (floored for log axes).
  const fs::path data = dir / "approx.dat";
  {
    std::ofstream out(data);
    out.precision(8);
    for (double e : eps) {
      for (const ToyApproxRow& r : rows) {
        if (r.eps != e || !r.ok) continue;
        auto f = [](double v) { return std::fmax(std::fabs(v), 1e-9); };
        out << r.beta << ' ' << f(r.lq_pi1[0].kl) << ' ' << f(r.mpogames_pi1.kl) << ' '
            << f(r.lq_pi2[0].kl) << ' ' << f(r.mpogames_pi2.kl) << ' ' << f(r.lq_pi1[0].mean_error)
            << ' ' << f(r.mpogames_pi1.mean_error) << ' ' << f(r.lq_pi2[0].std_error) << ' '
            << f(r.mpogames_pi2.std_error) << '\n';
      }
      out << "\n\n";
    }
  }
  const fs::path script = dir / "approx.gp";
  {
    std::ofstream gp(script);
    const std::string d = gp_quote(data.string());
    gp << "set terminal pngcairo size 1400,950 enhanced font 'Sans,11'\n"
       << "set output " << gp_quote(png) << "\n"
       << "set multiplot layout 2,2 title 'Toy game: LQ MaxEnt NE (mode 0, dashed) and MPOGames "
          "(solid) against the exact MaxEnt NE'\n"
       << "set logscale xy\nset grid\nset xlabel '{/Symbol b}'\nset key bottom right\n"
       << "set format y '10^{%T}'\n";
    const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};
    auto panel = [&](const char* title, int lq_col, int mp_col) {
      gp << "set title '" << title << "'\nplot ";
      for (size_t k = 0; k < eps.size(); ++k) {
        const char* c = colours[k % 6];
        gp << (k ? ", " : "") << d << " index " << k << " u 1:" << lq_col
           << " w lp lw 2 dt 2 lc rgb '" << c << "' t '' , " << d << " index " << k
           << " u 1:" << mp_col << " w lp lw 2 lc rgb '" << c << "' t '{/Symbol e} = " << eps[k]
           << "'";
      }
      gp << "\n";
    };
    panel("P1 (ego): KL(exact || approximation)", 2, 3);
    panel("P2: KL(exact || approximation); MPOGames = b_0-mixture of the modes", 4, 5);
    panel("P1: |mean error|", 6, 7);
    panel("P2: |std error|", 8, 9);
    gp << "unset multiplot\n";
  }
  return toy_cli::run_gnuplot("mpog-toy", dir.string(), script.string(), png);
}

}  // namespace

int run_toy_approx(int argc, char** argv) {
  std::map<std::string, std::string> o;
  const std::string error =
      parse_options("mpog-toy approx", argc, argv, {"--eps-values", "--beta-values", "--plot"},
                    {"--json", "--help"}, &o);
  if (!error.empty()) return usage_error("approx", error, kApproxUsage);
  if (o.count("--help")) {
    std::printf(
        "usage: %s\n"
        "  The LQ MaxEnt NE of each mode and MPOGames' policies against the exact MaxEnt NE of\n"
        "  the toy game: KL(exact || approximation), mean and std errors (approximation - "
        "exact).\n",
        kApproxUsage);
    return 0;
  }
  std::vector<double> eps = kDefaultEps;
  std::vector<double> beta = kDefaultBeta;
  std::string e = list_option(o, "--eps-values", any_finite, "", &eps);
  if (e.empty()) e = list_option(o, "--beta-values", positive, "beta must be > 0", &beta);
  if (e.empty() && o.count("--plot") && o["--plot"].empty()) e = "--plot needs a file name";
  if (!e.empty()) return usage_error("approx", e, kApproxUsage);

  std::vector<ToyApproxRow> rows;
  bool ok = true;
  for (double ep : eps) {
    for (double b : beta) {
      try {
        rows.push_back(toy_approximation(ep, b));
      } catch (const std::exception& ex) {
        return usage_error("approx", ex.what(), kApproxUsage);
      }
      if (!rows.back().ok) {
        std::fprintf(stderr,
                     "mpog-toy approx: eps %g beta %g: a mode or QMDP failed (run "
                     "mpog-toy --eps %g --beta %g)\n",
                     ep, b, ep, b);
        ok = false;
      }
    }
  }
  if (o.count("--json")) {
    std::printf("{\"rows\":[");
    for (size_t k = 0; k < rows.size(); ++k) {
      const ToyApproxRow& r = rows[k];
      std::printf("%s{\"eps\":%g,\"beta\":%g,\"ok\":%s,\"b0\":[%.6g,%.6g],\"pi1\":{\"lq\":[",
                  k ? "," : "", r.eps, r.beta, r.ok ? "true" : "false", r.b0[0], r.b0[1]);
      print_error_json(r.lq_pi1[0]);
      std::printf(",");
      print_error_json(r.lq_pi1[1]);
      std::printf("],\"mpogames\":");
      print_error_json(r.mpogames_pi1);
      std::printf("},\"pi2\":{\"lq\":[");
      print_error_json(r.lq_pi2[0]);
      std::printf(",");
      print_error_json(r.lq_pi2[1]);
      std::printf("],\"mpogames\":");
      print_error_json(r.mpogames_pi2);
      std::printf("}}");
    }
    std::printf("]}\n");
  } else {
    std::printf(
        "Toy game: approximations against the exact MaxEnt NE. KL = KL(exact || approx); dmean, "
        "dstd = approx - exact.\nLQ z = the LQ MaxEnt NE of mode z (0: P2 to +1); MPOGames: P1 "
        "= QMDP, P2 = the b0-mixture of the modes' LQ pi2.\nP1's std is 1/(2 sqrt(beta)) in the "
        "exact NE and in every approximation (dstd = 0).\n\n");
    std::printf("%5s %5s %6s | %-26s | %-26s | %-26s | %-26s | %-26s\n", "eps", "beta", "b0[0]",
                "P1 KL: LQ0 LQ1 MPOG", "P1 dmean: LQ0 LQ1 MPOG", "P2 KL: LQ0 LQ1 mix",
                "P2 dmean: LQ0 LQ1 mix", "P2 dstd: LQ0 LQ1 mix");
    for (const ToyApproxRow& r : rows) {
      if (!r.ok) {
        std::printf("%5g %5g  (failed)\n", r.eps, r.beta);
        continue;
      }
      std::printf(
          "%5g %5g %6.3f | %8.3g %8.3g %8.2g | %8.3f %8.3f %8.4f | %8.3g %8.3g %8.2g | %8.3f "
          "%8.3f %8.4f | %8.3f %8.3f %8.4f\n",
          r.eps, r.beta, r.b0[0], r.lq_pi1[0].kl, r.lq_pi1[1].kl, r.mpogames_pi1.kl,
          r.lq_pi1[0].mean_error, r.lq_pi1[1].mean_error, r.mpogames_pi1.mean_error, r.lq_pi2[0].kl,
          r.lq_pi2[1].kl, r.mpogames_pi2.kl, r.lq_pi2[0].mean_error, r.lq_pi2[1].mean_error,
          r.mpogames_pi2.mean_error, r.lq_pi2[0].std_error, r.lq_pi2[1].std_error,
          r.mpogames_pi2.std_error);
    }
  }
  if (!ok) return 1;
  if (o.count("--plot")) {
    if (!write_approx_plot(rows, eps, o["--plot"])) return 1;
    if (!o.count("--json")) std::printf("wrote %s\n", o["--plot"].c_str());
  }
  return 0;
}

// ---- merge1d -------------------------------------------------------------------------------

namespace {

const char* kMergeUsage =
    "mpog-toy merge1d [--beta-values 0.1,0.3,1,3,10] [--leads 0,0.25,0.5] [--horizon 2] "
    "[--points 41] [--half-width W] [--json] [--plot FILE.png]";

const char* branch_name(int b) {
  static const char* names[3] = {"hedged", "car1_ahead", "car2_ahead"};
  return names[b];
}

bool write_merge_plot(const std::vector<Merge1dStudy>& rows, const std::string& png) {
  namespace fs = std::filesystem;
  const std::string tmp = toy_cli::make_temp_dir("mpog-toy");
  if (tmp.empty()) return false;
  const fs::path dir(tmp);
  // Top row: car 1's policy at x0 for each beta of the first lead; bottom row: KL against beta.
  const double lead0 = rows.front().params.start[0] - rows.front().params.start[1];
  std::vector<const Merge1dStudy*> top;
  for (const Merge1dStudy& s : rows) {
    if (s.params.start[0] - s.params.start[1] == lead0) top.push_back(&s);
  }
  const int cols = static_cast<int>(top.size());
  for (int c = 0; c < cols; ++c) {
    std::ofstream out(dir / ("pi" + std::to_string(c) + ".dat"));
    out.precision(8);
    const Merge1dStudy& s = *top[c];
    const GridDensity1d& e0 = s.exact[0].pi[0];
    for (size_t k = 0; k < e0.prob.size(); ++k) {
      const double u = e0.u(static_cast<int>(k));
      auto pdf = [&](const Gaussian1d& g) { return std::exp(gaussian_log_pdf(g, u)); };
      out << u << ' ' << e0.prob[k] / e0.h << ' ' << s.exact[1].pi[0].prob[k] / e0.h << ' '
          << s.exact[2].pi[0].prob[k] / e0.h << ' '
          << (s.modes[0].valid ? pdf(s.modes[0].pi[0]) : 0.0) << ' '
          << (s.modes[1].valid ? pdf(s.modes[1].pi[0]) : 0.0) << ' '
          << (s.mpogames_ok ? pdf(s.mpogames_pi1) : 0.0) << '\n';
    }
  }
  {
    std::ofstream out(dir / "kl.dat");
    out.precision(8);
    for (const Merge1dStudy* s : top) {
      auto f = [](double v) { return std::fmax(v, 1e-6); };
      out << s->beta << ' ' << f(s->lq_vs_uniform[0][0].kl) << ' ' << f(s->lq_vs_branch[0][0].kl)
          << ' ' << f(s->mpogames_vs_uniform[0].kl) << ' ' << f(s->lq_vs_uniform[0][1].kl) << ' '
          << f(s->lq_vs_branch[0][1].kl) << ' ' << f(s->mpogames_vs_uniform[1].kl) << '\n';
    }
  }
  const fs::path script = dir / "merge1d.gp";
  {
    std::ofstream gp(script);
    gp << "set terminal pngcairo size " << std::max(1000, 330 * cols) << ",850 enhanced font "
       << "'Sans,10'\nset output " << gp_quote(png) << "\n"
       << "set multiplot layout 2," << std::max(cols, 2)
       << " title '1-D merge (T = " << top.front()->params.horizon << ", lead " << lead0
       << " m): car 1 policy at x_0 and KL(exact || approximation)'\n"
       << "set grid\nset key top left font ',8'\n";
    for (int c = 0; c < cols; ++c) {
      const std::string d = gp_quote((dir / ("pi" + std::to_string(c) + ".dat")).string());
      gp << "set title '{/Symbol b} = " << top[c]->beta << "'\nset xlabel 'u^1 (m/s)'\n"
         << "plot " << d << " u 1:2 w l lw 4 lc rgb '#2ca02c' t 'exact hedged', " << d
         << " u 1:3 w l lw 2 lc rgb '#17becf' t 'exact car 1 ahead', " << d
         << " u 1:4 w l lw 2 lc rgb '#bcbd22' t 'exact car 2 ahead', " << d
         << " u 1:5 w l lw 2 dt 2 lc rgb '#ff7f0e' t 'LQ mode 0', " << d
         << " u 1:6 w l lw 2 dt 4 lc rgb '#9467bd' t 'LQ mode 1', " << d
         << " u 1:7 w l lw 2 lc rgb '#1f77b4' t 'MPOGames (QMDP)'\n";
    }
    for (int c = cols; c < std::max(cols, 2); ++c) gp << "set multiplot next\n";
    const std::string k = gp_quote((dir / "kl.dat").string());
    gp << "set logscale xy\nset xlabel '{/Symbol b}'\nset key bottom left font ',9'\n"
       << "set title 'car 1: KL(exact || approximation)'\nplot " << k
       << " u 1:2 w lp lw 2 lc rgb '#ff7f0e' t 'LQ mode 0 vs hedged', " << k
       << " u 1:3 w lp lw 2 dt 2 lc rgb '#ff7f0e' t 'LQ mode 0 vs its branch', " << k
       << " u 1:4 w lp lw 2 lc rgb '#1f77b4' t 'MPOGames vs hedged'\n"
       << "set title 'car 2: KL(exact || approximation)'\nplot " << k
       << " u 1:5 w lp lw 2 lc rgb '#ff7f0e' t 'LQ mode 0 vs hedged', " << k
       << " u 1:6 w lp lw 2 dt 2 lc rgb '#ff7f0e' t 'LQ mode 0 vs its branch', " << k
       << " u 1:7 w lp lw 2 lc rgb '#1f77b4' t 'MPOGames mixture vs hedged'\n"
       << "unset multiplot\n";
  }
  return toy_cli::run_gnuplot("mpog-toy", dir.string(), script.string(), png);
}

}  // namespace

int run_toy_merge1d(int argc, char** argv) {
  std::map<std::string, std::string> o;
  const std::string error =
      parse_options("mpog-toy merge1d", argc, argv,
                    {"--beta-values", "--leads", "--horizon", "--points", "--half-width", "--plot"},
                    {"--json", "--help"}, &o);
  if (!error.empty()) return usage_error("merge1d", error, kMergeUsage);
  if (o.count("--help")) {
    std::printf(
        "usage: %s\n"
        "  A two-car 1-D merge: the exact MaxEnt NE by quadrature on a grid (soft Bellman fixed\n"
        "  point; three branches: hedged, car 1 ahead, car 2 ahead) against the LQ MaxEnt NE of\n"
        "  each local NE and MPOGames. --leads: car 1's head start at t = 0 (m).\n",
        kMergeUsage);
    return 0;
  }
  std::vector<double> beta = kDefaultBeta;
  std::vector<double> leads = kDefaultLeads;
  Merge1dParams params;
  params.horizon = 2;
  Merge1dGrid grid;
  std::string e = list_option(o, "--beta-values", positive, "beta must be > 0", &beta);
  if (e.empty()) e = list_option(o, "--leads", any_finite, "", &leads);
  if (e.empty() && o.count("--horizon") &&
      (!toy_cli::parse_int(o["--horizon"], &params.horizon) || params.horizon < 1 ||
       params.horizon > 3)) {
    e = "--horizon must be 1, 2 or 3, got '" + o["--horizon"] + "'";
  }
  if (e.empty() && o.count("--points") &&
      (!toy_cli::parse_int(o["--points"], &grid.points) || grid.points < 2)) {
    e = "--points must be an integer >= 2, got '" + o["--points"] + "'";
  }
  if (e.empty() && o.count("--half-width") &&
      (!toy_cli::parse_double(o["--half-width"], &grid.half_width) || !(grid.half_width > 0))) {
    e = "--half-width must be a number > 0, got '" + o["--half-width"] + "'";
  }
  if (e.empty() && o.count("--plot") && o["--plot"].empty()) e = "--plot needs a file name";
  if (!e.empty()) return usage_error("merge1d", e, kMergeUsage);

  std::vector<Merge1dStudy> rows;
  bool ok = true;
  for (double lead : leads) {
    for (double b : beta) {
      Merge1dParams p = params;
      p.start = {-1.0 + 0.5 * lead, -1.0 - 0.5 * lead};
      try {
        rows.push_back(study_merge1d(p, b, grid));
      } catch (const std::exception& ex) {
        return usage_error("merge1d", ex.what(), kMergeUsage);
      }
      const Merge1dStudy& s = rows.back();
      for (int br = 0; br < 3; ++br) {
        if (!s.exact[br].report.converged) {
          std::fprintf(stderr,
                       "mpog-toy merge1d: lead %g beta %g: branch %s: %d of %d stages did not "
                       "converge (largest residual %g)\n",
                       lead, b, branch_name(br), s.exact[br].report.unconverged,
                       s.exact[br].report.states, s.exact[br].report.max_residual);
          ok = false;
        }
      }
      if (!s.mpogames_ok) {
        std::fprintf(stderr, "mpog-toy merge1d: lead %g beta %g: no valid mode / QMDP failed\n",
                     lead, b);
        ok = false;
      }
    }
  }
  if (o.count("--json")) {
    std::printf("{\"horizon\":%d,\"dt\":%g,\"points\":%d,\"rows\":[", params.horizon, params.dt,
                grid.points);
    for (size_t k = 0; k < rows.size(); ++k) {
      const Merge1dStudy& s = rows[k];
      std::printf(
          "%s{\"lead\":%g,\"beta\":%g,\"grid_step\":%.6g,\"b0\":[%.6g,%.6g],"
          "\"exact_unique\":%s,\"exact\":{",
          k ? "," : "", s.params.start[0] - s.params.start[1], s.beta, s.grid_step, s.b0[0],
          s.b0[1], s.exact_unique ? "true" : "false");
      for (int br = 0; br < 3; ++br) {
        const Merge1dExact& x = s.exact[br];
        std::printf(
            "%s\"%s\":{\"converged\":%s,\"pi1\":{\"mean\":%.6g,\"std\":%.6g},\"pi2\":"
            "{\"mean\":%.6g,\"std\":%.6g},\"V\":[%.6g,%.6g]}",
            br ? "," : "", branch_name(br), x.report.converged ? "true" : "false",
            x.moments[0].mean, x.moments[0].std, x.moments[1].mean, x.moments[1].std, x.V[0],
            x.V[1]);
      }
      std::printf("},\"lq\":[");
      for (int z = 0; z < 2; ++z) {
        const Merge1dMode& m = s.modes[z];
        std::printf(
            "%s{\"valid\":%s,\"ne_converged\":%s,\"lq_status\":\"%s\",\"lead_T\":%.6g,\"pi1\":{"
            "\"mean\":%.6g,\"std\":%.6g},"
            "\"pi2\":{\"mean\":%.6g,\"std\":%.6g},\"V\":[%.6g,%.6g],\"vs_hedged\":[",
            z ? "," : "", m.valid ? "true" : "false", m.ne_report.converged ? "true" : "false",
            to_string(m.lq_status), m.lead, m.pi[0].mean, m.pi[0].std, m.pi[1].mean, m.pi[1].std,
            m.V[0], m.V[1]);
        print_error_json(s.lq_vs_uniform[z][0]);
        std::printf(",");
        print_error_json(s.lq_vs_uniform[z][1]);
        std::printf("],\"vs_own_branch\":[");
        print_error_json(s.lq_vs_branch[z][0]);
        std::printf(",");
        print_error_json(s.lq_vs_branch[z][1]);
        std::printf("]}");
      }
      std::printf("],\"mpogames\":{\"pi1\":{\"mean\":%.6g,\"std\":%.6g},\"vs_hedged\":[",
                  s.mpogames_pi1.mean, s.mpogames_pi1.std);
      print_error_json(s.mpogames_vs_uniform[0]);
      std::printf(",");
      print_error_json(s.mpogames_vs_uniform[1]);
      std::printf("]}}");
    }
    std::printf("]}\n");
  } else {
    std::printf(
        "1-D merge, T = %d, dt = %g s, grid %d points per car. Car i's policy at x0 N(mean, std);"
        " KL = KL(exact || approx).\nExact branches: hedged (symmetric / from uniform policies), "
        "A = car 1 ahead, B = car 2 ahead. LQ z: mode z (0: car 1 first).\nMPOGames: car 1 = "
        "QMDP, car 2 = the b0-mixture of the modes' LQ policies; compared with the hedged "
        "branch.\n\n",
        params.horizon, params.dt, grid.points);
    std::printf("%5s %5s %6s %5s | %-13s %-13s | %-13s %-13s | %-17s | %-17s | %-17s\n", "lead",
                "beta", "b0[0]", "uniq", "exact hedged", "exact A", "LQ 0", "MPOGames",
                "KL LQ0 vs A c1 c2", "KL LQ0 vs hedged", "KL MPOG vs hedged");
    for (const Merge1dStudy& s : rows) {
      const double lead = s.params.start[0] - s.params.start[1];
      std::printf(
          "%5g %5g %6.3f %5s | %5.2f±%-6.2f %5.2f±%-6.2f | %5.2f±%-6.2f %5.2f±%-6.2f | %8.3g "
          "%8.3g | %8.3g %8.3g | %8.3g %8.3g\n",
          lead, s.beta, s.b0[0], s.exact_unique ? "yes" : "no", s.exact[0].moments[0].mean,
          s.exact[0].moments[0].std, s.exact[1].moments[0].mean, s.exact[1].moments[0].std,
          s.modes[0].pi[0].mean, s.modes[0].pi[0].std, s.mpogames_pi1.mean, s.mpogames_pi1.std,
          s.lq_vs_branch[0][0].kl, s.lq_vs_branch[0][1].kl, s.lq_vs_uniform[0][0].kl,
          s.lq_vs_uniform[0][1].kl, s.mpogames_vs_uniform[0].kl, s.mpogames_vs_uniform[1].kl);
    }
    std::printf("\nValues V^1 at x0 (exact hedged / A / B; LQ 0 / LQ 1):\n");
    for (const Merge1dStudy& s : rows) {
      std::printf("  lead %g beta %g: %.3f / %.3f / %.3f; %.3f / %s\n",
                  s.params.start[0] - s.params.start[1], s.beta, s.exact[0].V[0], s.exact[1].V[0],
                  s.exact[2].V[0], s.modes[0].V[0],
                  s.modes[1].valid ? std::to_string(s.modes[1].V[0]).c_str() : "(no mode)");
    }
  }
  if (!ok) return 1;
  if (o.count("--plot")) {
    if (!write_merge_plot(rows, o["--plot"])) return 1;
    if (!o.count("--json")) std::printf("wrote %s\n", o["--plot"].c_str());
  }
  return 0;
}

}  // namespace mpog
