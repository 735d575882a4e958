#include "engine/mc_tolerance.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "engine/draws.h"
#include "engine/map.h"
#include "engine/run.h"
#include "engine/sequential.h"

namespace imr::engine {

const char* mc_limit_name(McLimitKind k) {
  switch (k) {
    case McLimitKind::reach: return "reach";
    case McLimitKind::unstable: return "unstable";
    case McLimitKind::nominal: return "nominal";
    case McLimitKind::infeasible: return "infeasible";
  }
  return "?";
}

int mc_tolerance_samples(const Study& st) {
  return st.tolerance.others_sampled || st.sensors.noise > 0 ? st.samples : 1;
}

InstanceSpec mc_error_instance(const Study& st, const Cell& cell, std::size_t cell_index, const ObserverChoice& obs,
                               const std::vector<SampleDraw>& draws, std::size_t s, Quantity q, double e) {
  SampleDraw d;
  if (st.tolerance.others_sampled)
    d = draws[s];
  else
    for (int k = 0; k < kQuantityCount; ++k) d.q[k] = nominal_value(st, Quantity(k));
  d.q[int(q)] = nominal_value(st, q) + e;
  return make_instance(st, cell, cell_index, d, s, obs);
}

SampleDraw scaled_draw(const Study& st, const SampleDraw& d, double scale) {
  SampleDraw out = d;
  for (int k = 0; k < kQuantityCount; ++k) {
    const Quantity q = Quantity(k);
    const double nominal = nominal_value(st, q);
    const DeviationBounds b = deviation_bounds(st, q);
    out.q[k] = nominal + std::clamp(scale * (d.q[k] - nominal), b.lo, b.hi);
  }
  return out;
}

namespace {

// One direction of one axis (an error, or the box's scale): the steps from
// 0 to `end`, then a bracket [lo, hi] bisected until it is `accuracy` wide.
struct Side {
  double end = 0, accuracy = 0;
  int steps = 1;
  McLimit* out = nullptr;
  std::vector<McPoint> scan;  // deviation 0 excluded
  McPoint lo, hi;
  bool open = false;
};

struct Axis {
  std::function<InstanceSpec(std::size_t sample, double x)> spec;
  int samples = 1;
  McPoint zero;
  std::vector<Side> sides;
};

bool tolerated(const McPoint& p, double level) { return double(p.unstable) <= level * double(p.n); }

}  // namespace

std::optional<McCellTolerance> mc_tolerance(const Study& st, const Cell& cell, std::size_t cell_index,
                                            const ObserverChoice& obs, const std::vector<ToleranceError>& errors,
                                            const std::vector<SampleDraw>& draws, const std::atomic<bool>* stop) {
  McCellTolerance t;
  t.samples = mc_tolerance_samples(st);
  t.errors.resize(errors.size());
  const double level = st.tolerance.level;
  std::vector<Axis> axes;
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const ToleranceError& err = errors[k];
    Axis a;
    a.samples = t.samples;
    a.spec = [&st, &cell, cell_index, &obs, &draws, q = err.q](std::size_t s, double x) {
      return mc_error_instance(st, cell, cell_index, obs, draws, s, q, x);
    };
    const double reach = st.tolerance.reach * err.half_width;
    for (int side = 0; side < 2; ++side) {
      Side sd;
      sd.end = side == 0 ? err.lower_end : err.upper_end;
      // The steps keep their length where an end is cut short (as the linear limit's).
      sd.steps = std::max(1, int(std::ceil(st.tolerance.steps * std::fabs(sd.end) / reach - 1e-9)));
      sd.accuracy = st.tolerance.accuracy * err.half_width;
      sd.out = &t.errors[k][std::size_t(side)];
      a.sides.push_back(sd);
    }
    axes.push_back(std::move(a));
  }
  if (st.tolerance.box) {
    Axis box;
    box.samples = st.samples;
    box.spec = [&st, &cell, cell_index, &obs, &draws](std::size_t s, double x) {
      return make_instance(st, cell, cell_index, scaled_draw(st, draws[s], x), s, obs);
    };
    Side sd;
    sd.end = st.tolerance.reach;
    sd.steps = st.tolerance.steps;
    sd.accuracy = st.tolerance.accuracy;
    sd.out = &t.box;
    box.sides.push_back(sd);
    axes.push_back(std::move(box));
  }

  // A round: every point asked for, simulated in one plan; then the
  // outcomes are counted into the points, in a fixed order.
  struct Ask {
    McPoint* point;
    const Axis* axis;
  };
  InstanceResult sensored;
  const auto simulate = [&](const std::vector<Ask>& asks, bool with_sensored) {
    // Ask a's sample s is drive (a's first) + s.
    std::vector<std::size_t> first(asks.size() + 1, 0);
    for (std::size_t a = 0; a < asks.size(); ++a) first[a + 1] = first[a] + std::size_t(asks[a].axis->samples);
    const auto spec_of = [&](std::size_t k) {
      const std::size_t a = std::size_t(std::upper_bound(first.begin(), first.end(), k) - first.begin()) - 1;
      return asks[a].axis->spec(k - first[a], asks[a].point->x);
    };
    const std::optional<CellDrives> sim =
        simulate_drives(st, cell, cell_index, obs, first.back(), spec_of, with_sensored, stop);
    if (!sim) return false;
    t.simulations += (long long)(first.back()) + (with_sensored ? 1 : 0);
    if (with_sensored) sensored = sim->sensored;
    for (std::size_t a = 0; a < asks.size(); ++a)
      for (std::size_t k = first[a]; k < first[a + 1]; ++k) {
        ++asks[a].point->n;
        asks[a].point->unstable += is_unstable(sim->drives[k].m.outcome);
      }
    return true;
  };

  // The first round: deviation 0 and every step of every side.
  std::vector<Ask> asks;
  for (Axis& a : axes) {
    a.zero.x = 0;
    asks.push_back({&a.zero, &a});
    for (Side& sd : a.sides) {
      sd.scan.resize(std::size_t(sd.steps));
      for (int i = 0; i < sd.steps; ++i) sd.scan[std::size_t(i)].x = sd.end * (i + 1) / sd.steps;
    }
  }
  for (Axis& a : axes)
    for (Side& sd : a.sides)
      for (McPoint& p : sd.scan) asks.push_back({&p, &a});
  if (!simulate(asks, true)) return std::nullopt;
  const bool reached = feasible(st, cell, sensored);
  for (std::size_t k = 0; k < errors.size(); ++k) t.zero.push_back(axes[k].zero);
  if (st.tolerance.box) t.box_zero = axes.back().zero;
  for (Axis& a : axes)
    for (Side& sd : a.sides) {
      McLimit& l = *sd.out;
      l.end = sd.end;
      if (!reached) {
        l.kind = McLimitKind::infeasible;
        continue;
      }
      if (!tolerated(a.zero, level)) {
        l.kind = McLimitKind::nominal;
        l.beyond = a.zero;
        continue;
      }
      // The first step not tolerated, outward from nominal.
      McPoint last = a.zero;
      l.kind = McLimitKind::reach;
      for (const McPoint& p : sd.scan) {
        if (!tolerated(p, level)) {
          sd.lo = last, sd.hi = p, sd.open = true;
          l.kind = McLimitKind::unstable;
          break;
        }
        last = p;
      }
      l.limit = last;
    }
  // Bisection of every open bracket, one midpoint each per round.
  for (;;) {
    std::vector<McPoint> mids;
    std::vector<std::pair<Side*, const Axis*>> owners;
    for (Axis& a : axes)
      for (Side& sd : a.sides)
        if (sd.open) {
          if (std::fabs(sd.hi.x - sd.lo.x) <= sd.accuracy) {
            sd.open = false;
            sd.out->limit = sd.lo;
            sd.out->beyond = sd.hi;
            continue;
          }
          McPoint m;
          m.x = 0.5 * (sd.lo.x + sd.hi.x);
          mids.push_back(m);
          owners.push_back({&sd, &a});
        }
    if (mids.empty()) break;
    asks.clear();
    for (std::size_t k = 0; k < mids.size(); ++k) asks.push_back({&mids[k], owners[k].second});
    if (!simulate(asks, false)) return std::nullopt;
    for (std::size_t k = 0; k < mids.size(); ++k) (tolerated(mids[k], level) ? owners[k].first->lo : owners[k].first->hi) = mids[k];
  }
  return t;
}

const std::vector<std::string>& tolerance_mc_columns() {
  static const std::vector<std::string> cols = {
      "speed",         "torque",          "observer",        "omega",        "error",           "unit",
      "half_width",    "others",          "level",           "samples",      "nominal_p",       "lower",
      "lower_limit",   "lower_p",         "lower_p_exact_lo", "lower_p_exact_hi", "lower_beyond", "lower_beyond_p",
      "lower_end",     "upper",           "upper_limit",     "upper_p",      "upper_p_exact_lo", "upper_p_exact_hi",
      "upper_beyond",  "upper_beyond_p",  "upper_end",       "simulations"};
  return cols;
}

namespace {

// One side's fields: the deviation tolerated, what ends it, p_unstable there
// with its exact interval, the nearest deviation not tolerated and its
// p_unstable, the end searched. Empty where the side was not searched.
void append_side(std::string& row, const McLimit* l) {
  const auto p = [](const McPoint& x) { return number_text(double(x.unstable) / double(x.n)); };
  std::vector<std::string> f(8);
  if (l) {
    const bool at_all = l->kind != McLimitKind::nominal && l->kind != McLimitKind::infeasible;
    if (at_all) {
      double lo = 0, hi = 1;
      clopper_pearson95(l->limit.unstable, l->limit.n, lo, hi);
      f[0] = number_text(l->limit.x), f[2] = p(l->limit), f[3] = number_text(lo), f[4] = number_text(hi);
    }
    f[1] = mc_limit_name(l->kind);
    if (l->beyond.n > 0) f[5] = number_text(l->beyond.x), f[6] = p(l->beyond);
    f[7] = number_text(l->end);
  }
  for (const std::string& x : f) {
    row += ',';
    row += x;
  }
}

}  // namespace

std::vector<std::string> tolerance_mc_rows(const Study& st, const Cell& cell, const ObserverChoice& obs,
                                           const std::vector<ToleranceError>& errors, const McCellTolerance& t) {
  const auto n = number_text;
  const std::string head = n(cell.speed_given) + "," + n(cell.torque) + "," + obs.label + "," + n(cell.omega);
  const std::string level = n(st.tolerance.level);
  const auto p = [](const McPoint& x) { return number_text(double(x.unstable) / double(x.n)); };
  std::vector<std::string> rows;
  const auto finish = [&](std::string row) {
    row += ',';
    row += std::to_string(t.simulations);
    rows.push_back(row + "\n");
  };
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const ToleranceError& err = errors[k];
    std::string row = head;
    for (const std::string& f : {std::string(quantity_key(err.q)), std::string(deviation_unit(err.q)), n(err.half_width),
                                 std::string(st.tolerance.others_sampled ? "sampled" : "nominal"), level,
                                 std::to_string(t.samples), p(t.zero[k])}) {
      row += ',';
      row += f;
    }
    append_side(row, &t.errors[k][0]);
    append_side(row, &t.errors[k][1]);
    finish(std::move(row));
  }
  if (!st.tolerance.box) return rows;
  // The whole box, scaled from 0 (every quantity nominal) upward.
  std::string row = head;
  for (const std::string& f : {std::string("box"), std::string("scale"), std::string("1"), std::string("sampled"), level,
                               std::to_string(st.samples), p(t.box_zero)}) {
    row += ',';
    row += f;
  }
  append_side(row, nullptr);
  append_side(row, &t.box);
  finish(std::move(row));
  return rows;
}

}  // namespace imr::engine
