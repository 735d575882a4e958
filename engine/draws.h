// What the uncertainty can draw, shared by the sampling (samples.cpp) and the
// study validation (study.cpp): the ends of each quantity's draws and the
// machine a sample describes. A header of its own, not samples.h, so that
// the per-width kernel translation units (which include samples.h) do not
// rebuild when it changes.
#pragma once

#include "engine/samples.h"

namespace imr::engine {

// The smallest and largest value draw_samples can give quantity q (its
// nominal when q is not uncertain).
struct DrawRange {
  double lo, hi;
};
DrawRange draw_range(const Study& st, Quantity q);
// A quantity's nominal value: 1 for a ratio, 0 K of temperature error, the
// nominal key's value for the inverter's and sensors'.
double nominal_value(const Study& st, Quantity q);
// The largest distance of a draw of q from its nominal value (the spread
// as given: 0.1 for uniform = 0.1, not (1 + 0.1) - 1).
double half_width(const Study& st, Quantity q);

// The machine a sample describes (the perturbed side's): independent ratios
// on Rs, Rr, Lm, the two leakages and J, and the temperature on Rs and Rr.
MachineParams<double> drawn_machine(const Study& st, const SampleDraw& draw);

}  // namespace imr::engine
