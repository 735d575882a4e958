#pragma once
// Iso-lines by marching squares over values sampled at grid nodes (for
// maps: the cell centres), joined into polylines in data coordinates.

#include <span>
#include <vector>

namespace imr::plots {

struct Polyline {
  std::vector<double> x, y;
};

// values[iy * x.size() + ix] is the value at (x[ix], y[iy]). Squares with a
// NaN corner are skipped, so missing data breaks the line instead of
// inventing one. Saddles are resolved by the mean of the four corners.
std::vector<Polyline> contour_lines(std::span<const double> x, std::span<const double> y,
                                    std::span<const double> values, double level);

}  // namespace imr::plots
