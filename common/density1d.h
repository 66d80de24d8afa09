// One-dimensional policies and how far apart two of them are: a Gaussian N(mean, std), a density
// given by its probabilities on a uniform grid (what the exact MaxEnt solvers produce), and the
// Kullback-Leibler divergence KL(p || q) = E_p[ln p - ln q] of an exact policy p from an
// approximation q (a Gaussian or a Gaussian mixture). Used by the toy and the 1-D merge studies
// (docs/toy.md, "How good the approximations are").
#pragma once

#include <vector>

namespace mpog {

struct Gaussian1d {
  double mean = 0.0;
  double std = 0.0;
};

// A density on the uniform grid u_k = u0 + k h: prob[k] = P(u_k), summing to 1 (density prob/h).
struct GridDensity1d {
  double u0 = 0.0;
  double h = 1.0;
  std::vector<double> prob;
  double u(int k) const { return u0 + k * h; }
};

// ln N(u; g.mean, g.std^2).
double gaussian_log_pdf(const Gaussian1d& g, double u);
// ln sum_z w_z N(u; g_z), computed stably (the weights need not be normalised; they are).
double mixture_log_pdf(const Gaussian1d* components, const double* weights, int count, double u);
// Mean and standard deviation of a grid density.
Gaussian1d grid_moments(const GridDensity1d& p);
// Mean and standard deviation of the mixture sum_z w_z N(g_z) (weights normalised).
Gaussian1d mixture_moments(const Gaussian1d* components, const double* weights, int count);
// KL(p || q) for two Gaussians, in closed form. Throws std::invalid_argument for a std <= 0.
double kl_gaussian(const Gaussian1d& p, const Gaussian1d& q);
// KL(p || q) of a grid density from a Gaussian / a Gaussian mixture, as the grid sum
// sum_k p_k (ln(p_k / h) - ln q(u_k)) (the grid's own quadrature of the integral).
double kl_grid_gaussian(const GridDensity1d& p, const Gaussian1d& q);
double kl_grid_mixture(const GridDensity1d& p, const Gaussian1d* components, const double* weights,
                       int count);

// How far an approximation q is from the exact policy p: KL(p || q) and the errors of the mean and
// of the standard deviation, signed as q - p.
struct ApproxError {
  double kl = 0.0;
  double mean_error = 0.0;
  double std_error = 0.0;
};
ApproxError approx_error(const Gaussian1d& exact, const Gaussian1d& approx);
ApproxError approx_error(const GridDensity1d& exact, const Gaussian1d& approx);
ApproxError approx_error(const GridDensity1d& exact, const Gaussian1d* components,
                         const double* weights, int count);

}  // namespace mpog
