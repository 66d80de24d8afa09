#include "common/density1d.h"

#include <cmath>

#include "common/check.h"

namespace mpog {
namespace {

constexpr double kLogSqrt2Pi = 0.91893853320467274178;  // ln sqrt(2 pi)

void check_gaussian(const Gaussian1d& g) {
  MPOG_THROW_UNLESS(
      std::isfinite(g.mean) && std::isfinite(g.std) && g.std > 0,
      "a Gaussian needs a finite mean and std > 0, got N(" << g.mean << ", " << g.std << ")");
}

template <class LogQ>
double kl_grid(const GridDensity1d& p, const LogQ& log_q) {
  MPOG_THROW_UNLESS(!p.prob.empty() && std::isfinite(p.h) && p.h > 0,
                    "a grid density needs points and a step h > 0, got h = " << p.h);
  const double log_h = std::log(p.h);
  double kl = 0.0;
  for (int k = 0; k < static_cast<int>(p.prob.size()); ++k) {
    const double pk = p.prob[k];
    if (pk > 0) kl += pk * (std::log(pk) - log_h - log_q(p.u(k)));
  }
  return kl;
}

}  // namespace

double gaussian_log_pdf(const Gaussian1d& g, double u) {
  const double s = (u - g.mean) / g.std;
  return -0.5 * s * s - std::log(g.std) - kLogSqrt2Pi;
}

double mixture_log_pdf(const Gaussian1d* components, const double* weights, int count, double u) {
  MPOG_THROW_UNLESS(count >= 1, "a mixture needs a component, got " << count);
  double best = -INFINITY;
  double total = 0.0;
  for (int z = 0; z < count; ++z) {
    MPOG_THROW_UNLESS(std::isfinite(weights[z]) && weights[z] >= 0,
                      "mixture weight " << z << " must be >= 0, got " << weights[z]);
    total += weights[z];
    if (weights[z] > 0) best = std::fmax(best, gaussian_log_pdf(components[z], u));
  }
  MPOG_THROW_UNLESS(total > 0, "mixture weights sum to " << total);
  double sum = 0.0;
  for (int z = 0; z < count; ++z) {
    if (weights[z] > 0) sum += weights[z] * std::exp(gaussian_log_pdf(components[z], u) - best);
  }
  return best + std::log(sum / total);
}

Gaussian1d grid_moments(const GridDensity1d& p) {
  double mean = 0.0;
  for (int k = 0; k < static_cast<int>(p.prob.size()); ++k) mean += p.prob[k] * p.u(k);
  double var = 0.0;
  for (int k = 0; k < static_cast<int>(p.prob.size()); ++k) {
    var += p.prob[k] * (p.u(k) - mean) * (p.u(k) - mean);
  }
  return {mean, std::sqrt(var)};
}

Gaussian1d mixture_moments(const Gaussian1d* components, const double* weights, int count) {
  MPOG_THROW_UNLESS(count >= 1, "a mixture needs a component, got " << count);
  double total = 0.0;
  double mean = 0.0;
  double second = 0.0;
  for (int z = 0; z < count; ++z) {
    total += weights[z];
    mean += weights[z] * components[z].mean;
    second += weights[z] *
              (components[z].std * components[z].std + components[z].mean * components[z].mean);
  }
  MPOG_THROW_UNLESS(total > 0, "mixture weights sum to " << total);
  mean /= total;
  second /= total;
  return {mean, std::sqrt(std::fmax(0.0, second - mean * mean))};
}

double kl_gaussian(const Gaussian1d& p, const Gaussian1d& q) {
  check_gaussian(p);
  check_gaussian(q);
  const double r = p.std / q.std;
  const double d = (p.mean - q.mean) / q.std;
  return 0.5 * (r * r + d * d - 1.0) - std::log(r);
}

double kl_grid_gaussian(const GridDensity1d& p, const Gaussian1d& q) {
  check_gaussian(q);
  return kl_grid(p, [&](double u) { return gaussian_log_pdf(q, u); });
}

double kl_grid_mixture(const GridDensity1d& p, const Gaussian1d* components, const double* weights,
                       int count) {
  for (int z = 0; z < count; ++z) check_gaussian(components[z]);
  return kl_grid(p, [&](double u) { return mixture_log_pdf(components, weights, count, u); });
}

ApproxError approx_error(const Gaussian1d& exact, const Gaussian1d& approx) {
  return {kl_gaussian(exact, approx), approx.mean - exact.mean, approx.std - exact.std};
}

ApproxError approx_error(const GridDensity1d& exact, const Gaussian1d& approx) {
  const Gaussian1d m = grid_moments(exact);
  return {kl_grid_gaussian(exact, approx), approx.mean - m.mean, approx.std - m.std};
}

ApproxError approx_error(const GridDensity1d& exact, const Gaussian1d* components,
                         const double* weights, int count) {
  const Gaussian1d m = grid_moments(exact);
  const Gaussian1d q = mixture_moments(components, weights, count);
  return {kl_grid_mixture(exact, components, weights, count), q.mean - m.mean, q.std - m.std};
}

}  // namespace mpog
