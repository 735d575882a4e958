// Prints the counted operations per instance-step for every configuration
// and the plant error budget table (used by bench/compare and the README).
#include <algorithm>
#include <cstdio>
#include <vector>

#include "bench/counts.h"

using namespace imr::bench;

int main() {
  std::printf("# counted operations per instance-step (counting lane, %s)\n", "64 steps");
  std::printf("default %s\n", PlantSetting{}.name().c_str());  // the kernel's, DriveConfig{}
  const PlantSetting cheap = cheapest_plant(plant_candidates(Variant::afo, kBudgetSteps), kPlantErrorBudget).setting;
  std::vector<PlantSetting> plants = bench_plants();
  for (const PlantSetting& ps : {cheap, PlantSetting{imr::PlantMethod::rk4, 1, 12}})
    if (std::none_of(plants.begin(), plants.end(), [&](const PlantSetting& q) { return q.name() == ps.name(); }))
      plants.push_back(ps);
  for (Variant v : kVariants)
    for (const PlantSetting& ps : plants) {
      const StepCounts c = count_step(v, ps);
      std::printf("count %s %s flops=%.1f add=%.1f sub=%.1f mul=%.1f div=%.1f sqrt=%.1f cmp=%.1f select=%.1f mask=%.1f neg=%.1f abs=%.1f\n",
                  variant_name(v), ps.name().c_str(), c.flops, c.add, c.sub, c.mul, c.div, c.sqrt, c.cmp, c.select,
                  c.mask, c.neg, c.abs);
    }
  std::printf("# plant discretization vs RK4x256 reference, %ld-step transient, budget %.0e p.u.\n", kBudgetSteps,
              kPlantErrorBudget);
  for (Variant v : kVariants) {
    const auto all = plant_candidates(v, kBudgetSteps);
    for (const PlantChoice& c : all)
      std::printf("budget %s %s error=%.3e flops=%.1f\n", variant_name(v), c.setting.name().c_str(), c.error, c.flops);
    const PlantChoice best = cheapest_plant(all, kPlantErrorBudget);
    std::printf("cheapest %s %s error=%.3e flops=%.1f\n", variant_name(v), best.setting.name().c_str(), best.error,
                best.flops);
  }
}
