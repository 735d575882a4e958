// Operation counts of the drive step (from the counting lane) and the error
// budget that picks the cheapest plant discretization.
#pragma once

#include <vector>

#include "bench/counting.h"  // first: its overloads must precede the kernel templates
#include "bench/common.h"

namespace imr::bench {

// Operations per instance-step of run_block on the counting lane, averaged
// over `steps` steps of population instance 0.
struct StepCounts {
  double flops, add, sub, mul, div, sqrt, cmp, select, mask, neg, abs;
};
StepCounts count_step(Variant v, const PlantSetting& ps, long steps = 64);

// The same for a registered observer O (its keys at their defaults) on the
// classical-AFO population.
template <class O>
StepCounts count_observer_step(const PlantSetting& ps, long steps = 64) {
  const DriveConfig cfg = variant_config(Variant::afo, ps);
  const InstanceSpec s = with_observer_of<O>(population_instance(Variant::afo, 0, cfg.Ts));
  auto b = make_block<Counted, O>({s});
  const OpCounts before = op_counts();
  run_block_of<O>(b, cfg, 0, steps);
  OpCounts c = op_counts();
  c -= before;
  const double n = double(steps);
  return {c.flops() / n, c.add / n, c.sub / n, c.mul / n, c.div / n, c.sqrt / n,
          c.cmp / n, c.select / n, c.mask / n, c.neg / n, c.abs / n};
}

// Largest deviation (max over lanes and samples of |i|, |psi| and omega_hat
// differences, p.u.) of the closed loop with `ps` from a fine-step reference
// (RK4 with 256 sub-steps) over the population's transient.
double plant_error(Variant v, const PlantSetting& ps, long steps);

struct PlantChoice {
  PlantSetting setting;
  double error;
  double flops;
};
// Every candidate with its error and cost; and the cheapest within budget.
std::vector<PlantChoice> plant_candidates(Variant v, long steps);
PlantChoice cheapest_plant(const std::vector<PlantChoice>& all, double budget);

inline constexpr double kPlantErrorBudget = 1e-6;  // p.u.; see README
inline constexpr long kBudgetSteps = 2000;         // 0.3 s of transient

}  // namespace imr::bench
