// Spatial refinement of a map (adaptive.coarse): compute a coarse subgrid
// first, then, level by level, only the cells between computed ones that
// differ in class or are undecided; the rest are filled from the nearest
// computed cell. Kernel-free: the caller computes a level's cells and says
// what each is (a class and whether it is undecided).
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace imr::engine {

// What a computed cell says: its class (equal strings: the same verdicts)
// and whether its interval holds a decision level (it may hide a boundary).
struct CellVerdict {
  std::string cls;
  bool undecided = false;
};

// A grid of n_speed x n_torque cells, cell index torque * n_speed + speed
// (make_cells' order). Level 0 is the subgrid of every 2^coarse-th index on
// each axis, the last index included; each further level halves the step.
// A cell of the finer lattice is computed when the corners of the coarser
// box (or edge) around it differ in class or one is undecided; otherwise it
// is filled from its nearest corner (of equally near ones the first in cell
// order, torque then speed), whose own source it takes.
class Refinement {
 public:
  Refinement(std::size_t n_speed, std::size_t n_torque, int coarse);

  // The cells to compute at the current level; empty when done.
  const std::vector<std::size_t>& level_cells() const { return todo_; }
  // Goes to the next level, given the verdict of every cell computed so far.
  void advance(const std::function<CellVerdict(std::size_t cell)>& verdict_of);
  bool done() const { return step_ == 0; }

  // Per cell: itself if computed, the computed cell it is filled from, or
  // kNone for a cell not reached yet.
  static constexpr std::size_t kNone = ~std::size_t(0);
  const std::vector<std::size_t>& source() const { return source_; }

 private:
  std::vector<std::size_t> lattice(std::size_t n, std::size_t step) const;
  std::size_t ns_, nt_, step_;  // step_: the current level's lattice step; 0 when done
  std::vector<std::size_t> source_, todo_;
};

// Replays the refinement over results already known (records, in any
// order): the source of every cell reached, stopping at the first level
// with a cell that `known` lacks. `missing` gets that level's unknown cells.
std::vector<std::size_t> replay_refinement(std::size_t n_speed, std::size_t n_torque, int coarse,
                                           const std::function<bool(std::size_t cell)>& known,
                                           const std::function<CellVerdict(std::size_t cell)>& verdict_of,
                                           std::vector<std::size_t>* missing = nullptr);

}  // namespace imr::engine
