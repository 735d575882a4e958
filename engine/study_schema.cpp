// The study's key tables (engine/study_schema.h) and the key reference made
// from them. A key's one-line doc is its row of studies/README.md.
#include "engine/study_schema.h"

#include "kernels/observers.h"

#include <sstream>
#include <stdexcept>

#include "engine/sequential.h"
#include "kernels/linear_names.h"

namespace imr::engine {

using nlohmann::json;

std::string format_number(double x) {
  std::ostringstream s;
  s.precision(12);
  s << x;
  return s.str();
}

std::vector<std::string> choice_names(const ObserverKey& key) {
  std::vector<std::string> out;
  std::string_view all = key.choices ? key.choices : "";
  for (std::size_t bar; (bar = all.find('|')) != std::string_view::npos; all.remove_prefix(bar + 1))
    out.emplace_back(all.substr(0, bar));
  if (!all.empty()) out.emplace_back(all);
  return out;
}

std::string Range::describe() const {
  if (lo > -kInf && hi < kInf)
    return std::string("must be in ") + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
           (hi_open ? ")" : "]");
  if (lo > -kInf) return std::string("must be ") + (lo_open ? "> " : ">= ") + format_number(lo);
  if (hi < kInf) return std::string("must be ") + (hi_open ? "< " : "<= ") + format_number(hi);
  return "must be finite";
}

std::string Range::text() const {
  const std::string d = describe();
  if (d == "must be finite") return "any";
  return d.substr(d.rfind("must be in ", 0) == 0 ? 11 : 8);
}

namespace schema {

namespace {

using S = Study;

const char* const kSweepParamsDoc =
    "`\"speed\"`, `\"torque\"`, `\"k_c\"`, `\"c_alpha\"`, `\"c_psi\"`, `\"gamma\"`, `\"gamma1\"`, `\"filter_bw\"`, or "
    "the model/plant ratios `\"Rs_ratio\"`, `\"Rr_ratio\"`, `\"Lm_ratio\"`, `\"Lsigma_ratio\"`; a list "
    "(`[\"c_psi\", \"k_c\"]`) moves several together";

// A choice whose member is not the index of its name: get and set by hand.
template <class T>
Key<T> choice_by(std::string name, std::vector<std::string> choices, std::function<int(const T&)> get,
                 std::function<void(T&, int)> set, std::string doc) {
  Key<T> k = listed<T>(std::move(name), Type::choice, nullptr, "", std::move(doc));
  k.choices = std::move(choices);
  k.get = [get](const T& t) { return json(get(t)); };
  k.set = [set](T& t, const json& v) { set(t, v.get<int>()); };
  return k;
}

// A key read by hand whose default is a member of T (shown, not set, here).
template <class T, auto... M>
Key<T> shown(Key<T> k) {
  k.get = [](const T& t) { return json(at<const T, M...>(t)); };
  k.set = nullptr;
  return k;
}

template <class T>
Key<T> with_range(Key<T> k, std::string range_text) {
  k.range_text = std::move(range_text);
  return k;
}
template <class T>
Key<T> with_default(Key<T> k, std::string default_text) {
  k.default_text = std::move(default_text);
  return k;
}

// The nominal keys of [inverter] and [sensors] accept the range of their
// uncertain quantity (QuantityInfo), which every draw respects too.
Range quantity_range(const char* key) {
  for (int q = 0; q < kQuantityCount; ++q) {
    const QuantityInfo& i = quantity_info(Quantity(q));
    if (std::string(i.key) == key) return between(i.lo, i.hi);
  }
  throw std::logic_error(std::string("no uncertain quantity ") + key);
}

void add_machine_section(std::vector<SectionSchema<S>>& all) {
  // The machine is read by hand: its values may be SI, converted once.
  const auto param = [](const char* name, auto get, double lo, double hi, std::string doc) {
    const bool r = name[0] == 'R';
    Key<S> k = listed<S>(name, Type::number, nullptr, r ? "p.u. (ohm if SI)" : "p.u. (H if SI)", std::move(doc));
    k.get = get;
    k.range = {lo, hi, false, false};
    k.range_text = k.range.text() + " in p.u. (after an SI conversion)";
    return k;
  };
  SectionSchema<S> m{"machine", "", "",
                     "The manifest records the p.u. values under `machine.per_unit`.", {}};
  m.keys.push_back(listed<S>("units", Type::choice, "pu", "",
                             "`\"pu\"`, or `\"si\"` (ohm and henry, converted once with `[machine.base]`)"));
  m.keys.back().choices = {"pu", "si"};
  m.keys.push_back(param("Rs", [](const S& s) { return json(s.machine.Rs); }, 1e-5, 10, "stator resistance"));
  m.keys.push_back(param("Rr", [](const S& s) { return json(s.machine.Rr); }, 1e-5, 10, "rotor resistance"));
  m.keys.push_back(param("Lm", [](const S& s) { return json(s.machine.Lm); }, 1e-3, 1000,
                         "magnetizing inductance; `Lm^2 < Ls*Lr` is required"));
  m.keys.push_back(param("Ls", [](const S& s) { return json(s.machine.Ls); }, 1e-3, 1000, "stator inductance"));
  m.keys.push_back(param("Lr", [](const S& s) { return json(s.machine.Lr); }, 1e-3, 1000, "rotor inductance"));
  Key<S> j = listed<S>("J", Type::number, nullptr, "p.u. (kg m^2 if SI)",
                       "inertia: p.u. (`J = omega_b * T_M`, `T_M = 0.2 s`: the paper gives none), or kg m^2 when "
                       "`units = \"si\"`, converted as `J_pu = omega_b * J * (omega_b/p)^2 / P_b` (needs the base "
                       "power); an SI study without `J` keeps the p.u. default");
  j.get = [](const S& s) { return json(s.machine.J); };
  j.range = positive();
  m.keys.push_back(j);
  m.keys.push_back(with_default(listed<S>("pole_pairs", Type::integer, 2, "",
                                          "Table I: 1430 rpm at 50 Hz; converts an SI inertia, and speeds in rpm"),
                                "2; with a nameplate, the largest `p` with `60 f/p` above its speed"));
  m.keys.back().lo = 1, m.keys.back().hi = 64;
  // The nameplate: the base in Table I's convention (kernels/per_unit.h).
  const auto plate = [&](const char* name, const char* unit, Range range, std::string doc) {
    m.keys.push_back(with_default(listed<S>(std::string("nameplate.") + name, Type::number, nullptr, unit,
                                            std::move(doc)),
                                  "—"));
    m.keys.back().range = range;
  };
  plate("voltage", "V", {1, 1e6, false, false},
        "rated voltage, line to line, rms: the base voltage `U_b`");
  plate("current", "A", {1e-3, 1e6, false, false},
        "rated current, rms: the base current is `I_b = sqrt(3) I_n` (`|i| = 1` p.u. at it)");
  plate("frequency", "Hz", {1e-3, 1e6, false, false}, "rated frequency: the base frequency");
  plate("power", "W", {1e-3, 1e9, false, false},
        "rated shaft power: with the speed, the rated torque (the base power is `U_b I_b`)");
  plate("speed", "rpm", {1e-3, 1e7, false, false}, "rated rotor speed, below `60 f / p`");
  m.keys.push_back(listed<S>("base.frequency", Type::number, 50.0, "Hz",
                             "`omega_b`, for SI inductances and the p.u. time"));
  m.keys.back().range = {0, 1e6, true, false};
  m.keys.push_back(with_default(listed<S>("base.impedance", Type::number, nullptr, "ohm",
                                          "SI only: the base impedance `Z_b`"),
                                "`voltage/current`"));
  m.keys.back().range = nonnegative();
  m.keys.push_back(with_default(listed<S>("base.voltage", Type::number, nullptr, "V",
                                          "the base voltage `U_b`, for `base.impedance` and `base.power` when they "
                                          "are absent; in Table I's convention the rated line-to-line rms voltage "
                                          "(400 V), `|u| = 1` p.u. at it"),
                                "—"));
  m.keys.back().range = nonnegative();
  m.keys.push_back(with_default(listed<S>("base.current", Type::number, nullptr, "A",
                                          "the base current `I_b`, as `base.voltage`; in Table I's convention "
                                          "`sqrt(3)` times the rated rms current (19 A for 11 A): the SI values are "
                                          "per phase of the equivalent star and divide by `Z_b = U_b/I_b`"),
                                "—"));
  m.keys.back().range = nonnegative();
  m.keys.push_back(with_default(listed<S>("base.power", Type::number, nullptr, "W",
                                          "SI only: the base power `P_b` (Table I: 400 V x 19 A = 7.6 kW), for an "
                                          "SI inertia"),
                                "`voltage*current`"));
  m.keys.back().range = nonnegative();
  all.push_back(std::move(m));
}

void add_control_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> c{"control", "", "", "", {}};
  c.keys.push_back(choice_by<S>(
      "mode", {"dynamometer", "speed"}, [](const S& s) { return s.mode == ControlMode::speed ? 1 : 0; },
      [](S& s, int i) { s.mode = i ? ControlMode::speed : ControlMode::dynamometer; },
      "`\"dynamometer\"`: speed imposed by a load machine, sensorless torque control (map coordinates are "
      "exact); `\"speed\"`: speed control, the profile's load torque acts"));
  c.keys.push_back(with_default(
      listed<S>("gains", Type::choice, "table2", "",
                "`\"table2\"`: Table II's PI gains and limits; `\"designed\"`: kernels/control_design.h's rule "
                "for this machine and `run.Ts` (studies/README.md, \"Your own machine\"); each key below overrides"),
      "`\"designed\"` with a nameplate, else `\"table2\"`"));
  c.keys.back().choices = {"table2", "designed"};
  c.keys.push_back(number<S, &S::control, &ControllerParams<double>::speed, &PiGains<double>::kp>(
      "speed_kp", nonnegative(), "", "speed PI's proportional gain (Table II)"));
  c.keys.push_back(number<S, &S::control, &ControllerParams<double>::speed, &PiGains<double>::ki>(
      "speed_ki", nonnegative(), "per sample", "speed PI's integral gain (Table II)"));
  c.keys.push_back(with_default(listed<S>("torque_limit", Type::number, kPaperTorqueLimit, "p.u.",
                                          "torque limit, the speed PI's limit on the x12 reference"),
                                "0.9; with a nameplate 1.2 x its rated torque (the paper's 0.9 at about 0.74)"));
  c.keys.back().range = positive();
  using C = ControllerParams<double>;
  using P = PiGains<double>;
  c.keys.push_back(number<S, &S::control, &C::x12, &P::kp>("x12_kp", nonnegative(), "", "x12 PI"));
  c.keys.push_back(number<S, &S::control, &C::x12, &P::ki>("x12_ki", nonnegative(), "per sample", "x12 PI"));
  c.keys.push_back(number<S, &S::control, &C::x12, &P::limit>("x12_limit", positive(), "p.u.", "x12 PI"));
  c.keys.push_back(number<S, &S::control, &C::flux, &P::kp>("flux_kp", nonnegative(), "", "x21 (flux) PI"));
  c.keys.push_back(number<S, &S::control, &C::flux, &P::ki>("flux_ki", nonnegative(), "per sample", "x21 (flux) PI"));
  c.keys.push_back(number<S, &S::control, &C::flux, &P::limit>("flux_limit", positive(), "p.u.", "x21 (flux) PI"));
  c.keys.push_back(number<S, &S::control, &C::x22, &P::kp>("x22_kp", nonnegative(), "", "x22 PI"));
  c.keys.push_back(number<S, &S::control, &C::x22, &P::ki>("x22_ki", nonnegative(), "per sample", "x22 PI"));
  c.keys.push_back(number<S, &S::control, &C::x22, &P::limit>("x22_limit", positive(), "p.u.", "x22 PI"));
  c.keys.push_back(with_default(number<S, &S::control, &C::x21_ref>("flux_ref", Range{0, 4, true, false}, "p.u.",
                                                                    "x21* = psi_r^2 reference"),
                                "1; with a nameplate the flux at which its rated point needs 1 p.u. of voltage"));
  c.keys.push_back(number<S, &S::control, &C::u_max>("u_max", positive(), "p.u.", "stator voltage circle"));
  c.keys.push_back(integer<S, &S::control, &C::delay>(
      "delay", 0, 1, "samples", "0: u[k] applied in period k; 1: one period of computation delay"));
  c.keys.push_back(listed<S>("current_feedback", Type::choice, "measured", "",
                             "current fed to the controller: `\"measured\"` or `\"estimated\"`"));
  c.keys.back().choices = {"measured", "estimated"};
  all.push_back(std::move(c));
}

void add_inverter_and_sensors_sections(std::vector<SectionSchema<S>>& all) {
  using I = InverterParams<double>;
  SectionSchema<S> v{"inverter", " (nominal values)", "", "", {}};
  v.keys.push_back(number<S, &S::inverter, &I::dead_voltage>(
      "dead_voltage", quantity_range("inverter.dead_voltage"), "p.u.",
      "dead-time voltage error per phase before compensation (`t_d * f_sw * U_dc / U_b`)"));
  v.keys.push_back(number<S, &S::inverter, &I::compensation>(
      "compensation", quantity_range("inverter.compensation"), "", "fraction of it compensated"));
  v.keys.push_back(number<S, &S::inverter, &I::threshold>("threshold", quantity_range("inverter.threshold"),
                                                            "p.u.", "device threshold voltage"));
  v.keys.push_back(
      number<S, &S::inverter, &I::r_on>("r_on", quantity_range("inverter.r_on"), "p.u.", "device on-resistance"));
  v.keys.push_back(number<S, &S::inverter, &I::i_linear>(
      "i_linear", positive(), "p.u.", "phase current below which the error is linear in the current"));
  v.keys.push_back(number<S, &S::inverter, &I::dc_gain_error>(
      "dc_gain_error", quantity_range("inverter.dc_gain_error"), "", "measured/true DC-link voltage - 1"));
  all.push_back(std::move(v));
  using N = SensorParams<double>;
  SectionSchema<S> n{"sensors", " (nominal values)", "", "", {}};
  n.keys.push_back(number<S, &S::sensors, &N::offset_a>("offset_a", quantity_range("sensors.offset_a"), "p.u.",
                                                          "current-sensor offset of phase a"));
  n.keys.push_back(number<S, &S::sensors, &N::offset_b>("offset_b", quantity_range("sensors.offset_b"), "p.u.",
                                                          "current-sensor offset of phase b"));
  n.keys.push_back(number<S, &S::sensors, &N::gain_a>("gain_a", quantity_range("sensors.gain_a"), "",
                                                        "relative gain error of phase a"));
  n.keys.push_back(number<S, &S::sensors, &N::gain_b>("gain_b", quantity_range("sensors.gain_b"), "",
                                                        "relative gain error of phase b"));
  n.keys.push_back(number<S, &S::sensors, &N::noise>(
      "noise", between(0, 1), "p.u.", "standard deviation per sample and phase (turns on the noise stream)"));
  n.keys.push_back(number<S, &S::sensors, &N::quantum>("quantum", between(0, 1), "p.u.", "ADC step (0: none)"));
  all.push_back(std::move(n));
}

void add_uncertainty_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> u{"uncertainty", "", "", "", {}};
  u.keys.push_back(choice_by<S>(
      "side", {"model", "plant"}, [](const S& s) { return s.perturb_model ? 0 : 1; },
      [](S& s, int i) { s.perturb_model = i == 0; },
      "which side the machine-parameter errors perturb: `\"model\"` (the drive's observer and controller; the "
      "plant stays nominal, so map coordinates and the omega_s = 0 line do not move) or `\"plant\"`"));
  u.keys.push_back(number<S, &S::copper_alpha>(
      "copper_alpha", nonnegative(), "1/K", "a temperature error dT multiplies Rs and Rr by `1 + copper_alpha*dT`"));
  u.keys.push_back(listed<S>("step_at", Type::number, "none", "s",
                             "with `side = \"plant\"`: the machine runs with its nominal parameters until this "
                             "time and with the drawn ones from then on (Table III steps Rs and Rr in operation); "
                             "the metrics window must start after it"));
  u.keys.back().range = positive();
  for (int q = 0; q < kQuantityCount; ++q) {
    const QuantityInfo& i = quantity_info(Quantity(q));
    std::string doc, unit;
    switch (i.kind) {
      case QuantityInfo::Kind::ratio:
        unit = "ratio";
        doc = std::string("the machine's ") + i.key + " as a ratio (perturbed/nominal)";
        if (Quantity(q) == Quantity::Lsigma_s || Quantity(q) == Quantity::Lsigma_r)
          doc += std::string(": the leakage ") + (Quantity(q) == Quantity::Lsigma_s ? "`Ls - Lm`" : "`Lr - Lm`") +
                 ", so `Ls*Lr > Lm^2` holds for any positive ratios (the validation checks the extreme draws in "
                 "floating point)";
        break;
      case QuantityInfo::Kind::temperature:
        unit = "K";
        doc = "copper temperature error (additive, nominal 0): scales Rs and Rr by `1 + copper_alpha*dT`";
        break;
      case QuantityInfo::Kind::additive: {
        const std::string key = i.key, section = key.substr(0, key.find('.'));
        unit = i.inverter && (Quantity(q) == Quantity::compensation || Quantity(q) == Quantity::dc_gain_error)
                   ? ""
                   : i.sensor && (Quantity(q) == Quantity::gain_a || Quantity(q) == Quantity::gain_b) ? "" : "p.u.";
        doc = "the actual value around the nominal `[" + section + "] " + key.substr(section.size() + 1) +
              "`; every draw must stay in its range (" + between(i.lo, i.hi).text() + ")";
        break;
      }
    }
    Key<S> k = listed<S>(i.key, Type::other, "none", unit, doc);
    k.range_text = "a distribution (below)";
    u.keys.push_back(std::move(k));
  }
  all.push_back(std::move(u));
}

void add_grid_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> g{"grid", "", "", "", {}};
  g.keys.push_back(with_range(
      listed<S>("speed", Type::other, json::array({-0.3, -0.2, -0.1, -0.05, 0, 0.05, 0.1, 0.2, 0.3}), "p.u.",
                "the speed values: a list (any spacing) or `{ from, to, steps }` (`steps` points, ends included)"),
      "finite, within +-10"));
  g.keys.push_back(with_range(listed<S>("torque", Type::other, json::array({-0.85, -0.5, 0, 0.5, 0.85}), "p.u.",
                                        "the torque values, in the same forms"),
                              "finite, within +-10"));
  g.keys.push_back(choice<S, &S::speed_axis>(
      "speed_axis", {"rotor", "stator_frequency"},
      "`\"rotor\"`: the speed values are rotor speed; `\"stator_frequency\"`: they are omega_s and each cell runs "
      "at `omega = omega_s - Rr*T/flux_ref`"));
  g.keys.push_back(listed<S>("speed_unit", Type::choice, "pu", "",
                             "the unit of the speed values and the maps' speed axis: `\"pu\"`, `\"rpm\"` (`60 f_b/p` "
                             "per p.u.) or `\"Hz\"` (electrical, `f_b` per p.u.; with `speed_axis = "
                             "\"stator_frequency\"` the stator frequency in Hz); the CSVs stay in p.u."));
  g.keys.back().choices = {"pu", "rpm", "Hz"};
  g.keys.push_back(listed<S>("torque_unit", Type::choice, "pu", "",
                             "`\"pu\"` or `\"Nm\"` (`P_b p/omega_b` per p.u.: needs the base power, from "
                             "`[machine.nameplate]` or `[machine.base]`)"));
  g.keys.back().choices = {"pu", "Nm"};
  all.push_back(std::move(g));
}

Key<S> adaptive_round() {
  Key<S> k = integer<S, &S::adaptive, &AdaptiveSpec::round>(
      "round", 1, 1000000, "samples",
      "samples per round (at most `mc.samples`); a study key, not the lane width, so the outputs do not depend "
      "on the lanes");
  k.prepare = [](S& s) { s.adaptive.round = std::min(s.samples, fewest_deciding(s.adaptive.levels)); };
  k.default_text = "the fewest samples that can decide every level (6 for `[0.5]`), at most `mc.samples`";
  return k;
}

void add_init_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> i{"init", "", "",
                     "The boundary a simulation finds moves with the initial error and the horizon; both are in "
                     "the manifest (`initial_error`, `horizon`).",
                     {}};
  Key<S> start = choice<S, &S::start>("start", {"operating_point", "standstill"},
                                      "start at the cell's steady state, or from a magnetised standstill");
  start.prepare = [](S& s) {
    s.start = s.mode == ControlMode::speed ? StartKind::standstill : StartKind::operating_point;
  };
  start.default_text = "`\"operating_point\"` (dynamometer), `\"standstill\"` (speed mode)";
  i.keys.push_back(start);
  i.keys.push_back(number<S, &S::init_speed_error>("speed_error", between(-1, 1), "p.u.",
                                                   "omega_hat - omega at the start (operating-point start)"));
  i.keys.push_back(number<S, &S::init_flux_error>("flux_error", Range{-0.9, 1, false, false}, "",
                                                  "relative flux-estimate error at the start (operating-point start)"));
  all.push_back(std::move(i));
}

void add_profile_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> p{"profile", "", "", "", {}};
  p.keys.push_back(with_default(
      with_range(listed<S>("speed", Type::other, nullptr, "s, factor",
                           "`[[time_s, factor], ...]`: the speed reference (speed mode) or imposed speed "
                           "(dynamometer) is factor x the cell's speed; piecewise linear, two points at one time "
                           "make a step"),
                 "at most 6 points, times >= 0 and non-decreasing"),
      "`[[0, 1]]`, or `[[0, 0], [ramp, 1]]` from standstill"));
  p.keys.push_back(with_default(
      with_range(listed<S>("torque", Type::other, nullptr, "s, factor",
                           "the same for the load torque (speed mode) or torque reference (dynamometer)"),
                 "as `speed`"),
      "`[[0, 1]]`, or `[[0, 0], [load_step, 0], [load_step, 1]]` from standstill"));
  p.keys.push_back(listed<S>("ramp", Type::number, 1.0, "s", "the default standstill speed ramp's end"));
  p.keys.back().range = nonnegative();
  p.keys.push_back(listed<S>("load_step", Type::number, 2.0, "s", "the default standstill load step's time"));
  p.keys.back().range = nonnegative();
  all.push_back(std::move(p));
}

void add_run_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> r{"run", "", "", "", {}};
  r.keys.push_back(number<S, &S::duration_s>(
      "duration", positive(), "s",
      "simulated time per instance (at least 8 samples); the metrics window must start after the last profile "
      "point"));
  r.keys.push_back(number<S, &S::Ts_s>("Ts", Range{1e-7, 1e-2, false, false}, "s", "control and observer sample time"));
  r.keys.push_back(number<S, &S::window>("window", Range{0, 1, true, false}, "",
                                         "final fraction of the horizon the metrics see (at least 2 samples)"));
  r.keys.push_back(choice<S, &S::base_config, &DriveConfig::plant>(
      "plant_method", {"rk4", "exact_hold", "by_mode"},
      "the plant's step over a sample: `\"rk4\"` sub-steps, `\"exact_hold\"` (the electrical part exact with the "
      "speed held, the speed by the trapezoidal rule), or `\"by_mode\"`: the cheapest inside the error budget of "
      "1e-6 p.u. (bench/README.md), the exact hold in dynamometer mode and RK4 in speed mode, where the exact "
      "hold's held speed is first order"));
  r.keys.push_back(integer<S, &S::base_config, &DriveConfig::plant_substeps>("plant_substeps", 1, 64, "",
                                                                             "RK4 sub-steps of the plant per sample"));
  r.keys.push_back(integer<S, &S::base_config, &DriveConfig::hold_terms>("hold_terms", 2, 40, "",
                                                                         "series terms of the plant's exact-hold solution"));
  r.keys.push_back(choice<S, &S::precision>("precision", {"double", "float"}, "`\"double\"` or `\"float\"` lanes. Float classifies as double does on the default, baselines and "
      "full-plane studies (no cell's p_unstable > 0.5 or > 0 verdict differs; 7 of 194,238 instances' outcomes do) "
      "and runs 1.7-2.1x faster (`bench/precision.py`, bench/README.md)"));
  // One 512-bit vector per variable: at two per variable (16 doubles, 32
  // floats) GCC 12 spills the step's ~75 live values (bench/README.md).
  Key<S> lanes = integer<S, &S::lanes>(
      "lanes", 1, 32, "",
      "lane width: double 1, 8, 16; float 1, 16, 32. Results are byte-identical across widths of one precision; "
      "the defaults are the fastest measured here (bench/README.md)");
  lanes.prepare = [](S& s) { s.lanes = s.precision == Precision::f64 ? 8 : 16; };
  lanes.default_text = "8 (double), 16 (float)";
  lanes.range_text = "double: 1, 8, 16; float: 1, 16, 32";
  r.keys.push_back(lanes);
  all.push_back(std::move(r));
}

void add_thresholds_section(std::vector<SectionSchema<S>>& all) {
  using O = OutcomeThresholds;
  SectionSchema<S> t{"thresholds", " (outcome classes)", "", "", {}};
  t.keys.push_back(number<S, &S::thresholds, &O::diverge_error>(
      "diverge_error", positive(), "p.u.", "estimation-error norm at which a lane is frozen as diverged"));
  t.keys.push_back(number<S, &S::thresholds, &O::bias>("bias", positive(), "p.u.", "|mean speed error| above this: biased"));
  t.keys.push_back(number<S, &S::thresholds, &O::oscillation>(
      "oscillation", positive(), "p.u.", "peak-to-peak speed error above this: oscillating"));
  t.keys.push_back(number<S, &S::thresholds, &O::limit_fraction>(
      "limit_fraction", between(0, 1), "", "fraction of the window at the torque or voltage limit: limit"));
  t.keys.push_back(number<S, &S::thresholds, &O::growth>(
      "growth", positive(), "1/p.u. time", "error growth rate above which a lane diverges"));
  t.keys.push_back(number<S, &S::thresholds, &O::lost>(
      "lost", positive(), "p.u.",
      "a lane whose RMS estimation-error norm and largest |speed error| in the window are both above this is lost "
      "(diverged): a wrong equilibrium far from the machine, or a limit cycle swinging that far"));
  t.keys.push_back(number<S, &S::thresholds, &O::flux_bias>(
      "flux_bias", positive(), "",
      "flux estimate off by more than this (relative magnitude |psi^|/|psi| - 1 of the window's RMS values, or "
      "angle in rad): biased"));
  t.keys.push_back(number<S, &S::thresholds, &O::flux_lost>(
      "flux_lost", positive(), "",
      "a lane whose flux estimate is off by more than this (relative magnitude: collapsed or run away; or angle in "
      "rad: the field orientation lost) is lost (diverged); must be above `flux_bias`"));
  t.keys.push_back(number<S, &S::feasible_torque>(
      "feasible_torque", positive(), "p.u.",
      "the cell's sensored run must reach its torque (dynamometer) within this, off the limits, for the cell to be "
      "feasible"));
  t.keys.push_back(number<S, &S::feasible_speed>(
      "feasible_speed", positive(), "p.u.", "the same for its speed (speed mode)"));
  all.push_back(std::move(t));
}

void add_linear_section(std::vector<SectionSchema<S>>& all) {
  SectionSchema<S> l{"linear", "", "", "", {}};
  l.keys.push_back(choice<S, &S::linear, &LinearStudy::closed_loop>(
      "analysis", {"estimator", "closed_loop"},
      "`\"estimator\"`: the observer driven by the true plant at steady state (the paper's (51)-(53)); "
      "`\"closed_loop\"`: plant + controller + observer, sensorless, discrete-time, the rotation's eigenvalue 1 "
      "removed"));
  l.keys.push_back(with_range(
      listed<S>("tolerance", Type::other, "accuracy", "1/(p.u. time)",
                "classification band on max Re(s): stable below -tol, marginal within, unstable above. "
                "`\"accuracy\"`: each cell's own bound on the error of max Re(s) (the dominant eigenvalue's "
                "condition number times the Jacobian's rounding and the fixed point's residual, "
                "kernels/LINEAR.md), written as `linear_map.csv`'s `max_real_tol`, about 1e-10 at most cells; "
                "a number: that band everywhere"),
      "`\"accuracy\"`, or a number > 0"));
  l.keys.push_back(boolean<S, &S::linear, &LinearStudy::monte_carlo>(
      "monte_carlo",
      "also linearize every cell for each of the `[mc]` samples drawn from `[uncertainty]` (the same paired draws "
      "as `imrobust run`, `[uncertainty] side` respected): `linear_map.csv` gains `mc_*` columns. Only machine "
      "parameters may be uncertain (inverter and sensor errors have no equilibrium: exit 2). Cost: about 1.5-1.8 x "
      "10^4 sample-cells per CPU second (kernels/LINEAR.md)"));
  all.push_back(std::move(l));
}

void add_linear_headline_section(std::vector<SectionSchema<S>>& all) {
  using H = LinearHeadlineSpec;
  SectionSchema<S> h{"linear.headline", "",
                     "The headline number of each observer, printed and in the manifest (`linear.headline`): the "
                     "smallest |omega_s| at which `torque` is held linearly stable for every model error of the "
                     "tolerance set (each given parameter of the model at 1 - d and 1 + d, every corner, and the "
                     "nominal point), scanning the speed down from `speed_from` to `speed_to`.",
                     "", {}};
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::torque>(
      "torque", between(-2, 2), "p.u.", "the torque held (the paper's machine's rated regenerating torque)"));
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::speed_from>(
      "speed_from", between(-2, 2), "p.u.", "the scan's first speed, deepest regeneration first"));
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::speed_to>(
      "speed_to", between(-2, 2), "p.u.", "the scan's last speed, below `speed_from`"));
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::speed_step>(
      "speed_step", Range{0, 1, true, false}, "p.u.", "the scan's step (at most 1e5 speeds)"));
  const Range fraction{0, 1, false, true};
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::Rs>(
      "Rs", fraction, "", "the tolerance set: the model's relative error d in Rs (0 leaves it exact)"));
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::Rr>("Rr", fraction, "", "the same for Rr"));
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::Lm>("Lm", fraction, "", "the same for Lm"));
  h.keys.push_back(number<S, &S::linear, &LinearStudy::headline, &H::Lsigma>(
      "Lsigma", fraction, "", "the same for both leakages together"));
  all.push_back(std::move(h));
}

void add_tolerance_section(std::vector<SectionSchema<S>>& all) {
  using T = ToleranceSpec;
  SectionSchema<S> t{"tolerance", "",
                     "Per cell and observer, for each error of `errors` alone (the others nominal), the farthest "
                     "value each way at which the linearized drive is still stable, into `tolerance.csv` by "
                     "`imrobust tolerance` (studies/README.md, \"Tolerance\"). The equilibrium is followed from the "
                     "nominal one by continuation; a step that turns the class brackets the limit, then located by "
                     "Newton on max Re(s) with its derivative (kernels/LINEAR.md).",
                     "", {}};
  t.keys.push_back(with_default(with_range(listed<S>("errors", Type::other, nullptr, "",
                                                     "the errors searched, by their `[uncertainty]` keys; the "
                                                     "inverter's and sensors' have no equilibrium to linearize "
                                                     "about and are listed as `not_linearizable`"),
                                           "a list of keys of `[uncertainty]` given a distribution there"),
                                "every uncertain quantity of `[uncertainty]`"));
  t.keys.push_back(number<S, &S::tolerance, &T::reach>(
      "reach", Range{0, 1000, true, false}, "",
      "how far each way, in multiples of the error's half-width in `[uncertainty]` (its largest draw's distance "
      "from nominal); a ratio stops at 0.05 of its nominal, a temperature where 1 + copper_alpha dT = 0.05"));
  t.keys.push_back(integer<S, &S::tolerance, &T::steps>(
      "steps", 1, 10000, "",
      "continuation steps over the reach, each way: an unstable island narrower than a step can be missed"));
  t.keys.push_back(number<S, &S::tolerance, &T::accuracy>(
      "accuracy", Range{0, 0.1, true, false}, "",
      "the limit's accuracy, as a fraction of the half-width: `tolerance.csv`'s stable value and the nearest "
      "value found not stable are at most this apart"));
  t.keys.push_back(integer<S, &S::tolerance, &T::curve_steps>(
      "curve_steps", 0, 1000, "",
      "the literature's curve (`tolerance_curve.csv`): the smallest |omega_s| at which `[linear.headline]`'s "
      "torque is held stably, its speed scan, against each error at this many deviations each way to its ends "
      "(and 0); 0: no curve"));
  t.keys.push_back(choice<S, &S::tolerance, &T::closed_loop>(
      "analysis", {"estimator", "closed_loop"},
      "`\"closed_loop\"` (the sensorless drive, whose equilibrium can be lost: the tolerance the simulation "
      "sees) or `\"estimator\"` (the observer alone on the true plant)"));
  t.keys.push_back(boolean<S, &S::tolerance, &T::monte_carlo>(
      "monte_carlo",
      "also by simulation, into `tolerance_mc.csv`: per error the farthest deviation each way at which at most "
      "`level` of the cell's drives are unstable in `imrobust run`'s sense (the same steps, then bisection to "
      "`accuracy`), with the p_unstable there and its exact interval; and the largest scale of the whole "
      "`[uncertainty]` box (row `box`). Inverter and sensor errors too"));
  t.keys.push_back(number<S, &S::tolerance, &T::level>(
      "level", Range{0, 1, false, true}, "",
      "Monte Carlo: the largest p_unstable a tolerated deviation may have"));
  t.keys.push_back(choice<S, &S::tolerance, &T::others_sampled>(
      "others", {"nominal", "sampled"},
      "Monte Carlo: the other errors `\"nominal\"` (as the linear limits; the drives then differ only by sensor "
      "noise, and without noise one drive stands for all) or `\"sampled\"` from `[uncertainty]` (the `[mc]` "
      "samples, the same at every deviation): the deviation tolerated by the study's population"));
  t.keys.push_back(boolean<S, &S::tolerance, &T::box>(
      "box",
      "Monte Carlo: also the largest scale of the whole `[uncertainty]` box (every sampled deviation from nominal "
      "times the scale, up to `reach`) at which at most `level` of the `[mc]` samples are unstable: the row "
      "`box` of `tolerance_mc.csv`, `mc.samples` drives per scale"));
  t.keys.push_back(integer<S, &S::tolerance, &T::sobol_samples>(
      "sobol_samples", 0, 1 << 20, "",
      "N > 0: also the Sobol indices of every uncertain quantity per cell and observer, into `sensitivity.csv`: "
      "first-order (Saltelli 2010) and total (Jansen 1999) indices of the failure indicator (run's unstable) and of "
      "the closed-loop growth rate max Re(s), over N (d + 2) drives for d uncertain quantities (the samples "
      "0..2N-1 run draws, split into A and B, and A with each quantity from B)"));
  t.keys.push_back(with_default(
      with_range(listed<S>("tornado", Type::other, nullptr, "",
                           "the cell whose Sobol indices are drawn as a tornado chart, `tornado_<speed>_<torque>.png` "
                           "(a grid of at most 4 cells draws every cell's)"),
                 "[speed, torque], values of `[grid]`"),
      "none"));
  t.keys.push_back(integer<S, &S::tolerance, &T::bootstrap>(
      "bootstrap", 0, 100000, "",
      "Sobol indices: resamples of the N rows for the 95 % intervals (percentile bootstrap); an index is "
      "significant where its total index's interval lies above 0"));
  all.push_back(std::move(t));
}

void add_tune_section(std::vector<SectionSchema<S>>& all) {
  using T = TuneSpec;
  SectionSchema<S> t{"tune", "",
                     "`imrobust tune`: one observer's keys within bounds, chosen by NLopt on the closed-loop "
                     "linearization over the study's error box (every corner of the `[uncertainty]` half-widths of "
                     "Rs, Rr, Lm and the leakages, and nominal), then the winner and the study's values run by Monte "
                     "Carlo on the same samples and compared (studies/README.md, \"Tuning\").",
                     "", {}};
  t.keys.push_back(with_default(text<S, &S::tune, &T::observer>("observer", "the label of the observer tuned"),
                                "the study's only observer"));
  t.keys.push_back(with_default(with_range(listed<S>("keys", Type::other, nullptr, "",
                                                     "the observer's keys tuned: number keys, and keys that "
                                                     "take a number or a name (`filter_bandwidth`), tuned as "
                                                     "numbers from the value in force"),
                                           "1 to 8 keys of the observer's kind"),
                                "(required)"));
  t.keys.push_back(with_default(with_range(listed<S>("lower", Type::other, nullptr, "",
                                                     "each key's lower bound, in the key's range"),
                                           "one number per key"),
                                "(required)"));
  t.keys.push_back(with_default(with_range(listed<S>("upper", Type::other, nullptr, "",
                                                     "each key's upper bound, above its lower"),
                                           "one number per key"),
                                "(required)"));
  t.keys.push_back(choice<S, &S::tune, &T::objective>(
      "objective", {"unstable_area", "headline"},
      "`\"unstable_area\"`: the fraction of the grid's cells (within the limits) where some error of the box is not "
      "stable, each stable cell within `band` of the boundary counted in part; `\"headline\"`: the smallest "
      "|omega_s| held stably at `[linear.headline]`'s torque over the box (its speed scan)"));
  t.keys.push_back(choice<S, &S::tune, &T::method>(
      "method", {"sbplx", "neldermead", "cobyla", "bobyqa", "direct", "crs2"},
      "NLopt's algorithm, derivative-free: local (`\"sbplx\"`, `\"neldermead\"`, `\"cobyla\"`, `\"bobyqa\"`) "
      "from each start, or global within the bounds (`\"direct\"`: DIRECT-L, `\"crs2\"`: CRS2 with local "
      "mutation, once)"));
  t.keys.push_back(integer<S, &S::tune, &T::starts>(
      "starts", 1, 100, "",
      "local methods: runs from the study's values, then from points scattered over the bounds (a Halton "
      "sequence), `evaluations` shared among them"));
  t.keys.push_back(integer<S, &S::tune, &T::evaluations>("evaluations", 1, 100000, "",
                                                         "objective evaluations in all"));
  t.keys.push_back(number<S, &S::tune, &T::band>(
      "band", Range{0, 1, true, false}, "1/(p.u. time)",
      "`unstable_area`: a stable cell whose worst max Re(s) over the box is within this of 0 counts as "
      "(1 + max Re / band) / 2 of a cell (a slope for the optimizer); `tune.csv` also has the plain count"));
  t.keys.push_back(number<S, &S::tune, &T::max_noise_gain>(
      "max_noise_gain", Range{0, 1e6, false, false}, "",
      "> 0: a candidate is feasible only where the speed estimate's noise gain (its standard deviation per unit "
      "current-sensor noise per phase, from the linearization, nominal model) at rated speed and torque is at "
      "most this; 0: not constrained"));
  t.keys.push_back(number<S, &S::tune, &T::max_bias>(
      "max_bias", Range{0, 1, false, false}, "p.u.",
      "> 0: feasible only where the steady-state speed bias |omega^ - omega| at rated speed and +-rated torque is "
      "at most this for every error of the box; 0: not constrained (the drive must still be stable there)"));
  t.keys.push_back(boolean<S, &S::tune, &T::check>(
      "check", "then run the winner and the study's values by Monte Carlo on the study's samples (`check/`) and "
               "compare them (`compare/`)"));
  all.push_back(std::move(t));
}

std::vector<SectionSchema<S>> make_study_sections() {
  std::vector<SectionSchema<S>> all;
  all.push_back({"study", "", "", "", {
      with_default(with_range(listed<S>("name", Type::text, nullptr, "",
                                        "names the default output directory `out/<name>`"),
                              "1 to 100 letters, digits, `_`, `-` or `.`, not starting with `.`"),
                   "the file name without `.toml`, other characters replaced by `_`"),
      text<S, &S::description>("description", "free text, copied to the manifest"),
  }});
  add_machine_section(all);
  add_control_section(all);
  add_inverter_and_sensors_sections(all);
  add_uncertainty_section(all);
  add_grid_section(all);
  all.push_back({"mc", "", "",
                 "Parameter draws are keyed by (seed, sample) only; sensor noise by (seed, sample, cell) and the step.",
                 {
                     integer<S, &S::samples>("samples", 1, 1000000, "", "samples per cell"),
                     integer<S, &S::seed>("seed", 0, std::numeric_limits<long long>::max(), "",
                                          "seed of every random stream"),
                     choice<S, &S::sampling>("sampling", {"random", "lhs"},
                                             "`\"random\"` or `\"lhs\"` (Latin hypercube over the samples)"),
                 }});
  all.push_back({"adaptive", "", "",
                 "Off by default. With `sequential`, each (cell, observer) takes its samples in rounds and stops "
                 "once the exact (Clopper-Pearson) 95 % interval of its p_unstable holds no level: the first n "
                 "samples of the same paired population, n in `map.csv`'s `samples`.",
                 {
                     boolean<S, &S::adaptive, &AdaptiveSpec::sequential>(
                         "sequential", "sample each (cell, observer) in rounds until its p_unstable is decided at "
                                       "every level, or `mc.samples` are used"),
                     with_range(listed<S>("levels", Type::other, json::array({0.5}), "",
                                          "decision levels of p_unstable: a cell is decided when its interval "
                                          "lies below or above each (`[0.05, 0.5]`: fails in under 5 %, fails "
                                          "mostly)"),
                                "1 to 16 values, each in (0, 1)"),
                     adaptive_round(),
                     integer<S, &S::adaptive, &AdaptiveSpec::coarse>(
                         "coarse", 0, 12, "",
                         "0: compute every cell. j > 0: compute every 2^j-th speed and torque (and the last of "
                         "each) first, then halve the step where the cells around differ in class (a verdict at "
                         "a level, or feasibility) or one is undecided; the others are filled from the nearest "
                         "computed cell (`map.csv`'s `computed` = 0, hatched on the maps). "
                         "Shards read each other's verdicts between levels: `--shard K/N --peers DIR...`"),
                 }});
  add_init_section(all);
  add_profile_section(all);
  add_run_section(all);
  add_thresholds_section(all);
  all.push_back({"output", "", "", "", {
      boolean<S, &S::write_instances>("instances", "write `instances.csv` (one row per instance)"),
      boolean<S, &S::render>("render", "draw the PNGs after `run` (also `--no-render`)"),
      integer<S, &S::trace_every>("trace_every", 1, 1000000, "",
                                  "`simulate` and one-cell `run`s: keep every N-th sample in `trace.csv`, with the extremes of the N "
                                  "(which the figures draw)"),
  }});
  add_linear_section(all);
  add_linear_headline_section(all);
  add_tolerance_section(all);
  add_tune_section(all);
  return all;
}

}  // namespace

const Study& study_defaults() {
  static const Study s = [] {
    Study d;
    d.machine = table1_pu();
    d.control = paper_control(d.machine);
    d.inverter = ideal_inverter();
    d.sensors = ideal_sensors();
    return d;
  }();
  return s;
}

const std::vector<SectionSchema<Study>>& study_sections() {
  static const std::vector<SectionSchema<Study>> all = make_study_sections();
  return all;
}

const SectionSchema<Study>& study_section(const std::string& name) {
  for (const SectionSchema<Study>& s : study_sections())
    if (s.name == name) return s;
  throw std::logic_error("no section [" + name + "] in the study schema");
}

const SectionSchema<LinearTfPoint>& linear_tf_section() {
  using T = LinearTfPoint;
  static const SectionSchema<T> s{
      "linear.tf", " (or several `[[linear.tf]]`)",
      "The adaptation loop's frequency response G(jw) (speed error to the adaptation bracket (i^ - i) x psi^ (+ k_c "
      "k_f s_omega), kernels/LINEAR.md) at one operating point, into `adaptation_tf.csv`.",
      "",
      {
          number<T, &T::speed>("speed", between(-2, 2), "p.u.", "the operating point's speed"),
          number<T, &T::torque>("torque", between(-2, 2), "p.u.", "the operating point's torque"),
          number<T, &T::w_min>("w_min", positive(), "rad per p.u. time", "lowest frequency (log-spaced)"),
          number<T, &T::w_max>("w_max", positive(), "rad per p.u. time", "highest frequency, above `w_min`"),
          integer<T, &T::steps>("steps", 2, 100000, "", "frequencies"),
          with_default(text<T, &T::observer>(
                           "observer", "the label of the one observer it applies to (the paper's AFO or NAFO)"),
                       "all"),
      }};
  return s;
}

const SectionSchema<LinearMismatch>& linear_mismatch_section() {
  using T = LinearMismatch;
  static const SectionSchema<T> s{
      "linear.mismatch", " (or several `[[linear.mismatch]]`)",
      "The equilibrium's steady-state speed error as each model parameter alone is off by a ratio (model / plant; "
      "the plant nominal), and whether there is an equilibrium at all, into `estimation_error.csv`.",
      "",
      {
          number<T, &T::speed>("speed", between(-2, 2), "p.u.", "the operating point's speed"),
          number<T, &T::torque>("torque", between(-2, 2), "p.u.", "the operating point's torque"),
          choice<T, &T::closed_loop>(
              "analysis", {"estimator", "closed_loop"},
              "`\"closed_loop\"` (the sensorless drive: plant, controller, observer) or `\"estimator\"` (the "
              "observer driven by the true plant, which keeps an equilibrium where the drive has none: at (0.05, "
              "-0.75) the robust AFO's estimator holds Rs ratios 0.5-1.5, the closed loop only 0.95 and up, as the "
              "simulated drive)"),
          with_default(
              with_range(listed<T>("params", Type::other, nullptr, "",
                                   "the ratios moved, each alone (`\"Lm_ratio\"` keeps the leakages, "
                                   "`\"Lsigma_ratio\"` moves both leakages)"),
                         "a list of `\"Rs_ratio\"`, `\"Rr_ratio\"`, `\"Lm_ratio\"`, `\"Lsigma_ratio\"`"),
              "all four"),
          with_default(with_range(listed<T>("values", Type::other, nullptr, "ratio",
                                            "the ratios, a list or `{ from, to, steps }`"),
                                  "> 0"),
                       "0.8 .. 1.2, step 0.01"),
          with_default(text<T, &T::observer>("observer", "the label of the one observer it applies to"), "all"),
      }};
  return s;
}

const SectionSchema<LinearSweep>& linear_sweep_section() {
  using T = LinearSweep;
  static const SectionSchema<T> s{
      "linear.sweep", " (or several `[[linear.sweep]]`)",
      "Spectra along one parameter at one operating point, into `spectra.csv`.",
      "",
      {
          with_default(with_range(listed<T>("param", Type::other, nullptr, "",
                                            "the swept parameter, or a list of them moved together"),
                                  kSweepParamsDoc),
                       "(required)"),
          with_default(with_range(listed<T>("values", Type::other, nullptr, "",
                                            "a list, or `{ from, to, steps }`; gains >= 0, `gamma`, `filter_bw` "
                                            "and ratios > 0"),
                                  "finite, within +-10"),
                       "(required)"),
          number<T, &T::speed>("speed", between(-2, 2), "p.u.", "the operating point's speed (replaced by the value "
                                                                "when swept)"),
          number<T, &T::torque>("torque", between(-2, 2), "p.u.", "the operating point's torque (the same)"),
          with_default(text<T, &T::observer>("observer", "the label of the one observer the sweep applies to"),
                       "all"),
      }};
  return s;
}

const SectionSchema<ObserverSweepKeys>& observer_sweep_section() {
  using T = ObserverSweepKeys;
  static const SectionSchema<T> s{
      "sweep", " (or several `[[sweep]]`)",
      "An observer key along a list of values, as a study axis: the observer is replaced by one observer per value, "
      "on the same samples (labelled `<label>_<key>=<value>`; several sweeps of one observer give their product). "
      "Every value is read as if written in the observer's table: its range and the observer's rules apply.",
      "",
      {
          with_default(listed<T>("observer", Type::text, nullptr, "", "the label of the observer swept"),
                       "the study's only observer"),
          with_default(with_range(listed<T>("key", Type::other, nullptr, "",
                                            "the observer key swept, or a list of keys moved together"),
                                  "keys of the observer's kind"),
                       "(required)"),
          with_default(with_range(listed<T>("values", Type::other, nullptr, "",
                                            "a list (of lists of one value per key, for several keys), or "
                                            "`{ from, to, steps }` (from and to lists for several keys)"),
                                  "each value in its key's range; 1 to 1000 steps"),
                       "(required)"),
          with_default(with_range(listed<T>("labels", Type::other, nullptr, "",
                                            "the swept observers' labels, one per value (a further sweep of the "
                                            "same observer appends its own)"),
                                  "no spaces, commas, quotes or slashes"),
                       "`<label>_<key>=<value>`"),
      }};
  return s;
}

// ---- the reference -------------------------------------------------------------------

namespace {

// A table cell: '|' would end it.
std::string cell(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '|') o += '\\';
    o += c;
  }
  return o;
}

std::string value_text(const json& v) {
  if (v.is_null()) return "—";
  if (v.is_boolean()) return v.get<bool>() ? "`true`" : "`false`";
  if (v.is_number_integer() || v.is_number_unsigned()) return std::to_string(v.get<long long>());
  if (v.is_number()) return format_number(v.get<double>());
  if (v.is_string()) return v.get<std::string>() == "none" ? "none" : "`\"" + v.get<std::string>() + "\"`";
  if (v.is_array()) {
    std::string s = "[";
    for (const json& x : v) s += (s.size() > 1 ? ", " : "") + (x.is_number() ? format_number(x.get<double>()) : x.dump());
    return "`" + s + "]`";
  }
  return "`" + v.dump() + "`";
}

template <class T>
std::string default_cell(const Key<T>& k, const T& defaults) {
  if (!k.default_text.empty()) return k.default_text;
  const json v = k.default_value(defaults);
  if (k.type == Type::choice && v.is_number_integer()) return "`\"" + k.choices.at(v.get<std::size_t>()) + "\"`";
  if (k.type == Type::text && v.is_string() && v.get<std::string>().empty()) return "`\"\"`";
  return value_text(v);
}

template <class T>
std::string range_cell(const Key<T>& k) {
  if (!k.range_text.empty()) return k.range_text;
  switch (k.type) {
    case Type::number: return k.range.text();
    case Type::integer: return "integer in [" + std::to_string(k.lo) + ", " + std::to_string(k.hi) + "]";
    case Type::boolean: return "`true`, `false`";
    case Type::text: return "text";
    case Type::choice: {
      std::string s;
      for (const std::string& c : k.choices) s += (s.empty() ? "" : ", ") + ("`\"" + c + "\"`");
      return s;
    }
    case Type::other: return "";
  }
  return "";
}

template <class T>
void section_markdown(std::ostringstream& o, const SectionSchema<T>& s, const T& defaults) {
  o << "### `[" << s.name << "]`" << s.title << "\n";
  if (!s.intro.empty()) o << s.intro << "\n\n";
  o << "| key | default | range/choices | unit | meaning |\n| --- | --- | --- | --- | --- |\n";
  for (const Key<T>& k : s.keys)
    o << "| `" << k.name << "` | " << cell(default_cell(k, defaults)) << " | " << cell(range_cell(k)) << " | "
      << cell(k.unit) << " | " << cell(k.doc) << " |\n";
  if (!s.note.empty()) o << "\n" << s.note << "\n";
}

// An observer key's row: its default, what it accepts.
std::string observer_default_cell(const ObserverKey& k) {
  if (k.default_text) return k.default_text;
  switch (k.kind) {
    case KeyKind::choice: return "`\"" + std::string(choice_name(k, k.value)) + "\"`";
    case KeyKind::sign: return std::to_string(int(k.value));
    default: return format_number(k.value);
  }
}
std::string observer_range_cell(const ObserverKey& k) {
  const auto names = [&](const char* sep) {
    std::string s;
    for (const std::string& c : choice_names(k)) s += (s.empty() ? "" : sep) + ("`\"" + c + "\"`");
    return s;
  };
  const std::string range = Range{k.lo, k.hi, k.lo_open, k.hi_open}.text();
  switch (k.kind) {
    case KeyKind::number: return range;
    case KeyKind::choice: return names(", ");
    case KeyKind::sign: return "-1 or +1";
    case KeyKind::number_or_name: return range + ", or " + names(", ");
    case KeyKind::hidden: break;
  }
  return "";
}

// The observers' keys, from their own tables (kernels/observers.h): the keys
// every observer takes and the paper's AFO's and NAFO's in `[observer]`,
// then one table per other family of keys.
void observer_markdown(std::ostringstream& o) {
  std::vector<std::string> kinds;
  for_each_observer([&]<class O>() { kinds.push_back(O::name); });
  std::string kind_list;
  for (const std::string& k : kinds) kind_list += (kind_list.empty() ? "" : ", ") + ("`\"" + k + "\"`");
  const auto rows = [&](const auto& keys) {
    for (const ObserverKey& k : keys)
      if (k.kind != KeyKind::hidden)
        o << "| `" << k.name << "` | " << cell(observer_default_cell(k)) << " | " << cell(observer_range_cell(k))
          << " |  | " << cell(k.doc) << " |\n";
  };
  std::vector<const ObserverKey*> done;
  bool first = true;
  for_each_observer([&]<class O>() {
    if (std::find(done.begin(), done.end(), O::keys.data()) != done.end()) return;
    done.push_back(O::keys.data());
    std::string same;
    for_each_observer([&]<class P>() {
      if (P::keys.data() == O::keys.data()) same += (same.empty() ? "" : ", ") + ("`\"" + std::string(P::name) + "\"`");
    });
    if (first) {
      o << "### `[observer]` (and each `[[observers]]` entry): every observer, and `kind` = " << same << "\n";
      o << "| key | default | range/choices | unit | meaning |\n| --- | --- | --- | --- | --- |\n";
      o << "| `label` | kind (`\"afo\"`/`\"nafo\"`), or `observerN` in `[[observers]]` | letters, digits, `_`, `-` |  | "
           "names the observer in files |\n";
      o << "| `kind` | `\"afo\"` | " << cell(kind_list) << " |  | " << cell("the observer (kernels/observers.h): its keys follow; "
           "`\"afo\"` is the adaptive law (21)/(23)/(28), `\"nafo\"` the algebraic (48)") << " |\n";
      o << "| `current_input` | `\"interpolated\"` | `\"held\"`, `\"error_held\"`, `\"interpolated\"`, `\"continuous\"` |  | "
        << cell("the measured current the observer's step sees inside a sample (kernels/README.md, \"The observer step\"): "
                "`\"interpolated\"` from i[k] to i[k+1], `\"held\"` at i[k], `\"error_held\"` (the current error held; "
                "observers with a current estimate), `\"continuous\"` (the reference: observer and plant integrated "
                "together); an observer that discretizes itself refuses it") << " |\n";
      first = false;
    } else {
      o << "\n### `kind` = " << same << ": its own keys\n";
      o << "| key | default | range/choices | unit | meaning |\n| --- | --- | --- | --- | --- |\n";
    }
    rows(O::keys);
  });
}

}  // namespace

std::string key_reference_markdown() {
  std::ostringstream o;
  bool first = true;
  const auto gap = [&] {
    if (!first) o << "\n";
    first = false;
  };
  for (const SectionSchema<Study>& s : study_sections()) {
    gap();
    section_markdown(o, s, study_defaults());
    if (s.name == "machine") {  // the observers' keys come next, from their own tables
      gap();
      observer_markdown(o);
      gap();
      section_markdown(o, observer_sweep_section(), ObserverSweepKeys{});
    }
  }
  gap();
  section_markdown(o, linear_tf_section(), LinearTfPoint{});
  gap();
  section_markdown(o, linear_mismatch_section(), LinearMismatch{});
  gap();
  section_markdown(o, linear_sweep_section(), LinearSweep{});
  return o.str();
}

}  // namespace schema
}  // namespace imr::engine
