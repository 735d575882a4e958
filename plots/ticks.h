#pragma once
// "Nice" axis ticks: steps of 1, 2 or 5 times a power of ten, and labels
// with just enough decimals to tell neighbours apart, true minus signs.

#include <string>
#include <vector>

namespace imr::plots {

struct Ticks {
  std::vector<double> values;
  double step = 0;
};

// At most max_count ticks (at least 2 when the range allows), all within [low, high].
Ticks nice_ticks(double low, double high, int max_count);

// Expands [low, high] outwards to the nearest nice steps (for data-driven axes).
void nice_range(double& low, double& high, int max_count);

// Formats value for a tick spaced step apart: "−0.5", "0", "1.25", "2e−05".
std::string format_tick(double value, double step);

inline constexpr char minus_sign[] = "\u2212";

}  // namespace imr::plots
