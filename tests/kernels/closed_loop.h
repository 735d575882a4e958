// Test harness: the sensorless drive (kernels/drive.h) with a registered
// observer O, one operating point and model error per lane, and the metrics
// of the final quarter.
#pragma once

#include <vector>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr::testing {

struct ClosedLoopCase {
  double omega = 0, torque = 0;
  double rs_error = 0, rr_error = 0;  // relative errors of the model's Rs, Rr
  double speed_error = 0.02, flux_error = 0.02;  // of the initial estimate
};

template <class O, class L = Simd<double, 8>>
std::vector<LaneMetrics> closed_loop(const std::vector<ClosedLoopCase>& cases, const std::vector<double>& keys,
                                     double duration, DriveConfig cfg = {}) {
  std::vector<InstanceSpec> specs;
  for (const ClosedLoopCase& c : cases) {
    InstanceSpec s = paper_instance();
    s.model_machine.Rs *= 1 + c.rs_error;
    s.model_machine.Rr *= 1 + c.rr_error;
    s.p.control = paper_control(s.model_machine);
    start_at_operating_point(s, c.omega, c.torque, c.speed_error, c.flux_error);
    s.observer = observer_index(O::name);
    s.observer_keys = default_keys<O>();
    for (std::size_t k = 0; k < keys.size(); ++k) s.observer_keys[k] = keys[k];
    prepare(s, cfg.Ts);
    specs.push_back(s);
  }
  const long steps = long(duration / cfg.Ts);
  set_window(cfg, steps, 0.25);
  std::vector<LaneMetrics> out;
  constexpr int W = width_v<L>;
  for (std::size_t first = 0; first < specs.size(); first += W) {
    const std::vector<InstanceSpec> part(specs.begin() + long(first),
                                         specs.begin() + long(std::min(specs.size(), first + W)));
    BlockFor<L, O> b = make_block<L, O>(part);
    run_block_of<O>(b, cfg, 0, steps);
    for (std::size_t k = 0; k < part.size(); ++k) out.push_back(lane_metrics(b, int(k), cfg, steps, OutcomeThresholds{}));
  }
  return out;
}

}  // namespace imr::testing
