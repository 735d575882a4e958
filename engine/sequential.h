// Sequential sampling per (cell, observer): a cell's samples arrive in
// rounds, and an observer stops sampling a cell once the exact interval of
// its p_unstable lies wholly on one side of every decision level of the
// study (adaptive.levels). The samples used are always the first n of the
// study's paired population, so observers and cells stay paired.
#pragma once

#include <vector>

namespace imr::engine {

// Clopper-Pearson ("exact") 95 % interval for k events in n trials: lo is
// the p at which P(X >= k) = 0.025 (0 for k = 0), hi the p at which
// P(X <= k) = 0.025 (1 for k = n); X ~ Binomial(n, p).
void clopper_pearson95(int k, int n, double& lo, double& hi);

// The interval of k in n lies below or above each level (none inside it).
bool decided(int k, int n, const std::vector<double>& levels);

// The stopping rule on a sequence of outcomes in sample order (true:
// unstable): the samples used are the first n = min(j * round, size) for
// the first j at which the interval is decided, or all of them.
int samples_used(const std::vector<bool>& unstable, int round, const std::vector<double>& levels);

// The fewest samples that can decide every level: n of n unstable lie above
// them all and 0 of n below (6 for the level 0.5).
int fewest_deciding(const std::vector<double>& levels);

// Regularized incomplete beta function I_x(a, b), a, b > 0, x in [0, 1].
double incomplete_beta(double a, double b, double x);

}  // namespace imr::engine
