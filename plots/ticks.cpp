#include "plots/ticks.h"

#include <cmath>
#include <cstdio>

namespace imr::plots {
namespace {

double nice_step_at_least(double raw) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * magnitude >= raw * (1 - 1e-9)) return m * magnitude;
  return 10 * magnitude;
}

}  // namespace

Ticks nice_ticks(double low, double high, int max_count) {
  Ticks ticks;
  if (!std::isfinite(low) || !std::isfinite(high) || max_count < 1) return ticks;
  if (high < low) std::swap(low, high);
  if (high == low) {
    ticks.values = {low};
    ticks.step = 1;
    return ticks;
  }
  // Start a little fine and coarsen until the real count fits: estimating
  // from the interval count alone jumps from 0.5 to 1 too early.
  double step = nice_step_at_least((high - low) / (max_count + 1));
  for (;;) {
    const double tolerance = step * 1e-9;
    const double first = std::ceil((low - tolerance) / step) * step;
    ticks.values.clear();
    for (double v = first; v <= high + tolerance; v = first + step * ticks.values.size()) {
      // Snap values that should be zero but carry rounding noise.
      ticks.values.push_back(std::abs(v) < tolerance ? 0.0 : v);
    }
    if (static_cast<int>(ticks.values.size()) <= max_count) break;
    step = nice_step_at_least(step * 1.01);
  }
  ticks.step = step;
  return ticks;
}

void nice_range(double& low, double& high, int max_count) {
  if (!std::isfinite(low) || !std::isfinite(high)) return;
  if (high == low) {
    const double pad = low == 0 ? 1 : std::abs(low) * 0.1;
    low -= pad, high += pad;
  }
  const double step = nice_step_at_least((high - low) / std::max(1, max_count - 1));
  low = std::floor(low / step + 1e-9) * step;
  high = std::ceil(high / step - 1e-9) * step;
}

std::string format_tick(double value, double step) {
  char buffer[64];
  const double magnitude = std::max(std::abs(value), std::abs(step));
  if (magnitude != 0 && (magnitude >= 1e5 || std::abs(step) < 1e-4)) {
    std::snprintf(buffer, sizeof buffer, "%.3g", value);
  } else {
    // Enough decimals for the step: 0.25 needs 2, 0.5 needs 1, 5 needs 0.
    int decimals = 0;
    while (decimals < 6) {
      const double scaled = step * std::pow(10.0, decimals);
      if (std::abs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, std::abs(scaled))) break;
      ++decimals;
    }
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  }
  std::string text = buffer;
  // "-0" or "-0.00" reads as a different number from zero; it is not.
  if (text[0] == '-' && text.find_first_not_of("-0.") == std::string::npos) text.erase(0, 1);
  std::string result;
  for (char c : text) {
    if (c == '-')
      result += minus_sign;
    else
      result += c;
  }
  return result;
}

}  // namespace imr::plots
