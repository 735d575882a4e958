// The lines every speed-torque figure carries: omega_s = 0 and the torque
// limit, clipped to the grid's extent. Shared by the Monte Carlo and the
// linearized renderers; only the omega_s = 0 line's style differs (it must
// stand out on viridis there and on the diverging map here).
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "kernels/controller.h"
#include "kernels/machine.h"
#include "plots/figure.h"

namespace imr::engine {

// From the result's manifest (engine/figures/manifest_facts.h); without one, the
// paper's machine and drive.
struct DriveLines {
  double Rr = table1_pu().Rr, flux_ref = 1.0, torque_limit = kPaperTorqueLimit;
  bool stator_frequency_axis = false;
  // The grid's units (grid.speed_unit, grid.torque_unit) and their value of 1 p.u.
  std::string speed_unit = "pu", torque_unit = "pu";
  double speed_per_pu = 1, torque_per_pu = 1;
};

// How a grid unit (grid.speed_unit, grid.torque_unit: "pu", "rpm", "Hz",
// "Nm") is written beside a number.
inline std::string unit_text(const std::string& u) {
  return u == "pu" ? "p.u." : u == "Nm" ? "N m" : u;
}

// The axes of every speed-torque map, Monte Carlo and linearized alike: the
// grid's torque is the load's (in dynamometer mode the drive's torque, which
// the load holds in steady state).
inline std::string torque_axis_label(const DriveLines& o) {
  return std::string("torque T_L (").append(unit_text(o.torque_unit)).append(")");
}
inline std::string speed_axis_label(const DriveLines& o) {
  if (o.stator_frequency_axis)
    return o.speed_unit == "rpm"  ? "synchronous speed n_s (rpm)"
           : o.speed_unit == "Hz" ? "stator frequency f_s (Hz)"
                                  : "stator frequency \\omega_s (p.u.)";
  return o.speed_unit == "rpm"  ? "rotor speed n (rpm)"
         : o.speed_unit == "Hz" ? "rotor speed f_r (Hz, electrical)"
                                : "rotor speed \\omega_r (p.u.)";
}

// A speed-torque figure built in p.u. (the CSVs' unit), shown in the grid's
// units: every panel's cells and lines scaled, the axes labelled.
inline void show_in_grid_units(imr::plots::MapFigure& f, const DriveLines& o) {
  f.x_axis.label = speed_axis_label(o);
  f.y_axis.label = torque_axis_label(o);
  const auto scale = [](std::vector<double>& v, double k) {
    for (double& x : v) x *= k;
  };
  for (imr::plots::MapPanel& p : f.panels) {
    scale(p.field.x, o.speed_per_pu);
    scale(p.field.y, o.torque_per_pu);
    for (imr::plots::PolylineOverlay& l : p.lines) {
      scale(l.x, o.speed_per_pu);
      scale(l.y, o.torque_per_pu);
    }
  }
  for (auto [axis, k] : {std::pair{&f.x_axis, o.speed_per_pu}, {&f.y_axis, o.torque_per_pu}}) {
    axis->min *= k;  // NaN (from the data) stays NaN
    axis->max *= k;
  }
}

inline void add_drive_lines(imr::plots::MapPanel& panel, const DriveLines& o, const std::vector<double>& xs,
                            const std::vector<double>& ys, const imr::plots::LineStyle& sync_style) {
  namespace plots = imr::plots;
  // The map's extent (plots' cell_edges): the grid's ends, or half a unit
  // each way around a single value.
  const double x0 = xs.size() > 1 ? xs.front() : xs.front() - 0.05, x1 = xs.size() > 1 ? xs.back() : xs.back() + 0.05;
  const double y_lo = ys.size() > 1 ? ys.front() : ys.front() - 0.05, y_hi = ys.size() > 1 ? ys.back() : ys.back() + 0.05;
  // omega_s = 0: T = slope * omega in rotor-speed coordinates, the vertical
  // axis itself in stator-frequency coordinates.
  plots::PolylineOverlay sync;
  sync.label = "\\omega_s = 0";
  sync.style = sync_style;
  if (o.stator_frequency_axis) {
    sync.x = {0, 0};
    sync.y = {y_lo, y_hi};
  } else {
    const double slope = zero_frequency_slope(o.Rr, o.flux_ref);
    const double wa = std::max(x0, std::min(x1, y_lo / slope)), wb = std::max(x0, std::min(x1, y_hi / slope));
    sync.x = {wa, wb};
    sync.y = {slope * wa, slope * wb};
  }
  panel.lines.push_back(sync);
  for (double sign : {1.0, -1.0}) {
    if (sign * o.torque_limit > y_hi || sign * o.torque_limit < y_lo) continue;
    plots::PolylineOverlay lim;
    lim.x = {x0, x1};
    lim.y = {sign * o.torque_limit, sign * o.torque_limit};
    lim.label = sign > 0 ? "torque limit" : "";
    // A white halo: black alone vanishes on viridis' dark end, where the
    // stable cells are.
    lim.style = {plots::colors::black, 1.5, plots::Dash::dotted, plots::colors::white};
    panel.lines.push_back(lim);
  }
}

}  // namespace imr::engine
