// Paired statistics of two designs on the same machines (issue 20's
// comparison): per cell the exact McNemar test on the discordant samples,
// over many cells the Benjamini-Hochberg false-discovery-rate adjustment,
// and over the map the paired difference of the unstable fraction with a
// bootstrap interval clustered by machine (a machine's cells are not
// independent of each other).
#pragma once

#include <cstdint>
#include <vector>

namespace imr::engine {

// Two-sided exact McNemar p-value: of n = b + c discordant pairs, b where
// only A failed and c where only B did; 2 P(X <= min(b, c)) for X ~
// Binomial(n, 1/2), at most 1 (1 without discordant pairs).
double mcnemar_exact_p(int b, int c);

// Benjamini-Hochberg adjusted p-values (q-values), in the input's order:
// a cell is a discovery at rate alpha where its q <= alpha.
std::vector<double> benjamini_hochberg(const std::vector<double>& p);

// The map's paired difference: d[s] is machine s's sum over the compared
// cells of (A unstable) - (B unstable), over `cells` cells. The difference
// of the unstable fractions, sum(d) / (cells * machines), and its 95 %
// percentile interval over `bootstrap` resamples of the machines (keyed).
struct PairedDifference {
  double difference = 0, lo = 0, hi = 0;
};
PairedDifference clustered_difference(const std::vector<double>& d, std::size_t cells, int bootstrap,
                                      std::uint64_t key);

// One design's unstable fraction of (cell, sample) pairs: machine s has
// unstable[s] of pairs[s] pairs unstable. The pooled fraction
// sum(unstable) / sum(pairs) and its 95 % percentile interval over
// `bootstrap` resamples of the machines (keyed), each machine's pairs together.
struct ClusteredFraction {
  double fraction = 0, lo = 0, hi = 0;
};
ClusteredFraction clustered_fraction(const std::vector<double>& unstable, const std::vector<double>& pairs,
                                     int bootstrap, std::uint64_t key);

}  // namespace imr::engine
