// Study -> cells and samples -> one InstanceSpec per (observer, cell, sample).
// Common random numbers: a sample's draws depend on (seed, sample) only, so
// every cell and every observer sees the same population of machines.
#pragma once

#include <cstddef>
#include <vector>

#include "engine/study.h"

namespace imr::engine {

struct Cell {
  double speed_given;  // the grid value (rotor speed, or stator frequency)
  double omega;        // rotor speed the cell runs at (imposed or referenced)
  double torque;
};

// Cells in row order: torque outer, speed inner (as map.csv lists them).
std::vector<Cell> make_cells(const Study& st);

// One sample's values of every uncertain quantity: the ratio model/plant for
// machine parameters (1 = exact), the actual value for additive quantities.
struct SampleDraw {
  double q[kQuantityCount];
};
std::vector<SampleDraw> draw_samples(const Study& st);

InstanceSpec make_instance(const Study& st, const Cell& cell, std::size_t cell_index, const SampleDraw& draw,
                           std::size_t sample, const ObserverChoice& obs);

// The cell's sensored reference run (nominal drive, controller fed the true
// state): tells an unreachable operating point from an unstable observer.
// The sensored reference runs this observer (its index), only watching.
int sensored_observer();
InstanceSpec make_sensored_instance(const Study& st, const Cell& cell, std::size_t cell_index);
// The study's nominal drive (model = plant: machine, controller, inverter,
// sensors), before any cell, sample or observer is applied.
InstanceSpec base_instance(const Study& st);

DriveConfig block_config(const Study& st, const ObserverChoice& obs);
DriveConfig sensored_config(const Study& st);

}  // namespace imr::engine
