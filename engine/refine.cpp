#include "engine/refine.h"

#include <algorithm>
#include <cstdlib>

namespace imr::engine {

Refinement::Refinement(std::size_t n_speed, std::size_t n_torque, int coarse)
    : ns_(n_speed), nt_(n_torque), step_(std::size_t(1) << std::max(0, coarse)),
      source_(n_speed * n_torque, kNone) {
  for (std::size_t t : lattice(nt_, step_))
    for (std::size_t s : lattice(ns_, step_)) todo_.push_back(t * ns_ + s);
  std::sort(todo_.begin(), todo_.end());
  for (std::size_t c : todo_) source_[c] = c;
}

std::vector<std::size_t> Refinement::lattice(std::size_t n, std::size_t step) const {
  std::vector<std::size_t> v;
  for (std::size_t i = 0; i < n; i += step) v.push_back(i);
  if (n > 0 && v.back() != n - 1) v.push_back(n - 1);
  return v;
}

void Refinement::advance(const std::function<CellVerdict(std::size_t cell)>& verdict_of) {
  todo_.clear();
  if (step_ <= 1) {
    step_ = 0;
    return;
  }
  const std::vector<std::size_t> cs = lattice(ns_, step_), ct = lattice(nt_, step_);
  const std::size_t half = step_ / 2;
  const std::vector<std::size_t> fs = lattice(ns_, half), ft = lattice(nt_, half);
  // The coarse lattice's neighbours of i: the largest point <= i, the smallest >= i.
  const auto around = [](const std::vector<std::size_t>& l, std::size_t i) {
    const auto hi = std::lower_bound(l.begin(), l.end(), i);
    const std::size_t up = *hi;
    const std::size_t down = *hi == i ? i : *(hi - 1);
    return std::pair{down, up};
  };
  std::vector<std::size_t> fill(source_.size(), kNone);
  for (std::size_t t : ft)
    for (std::size_t s : fs) {
      const std::size_t c = t * ns_ + s;
      if (source_[c] != kNone) continue;
      const auto [s0, s1] = around(cs, s);
      const auto [t0, t1] = around(ct, t);
      std::vector<std::size_t> corners;
      for (std::size_t tc : {t0, t1})
        for (std::size_t sc : {s0, s1})
          if (std::find(corners.begin(), corners.end(), tc * ns_ + sc) == corners.end()) corners.push_back(tc * ns_ + sc);
      bool refine = false;
      const CellVerdict first = verdict_of(source_[corners.front()]);
      for (std::size_t k : corners) {
        const CellVerdict v = verdict_of(source_[k]);
        if (v.undecided || v.cls != first.cls) refine = true;
      }
      if (refine) {
        todo_.push_back(c);
        continue;
      }
      // The nearest corner; of equally near ones the first in cell order.
      std::size_t best = corners.front(), best_d = ~std::size_t(0);
      for (std::size_t k : corners) {
        const std::size_t ks = k % ns_, kt = k / ns_;
        const std::size_t d = (ks > s ? ks - s : s - ks) + (kt > t ? kt - t : t - kt);
        if (d < best_d) best_d = d, best = k;
      }
      fill[c] = source_[best];
    }
  // Decided from the coarse level alone, then applied: the order of the loop
  // above does not matter.
  for (std::size_t c = 0; c < source_.size(); ++c)
    if (fill[c] != kNone) source_[c] = fill[c];
  std::sort(todo_.begin(), todo_.end());
  for (std::size_t c : todo_) source_[c] = c;
  step_ = half;
}

std::vector<std::size_t> replay_refinement(std::size_t n_speed, std::size_t n_torque, int coarse,
                                           const std::function<bool(std::size_t cell)>& known,
                                           const std::function<CellVerdict(std::size_t cell)>& verdict_of,
                                           std::vector<std::size_t>* missing) {
  Refinement r(n_speed, n_torque, coarse);
  if (missing) missing->clear();
  while (!r.done()) {
    std::vector<std::size_t> lacking;
    for (std::size_t c : r.level_cells())
      if (!known(c)) lacking.push_back(c);
    if (!lacking.empty()) {
      std::vector<std::size_t> src = r.source();
      for (std::size_t c : lacking) src[c] = Refinement::kNone;
      if (missing) *missing = std::move(lacking);
      return src;
    }
    r.advance(verdict_of);
  }
  return r.source();
}

}  // namespace imr::engine
