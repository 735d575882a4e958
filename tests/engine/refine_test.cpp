// Spatial refinement (engine/refine.h) on synthetic fields with a known
// boundary, no kernel: one of two neighbours across the boundary is computed, every
// filled cell is filled with its true class, and far fewer cells than the
// grid are computed.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <set>

#include "engine/refine.h"

namespace {

using imr::engine::CellVerdict;
using imr::engine::Refinement;
using imr::engine::replay_refinement;

struct Field {
  std::size_t ns, nt;
  std::function<std::string(std::size_t s, std::size_t t)> cls;
  std::function<bool(std::size_t s, std::size_t t)> undecided = [](std::size_t, std::size_t) { return false; };
};

// Runs the refinement, "computing" a cell by looking up its class.
std::set<std::size_t> refine(const Field& f, int coarse, Refinement& r) {
  std::set<std::size_t> computed;
  while (!r.done()) {
    for (std::size_t c : r.level_cells()) {
      EXPECT_TRUE(computed.insert(c).second) << "cell " << c << " computed twice";
    }
    r.advance([&](std::size_t c) {
      EXPECT_TRUE(computed.count(c)) << "a verdict asked of cell " << c << ", not computed";
      return CellVerdict{f.cls(c % f.ns, c / f.ns), f.undecided(c % f.ns, c / f.ns)};
    });
  }
  (void)coarse;
  return computed;
}

void expect_boundary_resolved(const Field& f, int coarse, double max_fraction) {
  Refinement r(f.ns, f.nt, coarse);
  const std::set<std::size_t> computed = refine(f, coarse, r);
  const auto& src = r.source();
  std::size_t boundary = 0;
  for (std::size_t t = 0; t < f.nt; ++t)
    for (std::size_t s = 0; s < f.ns; ++s) {
      const std::size_t c = t * f.ns + s;
      ASSERT_NE(src[c], Refinement::kNone) << "cell " << c << " not reached";
      ASSERT_TRUE(computed.count(src[c])) << "cell " << c << " filled from an uncomputed cell";
      // Filled with the true class.
      EXPECT_EQ(f.cls(src[c] % f.ns, src[c] / f.ns), f.cls(s, t)) << "cell (" << s << ", " << t << ")";
      // The boundary is found, not interpolated: of two neighbours of
      // different classes, one at least is computed.
      for (const auto& [ns, nt] : {std::pair{s + 1, t}, std::pair{s, t + 1}}) {
        if (ns >= f.ns || nt >= f.nt || f.cls(ns, nt) == f.cls(s, t)) continue;
        ++boundary;
        EXPECT_TRUE(computed.count(c) || computed.count(nt * f.ns + ns))
            << "boundary between (" << s << ", " << t << ") and (" << ns << ", " << nt << ") filled on both sides";
      }
      if (computed.count(c)) {
        EXPECT_EQ(src[c], c);
      }
    }
  EXPECT_GT(boundary, 0u);
  EXPECT_LT(double(computed.size()), max_fraction * double(f.ns * f.nt)) << computed.size() << " computed";
  std::cout << computed.size() << " of " << f.ns * f.nt << " cells computed, " << boundary << " pairs across the boundary\n";
}

TEST(Refinement, ATiltedLineIsComputedAlongItAndFilledRightElsewhere) {
  const Field f{81, 61, [](std::size_t s, std::size_t t) { return 3.0 * double(s) > 2.0 * double(t) + 70 ? "u" : "s"; }};
  expect_boundary_resolved(f, 4, 0.25);
}

TEST(Refinement, AnEllipseIsComputedAlongItAndFilledRightElsewhere) {
  const Field f{81, 61, [](std::size_t s, std::size_t t) {
                  const double x = (double(s) - 38.3) / 25.0, y = (double(t) - 29.6) / 17.0;
                  return x * x + y * y < 1 ? "u" : "s";
                }};
  expect_boundary_resolved(f, 3, 0.35);
}

TEST(Refinement, UndecidedCellsAreRefinedAroundAndAUniformFieldIsTheCoarseGrid) {
  // Uniform: only the coarse lattice (every 8th index and the last) is computed.
  const Field uniform{33, 17, [](std::size_t, std::size_t) { return "s"; }};
  Refinement r(33, 17, 3);
  const std::set<std::size_t> computed = refine(uniform, 3, r);
  EXPECT_EQ(computed.size(), 5u * 3u);  // speeds 0, 8, 16, 24, 32; torques 0, 8, 16
  // One undecided coarse cell: at each level, the cells of every box it is a
  // a corner of are computed (the boxes shrink with the step).
  Field f = uniform;
  f.undecided = [](std::size_t s, std::size_t t) { return s == 16 && t == 8; };
  Refinement r2(33, 17, 3);
  const std::set<std::size_t> c2 = refine(f, 3, r2);
  for (std::size_t step : {4, 2, 1})
    for (std::size_t t = 8 - step; t <= 8 + step; t += step)
      for (std::size_t s = 16 - step; s <= 16 + step; s += step)
        EXPECT_TRUE(c2.count(t * 33 + s)) << "(" << s << ", " << t << ") next to the undecided cell";
  EXPECT_FALSE(c2.count(2 * 33 + 2));  // far from it: filled
  EXPECT_GT(c2.size(), computed.size());
}

TEST(Refinement, ReplayOverKnownResultsStopsAtTheFirstLevelWithAMissingCell) {
  const Field f{33, 17, [](std::size_t s, std::size_t) { return s > 20 ? "u" : "s"; }};
  Refinement r(33, 17, 3);
  const std::set<std::size_t> computed = refine(f, 3, r);
  const auto verdict = [&](std::size_t c) { return CellVerdict{f.cls(c % 33, c / 33), false}; };
  // Everything known: the same sources.
  EXPECT_EQ(replay_refinement(33, 17, 3, [&](std::size_t c) { return computed.count(c) > 0; }, verdict), r.source());
  // A cell of a later level missing: the replay stops there and names it.
  const std::size_t late = *std::find_if(computed.begin(), computed.end(), [](std::size_t c) { return c % 2 == 1; });
  std::vector<std::size_t> missing;
  const auto src = replay_refinement(
      33, 17, 3, [&](std::size_t c) { return c != late && computed.count(c) > 0; }, verdict, &missing);
  ASSERT_FALSE(missing.empty());
  EXPECT_NE(std::find(missing.begin(), missing.end(), late), missing.end());
  EXPECT_EQ(src[late], Refinement::kNone);
}

}  // namespace
