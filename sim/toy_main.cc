// mpog-toy: the paper's illustrative toy game (Section III, Fig. 2) run through the library: the
// two local NE, the exact MaxEnt NE, the LQ MaxEnt NE of each mode and MPOGames (prior + QMDP).
//
//   mpog-toy [--eps E] [--beta B] [--json] [--plot FILE.png] [--help]
//   mpog-toy approx|merge1d ...   (sim/toy_approx_cmd.h)
//
// Exit codes: 0 ok, 1 a failed solve or plot, 2 a usage error.

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/toy_game.h"
#include "sim/toy_approx_cmd.h"
#include "sim/toy_cli.h"

namespace {

using mpog::Gaussian1d;
using mpog::ToyResult;
using mpog::toy_cli::gp_quote;
using mpog::toy_cli::make_temp_dir;
using mpog::toy_cli::parse_double;
using mpog::toy_cli::run_gnuplot;

constexpr double kPi = 3.14159265358979323846;

void print_usage(FILE* out) {
  std::fprintf(out,
               "usage: mpog-toy [--eps E] [--beta B] [--json] [--plot FILE.png] [--help]\n"
               "       mpog-toy approx|merge1d [--help] ...  (how good the approximations are)\n"
               "  The toy game of MPOGames (So et al., ICRA 2023, Sec. III) through the library.\n"
               "  --eps E         height of P2's left well (finite; default %g)\n"
               "  --beta B        rationality / inverse temperature (> 0; default %g)\n"
               "  --json          print one JSON object instead of the table\n"
               "  --plot FILE.png write the analogue of the paper's Fig. 2 (needs gnuplot)\n"
               "  --help          this text\n",
               mpog::kToyDefaultEps, mpog::kToyDefaultBeta);
}

struct Options {
  double eps = mpog::kToyDefaultEps;
  double beta = mpog::kToyDefaultBeta;
  bool json = false;
  bool help = false;
  std::string plot;
};

// Returns an empty string on success, else the usage error.
std::string parse_args(int argc, char** argv, Options* options) {
  std::map<std::string, std::string> o;
  const std::string error = mpog::toy_cli::parse_options(
      "mpog-toy", argc, argv, {"--eps", "--beta", "--plot"}, {"--json", "--help", "-h"}, &o,
      {{"approx", "the approximations against the exact MaxEnt NE"},
       {"merge1d", "a two-car 1-D merge against its exact MaxEnt NE"}});
  if (!error.empty()) return error;
  if (const auto it = o.find("--eps"); it != o.end()) {
    if (!parse_double(it->second, &options->eps)) {
      return "--eps must be a finite number, got '" + it->second + "'";
    }
  }
  if (const auto it = o.find("--beta"); it != o.end()) {
    double beta = 0.0;
    if (!parse_double(it->second, &beta) || !(beta > 0)) {
      return "--beta must be a finite number > 0, got '" + it->second + "'";
    }
    options->beta = beta;
  }
  if (const auto it = o.find("--plot"); it != o.end()) {
    if (it->second.empty()) return "--plot needs a file name";
    options->plot = it->second;
  }
  options->json = o.count("--json") != 0;
  options->help = o.count("--help") != 0 || o.count("-h") != 0;
  return "";
}

void print_json(const ToyResult& r) {
  auto gauss = [](const Gaussian1d& g) {
    std::printf("{\"mean\":%.10g,\"std\":%.10g}", g.mean, g.std);
  };
  std::printf("{\"eps\":%.10g,\"beta\":%.10g,\"ne\":[", r.eps, r.beta);
  for (int z = 0; z < 2; ++z) {
    std::printf("%s{\"u1\":%.10g,\"u2\":%.10g}", z ? "," : "", r.modes[z].u1, r.modes[z].u2);
  }
  std::printf("],\"exact\":{\"pi1\":");
  gauss(r.exact_pi1);
  std::printf(",\"pi2\":");
  gauss(r.exact_pi2);
  std::printf("},\"lq\":[");
  for (int z = 0; z < 2; ++z) {
    const mpog::ToyMode& m = r.modes[z];
    std::printf("%s{\"pi1\":", z ? "," : "");
    gauss(m.pi1);
    std::printf(",\"pi2\":");
    gauss(m.pi2);
    std::printf(",\"V1\":%.10g,\"V2\":%.10g}", m.V1, m.V2);
  }
  std::printf("],\"mpogames\":{\"b0\":[%.10g,%.10g],\"pi1\":", r.b0[0], r.b0[1]);
  gauss(r.mpogames_pi1);
  std::printf("}}\n");
}

void print_table(const ToyResult& r) {
  std::printf("MPOGames toy game (paper Sec. III): eps = %g, beta = %g\n", r.eps, r.beta);
  std::printf("policies N(mean, std); NE are deterministic; V = LQ MaxEnt values c^i_0\n\n");
  std::printf("%-28s %9s %9s %9s %9s %9s %9s\n", "", "P1 mean", "P1 std", "P2 mean", "P2 std", "V1",
              "V2");
  for (int z = 0; z < 2; ++z) {
    char label[64];
    std::snprintf(label, sizeof(label), "NE mode %d (start u2 = %+d)", z, z == 0 ? 1 : -1);
    std::printf("%-28s %9.4f %9s %9.4f %9s\n", label, r.modes[z].u1, "-", r.modes[z].u2, "-");
  }
  std::printf("%-28s %9.4f %9.4f %9.4f %9.4f\n", "exact MaxEnt (quadrature)", r.exact_pi1.mean,
              r.exact_pi1.std, r.exact_pi2.mean, r.exact_pi2.std);
  std::printf("%-28s %9.4f %9.4f %9.4f %9.4f%s\n", "Gaussian-mixture closed form",
              r.mixture_pi1.mean, r.mixture_pi1.std, r.mixture_pi2.mean, r.mixture_pi2.std,
              r.beta == 1.0 ? "" : "   (exact only at beta = 1)");
  for (int z = 0; z < 2; ++z) {
    const mpog::ToyMode& m = r.modes[z];
    char label[64];
    std::snprintf(label, sizeof(label), "LQ MaxEnt mode %d", z);
    std::printf("%-28s %9.4f %9.4f %9.4f %9.4f %9.4f %9.4f\n", label, m.pi1.mean, m.pi1.std,
                m.pi2.mean, m.pi2.std, m.V1, m.V2);
  }
  std::printf("%-28s %9.4f %9.4f\n", "MPOGames (QMDP, P1)", r.mpogames_pi1.mean,
              r.mpogames_pi1.std);
  std::printf("\nMPOGames prior b0 = [%.4f, %.4f]  (b0 ∝ exp(-beta sum_i V^{i,z}))\n", r.b0[0],
              r.b0[1]);
}

// Problems worth a warning (stderr); returns false when the result is unusable.
bool check_result(const ToyResult& r) {
  bool ok = true;
  for (int z = 0; z < 2; ++z) {
    const mpog::ToyMode& m = r.modes[z];
    if (!m.ne_report.converged) {
      std::fprintf(stderr,
                   "mpog-toy: mode %d: the iterative LQ game did not converge (status %s, "
                   "max|alpha| %g after %d iterations)\n",
                   z, mpog::to_string(m.ne_report.status), m.ne_report.max_alpha,
                   m.ne_report.iterations);
      if (std::fabs(r.eps) > 1.4) {
        std::fprintf(stderr,
                     "mpog-toy: for |eps| > 1.4293 J^2 has a single local minimum, so the toy "
                     "has a single NE (docs/toy.md)\n");
      }
      ok = false;
    }
    if (m.lq_status != mpog::LqStatus::kOk) {
      std::fprintf(stderr, "mpog-toy: mode %d: the MaxEnt LQ game failed (%s)\n", z,
                   mpog::to_string(m.lq_status));
      ok = false;
    }
  }
  if (ok && std::fabs(r.modes[0].u2 - r.modes[1].u2) < 1e-6) {
    std::fprintf(stderr, "mpog-toy: warning: both starts reached the same NE (u2 = %g)\n",
                 r.modes[0].u2);
  }
  if (!r.mpogames_ok) {
    std::fprintf(stderr, "mpog-toy: the QMDP policy failed\n");
    ok = false;
  }
  return ok;
}

double normal_pdf(const Gaussian1d& g, double u) {
  const double s = (u - g.mean) / g.std;
  return std::exp(-0.5 * s * s) / (g.std * std::sqrt(2.0 * kPi));
}

// Writes the data and the script to a fresh temporary directory and runs gnuplot on them.
bool write_plot(const ToyResult& r, const std::string& png) {
  namespace fs = std::filesystem;
  const std::string tmp = make_temp_dir("mpog-toy");
  if (tmp.empty()) return false;
  const fs::path dir(tmp);
  const fs::path data = dir / "toy.dat";
  const fs::path script = dir / "toy.gp";
  const mpog::ToyGame game(r.eps);

  // Columns: u, exact pi1, LQ pi1 mode 0, mode 1, MPOGames pi1, exact pi2, LQ pi2 mode 0, mode
  // 1, J^1(u; u2 = NE 0), J^1(u; u2 = NE 1), J^2(u), E[J^1(u, u2)] under the exact pi2, and the
  // b0-blend of the per-mode J^1 (QMDP's objective up to constants).
  double ymax1 = 0.0;
  double ymax2 = 0.0;
  // E[J^1] = 1/2 u^2 + 3/2 (u^2 - 2 u E[u2] + E[u2^2]).
  const double m2 = r.exact_pi2.mean;
  const double s2 = r.exact_pi2.std;
  auto expected_j1 = [&](double u) {
    return 0.5 * u * u + 1.5 * (u * u - 2.0 * u * m2 + m2 * m2 + s2 * s2);
  };
  {
    std::ofstream out(data);
    out.precision(8);
    constexpr int kPoints = 801;
    constexpr double kRange = 2.0;
    for (int k = 0; k < kPoints; ++k) {
      const double u = -kRange + 2.0 * kRange * k / (kPoints - 1);
      const double p1[4] = {normal_pdf(r.exact_pi1, u), normal_pdf(r.modes[0].pi1, u),
                            normal_pdf(r.modes[1].pi1, u), normal_pdf(r.mpogames_pi1, u)};
      const double p2[3] = {mpog::toy_exact_pi2_density(game, r, u), normal_pdf(r.modes[0].pi2, u),
                            normal_pdf(r.modes[1].pi2, u)};
      for (double p : p1) ymax1 = std::fmax(ymax1, p);
      for (double p : p2) ymax2 = std::fmax(ymax2, p);
      out << u << ' ' << p1[0] << ' ' << p1[1] << ' ' << p1[2] << ' ' << p1[3] << ' ' << p2[0]
          << ' ' << p2[1] << ' ' << p2[2] << ' ' << game.j1(u, r.modes[0].u2) << ' '
          << game.j1(u, r.modes[1].u2) << ' ' << game.j2(u) << ' ' << expected_j1(u) << ' '
          << r.b0[0] * game.j1(u, r.modes[0].u2) + r.b0[1] * game.j1(u, r.modes[1].u2) << '\n';
    }
    if (!out) {
      std::fprintf(stderr, "mpog-toy: cannot write %s\n", data.c_str());
      fs::remove_all(dir);
      return false;
    }
  }
  {
    std::ofstream gp(script);
    const std::string d = gp_quote(data.string());
    gp << "set terminal pngcairo size 1400,900 enhanced font 'Sans,11'\n"
       << "set output " << gp_quote(png) << "\n"
       << "set multiplot layout 2,2 title 'MPOGames toy game ({/Symbol e} = " << r.eps
       << ", {/Symbol b} = " << r.beta << ")'\n"
       << "set key top right samplen 3 spacing 1.1\nset grid\nset xrange [-2:2]\nset xlabel 'u^1'\n"
       << "set style line 1 lc rgb '#2ca02c' lw 6\n"       // exact
       << "set style line 2 lc rgb '#ff7f0e' lw 2 dt 2\n"  // LQ mode 0
       << "set style line 3 lc rgb '#9467bd' lw 2 dt 4\n"  // LQ mode 1
       << "set style line 4 lc rgb '#1f77b4' lw 2\n"       // MPOGames
       << "set style line 5 lc rgb '#000000' lw 2\n"       // NE
       << "set style arrow 1 head filled size screen 0.012,20 lc rgb '#000000' lw 2\n";
    // Top row: the costs each player faces.
    gp << "set title 'P1 cost J^1(u^1)'\nset ylabel 'J^1'\nset yrange [0:*]\n"
       << "plot " << d << " u 1:12 w l ls 1 t 'E[J^1] under exact {/Symbol p}^2', " << d
       << " u 1:9 w l ls 2 t sprintf('u^2 = NE 0 (%.3f)', " << r.modes[0].u2 << "), " << d
       << " u 1:10 w l ls 3 t sprintf('u^2 = NE 1 (%.3f)', " << r.modes[1].u2 << "), " << d
       << " u 1:13 w l ls 4 t 'b_0-blend (QMDP)'\n";
    gp << "set title 'P2 cost J^2(u^2) (the left well is {/Symbol e} higher)'\nset xlabel 'u^2'\n"
       << "set ylabel 'J^2'\nset yrange [*:*]\n"
       << "plot " << d << " u 1:11 w l ls 1 t 'J^2'\n";
    // Bottom row: the policies, NE as Dirac spikes.
    const double h1 = 1.15 * ymax1;
    gp << "set title 'P1 (ego) policy {/Symbol p}^1'\nset xlabel 'u^1'\nset ylabel 'density'\n"
       << "set yrange [0:" << 1.5 * ymax1 << "]\n";
    for (int z = 0; z < 2; ++z) {
      gp << "set arrow " << z + 1 << " from " << r.modes[z].u1 << ",0 to " << r.modes[z].u1 << ","
         << h1 << " as 1\n";
    }
    gp << "plot " << d << " u 1:2 w l ls 1 t 'exact MaxEnt', " << d
       << " u 1:3 w l ls 2 t 'LQ mode 0', " << d << " u 1:4 w l ls 3 t 'LQ mode 1', " << d
       << " u 1:5 w l ls 4 t sprintf('MPOGames (b_0 = [%.2f, %.2f])', " << r.b0[0] << ", "
       << r.b0[1] << "), NaN w l ls 5 t 'NE (Dirac)'\n";
    const double h2 = 1.15 * ymax2;
    gp << "unset arrow\nset title 'P2 (non-ego) policy {/Symbol p}^2'\nset xlabel 'u^2'\n"
       << "set yrange [0:" << 1.5 * ymax2 << "]\n";
    for (int z = 0; z < 2; ++z) {
      gp << "set arrow " << z + 1 << " from " << r.modes[z].u2 << ",0 to " << r.modes[z].u2 << ","
         << h2 << " as 1\n";
    }
    gp << "plot " << d << " u 1:6 w l ls 1 t 'exact MaxEnt (mixture)', " << d
       << " u 1:7 w l ls 2 t 'LQ mode 0', " << d << " u 1:8 w l ls 3 t 'LQ mode 1', "
       << "NaN w l ls 5 t 'NE (Dirac)'\n"
       << "unset multiplot\n";
    if (!gp) {
      std::fprintf(stderr, "mpog-toy: cannot write %s\n", script.c_str());
      fs::remove_all(dir);
      return false;
    }
  }
  return run_gnuplot("mpog-toy", dir.string(), script.string(), png);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "approx") return mpog::run_toy_approx(argc - 1, argv + 1);
  if (argc > 1 && std::string(argv[1]) == "merge1d") {
    return mpog::run_toy_merge1d(argc - 1, argv + 1);
  }
  Options options;
  const std::string error = parse_args(argc, argv, &options);
  if (!error.empty()) {
    std::fprintf(stderr,
                 "mpog-toy: %s\nusage: mpog-toy [--eps E] [--beta B] [--json] [--plot FILE.png] "
                 "[--help]\n",
                 error.c_str());
    return 2;
  }
  if (options.help) {
    print_usage(stdout);
    return 0;
  }
  ToyResult result;
  try {
    result = mpog::study_toy(options.eps, options.beta);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mpog-toy: %s\n", e.what());
    return 2;
  }
  const bool ok = check_result(result);
  if (options.json) {
    print_json(result);
  } else {
    print_table(result);
  }
  if (!ok) return 1;
  if (!options.plot.empty()) {
    if (!write_plot(result, options.plot)) return 1;
    if (!options.json) std::printf("wrote %s\n", options.plot.c_str());
  }
  return 0;
}
