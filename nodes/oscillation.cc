#include "nodes/oscillation.h"

#include <cmath>

namespace mpog::nodes {

DominantComponents dominant_components(const double* samples, std::size_t n, double rate_hz,
                                       double min_frequency_hz) {
  DominantComponents best;
  if (n < 4) return best;
  double mean = 0.0;
  for (std::size_t j = 0; j < n; ++j) mean += samples[j];
  mean /= static_cast<double>(n);
  for (std::size_t k = 1; k <= n / 2; ++k) {
    double re = 0.0, im = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      const double phase = -2.0 * M_PI * static_cast<double>(k * j % n) / static_cast<double>(n);
      re += (samples[j] - mean) * std::cos(phase);
      im += (samples[j] - mean) * std::sin(phase);
    }
    // The Nyquist bin (k = n/2, n even) has no mirror: its amplitude is |X_k| / n.
    const double scale = (2 * k == n ? 1.0 : 2.0) / static_cast<double>(n);
    const DominantComponent c{static_cast<double>(k) * rate_hz / static_cast<double>(n),
                              scale * std::hypot(re, im)};
    if (c.amplitude > best.every.amplitude) best.every = c;
    if (c.frequency_hz >= min_frequency_hz - 1e-9 && c.amplitude > best.band.amplitude) {
      best.band = c;
    }
  }
  return best;
}

}  // namespace mpog::nodes
