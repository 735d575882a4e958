#include "bench/counts.h"

#include <algorithm>
#include <cmath>

namespace imr::bench {

StepCounts count_step(Variant v, const PlantSetting& ps, long steps) {
  const DriveConfig cfg = variant_config(v, ps);
  Block<Counted> b = make_block<Counted>({population_instance(v, 0, cfg.Ts)});
  const OpCounts before = op_counts();
  run_variant(v, b, cfg, 0, steps);
  OpCounts c = op_counts();
  c -= before;
  const double n = double(steps);
  return {c.flops() / n, c.add / n, c.sub / n, c.mul / n, c.div / n, c.sqrt / n,
          c.cmp / n, c.select / n, c.mask / n, c.neg / n, c.abs / n};
}

double plant_error(Variant v, const PlantSetting& ps, long steps) {
  using L = Simd<double, 16>;
  const DriveConfig cfg = variant_config(v, ps);
  const DriveConfig ref_cfg = variant_config(v, PlantSetting{PlantMethod::rk4, 256, 12});
  Block<L> a = population_block<L>(v, 0, cfg.Ts), r = a;
  double worst = 0;
  for (long k = 0; k < steps; ++k) {
    run_variant(v, a, cfg, k, 1);
    run_variant(v, r, ref_cfg, k, 1);
    const L d[] = {a.x.plant.i.a - r.x.plant.i.a, a.x.plant.i.b - r.x.plant.i.b,
                   a.x.plant.psi.a - r.x.plant.psi.a, a.x.plant.psi.b - r.x.plant.psi.b,
                   a.x.obs.omega - r.x.obs.omega};
    for (const L& x : d)
      for (int l = 0; l < 16; ++l) worst = std::max(worst, std::fabs(x[l]));
    if (!all_of(a.active) || !all_of(r.active)) return INFINITY;
  }
  return worst;
}

std::vector<PlantChoice> plant_candidates(Variant v, long steps) {
  std::vector<PlantSetting> cand;
  for (int n : {1, 2, 3, 4}) cand.push_back({PlantMethod::rk4, n, 12});
  for (int t : {2, 3, 4, 5, 6, 8, 12}) cand.push_back({PlantMethod::exact_hold, 4, t});
  std::vector<PlantChoice> out;
  for (const PlantSetting& ps : cand) out.push_back({ps, plant_error(v, ps, steps), count_step(v, ps).flops});
  return out;
}

PlantChoice cheapest_plant(const std::vector<PlantChoice>& all, double budget) {
  PlantChoice best{PlantSetting{}, INFINITY, INFINITY};
  for (const PlantChoice& c : all)
    if (c.error <= budget && c.flops < best.flops) best = c;
  return best;
}

}  // namespace imr::bench
