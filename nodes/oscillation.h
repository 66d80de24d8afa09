// The dominant component of an evenly sampled signal: the ego's acceleration oscillation of the
// paper's "ML under latency" finding (docs/study.md), reported by MergeRecorder for the simulator
// and the stack alike. The mean removed, the discrete Fourier transform over the n samples (a
// rectangular window, bins k / (n dt) for k = 1 .. n/2), and its largest bin, over every bin and
// over those at or above min_frequency_hz: frequency_hz = k rate_hz / n, amplitude = 2 |X_k| / n
// (the amplitude of a sine on that bin; less for one between bins). n < 4 or no bin in the band:
// both 0.
#pragma once

#include <cstddef>

namespace mpog::nodes {

struct DominantComponent {
  double frequency_hz = 0.0;
  double amplitude = 0.0;
};

struct DominantComponents {
  DominantComponent every;  // the largest bin
  DominantComponent band;   // the largest bin at or above min_frequency_hz
};

// One pass over the bins for both.
DominantComponents dominant_components(const double* samples, std::size_t n, double rate_hz,
                                       double min_frequency_hz);

}  // namespace mpog::nodes
