#include "engine/tolerance.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/draws.h"
#include "engine/map.h"

namespace imr::engine {

namespace {

// A ratio, or the temperature's factor 1 + copper_alpha dT, stays at 0.05
// of nominal or more: the machine stays a machine.
constexpr double kSmallestFactor = 0.05;

}  // namespace

DeviationBounds deviation_bounds(const Study& st, Quantity q) {
  const QuantityInfo& info = quantity_info(q);
  const double inf = std::numeric_limits<double>::infinity();
  switch (info.kind) {
    case QuantityInfo::Kind::ratio: return {kSmallestFactor - 1, inf};
    case QuantityInfo::Kind::temperature:
      return {st.copper_alpha > 0 ? (kSmallestFactor - 1) / st.copper_alpha : -inf, inf};
    case QuantityInfo::Kind::additive: break;
  }
  const double nominal = nominal_value(st, q);
  return {info.lo - nominal, info.hi - nominal};
}

std::vector<ToleranceError> tolerance_errors(const Study& st) {
  std::vector<ToleranceError> out;
  for (int qi : st.tolerance.errors) {
    const Quantity q = Quantity(qi);
    ToleranceError e{q, half_width(st, q), 0, 0, quantity_info(q).kind != QuantityInfo::Kind::additive};
    const double reach = st.tolerance.reach * e.half_width;
    const DeviationBounds b = deviation_bounds(st, q);
    e.lower_end = std::max(-reach, b.lo);
    e.upper_end = std::min(reach, b.hi);
    out.push_back(e);
  }
  return out;
}

InstanceSpec tolerance_instance(const Study& st, const Cell& cell, std::size_t cell_index, const ObserverChoice& obs,
                                Quantity q, double e) {
  SampleDraw d;
  for (int k = 0; k < kQuantityCount; ++k) d.q[k] = nominal_value(st, Quantity(k));
  d.q[int(q)] += e;
  InstanceSpec spec = make_instance(st, cell, cell_index, d, 0, obs);
  // uncertainty.step_at steps the plant to the drawn one during a run; the
  // linearization is of the drive that has the error.
  if (spec.plant_step_at >= 0) {
    spec.plant_machine = spec.plant_after;
    spec.plant_step_at = -1;
  }
  return spec;
}

LinearOptions tolerance_options(const Study& st) {
  LinearOptions o;
  o.analysis = st.tolerance.closed_loop ? Analysis::closed_loop : Analysis::estimator;
  o.tol = st.linear.tolerance;
  return o;
}

std::string linearization_obstacle(const Study& st) {
  std::string why;
  const auto add = [&](bool bad, const char* what) {
    if (bad) why += (why.empty() ? "" : ", ") + std::string(what);
  };
  add(st.inverter.dead_voltage * (1 - st.inverter.compensation) != 0, "an uncompensated dead time");
  add(st.inverter.threshold != 0, "a device threshold");
  add(st.sensors.offset_a != 0 || st.sensors.offset_b != 0, "current-sensor offsets");
  add(st.sensors.gain_a != st.sensors.gain_b, "unequal sensor gains");
  add(st.sensors.noise != 0, "sensor noise");
  add(st.sensors.quantum != 0, "quantization");
  if (const std::size_t last = why.rfind(", "); last != std::string::npos) why.replace(last, 2, " and ");
  return why;
}

CellTolerance linear_tolerance(const Study& st, const Cell& cell, std::size_t cell_index, const ObserverChoice& obs,
                               const DriveConfig& cfg, const std::vector<ToleranceError>& errors) {
  const LinearOptions opt = tolerance_options(st);
  const OperatingPoint op{cell.omega, cell.torque};
  CellTolerance t;
  // Every error's e = 0 is the same nominal drive.
  t.nominal = linearize(tolerance_instance(st, cell, cell_index, obs, Quantity::Rs, 0.0), cfg, op, opt);
  for (const ToleranceError& err : errors) {
    std::array<StabilityLimit, 2> lim{};
    double slope = std::numeric_limits<double>::quiet_NaN();
    if (err.linearizable) {
      const auto spec_at = [&](double e) { return tolerance_instance(st, cell, cell_index, obs, err.q, e); };
      const double reach = st.tolerance.reach * err.half_width;
      const double h = 1e-5 * err.half_width;
      slope = max_real_slope(spec_at, 0.0, h, cfg, op, opt, t.nominal);
      for (int side = 0; side < 2; ++side) {
        LimitSearch s;
        s.end = side == 0 ? err.lower_end : err.upper_end;
        // The steps keep their length where an end is cut short.
        s.steps = std::max(1, int(std::ceil(st.tolerance.steps * std::fabs(s.end) / reach - 1e-9)));
        s.accuracy = st.tolerance.accuracy * err.half_width;
        s.slope_step = h;
        lim[std::size_t(side)] = stability_limit(spec_at, cfg, op, opt, t.nominal, s);
      }
    }
    t.slope.push_back(slope);
    t.limits.push_back(lim);
  }
  return t;
}

const std::vector<std::string>& tolerance_columns() {
  static const std::vector<std::string> cols = {
      "speed",       "torque",      "observer",     "omega",       "error",       "unit",
      "half_width",  "nominal_class", "nominal_max_real", "slope",  "lower",       "lower_limit",
      "lower_beyond", "lower_end",  "upper",        "upper_limit", "upper_beyond", "upper_end",
      "linearizations", "analysis"};
  return cols;
}

const char* deviation_unit(Quantity q) {
  const QuantityInfo& i = quantity_info(q);
  if (i.kind == QuantityInfo::Kind::ratio) return "relative";
  if (i.kind == QuantityInfo::Kind::temperature) return "K";
  const std::string key = i.key;
  return key.find("gain") != std::string::npos || key.find("compensation") != std::string::npos ? "" : "p.u.";
}

std::vector<std::string> tolerance_rows(const Study& st, const Cell& cell, const ObserverChoice& obs,
                                        const std::vector<ToleranceError>& errors, const CellTolerance& t) {
  const auto n = number_text;
  const auto maybe = [](bool have, double x) { return have && std::isfinite(x) ? number_text(x) : std::string(); };
  std::vector<std::string> rows;
  const bool eq = t.nominal.equilibrium && t.nominal.n_eig > 0;
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const ToleranceError& err = errors[k];
    std::string row = n(cell.speed_given) + "," + n(cell.torque) + "," + obs.label + "," + n(cell.omega) + "," +
                      quantity_key(err.q) + "," + deviation_unit(err.q) + "," + n(err.half_width) + "," +
                      linear_class_name(t.nominal.cls) + "," + maybe(eq, t.nominal.max_real) + "," +
                      maybe(err.linearizable, t.slope[k]);
    int solved = 0;
    for (int side = 0; side < 2; ++side) {
      const StabilityLimit& l = t.limits[k][std::size_t(side)];
      const double end = side == 0 ? err.lower_end : err.upper_end;
      solved += l.linearizations;
      // The fields appended one by one: GCC 12 warns (-Wrestrict, a false
      // positive) on "literal" + std::string&&.
      const bool none = l.kind == LimitKind::nominal;
      for (const std::string& f :
           {err.linearizable ? maybe(!none, l.stable) : std::string(),
            std::string(err.linearizable ? limit_kind_name(l.kind) : "not_linearizable"),
            err.linearizable ? maybe(!none && l.kind != LimitKind::reach, l.beyond) : std::string(), n(end)}) {
        row += ',';
        row += f;
      }
    }
    row += ',';
    row += std::to_string(solved);
    row += st.tolerance.closed_loop ? ",closed_loop\n" : ",estimator\n";
    rows.push_back(std::move(row));
  }
  return rows;
}

Headline min_stable_omega_s(const Study& st, const ObserverChoice& obs, const DriveConfig& cfg, Quantity q, double e,
                            double torque, std::vector<double> speeds) {
  const LinearOptions opt = tolerance_options(st);
  return scan_min_omega_s(torque, std::move(speeds), [&](double w, int& cells, const auto& on_stable) {
    ++cells;
    const Cell cell{w, w, torque};
    const LinearResult r = linearize(tolerance_instance(st, cell, 0, obs, q, e), cfg, {w, torque}, opt);
    if (r.cls == LinearClass::stable) on_stable(r);
    return r;
  });
}

std::vector<double> curve_deviations(const Study& st, const ToleranceError& err) {
  const int n = st.tolerance.curve_steps;
  std::vector<double> v;
  for (int k = n; k >= 1; --k) v.push_back(err.lower_end * k / n);
  v.push_back(0.0);
  for (int k = 1; k <= n; ++k) v.push_back(err.upper_end * k / n);
  return v;
}

const std::vector<std::string>& tolerance_curve_columns() {
  static const std::vector<std::string> cols = {"observer", "error",        "unit",          "deviation",
                                                "torque",   "found",        "min_abs_omega_s", "speed",
                                                "first_failure", "failure", "analysis"};
  return cols;
}

std::string tolerance_curve_row(const Study& st, const ObserverChoice& obs, const ToleranceError& err, double e,
                                const Headline& c) {
  const bool failed = c.failure != LinearClass::stable;
  const auto n = number_text;
  std::string row = obs.label;
  for (const std::string& f :
       {std::string(quantity_key(err.q)), std::string(deviation_unit(err.q)), n(e), n(st.linear.headline.torque),
        std::string(c.found ? "1" : "0"), c.found ? n(std::fabs(c.omega_s)) : std::string(),
        c.found ? n(c.speed) : std::string(), failed ? n(c.first_failure) : std::string(),
        failed ? std::string(linear_class_name(c.failure)) : std::string(),
        std::string(st.tolerance.closed_loop ? "closed_loop" : "estimator")}) {
    row += ',';
    row += f;
  }
  return row + "\n";
}

}  // namespace imr::engine
