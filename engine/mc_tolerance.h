// How far each error of [tolerance] may go by simulation: per (cell,
// observer), the farthest deviation each way at which at most
// tolerance.level of the cell's drives are unstable as imrobust run judges
// them (diverged or oscillating), the error at that deviation in every
// drive and the other errors nominal or drawn (tolerance.others); and the
// largest scale of the whole [uncertainty] box so. The deviations searched
// are the linear limit's steps, all at once, then bisection of the first
// step found failing, outward from nominal, to tolerance.accuracy: a
// deterministic function of the instances' outcomes.
#pragma once

#include <array>
#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "engine/samples.h"
#include "engine/tolerance.h"

namespace imr::engine {

// Outcomes of the drives at one deviation (or box scale).
struct McPoint {
  double x = 0;
  int unstable = 0, n = 0;  // n = 0: not simulated
};

enum class McLimitKind {
  reach,       // at most `level` unstable to the end searched
  unstable,    // more than `level` unstable beyond `limit`
  nominal,     // more than `level` unstable at deviation 0 already
  infeasible,  // the sensored reference does not reach the cell
};
const char* mc_limit_name(McLimitKind k);

struct McLimit {
  McLimitKind kind = McLimitKind::reach;
  double end = 0;
  McPoint limit, beyond;  // the farthest tolerated, the nearest not (beyond.n = 0: none)
};

struct McCellTolerance {
  int samples = 0;                             // drives per deviation of an error
  std::vector<McPoint> zero;                   // per error, its deviation 0 (others sampled: each its own population)
  std::vector<std::array<McLimit, 2>> errors;  // [lower, upper] per error
  McPoint box_zero;                            // scale 0: every quantity nominal
  McLimit box;                                 // the scale of the whole box (upper side)
  long long simulations = 0;                   // instances simulated, the sensored run included
};

// The drives per deviation: the study's samples where they differ (the
// others drawn, or sensor noise), else one.
int mc_tolerance_samples(const Study& st);

// Sample s of the error axis: the other errors nominal or as drawn, q at
// its nominal + e.
InstanceSpec mc_error_instance(const Study& st, const Cell& cell, std::size_t cell_index, const ObserverChoice& obs,
                               const std::vector<SampleDraw>& draws, std::size_t s, Quantity q, double e);
// Sample s with every quantity's deviation from nominal times `scale`
// (ratios kept at 0.05 of nominal or more, inverter and sensor values in
// their ranges).
SampleDraw scaled_draw(const Study& st, const SampleDraw& d, double scale);

// nullopt when `stop` came first. `draws` are draw_samples(st).
std::optional<McCellTolerance> mc_tolerance(const Study& st, const Cell& cell, std::size_t cell_index,
                                            const ObserverChoice& obs, const std::vector<ToleranceError>& errors,
                                            const std::vector<SampleDraw>& draws, const std::atomic<bool>* stop);

// tolerance_mc.csv: its columns, and the rows of one (cell, observer), one
// per error and (tolerance.box) the box's last, each with its newline.
const std::vector<std::string>& tolerance_mc_columns();
std::vector<std::string> tolerance_mc_rows(const Study& st, const Cell& cell, const ObserverChoice& obs,
                                           const std::vector<ToleranceError>& errors, const McCellTolerance& t);

}  // namespace imr::engine
