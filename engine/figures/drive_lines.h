// The lines every speed-torque figure carries: omega_s = 0 and the torque
// limit, clipped to the grid's extent. Shared by the Monte Carlo and the
// linearized renderers; only the omega_s = 0 line's style differs (it must
// stand out on viridis there and on the diverging map here).
#pragma once

#include <algorithm>
#include <optional>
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
};

inline void add_drive_lines(imr::plots::MapPanel& panel, const DriveLines& o, const std::vector<double>& xs,
                            const std::vector<double>& ys, const imr::plots::LineStyle& sync_style) {
  namespace plots = imr::plots;
  const double x0 = xs.front() - 0.5 * (xs.size() > 1 ? xs[1] - xs[0] : 0.1);
  const double x1 = xs.back() + 0.5 * (xs.size() > 1 ? xs.back() - xs[xs.size() - 2] : 0.1);
  const double y_lo = ys.front() - 0.5 * (ys.size() > 1 ? ys[1] - ys[0] : 0.1);
  const double y_hi = ys.back() + 0.5 * (ys.size() > 1 ? ys.back() - ys[ys.size() - 2] : 0.1);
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
    lim.style = {plots::colors::black, 1.5, plots::Dash::dotted, std::nullopt};
    panel.lines.push_back(lim);
  }
}

}  // namespace imr::engine
