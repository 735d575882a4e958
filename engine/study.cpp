// Study loading: TOML (toml++) -> overrides -> validation -> Study.
// Every accessor below both reads a key and records its resolved value, so
// the manifest's copy of the study cannot drift from what was run.
#include "engine/study.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

#include <toml++/toml.h>
#include <unistd.h>

#include "engine/draws.h"
#include "engine/lanes.h"
#include "engine/map.h"
#include "engine/study_schema.h"
#include "kernels/control_design.h"
#include "kernels/linear_names.h"
#include "kernels/per_unit.h"

namespace imr::engine {

using nlohmann::json;

std::string StudyIssue::text() const {
  std::ostringstream s;
  s << source;
  if (line > 0) s << ':' << line << ':' << column;
  s << ": ";
  if (!key.empty()) s << "key '" << key << "': ";
  s << reason;
  return s.str();
}

static std::string join_issues(const std::vector<StudyIssue>& all) {
  std::string s;
  for (const StudyIssue& i : all) s += i.text() + "\n";
  return s;
}

StudyError::StudyError(std::vector<StudyIssue> all) : std::runtime_error(join_issues(all)), issues(std::move(all)) {}

const QuantityInfo& quantity_info(Quantity q) {
  using K = QuantityInfo::Kind;
  using Inv = InverterParams<double>;
  using Sen = SensorParams<double>;
  constexpr double inf = std::numeric_limits<double>::infinity();
  static const QuantityInfo table[] = {
      {Quantity::Rs, "Rs", K::ratio},
      {Quantity::Rr, "Rr", K::ratio},
      {Quantity::Lm, "Lm", K::ratio},
      {Quantity::Lsigma_s, "Lsigma_s", K::ratio},
      {Quantity::Lsigma_r, "Lsigma_r", K::ratio},
      {Quantity::J, "J", K::ratio},
      {Quantity::temperature, "temperature", K::temperature},
      {Quantity::dead_voltage, "inverter.dead_voltage", K::additive, 0, inf, &Inv::dead_voltage},
      {Quantity::compensation, "inverter.compensation", K::additive, 0, 1, &Inv::compensation},
      {Quantity::threshold, "inverter.threshold", K::additive, 0, inf, &Inv::threshold},
      {Quantity::r_on, "inverter.r_on", K::additive, 0, inf, &Inv::r_on},
      {Quantity::dc_gain_error, "inverter.dc_gain_error", K::additive, -0.5, 0.5, &Inv::dc_gain_error},
      {Quantity::offset_a, "sensors.offset_a", K::additive, -1, 1, nullptr, &Sen::offset_a},
      {Quantity::offset_b, "sensors.offset_b", K::additive, -1, 1, nullptr, &Sen::offset_b},
      {Quantity::gain_a, "sensors.gain_a", K::additive, -0.5, 0.5, nullptr, &Sen::gain_a},
      {Quantity::gain_b, "sensors.gain_b", K::additive, -0.5, 0.5, nullptr, &Sen::gain_b},
  };
  static_assert(std::size(table) == kQuantityCount, "one entry per quantity");
  return table[int(q)];
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      // unsigned char: std::tolower of a negative char (UTF-8 in a key) is undefined.
      const std::size_t sub =
          prev[j - 1] + (std::tolower((unsigned char)a[i - 1]) == std::tolower((unsigned char)b[j - 1]) ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

// The values an additive uncertain quantity may take: the range of its
// nominal key, which every drawn value must respect too (a distribution may
// not reach what the key itself refuses, e.g. a negative on-resistance).
Range additive_range(Quantity q) {
  const QuantityInfo& i = quantity_info(q);
  return i.kind == QuantityInfo::Kind::additive ? between(i.lo, i.hi) : any_finite();
}

struct Context {
  std::vector<StudyIssue> issues;
  std::string file;  // default source for nodes without one

  // Nodes the reader made (a sweep's {from, to, steps} values), blamed on
  // the file's node they came from.
  std::map<const toml::node*, const toml::node*> made_from;

  StudyIssue locate(const toml::node* n, const std::string& key) const {
    StudyIssue i;
    i.source = file;
    i.key = key;
    if (const auto m = made_from.find(n); m != made_from.end()) n = m->second;
    if (n) {
      const toml::source_region& r = n->source();
      if (r.path) i.source = *r.path;
      i.line = int(r.begin.line);
      i.column = int(r.begin.column);
    }
    return i;
  }
  void add(const toml::node* n, const std::string& key, const std::string& reason) {
    StudyIssue i = locate(n, key);
    i.reason = reason;
    // A table read again (each value of a sweep) repeats its own problems once.
    for (const StudyIssue& e : issues)
      if (e.source == i.source && e.line == i.line && e.column == i.column && e.key == i.key && e.reason == i.reason)
        return;
    issues.push_back(std::move(i));
  }
};

// One table of the study: reads typed keys with defaults, records the
// resolved values, and at the end reports keys nobody asked for.
class Section {
 public:
  Section(Context& cx, const toml::table* table, std::string prefix, json& out)
      : cx_(cx), table_(table), prefix_(std::move(prefix)), out_(out) {
    if (!out_.is_object()) out_ = json::object();
  }

  // Keys whose values come from elsewhere than the table (a sweep's value
  // of an observer key), each with the path its messages name.
  struct Given {
    const toml::node* value;
    std::string path;
  };
  void give(const std::string& key, Given g) { given_[key] = std::move(g); }

  std::string path(const std::string& key) const {
    if (const auto g = given_.find(key); g != given_.end()) return g->second.path;
    return prefix_.empty() ? key : prefix_ + "." + key;
  }
  const toml::node* where() const { return table_; }
  const toml::node* node(const std::string& key) {
    known_.push_back(key);
    return lookup(key);
  }
  bool has(const std::string& key) const { return lookup(key); }
  // Position to blame for a problem that involves this key (or the table).
  const toml::node* blame(const std::string& key) const {
    const toml::node* n = lookup(key);
    return n ? n : table_;
  }
  void issue(const std::string& key, const std::string& reason) { cx_.add(blame(key), path(key), reason); }

  double number(const std::string& key, double def, Range range) {
    const toml::node* n = node(key);
    double v = def;
    if (n) {
      if (!n->is_number()) {
        cx_.add(n, path(key), "expected a number, got " + type_name(*n));
      } else {
        v = n->value<double>().value_or(def);
        if (!std::isfinite(v)) {
          cx_.add(n, path(key), "must be a finite number (got " + format_number(v) + ")");
          v = def;
        } else if (!range.contains(v)) {
          cx_.add(n, path(key), range.describe() + " (got " + format_number(v) + ")");
          v = def;
        }
      }
    }
    out_[key] = v;
    return v;
  }
  long long integer(const std::string& key, long long def, long long lo, long long hi) {
    const toml::node* n = node(key);
    long long v = def;
    if (n) {
      if (!n->is_integer()) {
        cx_.add(n, path(key), "expected an integer, got " + type_name(*n));
      } else {
        v = n->value<long long>().value_or(def);
        if (v < lo || v > hi) {
          cx_.add(n, path(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " +
                                    std::to_string(v) + ")");
          v = def;
        }
      }
    }
    out_[key] = v;
    return v;
  }
  bool boolean(const std::string& key, bool def) {
    const toml::node* n = node(key);
    bool v = def;
    if (n) {
      if (!n->is_boolean())
        cx_.add(n, path(key), "expected true or false, got " + type_name(*n));
      else
        v = n->value<bool>().value_or(def);
    }
    out_[key] = v;
    return v;
  }
  std::string string(const std::string& key, const std::string& def) {
    const toml::node* n = node(key);
    std::string v = def;
    if (n) {
      if (!n->is_string())
        cx_.add(n, path(key), "expected a string, got " + type_name(*n));
      else
        v = n->value<std::string>().value_or(def);
    }
    out_[key] = v;
    return v;
  }
  std::string choice(const std::string& key, const std::string& def, const std::vector<const char*>& options) {
    const toml::node* n = node(key);
    std::string v = def;
    if (n) {
      if (!n->is_string()) {
        cx_.add(n, path(key), "expected a string, got " + type_name(*n));
      } else {
        v = n->value<std::string>().value_or(def);
        if (std::find(options.begin(), options.end(), v) == options.end()) {
          std::string list;
          for (const char* o : options) list += std::string(list.empty() ? "" : ", ") + '"' + o + '"';
          cx_.add(n, path(key), "must be one of " + list + " (got \"" + v + "\")");
          v = def;
        }
      }
    }
    out_[key] = v;
    return v;
  }
  // A nested table; a missing one reads as empty (all defaults).
  Section sub(const std::string& key) {
    const toml::node* n = node(key);
    const toml::table* t = nullptr;
    if (n) {
      if (n->is_table())
        t = n->as_table();
      else
        cx_.add(n, path(key), "expected a table, got " + type_name(*n));
    }
    return Section(cx_, t, path(key), out_[key]);
  }
  // Keys present in the file that no accessor asked for.
  void finish() {
    if (!table_) return;
    for (auto&& [k, v] : *table_) {
      const std::string key(k.str());
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      std::string best;
      std::size_t best_d = 1000;
      for (const std::string& cand : known_) {
        const std::size_t d = edit_distance(key, cand);
        if (d < best_d) best_d = d, best = cand;
      }
      std::string reason = "unknown key";
      if (!best.empty() && best_d <= std::max<std::size_t>(2, key.size() / 3))
        reason += "; did you mean '" + path(best) + "'?";
      cx_.add(&v, path(key), reason);
    }
  }
  json& out() { return out_; }
  Context& context() { return cx_; }

 private:
  const toml::node* lookup(const std::string& key) const {
    if (const auto g = given_.find(key); g != given_.end()) return g->second.value;
    return table_ ? table_->get(key) : nullptr;
  }
  Context& cx_;
  const toml::table* table_;
  std::string prefix_;
  json& out_;
  std::vector<std::string> known_;
  std::map<std::string, Given> given_;
};

// ---- keys of the schema (engine/study_schema.h) ------------------------------

// One key, read and validated as its schema entry says, `def` its default:
// the value (a choice's as its index).
template <class T>
json read_key(Section& s, const schema::Key<T>& k, const json& def) {
  using schema::Type;
  switch (k.type) {
    case Type::number: return s.number(k.name, def.get<double>(), k.range);
    case Type::integer: return s.integer(k.name, def.get<long long>(), k.lo, k.hi);
    case Type::boolean: return s.boolean(k.name, def.get<bool>());
    case Type::text: return s.string(k.name, def.get<std::string>());
    case Type::choice: {
      std::vector<const char*> options;
      for (const std::string& c : k.choices) options.push_back(c.c_str());
      const std::string name = s.choice(k.name, def.is_string() ? def.get<std::string>() : k.choices.at(def.get<std::size_t>()), options);
      return int(std::find(k.choices.begin(), k.choices.end(), name) - k.choices.begin());
    }
    case Type::other: break;
  }
  throw std::logic_error("key '" + k.name + "' is read by hand");
}
// A hand-read key with a default of its own (`value`), read as its entry says.
template <class T>
json read_key(Section& s, const schema::Key<T>& k) {
  return read_key(s, k, k.value);
}

// Every key of a section in the schema's order: a regular one into
// `target`, defaulting to what `target` holds (prepared from the keys
// before), then `then(name)`; a hand-read one by `then(name)` alone. So a
// hand-read key, or a check of the keys before, keeps its place in the
// order (the order of the messages).
template <class T>
void read_keys(Section& s, const schema::SectionSchema<T>& schema, T& target,
               const std::function<void(const std::string&)>& then = {}) {
  for (const schema::Key<T>& k : schema.keys) {
    if (k.regular()) {
      if (k.prepare) k.prepare(target);
      k.set(target, read_key(s, k, k.get(target)));
    }
    if (then) then(k.name);
  }
}

// ---- values with structure ---------------------------------------------------

// A grid axis: a list of numbers, or { from, to, steps } (steps = point count).
// adaptive.levels: a list of 1 to 16 numbers, each in (0, 1).
std::vector<double> read_levels(Section& s, const std::vector<double>& def) {
  const std::string key = "levels";
  const toml::node* n = s.node(key);
  std::vector<double> v = def;
  if (n) {
    const toml::array* a = n->as_array();
    if (!a) {
      s.issue(key, "expected a list of numbers in (0, 1), got " + type_name(*n));
    } else if (a->empty() || a->size() > 16) {
      s.issue(key, "give 1 to 16 levels (got " + std::to_string(a->size()) + ")");
    } else {
      v.clear();
      for (const toml::node& e : *a) {
        const double x = e.value<double>().value_or(NAN);
        if (!e.is_number() || !(x > 0 && x < 1)) {
          s.context().add(&e, s.path(key), "every level must be a number in (0, 1), got " +
                                               (e.is_number() ? format_number(x) : type_name(e)));
          return def;
        }
        v.push_back(x);
      }
    }
  }
  s.out()[key] = v;
  return v;
}

// In p.u.; the study gives them in `unit`, `per_pu` of it to 1 p.u.
std::vector<double> read_axis(Section& s, const std::string& key, const std::vector<double>& def, double per_pu = 1,
                              const std::string& unit = "p.u.") {
  const toml::node* n = s.node(key);
  std::vector<double> v = def;
  Context& cx = s.context();
  const std::string path = s.path(key);
  if (n) {
    v.clear();
    if (const toml::array* a = n->as_array()) {
      for (const toml::node& e : *a) {
        if (!e.is_number() || !std::isfinite(e.value<double>().value_or(NAN))) {
          cx.add(&e, path, "every grid value must be a finite number, got " + type_name(e));
          return def;
        }
        v.push_back(e.value<double>().value_or(0));
      }
      if (v.empty()) cx.add(n, path, "empty grid: give at least one value");
    } else if (const toml::table* t = n->as_table()) {
      json ignored;
      Section g(cx, t, path, ignored);
      const double from = g.number("from", 0, any_finite());
      const double to = g.number("to", 0, any_finite());
      const long long steps = g.integer("steps", 0, -(1ll << 40), 1ll << 40);
      for (const char* req : {"from", "to", "steps"})
        if (!t->get(req)) g.issue(req, "missing: a grid table needs from, to and steps");
      g.finish();
      if (steps < 1)
        cx.add(t->get("steps") ? t->get("steps") : n, path + ".steps",
               "empty grid: steps must be >= 1 (got " + std::to_string(steps) + ")");
      else if (steps > 100000)
        cx.add(t->get("steps"), path + ".steps", "absurd grid size (" + std::to_string(steps) + " > 100000 points)");
      else if (!std::isfinite(to - from))
        cx.add(n, path, "from and to are too far apart to divide (to - from overflows)");
      else
        for (long long k = 0; k < steps; ++k)
          v.push_back(steps == 1 ? from : from + (to - from) * double(k) / double(steps - 1));
    } else {
      cx.add(n, path, "expected a list of numbers or a table { from, to, steps }, got " + type_name(*n));
      return def;
    }
  }
  // Physically absurd (a finite 1e300 ran to all-NaN results): the grid is
  // in p.u. of the rated speed and torque.
  constexpr double kGridLimit = 10;
  for (double x : v)
    if (!(std::fabs(x) <= kGridLimit * per_pu)) {
      std::string why = "value " + format_number(x) + " is beyond +-" + format_number(kGridLimit * per_pu);
      why.append(" ").append(unit);
      why.append(per_pu == 1 ? " (the grid is in p.u. of rated speed and torque)" : " (10 p.u. of the machine's base)");
      cx.add(n, path, why);
      return def;
    }
  s.out()[key] = v;
  if (per_pu != 1)
    for (double& x : v) x /= per_pu;
  return v;
}

// A profile shape: [[t_seconds, factor], ...], times non-decreasing.
std::vector<ProfilePoint> read_shape(Section& s, const std::string& key, const std::vector<ProfilePoint>& def_s,
                                     double omega_base) {
  const toml::node* n = s.node(key);
  Context& cx = s.context();
  const std::string path = s.path(key);
  std::vector<ProfilePoint> pts;
  if (!n) {
    json list = json::array();
    for (const ProfilePoint& p : def_s) list.push_back({p.t, p.v});
    s.out()[key] = list;
    for (ProfilePoint p : def_s) pts.push_back({p.t * omega_base, p.v});
    return pts;
  }
  const toml::array* a = n->as_array();
  if (!a || a->empty()) {
    cx.add(n, path, "expected a non-empty list of [time_s, factor] pairs");
    return {{0, 1}};
  }
  if (a->size() > std::size_t(kKnots)) {
    cx.add(n, path, "at most " + std::to_string(kKnots) + " points (got " + std::to_string(a->size()) + ")");
    return {{0, 1}};
  }
  json list = json::array();
  double last_t = -kInf;
  for (const toml::node& e : *a) {
    const toml::array* pair = e.as_array();
    if (!pair || pair->size() != 2 || !(*pair)[0].is_number() || !(*pair)[1].is_number()) {
      cx.add(&e, path, "each point must be [time_s, factor] with two numbers");
      return {{0, 1}};
    }
    const double t = (*pair)[0].value<double>().value_or(0), v = (*pair)[1].value<double>().value_or(0);
    if (!std::isfinite(t) || !std::isfinite(v) || t < 0 || t < last_t) {
      cx.add(&e, path, "times must be finite, >= 0 and non-decreasing");
      return {{0, 1}};
    }
    last_t = t;
    list.push_back({t, v});
    pts.push_back({t * omega_base, v});
  }
  s.out()[key] = list;
  return pts;
}

// An uncertainty entry: a number (fixed) or a table with exactly one of
// fixed / uniform / normal (with optional truncate) / list.
Distribution read_distribution(Section& parent, const std::string& key, bool ratio) {
  Distribution d;
  const toml::node* n = parent.node(key);
  Context& cx = parent.context();
  const std::string path = parent.path(key);
  json& out = parent.out()[key];
  if (!n) {
    out = "none";
    return d;
  }
  if (n->is_number()) {
    d.kind = Distribution::Kind::fixed;
    d.value = n->value<double>().value_or(0);
    if (!std::isfinite(d.value)) {
      cx.add(n, path, "must be a finite number (got " + format_number(d.value) + ")");
      return {};
    }
  } else if (const toml::table* t = n->as_table()) {
    Section s(cx, t, path, out);
    int given = 0;
    for (const char* k : {"fixed", "uniform", "normal", "list"}) given += t->get(k) ? 1 : 0;
    if (given != 1) {
      cx.add(n, path, "give exactly one of fixed, uniform, normal or list");
      s.finish();
      return {};
    }
    if (t->get("fixed")) {
      d.kind = Distribution::Kind::fixed;
      d.value = s.number("fixed", ratio ? 1.0 : 0.0, any_finite());
    } else if (t->get("uniform")) {
      d.kind = Distribution::Kind::uniform;
      d.spread = s.number("uniform", 0, ratio ? Range{0, 1, false, true} : nonnegative());
    } else if (t->get("normal")) {
      d.kind = Distribution::Kind::normal;
      d.spread = s.number("normal", 0, nonnegative());
      d.truncate = s.number("truncate", 3.0, positive());
      if (ratio && d.spread * d.truncate >= 1.0)
        s.issue("normal", "sigma * truncate must stay below 1 so the ratio stays positive (got " +
                              format_number(d.spread * d.truncate) + ")");
    } else {
      d.kind = Distribution::Kind::list;
      const toml::node* l = s.node("list");
      const toml::array* a = l->as_array();
      if (!a || a->empty()) {
        cx.add(l, path + ".list", "expected a non-empty list of numbers");
      } else {
        for (const toml::node& e : *a) {
          if (!e.is_number()) {
            cx.add(&e, path + ".list", "expected a number, got " + type_name(e));
            break;
          }
          d.values.push_back(e.value<double>().value_or(0));
          if (!std::isfinite(d.values.back())) {
            cx.add(&e, path + ".list", "must be finite numbers (got " + format_number(d.values.back()) + ")");
            d.values.clear();
            break;
          }
        }
        s.out()["list"] = d.values;
      }
    }
    s.finish();
    out["kind"] = std::array<const char*, 5>{"none", "fixed", "uniform", "normal", "list"}[int(d.kind)];
  } else {
    cx.add(n, path, "expected a number or a table such as { uniform = 0.1 }, got " + type_name(*n));
    return {};
  }
  auto check_ratio = [&](double r) {
    if (ratio && !(r > 0)) cx.add(n, path, "a ratio must be > 0 (got " + format_number(r) + ")");
  };
  if (d.kind == Distribution::Kind::fixed) {
    check_ratio(d.value);
    if (n->is_number()) out = json{{"kind", "fixed"}, {"fixed", d.value}};
  }
  for (double v : d.values) check_ratio(v);
  return d;
}

// What the observer's step sees of the measured current over the sample
// (observer.current_input, kernels/README.md "The observer step"), among
// those its step takes (kernels/observer_concept.h, current_inputs): none
// for an observer that discretizes itself, error_held only with a current
// estimate. An inherited choice it cannot take falls back to the default.
void read_current_input(Section& s, ObserverChoice& o, const ObserverChoice& base, unsigned accepted) {
  if (accepted == 0) {
    if (s.node("current_input"))
      s.issue("current_input", "this observer discretizes itself (its own step at the sample instant); the key does not apply");
    // Whatever [observer] chose: "continuous" would integrate it with the plant.
    o.current_input = DriveConfig{}.observer_current;
    return;
  }
  ObserverCurrent def = base.current_input;
  if (!(accepted & current_bit(def))) def = DriveConfig{}.observer_current;
  const std::vector<const char*> names(std::begin(kObserverCurrentNames), std::end(kObserverCurrentNames));
  const std::string name = s.choice("current_input", kObserverCurrentNames[int(def)], names);
  o.current_input = ObserverCurrent(std::find(names.begin(), names.end(), name) - names.begin());
  if (!(accepted & current_bit(o.current_input)))
    s.issue("current_input", o.current_input == ObserverCurrent::error_held
                                 ? "\"error_held\" holds the error of a current estimate, which this observer does not have"
                                 : "\"" + name + "\" is not a current input this observer's step takes");
}

// One of the observer's own keys (kernels/observer_concept.h, ObserverKey),
// read against the value it inherits.
void read_observer_key(Section& s, const ObserverKey& key, double& v) {
  const auto find = [](const std::vector<std::string>& list, const std::string& x) {
    return double(std::find(list.begin(), list.end(), x) - list.begin());
  };
  const auto pointers = [](const std::vector<std::string>& list) {
    std::vector<const char*> out;
    for (const std::string& x : list) out.push_back(x.c_str());
    return out;
  };
  switch (key.kind) {
    case KeyKind::number:
      v = s.number(key.name, v, Range{key.lo, key.hi, key.lo_open, key.hi_open});
      return;
    case KeyKind::choice: {
      const std::vector<std::string> list = choice_names(key);
      v = find(list, s.choice(key.name, std::string(choice_name(key, v)), pointers(list)));
      return;
    }
    case KeyKind::sign:
      v = double(s.integer(key.name, (long long)v, -1, 1));
      if (s.has(key.name) && v == 0) s.issue(key.name, "must be -1 or +1");
      return;
    case KeyKind::number_or_name: {
      // A name is -1 - its index; 0 (never given) leaves the choice to the observer's rules.
      const toml::node* n = s.node(key.name);
      if (n && n->is_string()) {
        const std::vector<std::string> list = choice_names(key);
        v = -1 - find(list, s.choice(key.name, list.front(), pointers(list)));
      } else if (n || v > 0) {
        v = s.number(key.name, v > 0 ? v : key.value, Range{key.lo, key.hi, key.lo_open, key.hi_open});
      }
      return;
    }
    case KeyKind::hidden: return;
  }
}

// An observer's table as its rules (O::check_keys) see it.
class StudyKeyTable final : public ObserverKeyTable {
 public:
  template <class Keys>
  StudyKeyTable(Section& s, const Keys& keys, ObserverChoice& o, double a3, double psi_sq)
      : s_(s), keys_(keys.data()), n_(keys.size()), o_(o), a3_(a3), psi_sq_(psi_sq) {}
  bool given(const char* key) const override { return s_.has(key); }
  double get(const char* key) const override { return o_.keys[index(key)]; }
  void set(const char* key, double v) override {
    o_.keys[index(key)] = v;
    if (keys_[index(key)].kind != KeyKind::hidden) record(key, v);
  }
  void record(const char* key, double v) override {
    const ObserverKey& k = keys_[index(key)];
    json& out = s_.out()[key];
    if (k.kind == KeyKind::choice)
      out = std::string(choice_name(k, v));
    else if (k.kind == KeyKind::sign)
      out = int(v);
    else if (k.kind == KeyKind::number_or_name && v < 0)
      out = std::string(choice_name(k, -1 - v));
    else
      out = v;
  }
  void refuse(const char* key, const std::string& why) override { s_.issue(key, why); }
  ObserverCurrent current_input() const override { return o_.current_input; }
  void set_current_input(ObserverCurrent c) override {
    o_.current_input = c;
    s_.out()["current_input"] = kObserverCurrentNames[int(c)];
  }
  double nominal_a3() const override { return a3_; }
  double psi_sq_ref() const override { return psi_sq_; }

 private:
  std::size_t index(const char* key) const {
    for (std::size_t k = 0; k < n_; ++k)
      if (std::string_view(keys_[k].name) == key) return k;
    throw std::logic_error(std::string("an observer's rules name a key it does not declare: ") + key);
  }
  Section& s_;
  const ObserverKey* keys_;
  std::size_t n_;
  ObserverChoice& o_;
  double a3_, psi_sq_;
};

// The nominal drive an observer's rules may compute presets from.
struct NominalDrive {
  double a3, psi_sq;  // of the nominal model: a3 (4)-(5) and the reference of |psi|^2
};

// One [observer] table or [[observers]] entry: its kind, the observer's own
// keys (inherited from `base` when it is of the same family of keys,
// otherwise from the observer's defaults), its current input, its rules and
// its label.
ObserverChoice read_observer(Section& s, const ObserverChoice& base, const std::string& default_label,
                             const NominalDrive& nominal) {
  ObserverChoice o = base;
  std::vector<const char*> kinds;
  for_each_observer([&]<class O>() { kinds.push_back(O::name); });
  const std::string kind = s.choice("kind", kinds[std::size_t(base.observer)], kinds);
  o.observer = observer_index(kind);
  const ObserverKey* base_keys = nullptr;
  with_observer(base.observer, [&]<class B>() { base_keys = B::keys.data(); });
  with_observer(o.observer, [&]<class O>() {
    if (O::keys.data() != base_keys) o.keys = default_keys<O>();
    for (std::size_t k = 0; k < O::keys.size(); ++k) read_observer_key(s, O::keys[k], o.keys[k]);
    read_current_input(s, o, base, current_inputs<O>());
    if constexpr (requires(ObserverKeyTable& t) { O::check_keys(t); }) {
      StudyKeyTable t(s, O::keys, o, nominal.a3, nominal.psi_sq);
      O::check_keys(t);
    }
  });
  o.label = s.string("label", default_label);
  if ((s.has("label") || !default_label.empty()) && (o.label.empty() || o.label.find_first_of("/\\ ,\"") != std::string::npos))
    s.issue("label", "a label names files and CSV rows: non-empty, without spaces, commas, quotes or slashes");
  return o;
}

}  // namespace

// ---- the whole study -------------------------------------------------------------

namespace {

void merge_override(toml::table& into, toml::table&& from, Context& cx, const std::string& prefix) {
  for (auto&& [k, v] : from) {
    const std::string key(k.str());
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    toml::node* existing = into.get(key);
    // Dotted keys merge into the study's tables; an inline table is a value
    // (a distribution, a grid range) and replaces what was there.
    if (v.is_table() && !v.as_table()->is_inline() && existing && existing->is_table()) {
      merge_override(*existing->as_table(), std::move(*v.as_table()), cx, path);
    } else if (v.is_table() && existing && !existing->is_table() && !existing->is_array()) {
      cx.add(&v, path, "cannot override: the study has a value, not a table, here");
    } else {
      v.visit([&](auto&& concrete) { into.insert_or_assign(key, std::move(concrete)); });
    }
  }
}

// The entry of [[observers]] or [[sweep]] (`name`) named by an index (from
// 0, as in error messages) or, for an observer, by its label; its default
// label is "observer<K+1>", as read_observer gives.
toml::table* array_entry(toml::table& root, const std::string& name, const std::string& which, std::string& path,
                         std::string& error) {
  const bool observers = name == "observers";
  toml::array* list = root.get(name) ? root.get(name)->as_array() : nullptr;
  if (!list || list->empty()) {
    error = "the study has no [[" + name + "]] entries (for a single [" + (observers ? "observer" : name) +
            "] table use " + (observers ? "observer" : name) + ".KEY)";
    return nullptr;
  }
  const bool numeric = !which.empty() && which.find_first_not_of("0123456789") == std::string::npos;
  if (!numeric && !observers) {
    error = "a [[" + name + "]] entry is named by its index: " + name + "[K].key, K from 0";
    return nullptr;
  }
  std::string labels;
  for (std::size_t k = 0; k < list->size(); ++k) {
    toml::table* t = (*list)[k].as_table();
    if (!t) continue;
    const std::string label = t->get("label") && t->get("label")->is_string()
                                  ? t->get("label")->value<std::string>().value()
                                  : "observer" + std::to_string(k + 1);
    labels += (labels.empty() ? "" : ", ") + label;
    if (numeric ? which.size() < 6 && std::stoul(which) == k : label == which) {
      path = name + "[" + std::to_string(k) + "]";
      return t;
    }
  }
  error = numeric ? "no " + name + "[" + which + "]: the study has " + std::to_string(list->size()) +
                        " entries, numbered from 0"
                  : "no observer labelled '" + which + "' (labels: " + labels + ")";
  return nullptr;
}

// toml++ 3.3.0 (Debian 12) reaches __builtin_unreachable() when it asks
// whether one of these code points is whitespace, which it does outside
// strings and comments and after a backslash in a multi-line string: its
// generated table has no case for them (marzer/tomlplusplus#190, #295; found
// by tests/fuzz). Undefined behaviour is no answer to a user's file, so they
// are refused, anywhere, before the parser sees them; a string can still
// hold one as an escape (backslash-u and four hex digits).
bool toml_cannot_classify(char32_t c) {
  return (c >= 0xA1 && c <= 0x499) || (c >= 0x2C5E && c <= 0x2FFF) || (c >= 0x3001 && c <= 0x3057) ||
         (c >= 0xFB26 && c <= 0xFEFE);
}

std::optional<StudyIssue> unparseable_character(const std::string& text, const std::string& source) {
  const auto cont = [&](std::size_t i) { return i < text.size() && (static_cast<unsigned char>(text[i]) & 0xC0) == 0x80; };
  int line = 1, column = 1;
  for (std::size_t i = 0; i < text.size(); ++column) {
    const unsigned char b = static_cast<unsigned char>(text[i]);
    // A byte that starts no 2- or 3-byte sequence is ASCII or invalid UTF-8,
    // which the parser reports itself.
    char32_t c = b < 0x80 ? b : 0;
    std::size_t n = 1;
    if (b >= 0xC0 && b < 0xE0 && cont(i + 1)) {
      c = char32_t(b & 0x1F) << 6 | char32_t(text[i + 1] & 0x3F);
      n = 2;
    } else if (b >= 0xE0 && b < 0xF0 && cont(i + 1) && cont(i + 2)) {
      c = char32_t(b & 0x0F) << 12 | char32_t(text[i + 1] & 0x3F) << 6 | char32_t(text[i + 2] & 0x3F);
      n = 3;
    }
    if (toml_cannot_classify(c)) {
      char code[16];
      std::snprintf(code, sizeof code, "U+%04X", unsigned(c));
      return StudyIssue{source, line, column, "",
                        std::string("character ") + code +
                            " refused: the TOML library (toml++ 3.3) has undefined behaviour on U+00A1-U+0499, "
                            "U+2C5E-U+2FFF, U+3001-U+3057 and U+FB26-U+FEFE; in a string write it as \\u" +
                            (code + 2)};
    }
    if (b == '\n') ++line, column = 0;
    i += n;
  }
  return std::nullopt;
}

// Where to blame a problem of the study as a whole: the first of `keys` the
// study sets (a key's own line), else the file.
std::pair<const toml::node*, std::string> first_given(const toml::table& root, std::initializer_list<const char*> keys) {
  for (const char* k : keys)
    if (const toml::node* n = root.at_path(k).node()) return {n, k};
  return {nullptr, *keys.begin()};
}

std::string format_seconds(double s) {
  if (s < 3600) return format_number(std::round(s)) + " s";
  if (s < 86400 * 3) return format_number(std::round(s / 360) / 10) + " h";
  if (s < 86400 * 365 * 3) return format_number(std::round(s / 8640) / 10) + " days";
  return format_number(std::round(s / (86400 * 365 * 0.1)) / 10) + " years";
}

std::string format_bytes(double b) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (b >= 1000 && u < 6) b /= 1000, ++u;
  return format_number(std::round(b * 10) / 10) + " " + units[u];
}

// One core's rate of the default study with the default lanes (double x8),
// half the README's two-core figure: only for the estimate in the message.
// The bound is on instance-steps, so a study validates alike on every machine.
constexpr double kInstanceStepsPerCoreSecond = 5.1e7;
constexpr double kMaxInstanceSteps = 1e14;

// A run that would take absurdly long, or hold more than this machine's memory.
void check_size(Context& cx, const toml::table& root, const Study& st) {
  const double cells = double(st.grid_speed.size()) * double(st.grid_torque.size());
  const double per_cell = double(st.samples) * double(st.observers.size()) + 1;  // + the sensored run
  const double instance_steps = cells * per_cell * double(st.steps);
  const auto rough = [](double x) {  // an estimate's digits
    std::ostringstream o;
    o.precision(3);
    o << x;
    return o.str();
  };
  if (instance_steps > kMaxInstanceSteps) {
    const auto [node, key] = first_given(root, {"mc.samples", "run.duration", "grid"});
    const double cores = std::max(1u, std::thread::hardware_concurrency());
    cx.add(node, key,
           "absurd size: " + format_number(cells) + " cells x (" + std::to_string(st.samples) + " samples x " +
               std::to_string(st.observers.size()) + " observers + 1 sensored) x " + std::to_string(st.steps) +
               " steps = " + rough(instance_steps) + " instance-steps (> " + rough(kMaxInstanceSteps) +
               "): about " + format_seconds(instance_steps / (kInstanceStepsPerCoreSecond * cores)) +
               " on this machine's " + format_number(cores) + " cores at " +
               rough(kInstanceStepsPerCoreSecond) + " instance-steps/s per core");
  }
  const double bytes = estimated_run_bytes(st);
  const double memory = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE));
  if (memory > 0 && bytes > memory) {
    const auto [node, key] = first_given(root, {"mc.samples", "grid"});
    cx.add(node, key,
           "beyond memory: " + std::to_string(st.samples) + " samples x " + std::to_string(st.observers.size()) +
               " observers per cell over " + format_number(cells) + " cells need about " + format_bytes(bytes) +
               ", more than this machine's " + format_bytes(memory));
  }
}

// The machines and values the uncertainty can draw: every drawn value must
// be one its nominal key accepts, and every drawn machine a possible one.
void check_draws(Context& cx, const toml::table& root, const Study& st) {
  const auto blame = [&](Quantity q) {
    const std::string key = std::string("uncertainty.") + quantity_key(q);
    return std::pair<const toml::node*, std::string>{root.at_path(key).node(), key};
  };
  const auto given = [&](Quantity q) { return st.uncertainty[int(q)].kind != Distribution::Kind::none; };
  for (int qi = 0; qi < kQuantityCount; ++qi) {
    const Quantity q = Quantity(qi);
    if (is_ratio_quantity(q) || q == Quantity::temperature || !given(q)) continue;
    const DrawRange r = draw_range(st, q);
    const Range allowed = additive_range(q);
    if (!std::isfinite(r.lo) || !std::isfinite(r.hi) || !allowed.contains(r.lo) || !allowed.contains(r.hi)) {
      const auto [node, key] = blame(q);
      cx.add(node, key, "draws reach [" + format_number(r.lo) + ", " + format_number(r.hi) + "], but " +
                            quantity_key(q) + " " + allowed.describe() + "; narrow the distribution or move the nominal");
    }
  }
  const DrawRange t = draw_range(st, Quantity::temperature);
  const double heat_lo = 1 + st.copper_alpha * t.lo, heat_hi = 1 + st.copper_alpha * t.hi;
  if (!(heat_lo > 0) || !std::isfinite(heat_hi)) {
    const auto [node, key] = blame(Quantity::temperature);
    cx.add(node, key, "a copper temperature error of " + format_number(t.lo) + " K scales Rs and Rr by 1 + copper_alpha*dT = " +
                          format_number(heat_lo) + ": the resistances would be <= 0");
    return;
  }
  // The extreme machines: sigma = 1 - Lm^2/(Ls*Lr) is smallest at the largest
  // Lm and the smallest leakages; the other parameters at either end.
  SampleDraw low{}, high{};
  for (int qi = 0; qi < kQuantityCount; ++qi) {
    const DrawRange r = draw_range(st, Quantity(qi));
    low.q[qi] = r.lo;
    high.q[qi] = r.hi;
  }
  SampleDraw tight = low;
  tight.q[int(Quantity::Lm)] = high.q[int(Quantity::Lm)];
  for (const SampleDraw* d : {&low, &high, &tight}) {
    const MachineParams<double> m = drawn_machine(st, *d);
    const struct {
      const char* name;
      double value;
      Quantity q;  // the distribution to blame
    } params[] = {{"Rs", m.Rs, Quantity::Rs},       {"Rr", m.Rr, Quantity::Rr},       {"Lm", m.Lm, Quantity::Lm},
                  {"Ls", m.Ls, Quantity::Lsigma_s}, {"Lr", m.Lr, Quantity::Lsigma_r}, {"J", m.J, Quantity::J}};
    for (const auto& [name, v, q] : params)
      if (!(v > 0) || !std::isfinite(v)) {
        const auto [node, key] = blame(given(q) ? q : Quantity::Lm);
        return cx.add(node, key, std::string("a drawn machine has ") + name + " = " + format_number(v) +
                                     " p.u.: every drawn parameter must stay finite and > 0");
      }
    if (m.Lm * m.Lm >= m.Ls * m.Lr) {
      const Quantity q = given(Quantity::Lm) ? Quantity::Lm : given(Quantity::Lsigma_s) ? Quantity::Lsigma_s : Quantity::Lsigma_r;
      const auto [node, key] = blame(q);
      return cx.add(node, key, "a drawn machine is impossible: Lm^2 >= Ls*Lr (Lm = " + format_number(m.Lm) +
                                   ", Ls = " + format_number(m.Ls) + ", Lr = " + format_number(m.Lr) +
                                   " p.u., Lm x" + format_number(d->q[int(Quantity::Lm)]) + ", leakages x" +
                                   format_number(d->q[int(Quantity::Lsigma_s)]) + " and x" +
                                   format_number(d->q[int(Quantity::Lsigma_r)]) + ")");
    }
  }
}

}  // namespace

namespace {

// The study document: the file (or the given text) parsed as TOML.
toml::table read_document(const std::string& path, const std::optional<std::string>& text) {
  toml::table root;
  try {
    std::string doc;
    if (text) {
      doc = *text;
    } else {
      // A directory opens as an empty stream on Linux, which would parse as
      // the empty study (every default).
      std::error_code ec;
      if (std::filesystem::is_directory(path, ec))
        throw StudyError({StudyIssue{path, 0, 0, "", "is a directory, not a study file"}});
      std::ifstream in(path, std::ios::binary);
      if (!in) throw StudyError({StudyIssue{path, 0, 0, "", "cannot open the study file"}});
      std::stringstream buf;
      buf << in.rdbuf();
      doc = buf.str();
    }
    if (std::optional<StudyIssue> bad = unparseable_character(doc, path)) throw StudyError({*bad});
    root = toml::parse(doc, path);
  } catch (const toml::parse_error& e) {
    const toml::source_region& r = e.source();
    throw StudyError({StudyIssue{r.path ? *r.path : path, int(r.begin.line), int(r.begin.column), "",
                                 "TOML syntax error: " + std::string(e.description())}});
  }
  return root;
}

// --set KEY=VALUE: parsed as the TOML line `KEY = VALUE`, so dotted keys and
// every TOML value type work, and each value keeps its own source region.
void apply_overrides(toml::table& root, const std::vector<std::string>& overrides, Context& cx, json& recorded) {
  recorded = json::array();
  for (std::size_t k = 0; k < overrides.size(); ++k) {
    const std::string& o = overrides[k];
    const std::string src = "--set[" + std::to_string(k + 1) + "]";
    recorded.push_back(o);
    const std::size_t eq = o.find('=');
    if (eq == std::string::npos || eq == 0) {
      cx.issues.push_back({src, 1, 1, "", "expected KEY=VALUE, got '" + o + "'"});
      continue;
    }
    if (std::optional<StudyIssue> bad = unparseable_character(o, src)) {
      cx.issues.push_back(*bad);
      continue;
    }
    // One key, one value: a line break would let an override add whole tables.
    if (const std::size_t nl = o.find_first_of("\r\n"); nl != std::string::npos) {
      cx.issues.push_back({src, 1, int(nl) + 1, o.substr(0, eq), "a --set is one line: KEY=VALUE without line breaks"});
      continue;
    }
    std::string key = o.substr(0, eq);
    toml::table* into = &root;
    std::string prefix;
    // observers[K].key or observers[LABEL].key: one entry of [[observers]],
    // sweep[K].key one of [[sweep]] (TOML's dotted keys cannot index an array).
    const std::string array = key.rfind("observers[", 0) == 0 ? "observers" : key.rfind("sweep[", 0) == 0 ? "sweep" : "";
    if (!array.empty()) {
      const std::size_t close = key.find(']');
      if (close == std::string::npos || close + 1 >= key.size() || key[close + 1] != '.') {
        cx.issues.push_back({src, 1, 1, key,
                             array == "observers" ? "expected observers[K].key or observers[LABEL].key"
                                                  : "expected sweep[K].key"});
        continue;
      }
      std::string error;
      into = array_entry(root, array, key.substr(array.size() + 1, close - array.size() - 1), prefix, error);
      if (!into) {
        cx.issues.push_back({src, 1, 1, key, error});
        continue;
      }
      key = key.substr(close + 2);
    }
    try {
      toml::table t = toml::parse(key + " = " + o.substr(eq + 1), src);
      merge_override(*into, std::move(t), cx, prefix);
    } catch (const toml::parse_error& e) {
      cx.issues.push_back({src, 1, int(e.source().begin.column), o.substr(0, eq),
                           "not a TOML value: " + std::string(e.description()) +
                               " (strings need quotes: --set observer.kind='\"nafo\"')"});
    }
  }

}

// One reader per section of the study, in the order the sections depend
// on each other (the machine before the control, the control before the
// observers, [uncertainty] before [run]); each fills the Study and its
// resolved copy, and reports problems to the context.
struct StudyReader {
  Context& cx;
  toml::table& root;
  Section& top;
  json& R;
  Study& st;
  const std::string& path;
  double step_at_s = 0;          // uncertainty.step_at (s), converted once [run] has Ts
  std::vector<std::unique_ptr<toml::node>> made_{};  // nodes of values the reader made (a sweep's range)
  std::vector<ObserverChoice> unswept_{};           // the observers before [[sweep]] replaced them (if it did)
  std::optional<Nameplate> plate_{};                // [machine.nameplate], when complete
  int pole_pairs_ = 2;
  double power_base_ = 0;                           // W; 0: unknown (a p.u. machine without a base)

  // [study]
  void read_study() {
    Section s = top.sub("study");
    // The name becomes a directory (out/<name>) and a file prefix: a safe
    // alphabet, never "." or "..", no control characters. A file name
    // outside it gives its safe spelling as the default.
    const auto safe_char = [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '.';
    };
    std::string stem = std::filesystem::path(path).stem().string();
    for (char& c : stem)
      if (!safe_char(c)) c = '_';
    if (stem.empty() || stem[0] == '.') stem = "study";
    st.name = s.string("name", stem);
    if (st.name.empty() || st.name.size() > 100 || st.name[0] == '.' ||
        !std::all_of(st.name.begin(), st.name.end(), safe_char))
      s.issue("name", "the name becomes a directory: 1 to 100 letters, digits, '_', '-' or '.', not starting with '.'");
    read_keys(s, schema::study_section("study"), st);
    s.finish();
  }

  // [machine.nameplate]: true, with plate_ set, when it is complete and
  // consistent (its pole pairs from machine.pole_pairs or its speed).
  bool read_nameplate(Section& s, const schema::SectionSchema<Study>& K) {
    Section plate = s.sub("nameplate");
    Nameplate n;
    bool complete = true;
    const auto need = [&](const char* key) {
      if (!plate.has(key)) {
        plate.issue(key, "a nameplate needs its rated voltage, current, frequency, power and speed");
        complete = false;
      }
      return plate.number(key, 0, K.key(std::string("nameplate.") + key).range);
    };
    n.voltage = need("voltage");
    n.current = need("current");
    n.frequency = need("frequency");
    n.power = need("power");
    n.speed = need("speed");
    plate.finish();
    if (!complete || !(n.voltage > 0 && n.current > 0 && n.frequency > 0 && n.power > 0 && n.speed > 0)) return false;
    const int implied = pole_pairs_of(n.frequency, n.speed);
    n.pole_pairs = s.has("pole_pairs") ? int(read_key(s, K.key("pole_pairs")).get<long long>()) : implied;
    if (n.pole_pairs < 1 || n.speed >= 60 * n.frequency / n.pole_pairs) {
      plate.issue("speed", "rated speed " + format_number(n.speed) + " rpm is not below the synchronous speed " +
                               (n.pole_pairs >= 1 ? format_number(60 * n.frequency / n.pole_pairs) + " rpm (60 f/p)"
                                                  : format_number(60 * n.frequency) + " rpm of one pole pair"));
      return false;
    }
    plate_ = n;
    return true;
  }

  // [machine]
  void read_machine() {
    Section s = top.sub("machine");
    const schema::SectionSchema<Study>& K = schema::study_section("machine");
    const bool si = read_key(s, K.key("units")) == 1;
    const std::string units = si ? "si" : "pu";
    Section base = s.sub("base");
    // Bounded so omega_b, and every time converted with it, stays finite.
    const schema::Key<Study>& frequency = K.key("base.frequency");
    double f_base = frequency.value.get<double>(), z_base = 1, p_base = 0;
    const auto base_number = [&](const char* key, double def) {
      return base.number(key, def, K.key(std::string("base.") + key).range);
    };
    int pole_pairs_default = 2;
    if (s.has("nameplate")) {
      for (const char* k : {"frequency", "voltage", "current", "impedance", "power"})
        if (base.has(k)) {
          base.issue(k, "the nameplate sets the base: give [machine.base] or [machine.nameplate], not both");
          base.node(k);  // reported once, not again as unknown
        }
      if (read_nameplate(s, K)) {
        const PerUnitBase b = per_unit_base(*plate_);
        f_base = plate_->frequency;
        z_base = b.impedance;
        p_base = b.power;
        pole_pairs_default = plate_->pole_pairs;
      }
    } else if (units == "si") {
      f_base = base.number("frequency", f_base, frequency.range);
      const bool has_z = base.has("impedance");
      const double u_b = base_number("voltage", 0);
      const double i_b = base_number("current", 0);
      z_base = base_number("impedance", (u_b > 0 && i_b > 0) ? u_b / i_b : 0);
      if (!has_z && !(u_b > 0 && i_b > 0)) s.issue("base", "SI units need base.impedance, or base.voltage and base.current");
      if (!(z_base > 0)) z_base = 1;
      base.out()["impedance"] = z_base;
      // Table I's P_b = U_b * I_b (400 V x 19 A = 7.6 kW).
      p_base = base_number("power", u_b * i_b);
      if (base.has("power") || p_base > 0) base.out()["power"] = p_base;
    } else {
      f_base = base.number("frequency", f_base, frequency.range);
      // A p.u. machine's base power only converts torques in N m ([grid]).
      const double u_b = base_number("voltage", 0), i_b = base_number("current", 0);
      p_base = base_number("power", u_b * i_b);
      base.node("impedance");
    }
    base.finish();
    const double omega_b = 2 * 3.14159265358979323846 * f_base;
    st.omega_base = omega_b;
    const MachineParams<double> pu = table1_pu();
    // SI: R in ohm -> R/Z_b; L in henry -> omega_b*L/Z_b. Defaults stay p.u.
    const double r_scale = units == "si" ? 1.0 / z_base : 1.0, l_scale = units == "si" ? omega_b / z_base : 1.0;
    // In p.u. within a few orders of a real machine's (Table I: R ~ 0.03,
    // L ~ 2): outside, the drive's model is not a machine, and finite
    // absurd values ran to all-NaN maps.
    auto param = [&](const char* key, double pu_default, double scale) {
      const double lo = K.key(key).range.lo, hi = K.key(key).range.hi;
      const double given = s.number(key, pu_default / scale, positive());
      const double pu = given * scale;
      // An SI value over an extreme base can leave the double range in p.u.
      if (!(pu > 0) || !std::isfinite(pu)) {
        s.issue(key, "is " + format_number(pu) + " in p.u. with this base: give a base that keeps it finite and > 0");
        return pu_default;
      }
      if (!(pu >= lo && pu <= hi)) {
        s.issue(key, "is " + format_number(pu) + " p.u., outside " + format_number(lo) + " .. " + format_number(hi) +
                         " p.u. (Table I's is " + format_number(pu_default) + ")");
        return pu_default;
      }
      return pu;
    };
    st.machine.Rs = param("Rs", pu.Rs, r_scale);
    st.machine.Rr = param("Rr", pu.Rr, r_scale);
    st.machine.Lm = param("Lm", pu.Lm, l_scale);
    st.machine.Ls = param("Ls", pu.Ls, l_scale);
    st.machine.Lr = param("Lr", pu.Lr, l_scale);
    // The pole pairs only convert an SI inertia: 1430 rpm at 50 Hz makes Table I's machine 4-pole.
    const double pole_pairs = double(read_key(s, K.key("pole_pairs"), json(pole_pairs_default)).get<long long>());
    pole_pairs_ = int(pole_pairs);
    power_base_ = p_base;
    if (units == "si" && !s.has("J")) {
      st.machine.J = pu.J;  // recorded under per_unit only: a p.u. number under units = "si" would read as kg m^2
    } else if (units == "si") {
      // J [kg m^2] -> T_M = J * omega_mb / T_b with omega_mb = omega_b / p and
      // T_b = P_b / omega_mb; the p.u. inertia is omega_b * T_M.
      const double j_si = s.number("J", 0, K.key("J").range);
      if (!(p_base > 0))
        s.issue("J", "an SI inertia (kg m^2) needs the base power: machine.base.power, or base.voltage and base.current");
      st.machine.J = p_base > 0 ? inertia_pu(j_si, {.power = p_base, .omega = omega_b}, int(pole_pairs)) : pu.J;
      if (!(st.machine.J > 0) || !std::isfinite(st.machine.J)) {
        s.issue("J", "is " + format_number(st.machine.J) + " in p.u. with this base: give a base that keeps it finite and > 0");
        st.machine.J = pu.J;
      }
    } else {
      st.machine.J = s.number("J", pu.J, K.key("J").range);  // p.u.: J = omega_b * T_M
    }
    if (plate_) {
      const PerUnitBase b = per_unit_base(*plate_);
      const RatedPoint r = rated_point(*plate_, b);
      s.out()["derived"] = {{"base",
                             {{"voltage", b.voltage},
                              {"current", b.current},
                              {"impedance", b.impedance},
                              {"power", b.power},
                              {"frequency", plate_->frequency},
                              {"torque", b.torque},
                              {"speed_rpm", b.speed_rpm}}},
                            {"rated", {{"speed", r.speed}, {"torque", r.torque}}}};
    }
    s.out()["per_unit"] = {{"Rs", st.machine.Rs}, {"Rr", st.machine.Rr}, {"Lm", st.machine.Lm},
                           {"Ls", st.machine.Ls}, {"Lr", st.machine.Lr}, {"J", st.machine.J}};
    const MachineParams<double>& m = st.machine;
    if (m.Lm * m.Lm >= m.Ls * m.Lr)
      s.issue("Lm", "impossible machine: Lm^2 >= Ls*Lr (Lm = " + format_number(m.Lm) + ", Ls = " + format_number(m.Ls) +
                        ", Lr = " + format_number(m.Lr) + " p.u.); the leakages must be positive");
    else if (m.Lm >= m.Ls || m.Lm >= m.Lr)
      s.issue("Lm", "Lm must be below Ls and Lr (negative leakage inductance)");
    s.finish();
  }

  // [control]
  void read_control() {
    Section s = top.sub("control");
    const schema::SectionSchema<Study>& K = schema::study_section("control");
    // Without a nameplate, the paper's torque limit and flux; with one, 1.2x
    // its rated torque (the paper's 0.9 at its nominal 0.74) and the flux
    // that needs the rated voltage at the rated point (kernels/control_design.h).
    double torque_limit = kPaperTorqueLimit, flux_ref = 1.0;
    if (plate_) {
      const RatedPoint rated = rated_point(*plate_, per_unit_base(*plate_));
      torque_limit = 1.2 * rated.torque;
      if (!s.has("flux_ref")) {
        flux_ref = rated_flux_sq(st.machine, rated.speed, rated.torque);
        if (!(flux_ref > 0)) {
          s.issue("flux_ref", "no flux up to 4 p.u. reaches the rated point (" + format_number(rated.speed) + ", " +
                                  format_number(rated.torque) + ") at 1 p.u. of voltage: give control.flux_ref");
          flux_ref = 1.0;
        }
      }
    }
    // Table II's gains (or the designed ones) are every gain's default, the
    // speed PI's limit from the torque limit in this machine's inductances.
    st.control = paper_control(st.machine);
    st.control.x21_ref = flux_ref;
    st.control.speed.limit = x12_limit_of_torque(torque_limit, st.machine);
    read_keys(s, K, st, [&](const std::string& key) {
      if (key == "gains") {
        if (read_key(s, K.key(key), json(plate_ ? "designed" : "table2")) == 1) design_control(s, torque_limit, flux_ref);
      } else if (key == "torque_limit") {
        // The torque limit enters the speed PI as a limit on x12* in the model's inductances.
        st.control.speed.limit = x12_limit_of_torque(read_key(s, K.key(key), json(torque_limit)).get<double>(), st.machine);
      } else if (key == "current_feedback") {
        st.base_config.controller_uses_estimated_current = read_key(s, K.key(key)) == 1;
      }
    });
    s.finish();
  }

  // control.gains = "designed": the rule for this machine and run.Ts (read
  // properly by read_run; a bad one is reported there, the default used here).
  void design_control(Section& s, double torque_limit, double flux_ref) {
    double ts = st.Ts_s;
    if (const toml::table* run = root["run"].as_table())
      if (const toml::node* t = run->get("Ts"); t && t->is_number()) {
        const double given = t->value<double>().value_or(NAN);
        if (schema::study_section("run").key("Ts").range.contains(given)) ts = given;
      }
    st.control = designed_control(st.machine, ts * st.omega_base, torque_limit, flux_ref);
    for (const PiGains<double>* g : {&st.control.x12, &st.control.flux})
      if (!(g->kp > 0)) {
        s.issue("gains", "the rule's bandwidth (0.1/Ts = " + format_number(0.1 / (ts * st.omega_base)) +
                             " p.u.) is below this machine's own " + (g == &st.control.x12 ? "current" : "flux") +
                             " loop: give the PI gains");
        return;
      }
  }

  // [observer] and [[observers]], then [[sweep]]
  void read_observers() {
    ObserverChoice base;
    base.observer = observer_index(FullOrderAfo::name);
    base.keys = default_keys<FullOrderAfo>();
    const ObserverChoice default_base = base;
    Section s = top.sub("observer");
    const NominalDrive nominal{coefficients(st.machine).a3, st.control.x21_ref};
    base = read_observer(s, base, "", nominal);
    s.finish();
    // Each observer's table, for the sweeps that read it again.
    std::vector<ObserverEntry> entries;
    const toml::node* list = top.node("observers");
    if (!list) {
      if (base.label.empty()) with_observer(base.observer, [&]<class O>() { base.label = O::name; });
      R["observer"]["label"] = base.label;
      st.observers.push_back(base);
      entries.push_back({s.where() ? s.where()->as_table() : nullptr, "observer", "", R["observer"], default_base});
    } else if (const toml::array* a = list->as_array(); a && a->is_array_of_tables() && !a->empty()) {
      json& out = R["observers"] = json::array();
      for (std::size_t k = 0; k < a->size(); ++k) {
        out.push_back(json::object());
        const std::string path = "observers[" + std::to_string(k) + "]", default_label = "observer" + std::to_string(k + 1);
        Section e(cx, (*a)[k].as_table(), path, out.back());
        ObserverChoice o = read_observer(e, base, default_label, nominal);
        e.finish();
        for (const ObserverChoice& prev : st.observers)
          if (prev.label == o.label) e.issue("label", "duplicate observer label '" + o.label + "'");
        st.observers.push_back(o);
        entries.push_back({(*a)[k].as_table(), path, default_label, out.back(), base});
      }
    } else {
      cx.add(list, "observers", "expected an array of tables ([[observers]]) with at least one entry");
      return;
    }
    read_sweeps(nominal, entries);
  }

  struct ObserverEntry {
    const toml::table* table;
    std::string path, default_label;
    json resolved;        // its keys as read
    ObserverChoice base;  // what it inherits
  };

  // One [[sweep]]: the observer it expands, the keys it moves together and
  // their values, one tuple (and one label suffix) per expanded observer.
  struct SweepSpec {
    std::size_t entry = 0;
    std::vector<std::string> keys;
    std::vector<std::vector<Section::Given>> values;  // per value: one per key
    std::vector<std::string> suffix;                  // per value
    std::vector<std::string> text;                    // per value: "k_c = 4, c_alpha = 0.5"
    bool labelled = false;                            // suffix: the labels given
  };

  // [[sweep]]: each observer a sweep names is replaced by one observer per
  // value (several sweeps of one observer: their product), read from its
  // table with the swept keys given, so every key's range and every rule of
  // the observer applies to each value.
  void read_sweeps(const NominalDrive& nominal, const std::vector<ObserverEntry>& entries) {
    const toml::node* n = top.node("sweep");
    if (!n) return;
    std::vector<const toml::table*> tables;
    std::vector<std::string> paths;
    json& out = R["sweep"];
    if (const toml::array* a = n->as_array(); a && a->is_array_of_tables() && !a->empty()) {
      for (std::size_t k = 0; k < a->size(); ++k)
        tables.push_back((*a)[k].as_table()), paths.push_back("sweep[" + std::to_string(k) + "]");
      out = json::array();
    } else if (const toml::table* t = n->as_table()) {
      tables.push_back(t), paths.push_back("sweep");
    } else {
      return cx.add(n, "sweep", "expected a table [sweep] or an array of tables [[sweep]], got " + type_name(*n));
    }
    std::vector<SweepSpec> sweeps;
    for (std::size_t k = 0; k < tables.size(); ++k) {
      json& o = out.is_array() ? (out.push_back(json::object()), out.back()) : out;
      if (std::optional<SweepSpec> w = read_sweep(tables[k], paths[k], o, entries)) sweeps.push_back(std::move(*w));
    }
    if (sweeps.size() != tables.size()) return;
    // The expansion, observer by observer in the study's order.
    struct Variant {
      std::map<std::string, Section::Given> given;
      std::string label, text;
    };
    std::vector<ObserverChoice> expanded;
    json resolved = json::array();
    for (std::size_t e = 0; e < entries.size(); ++e) {
      std::vector<Variant> variants{{{}, st.observers[e].label, ""}};
      for (std::size_t w = 0; w < sweeps.size(); ++w) {
        const SweepSpec& sw = sweeps[w];
        if (sw.entry != e) continue;
        std::vector<Variant> next;
        for (const Variant& v : variants)
          for (std::size_t i = 0; i < sw.values.size(); ++i) {
            Variant x = v;
            for (std::size_t q = 0; q < sw.keys.size(); ++q) {
              if (x.given.count(sw.keys[q]))
                cx.add(tables[w], paths[w] + ".key", "'" + sw.keys[q] + "' of observer '" + st.observers[e].label +
                                                         "' is swept by an earlier [[sweep]] too");
              x.given[sw.keys[q]] = sw.values[i][q];
            }
            // Given labels name the observer; a further sweep of it appends its own.
            x.label = sw.labelled && x.text.empty() ? sw.suffix[i] : x.label + "_" + sw.suffix[i];
            x.text += (x.text.empty() ? "" : ", ") + sw.text[i];
            next.push_back(std::move(x));
          }
        variants = std::move(next);
      }
      for (const Variant& v : variants) {
        if (v.given.empty()) {
          expanded.push_back(st.observers[e]);
          resolved.push_back(entries[e].resolved);
          continue;
        }
        json o = json::object();
        Section sec(cx, entries[e].table, entries[e].path, o);
        for (const auto& [key, g] : v.given) sec.give(key, g);
        ObserverChoice c = read_observer(sec, entries[e].base, entries[e].default_label, nominal);
        sec.finish();
        c.label = o["label"] = v.label;
        o["swept"] = v.text;
        expanded.push_back(std::move(c));
        resolved.push_back(std::move(o));
      }
    }
    for (std::size_t i = 0; i < expanded.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (expanded[i].label == expanded[j].label)
          cx.add(n, "sweep", "two observers are labelled '" + expanded[i].label + "' after the sweeps (give labels = [...])");
    unswept_ = std::move(st.observers);
    st.observers = std::move(expanded);
    R["observers"] = std::move(resolved);
  }

  std::optional<SweepSpec> read_sweep(const toml::table* t, const std::string& path, json& o,
                                      const std::vector<ObserverEntry>& entries) {
    Section e(cx, t, path, o);
    SweepSpec w;
    const std::size_t issues_before = cx.issues.size();
    // The observer: named by its label, or the study's only one.
    const std::string label = e.string("observer", "");
    if (label.empty() && entries.size() > 1) {
      e.issue("observer", "missing: the study has " + std::to_string(entries.size()) +
                              " observers; name the one to sweep (observer = \"LABEL\")");
    } else {
      bool found = false;
      for (std::size_t k = 0; k < entries.size() && !found; ++k)
        if (label.empty() || st.observers[k].label == label) w.entry = k, found = true;
      if (!found) {
        std::string labels;
        for (const ObserverChoice& c : st.observers) labels += (labels.empty() ? "" : ", ") + c.label;
        e.issue("observer", "no observer labelled '" + label + "' (labels: " + labels + ")");
      }
    }
    if (cx.issues.size() != issues_before) return std::nullopt;
    const ObserverChoice& target = st.observers[w.entry];
    // The keys: one name or a list moved together, each a key of the observer's kind.
    const toml::node* kn = e.node("key");
    std::vector<const toml::node*> key_nodes;
    if (!kn)
      e.issue("key", "missing: a sweep needs key (an observer key, or a list of keys moved together) and values");
    else if (const toml::array* a = kn->as_array())
      for (const toml::node& x : *a) key_nodes.push_back(&x);
    else
      key_nodes.push_back(kn);
    if (kn && key_nodes.empty()) cx.add(kn, path + ".key", "empty list of keys");
    with_observer(target.observer, [&]<class O>() {
      for (const toml::node* x : key_nodes) {
        const std::optional<std::string> v = x->value<std::string>();
        const int k = v ? key_index(O::keys, *v) : -1;
        if (!v) {
          cx.add(x, path + ".key", "expected an observer key (a string), got " + type_name(*x));
        } else if (k < 0 || O::keys[std::size_t(k)].kind == KeyKind::hidden) {
          std::string names;
          for (const ObserverKey& key : O::keys)
            if (key.kind != KeyKind::hidden) names += (names.empty() ? "" : ", ") + std::string(key.name);
          cx.add(x, path + ".key", "'" + *v + "' is not a key of observer '" + target.label + "' (kind \"" + O::name +
                                       "\"; its keys: " + names + ")");
        } else if (std::find(w.keys.begin(), w.keys.end(), *v) != w.keys.end()) {
          cx.add(x, path + ".key", "'" + *v + "' is listed twice");
        } else {
          w.keys.push_back(*v);
        }
      }
    });
    o["key"] = w.keys;
    if (cx.issues.size() != issues_before) return std::nullopt;
    // The values: a list (of tuples for several keys), or { from, to, steps }.
    const std::size_t nk = w.keys.size();
    const toml::node* vn = e.node("values");
    const auto value_text = [](const toml::node& x) {
      return x.is_string() ? x.value<std::string>().value_or("") : format_number(x.value<double>().value_or(0));
    };
    if (!vn) {
      e.issue("values", "missing: a sweep needs values (a list, or { from, to, steps })");
    } else if (const toml::array* a = vn->as_array()) {
      for (std::size_t i = 0; i < a->size(); ++i) {
        const std::string at = path + ".values[" + std::to_string(i) + "]";
        const toml::node& x = (*a)[i];
        std::vector<Section::Given> tuple;
        if (nk == 1 && !x.is_array()) {
          tuple.push_back({&x, at});
        } else if (const toml::array* xs = x.as_array(); xs && xs->size() == nk) {
          for (std::size_t q = 0; q < nk; ++q) tuple.push_back({&(*xs)[q], at + "[" + std::to_string(q) + "]"});
        } else {
          cx.add(&x, at, nk == 1 ? "expected a value of " + w.keys[0] + ", got a list"
                                 : "expected a list of " + std::to_string(nk) + " values (one per key), got " +
                                       (xs ? "a list of " + std::to_string(xs->size()) : type_name(x)));
          continue;
        }
        for (const Section::Given& g : tuple)
          if (!g.value->is_number() && !g.value->is_string() && !g.value->is_boolean())
            cx.add(g.value, g.path, "expected a number or a name, got " + type_name(*g.value));
        w.values.push_back(std::move(tuple));
      }
      if (a->empty()) cx.add(vn, path + ".values", "empty list of values");
    } else if (const toml::table* r = vn->as_table()) {
      // From and to: a number each, or for several keys a list of one per key.
      json ignored;
      Section g(cx, r, path + ".values", ignored);
      const long long steps = g.integer("steps", 0, 1, 1000);
      std::vector<double> from(nk, 0), to(nk, 0);
      for (const char* end : {"from", "to"}) {
        std::vector<double>& v = std::string(end) == "from" ? from : to;
        const toml::node* x = g.node(end);
        const toml::array* xs = x ? x->as_array() : nullptr;
        if (!x) {
          g.issue(end, "missing: a range of values needs from, to and steps");
        } else if (nk == 1 && x->is_number()) {
          v[0] = x->value<double>().value_or(0);
        } else if (xs && xs->size() == nk && std::all_of(xs->begin(), xs->end(), [](const toml::node& y) { return y.is_number(); })) {
          for (std::size_t q = 0; q < nk; ++q) v[q] = (*xs)[q].value<double>().value_or(0);
        } else {
          cx.add(x, path + ".values." + end, nk == 1 ? "expected a number" : "expected a list of " + std::to_string(nk) + " numbers (one per key)");
        }
        for (double y : v)
          if (!std::isfinite(y)) cx.add(x, path + ".values." + end, "must be finite");
      }
      if (!r->get("steps")) g.issue("steps", "missing: a range of values needs from, to and steps");
      g.finish();
      for (long long i = 0; i < steps && cx.issues.size() == issues_before; ++i) {
        std::vector<Section::Given> tuple;
        for (std::size_t q = 0; q < nk; ++q) {
          const double y = steps == 1 ? from[q] : from[q] + (to[q] - from[q]) * double(i) / double(steps - 1);
          made_.push_back(std::make_unique<toml::value<double>>(y));
          cx.made_from[made_.back().get()] = vn;
          tuple.push_back({made_.back().get(), path + ".values"});
        }
        w.values.push_back(std::move(tuple));
      }
    } else {
      cx.add(vn, path + ".values", "expected a list or a table { from, to, steps }, got " + type_name(*vn));
    }
    // Labels: given, or "<key>=<value>" joined by "_" after the observer's.
    const toml::node* ln = e.node("labels");
    const toml::array* la = ln ? ln->as_array() : nullptr;
    if (ln && (!la || la->size() != w.values.size()))
      cx.add(ln, path + ".labels", "expected a list of " + std::to_string(w.values.size()) + " labels, one per value");
    for (std::size_t i = 0; i < w.values.size(); ++i) {
      std::string suffix, text;
      for (std::size_t q = 0; q < nk; ++q) {
        suffix += (q ? "_" : "") + w.keys[q] + "=" + value_text(*w.values[i][q].value);
        // The titles' text: four significant digits (the manifest has the value itself).
        const toml::node& x = *w.values[i][q].value;
        std::ostringstream shown;
        shown << std::setprecision(4) << x.value<double>().value_or(0);
        text += (q ? ", " : "") + w.keys[q] + " = " + (x.is_string() ? value_text(x) : shown.str());
      }
      if (la && la->size() == w.values.size()) {
        const toml::node& x = (*la)[i];
        if (!x.is_string() || x.value<std::string>()->empty() ||
            x.value<std::string>()->find_first_of("/\\ ,\"") != std::string::npos)
          cx.add(&x, path + ".labels[" + std::to_string(i) + "]",
                 "a label names files and CSV rows: non-empty, without spaces, commas, quotes or slashes");
        else
          suffix = *x.value<std::string>(), w.labelled = true;
      }
      w.suffix.push_back(suffix);
      w.text.push_back(text);
    }
    // Resolved: each value (a tuple for several keys) as read, and the labels' suffixes.
    json values = json::array();
    for (const std::vector<Section::Given>& tuple : w.values) {
      json v = json::array();
      for (const Section::Given& g : tuple)
        if (g.value->is_string())
          v.push_back(g.value->value<std::string>().value_or(""));
        else if (g.value->is_boolean())
          v.push_back(g.value->value<bool>().value_or(false));
        else
          v.push_back(g.value->value<double>().value_or(0));
      values.push_back(nk == 1 ? v[0] : v);
    }
    o["values"] = std::move(values);
    o["labels"] = w.suffix;
    e.finish();
    if (cx.issues.size() != issues_before) return std::nullopt;
    return w;
  }

  // [inverter], [sensors]
  void read_drive_errors() {
    // The nominal keys of the uncertain quantities read in the ranges of
    // their QuantityInfo (engine/study_schema.cpp).
    Section s = top.sub("inverter");
    st.inverter = ideal_inverter();
    read_keys(s, schema::study_section("inverter"), st);
    s.finish();
    Section n = top.sub("sensors");
    st.sensors = ideal_sensors();
    read_keys(n, schema::study_section("sensors"), st);
    n.finish();
  }

  // [uncertainty]
  void read_uncertainty() {
    Section s = top.sub("uncertainty");
    const schema::SectionSchema<Study>& K = schema::study_section("uncertainty");
    read_keys(s, K, st);
    if (s.has("step_at")) {
      step_at_s = s.number("step_at", 0.0, K.key("step_at").range);
      if (st.perturb_model)
        s.issue("step_at", "steps the machine's parameters during the run: it needs side = \"plant\" (the drive's model is set once)");
    }
    Section inv = s.sub("inverter");
    Section sen = s.sub("sensors");
    for (int q = 0; q < kQuantityCount; ++q) {
      const QuantityInfo& i = quantity_info(Quantity(q));
      const std::string key = i.key;
      const bool ratio = i.kind == QuantityInfo::Kind::ratio;
      if (i.inverter)
        st.uncertainty[q] = read_distribution(inv, key.substr(9), ratio);
      else if (i.sensor)
        st.uncertainty[q] = read_distribution(sen, key.substr(8), ratio);
      else
        st.uncertainty[q] = read_distribution(s, key, ratio);
    }
    inv.finish();
    sen.finish();
    s.finish();
  }

  // [grid]
  void read_grid() {
    Section s = top.sub("grid");
    const schema::SectionSchema<Study>& K = schema::study_section("grid");
    read_keys(s, K, st);
    // Engineering units: 1 p.u. rotor (or stator) speed is 60 f_b/p rpm and
    // f_b Hz (electrical); 1 p.u. torque is P_b p/omega_b N m.
    const int speed_unit = read_key(s, K.key("speed_unit")).get<int>();
    const int torque_unit = read_key(s, K.key("torque_unit")).get<int>();
    const double f_base = st.omega_base / (2 * std::numbers::pi);
    const double speed_per_pu = speed_unit == 1 ? 60 * f_base / pole_pairs_ : speed_unit == 2 ? f_base : 1;
    double torque_per_pu = 1;
    if (torque_unit == 1) {
      if (power_base_ > 0)
        torque_per_pu = power_base_ * pole_pairs_ / st.omega_base;
      else
        s.issue("torque_unit", "a torque in N m needs the base power: [machine.nameplate], or machine.base.power "
                               "(or base.voltage and base.current)");
    }
    const auto in_unit = [](const char* key, const schema::SectionSchema<Study>& K, double per_pu) {
      std::vector<double> v = K.key(key).value.get<std::vector<double>>();  // the default grid, in p.u.
      for (double& x : v) x *= per_pu;
      return v;
    };
    const char* speed_units[] = {"p.u.", "rpm", "Hz"};
    st.grid_speed = read_axis(s, "speed", in_unit("speed", K, speed_per_pu), speed_per_pu, speed_units[speed_unit]);
    st.grid_torque = read_axis(s, "torque", in_unit("torque", K, torque_per_pu), torque_per_pu,
                               torque_unit == 1 ? "N m" : "p.u.");
    // For the figures' axes (engine/figures/drive_lines.h): the unit's value of 1 p.u.
    if (speed_unit != 0) s.out()["per_pu"]["speed"] = speed_per_pu;
    if (torque_unit != 0) s.out()["per_pu"]["torque"] = torque_per_pu;
    s.finish();
  }

  // [mc]
  void read_mc() {
    Section s = top.sub("mc");
    read_keys(s, schema::study_section("mc"), st);
    s.finish();
  }

  // [adaptive]
  void read_adaptive() {
    Section s = top.sub("adaptive");
    const schema::SectionSchema<Study>& K = schema::study_section("adaptive");
    read_keys(s, K, st, [&](const std::string& key) {
      if (key == "round" && st.adaptive.round > st.samples && s.has("round"))
        s.issue("round", "must be at most mc.samples (" + std::to_string(st.samples) + ", got " +
                             std::to_string(st.adaptive.round) + ")");
      if (key == "levels") st.adaptive.levels = read_levels(s, K.key("levels").value.get<std::vector<double>>());
    });
    s.finish();
  }

  // [init], [profile]
  void read_init_profile() {
    Section s = top.sub("init");
    read_keys(s, schema::study_section("init"), st);
    s.finish();
    Section p = top.sub("profile");
    const schema::SectionSchema<Study>& K = schema::study_section("profile");
    const double ramp = read_key(p, K.key("ramp")).get<double>();
    const double load_step = read_key(p, K.key("load_step")).get<double>();
    std::vector<ProfilePoint> def_speed{{0, 1}}, def_torque{{0, 1}};
    if (st.start == StartKind::standstill) {
      def_speed = {{0, 0}, {ramp, 1}};
      def_torque = {{0, 0}, {load_step, 0}, {load_step, 1}};
    }
    st.speed_shape = read_shape(p, "speed", def_speed, st.omega_base);
    st.torque_shape = read_shape(p, "torque", def_torque, st.omega_base);
    p.finish();
  }

  // [run]
  void read_run() {
    Section s = top.sub("run");
    read_keys(s, schema::study_section("run"), st);
    st.base_config.Ts = st.Ts_s * st.omega_base;
    const std::string precision = st.precision == Precision::f64 ? "double" : "float";
    if (!lane_type_built(st.precision == Precision::f64, st.lanes))
      s.issue("lanes", std::string("lane width ") + std::to_string(st.lanes) + " is not built for " + precision +
                           " (" + lane_types_built() + ")");
    const double steps = st.duration_s / st.Ts_s;
    if (steps > 1e8) s.issue("duration", "absurd horizon: " + format_number(steps) + " samples (> 1e8)");
    st.steps = long(std::llround(std::min(steps, 1e8)));
    if (st.steps < 8) s.issue("duration", "the horizon must cover at least 8 samples of Ts");
    if (step_at_s > 0) st.plant_step_at = long(std::llround(std::min(step_at_s / st.Ts_s, 1e8)));
    s.finish();
  }

  // [thresholds]
  void read_thresholds() {
    Section s = top.sub("thresholds");
    const OutcomeThresholds& t = st.thresholds;
    read_keys(s, schema::study_section("thresholds"), st, [&](const std::string& key) {
      if (key == "flux_lost" && t.flux_lost <= t.flux_bias)
        s.issue("flux_lost", "must be above flux_bias (" + number_text(t.flux_bias) + "): a flux error that loses the drive also biases it");
    });
    st.base_config.diverge_error = t.diverge_error;
    s.finish();
  }

  // [output]
  void read_output() {
    Section s = top.sub("output");
    read_keys(s, schema::study_section("output"), st);
    s.finish();
  }

  // [linear]: imrobust linearize (the analysis, and [linear.sweep] / [[linear.sweep]])
  void read_linear() {
    Section s = top.sub("linear");
    read_keys(s, schema::study_section("linear"), st, [&](const std::string& key) {
      if (key != "tolerance") return;
      // "accuracy": each cell's own bound on max_real (kernels/LINEAR.md); a number: that band.
      if (const toml::node* t = s.node("tolerance"); t && t->is_string()) {
        s.choice("tolerance", "accuracy", {"accuracy"});
        st.linear.tolerance = 0;
      } else if (t)
        st.linear.tolerance = s.number("tolerance", 0.0, positive());
      else
        s.out()["tolerance"] = "accuracy";
    });
    if (st.linear.monte_carlo)
      for (int q = int(Quantity::dead_voltage); q < kQuantityCount; ++q)
        if (st.uncertainty[q].kind != Distribution::Kind::none) {
          s.issue("monte_carlo", std::string("the linearization has no equilibrium under uncertain '") +
                                     quantity_key(Quantity(q)) +
                                     "' (inverter and sensor errors break rotational invariance): only machine "
                                     "parameters may be uncertain with linear.monte_carlo");
          break;
        }
    const auto check_observer = [&](Section& e, const std::string& label) {
      if (!label.empty() &&
          std::none_of(st.observers.begin(), st.observers.end(), [&](const ObserverChoice& c) { return c.label == label; }))
        e.issue("observer", "no observer labelled '" + label + "' in the study");
    };
    // [linear.X] or [[linear.X]]: one table or an array of tables, each read by `one`.
    const auto tables = [&](const std::string& key, const auto& one) {
      const toml::node* n = s.node(key);
      if (!n) return;
      json& out = s.out()[key];
      if (const toml::array* a = n->as_array(); a && a->is_array_of_tables() && !a->empty()) {
        out = json::array();
        for (std::size_t k = 0; k < a->size(); ++k) {
          out.push_back(json::object());
          one((*a)[k].as_table(), "linear." + key + "[" + std::to_string(k) + "]", out.back());
        }
      } else if (const toml::table* t = n->as_table()) {
        one(t, "linear." + key, out);
      } else {
        cx.add(n, "linear." + key,
               "expected a table [linear." + key + "] or an array of tables [[linear." + key + "]], got " + type_name(*n));
      }
    };
    tables("tf", [&](const toml::table* t, const std::string& path, json& o) {
      Section e(cx, t, path, o);
      LinearTfPoint p;
      read_keys(e, schema::linear_tf_section(), p, [&](const std::string& key) {
        if (key == "w_max" && !(p.w_max > p.w_min))
          e.issue("w_max", "must be greater than w_min (" + format_number(p.w_min) + ")");
      });
      check_observer(e, p.observer);
      for (const ObserverChoice& c : st.observers)
        if (c.label == p.observer && !has_adaptation_tf(c.observer))
          e.issue("observer", "the adaptation transfer function is of the paper's speed laws (afo, nafo); '" +
                                  p.observer + "' is another observer");
      e.finish();
      st.linear.tf.push_back(p);
    });
    tables("mismatch", [&](const toml::table* t, const std::string& path, json& o) {
      Section e(cx, t, path, o);
      // The closed loop by default: the estimator analysis keeps an
      // equilibrium where the sensorless drive has none (kernels/LINEAR.md).
      LinearMismatch m;
      read_keys(e, schema::linear_mismatch_section(), m, [&](const std::string& key) {
        if (key == "params") {
          std::string ratio_names;
          m.params.clear();
          for (int k = 0; k < kSweepParamCount; ++k)
            if (is_model_ratio(SweepParam(k))) {
              m.params.push_back(kSweepParamNames[k]);
              ratio_names += std::string(ratio_names.empty() ? "" : ", ") + '"' + kSweepParamNames[k] + '"';
            }
          if (const toml::node* pn = e.node("params")) {
            m.params.clear();
            const toml::array* a = pn->as_array();
            if (!a || a->empty()) e.issue("params", "expected a non-empty list of ratio names, got " + type_name(*pn));
            if (a)
              for (const toml::node& n : *a) {
                const std::optional<std::string> v = n.value<std::string>();
                if (!v || sweep_param_index(*v) < 0 || !is_model_ratio(SweepParam(sweep_param_index(*v))))
                  cx.add(&n, path + ".params", "must be one of " + ratio_names + " (got " +
                                                   (v ? '"' + *v + '"' : type_name(n)) + ")");
                else
                  m.params.push_back(*v);
              }
          }
          o["params"] = m.params;
        } else if (key == "values") {
          std::vector<double> def;
          for (int k = 0; k <= 40; ++k) def.push_back(0.8 + 0.01 * k);
          m.values = read_axis(e, "values", def);
          for (double v : m.values)
            if (!(v > 0)) {
              e.issue("values", "ratios must be > 0 (got " + format_number(v) + ")");
              break;
            }
        }
      });
      check_observer(e, m.observer);
      e.finish();
      st.linear.mismatch.push_back(std::move(m));
    });
    const auto read_sweep = [&](const toml::table* t, const std::string& path, json& o) {
      Section e(cx, t, path, o);
      LinearSweep w;
      const auto& names = kSweepParamNames;
      read_keys(e, schema::linear_sweep_section(), w, [&](const std::string& key) {
        if (key == "param") {
          const toml::node* pn = e.node("param");
          const auto take = [&](const toml::node& n) {
            const std::optional<std::string> v = n.value<std::string>();
            if (!v) return cx.add(&n, path + ".param", "expected a parameter name (a string), got " + type_name(n));
            if (std::find_if(std::begin(names), std::end(names), [&](const char* x) { return *v == x; }) == std::end(names)) {
              std::string list;
              for (const char* x : names) list += std::string(list.empty() ? "" : ", ") + '"' + x + '"';
              return cx.add(&n, path + ".param", "must be one of " + list + " (got \"" + *v + "\")");
            }
            w.params.push_back(*v);
          };
          if (!pn)
            e.issue("param", "missing: a sweep needs param (a name, or a list of names moved together) and values");
          else if (const toml::array* a = pn->as_array())
            for (const toml::node& n : *a) take(n);
          else
            take(*pn);
          if (pn && pn->is_array() && pn->as_array()->empty()) cx.add(pn, path + ".param", "empty list of parameters");
          o["param"] = w.params;
        } else if (key == "values") {
          if (!e.has("values")) e.issue("values", "missing: a sweep needs values (a list, or { from, to, steps })");
          w.values = read_axis(e, "values", {});
          for (const std::string& p : w.params) {
            const bool any_sign = p == "speed" || p == "torque" || p == "c_psi";
            const bool strictly = p == "gamma" || p == "filter_bw" || p.find("_ratio") != std::string::npos;
            for (double v : w.values)
              if (!any_sign && (strictly ? !(v > 0) : !(v >= 0))) {
                e.issue("values", p + (strictly ? " must be > 0" : " must be >= 0") + " (got " + format_number(v) + ")");
                break;
              }
          }
        }
      });
      check_observer(e, w.observer);
      // A gain swept is a key of the observer; another observer would ignore it.
      for (const std::string& p : w.params) {
        const int sp = sweep_param_index(p);
        const char* key = sp >= 0 ? sweep_observer_key(SweepParam(sp)) : nullptr;
        if (!key) continue;
        double v = 0;
        for (const ObserverChoice& c : st.observers)
          if (!observer_key_value(c.observer, c.keys, key, v) && (w.observer.empty() || w.observer == c.label)) {
            e.issue("param", "'" + p + "' is a gain of the paper's observers; observer '" + c.label +
                                 "' has its own keys (name the paper's observer with observer = \"LABEL\")");
            break;
          }
        // shift_angle made k_c, gamma and gamma1 from one angle; a sweep of one would break the rotation.
        const bool rotated = p == "k_c" || p == "gamma" || p == "gamma1";
        for (const ObserverChoice& c : st.observers)
          if (rotated && observer_key_value(c.observer, c.keys, "shift_angle", v) && v != 0 &&
              (w.observer.empty() || w.observer == c.label)) {
            e.issue("param", "'" + p + "' is set by observer '" + c.label + "''s shift_angle (k_c = tan, gamma and gamma1 times cos); sweep an observer without it");
            break;
          }
      }
      e.finish();
      st.linear.sweeps.push_back(std::move(w));
    };
    tables("sweep", read_sweep);
    const LinearHeadlineSpec& h = st.linear.headline;
    Section hs = s.sub("headline");
    read_keys(hs, schema::study_section("linear.headline"), st, [&](const std::string& key) {
      if (key != "speed_step") return;
      if (!(h.speed_from > h.speed_to))
        hs.issue("speed_to", "the scan runs down from speed_from (" + format_number(h.speed_from) + "): speed_to must be below it");
      else if ((h.speed_from - h.speed_to) / h.speed_step > 1e5)
        hs.issue("speed_step", "more than 1e5 speeds between speed_from and speed_to");
    });
    hs.finish();
    s.finish();
  }

  // [tolerance]: read only where given, so that a study without it
  // resolves (and is identified) as before; without it, its defaults.
  void read_tolerance() {
    ToleranceSpec& t = st.tolerance;
    if (!top.has("tolerance")) {
      t.errors = uncertain_errors();
      return;
    }
    Section s = top.sub("tolerance");
    read_keys(s, schema::study_section("tolerance"), st, [&](const std::string& key) {
      if (key == "errors") t.errors = read_tolerance_errors(s);
      if (key == "tornado") t.tornado = read_tornado(s);
    });
    s.finish();
  }

  // [tune]: read only where given, as [tolerance]. Its observer is one of
  // the study's entries before any [[sweep]] (imrobust tune refuses a swept
  // study; its Monte Carlo check sweeps the observer itself).
  void read_tune() {
    if (!top.has("tune")) return;
    TuneSpec& t = st.tune;
    Section s = top.sub("tune");
    const std::vector<ObserverChoice>& observers = unswept_.empty() ? st.observers : unswept_;
    const ObserverChoice* target = nullptr;
    read_keys(s, schema::study_section("tune"), st, [&](const std::string& key) {
      if (key == "observer") {
        for (const ObserverChoice& o : observers)
          if (t.observer.empty() ? observers.size() == 1 : o.label == t.observer) target = &o;
        if (!target && t.observer.empty())
          s.issue("observer", "missing: the study has " + std::to_string(observers.size()) +
                                  " observers; name the one to tune (observer = \"LABEL\")");
        else if (!target)
          s.issue("observer", "no observer labelled '" + t.observer + "'");
        if (target) t.observer = s.out()["observer"] = target->label;
      } else if (key == "keys") {
        const toml::node* n = s.node("keys");
        const toml::array* a = n ? n->as_array() : nullptr;
        if (!a || a->empty() || a->size() > 8) {
          s.issue("keys", "expected a list of 1 to 8 observer keys");
        } else if (target) {
          with_observer(target->observer, [&]<class O>() {
            for (const toml::node& e : *a) {
              const std::optional<std::string> v = e.value<std::string>();
              const int k = v ? key_index(O::keys, *v) : -1;
              const auto tunable = [](const ObserverKey& x) {
                return x.kind == KeyKind::number || x.kind == KeyKind::number_or_name;
              };
              if (k < 0 || !tunable(O::keys[std::size_t(k)])) {
                std::string names;
                for (const ObserverKey& x : O::keys)
                  if (tunable(x)) names += (names.empty() ? "" : ", ") + std::string(x.name);
                cx.add(&e, s.path("keys"), "'" + (v ? *v : type_name(e)) + "' is not a number key of observer '" +
                                               target->label + "' (kind \"" + O::name + "\": " + names + ")");
              } else if (std::find(t.keys.begin(), t.keys.end(), *v) != t.keys.end()) {
                cx.add(&e, s.path("keys"), "'" + *v + "' is listed twice");
              } else {
                t.keys.push_back(*v);
              }
            }
          });
        }
        s.out()["keys"] = t.keys;
      } else if (key == "lower" || key == "upper") {
        std::vector<double>& v = key == "lower" ? t.lower : t.upper;
        const toml::node* n = s.node(key);
        const toml::array* a = n ? n->as_array() : nullptr;
        if (!a || a->size() != t.keys.size()) {
          s.issue(key, "expected a list of " + std::to_string(t.keys.size()) + " numbers, one per key");
        } else {
          for (std::size_t i = 0; i < a->size(); ++i) {
            const toml::node& e = (*a)[i];
            const double x = e.value<double>().value_or(NAN);
            if (!e.is_number() || !std::isfinite(x)) {
              cx.add(&e, s.path(key), "expected a finite number, got " + type_name(e));
              continue;
            }
            if (target) with_observer(target->observer, [&]<class O>() {
              const ObserverKey& k = O::keys[std::size_t(key_index(O::keys, t.keys[i]))];
              const Range r{k.lo, k.hi, k.lo_open, k.hi_open};
              if (!r.contains(x)) cx.add(&e, s.path(key), t.keys[i] + ": " + r.describe() + " (got " + format_number(x) + ")");
            });
            v.push_back(x);
            if (key == "upper" && t.lower.size() == t.keys.size() && !(x > t.lower[i]))
              cx.add(&e, s.path(key), t.keys[i] + ": must be above its lower bound " + format_number(t.lower[i]));
          }
        }
        s.out()[key] = v;
      }
    });
    s.finish();
  }

  // tolerance.errors: keys of [uncertainty] that have a distribution there
  // (their half-width sets the scale); default every one of them.
  std::vector<int> uncertain_errors() const {
    std::vector<int> uncertain;
    for (int q = 0; q < kQuantityCount; ++q)
      if (half_width(st, Quantity(q)) > 0) uncertain.push_back(q);  // 0 also for no distribution
    return uncertain;
  }
  std::vector<int> read_tolerance_errors(Section& s) {
    const std::vector<int> uncertain = uncertain_errors();
    const toml::node* n = s.node("errors");
    std::vector<int> v;
    if (!n) {
      if (uncertain.empty())
        s.issue("errors", "the study has no uncertain quantity: give [uncertainty] a distribution for each error "
                          "the tolerance should search (its half-width sets the scale)");
      v = uncertain;
    } else if (const toml::array* a = n->as_array(); !a || a->empty()) {
      s.issue("errors", "expected a non-empty list of [uncertainty] keys, got " + type_name(*n));
    } else {
      for (const toml::node& e : *a) {
        const std::optional<std::string> key = e.value<std::string>();
        int found = -1;
        for (int q = 0; key && q < kQuantityCount; ++q)
          if (*key == quantity_key(Quantity(q))) found = q;
        if (found < 0) {
          s.context().add(&e, s.path("errors"), "'" + (key ? *key : type_name(e)) + "' is not a key of [uncertainty]");
        } else if (st.uncertainty[found].kind == Distribution::Kind::none) {
          s.context().add(&e, s.path("errors"), "'" + *key + "' has no distribution in [uncertainty]: give it one "
                                                "(its half-width sets the tolerance's scale)");
        } else if (half_width(st, Quantity(found)) == 0) {
          s.context().add(&e, s.path("errors"), "'" + *key + "' never leaves its nominal value in [uncertainty]: "
                                                "no half-width to scale the search by");
        } else if (std::find(v.begin(), v.end(), found) != v.end()) {
          s.context().add(&e, s.path("errors"), "'" + *key + "' is listed twice");
        } else {
          v.push_back(found);
        }
      }
    }
    json names = json::array();
    for (int q : v) names.push_back(quantity_key(Quantity(q)));
    s.out()["errors"] = names;
    return v;
  }

  // tolerance.tornado: [speed, torque], a cell of the grid.
  std::vector<double> read_tornado(Section& s) {
    const toml::node* n = s.node("tornado");
    std::vector<double> v;
    if (n) {
      const toml::array* a = n->as_array();
      if (a && a->size() == 2)
        for (const toml::node& e : *a)
          if (const std::optional<double> x = e.value<double>(); x && std::isfinite(*x)) v.push_back(*x);
      if (v.size() != 2) {
        s.issue("tornado", "expected [speed, torque], two numbers, got " + type_name(*n));
        v.clear();
      } else if (std::find(st.grid_speed.begin(), st.grid_speed.end(), v[0]) == st.grid_speed.end() ||
                 std::find(st.grid_torque.begin(), st.grid_torque.end(), v[1]) == st.grid_torque.end()) {
        s.issue("tornado", "(" + format_number(v[0]) + ", " + format_number(v[1]) +
                               ") is not a cell of [grid]: its speed and torque must be grid values");
        v.clear();
      }
    }
    s.out()["tornado"] = v;
    return v;
  }

  // Cross-key checks, once every key has a value.
  void cross_checks() {
    double last_knot = 0;
    for (const auto* shape : {&st.speed_shape, &st.torque_shape})
      for (const ProfilePoint& p : *shape) last_knot = std::max(last_knot, p.t);
    if (last_knot / st.omega_base >= st.duration_s * (1 - st.window))
      cx.add(root.get("run") && root["run"]["duration"].node() ? root["run"]["duration"].node() : nullptr,
             "run.duration", "the metrics window (the final " + format_number(st.window * 100) +
                                 "%) starts before the last profile point at " +
                                 format_number(last_knot / st.omega_base) + " s");
    if (st.plant_step_at >= 0 && step_at_s >= st.duration_s * (1 - st.window))
      cx.add(root["uncertainty"]["step_at"].node(), "uncertainty.step_at",
             "the metrics window (the final " + format_number(st.window * 100) + "%, from " +
                 format_number(st.duration_s * (1 - st.window)) + " s) must start after the step at " +
                 format_number(step_at_s) + " s");
    const double cells = double(st.grid_speed.size()) * double(st.grid_torque.size());
    if (cells > 1e6) cx.add(root["grid"].node(), "grid", "absurd grid: " + format_number(cells) + " cells (> 1e6)");
    const double window_steps = std::floor(double(st.steps) * st.window);
    if (window_steps < 2)
      cx.add(root["run"]["window"].node() ? root["run"]["window"].node() : root["run"]["duration"].node(), "run.window",
             "the metrics window covers " + format_number(window_steps) + " samples of Ts; it needs at least 2");
    check_size(cx, root, st);
    check_draws(cx, root, st);
  }
};

}  // namespace

Study load_study(const std::string& path, const std::vector<std::string>& overrides,
                 const std::optional<std::string>& text) {
  Context cx;
  cx.file = path;
  Study st;
  st.source = path;

  toml::table root = read_document(path, text);
  apply_overrides(root, overrides, cx, st.overrides);

  json& R = st.resolved;
  R = json::object();
  Section top(cx, &root, "", R);
  StudyReader reader{cx, root, top, R, st, path, 0};
  reader.read_study();
  reader.read_machine();
  reader.read_control();
  reader.read_observers();
  reader.read_drive_errors();
  reader.read_uncertainty();
  reader.read_grid();
  reader.read_mc();
  reader.read_adaptive();
  reader.read_init_profile();
  reader.read_run();
  reader.read_thresholds();
  reader.read_output();
  reader.read_linear();
  reader.read_tolerance();
  reader.read_tune();
  top.finish();
  reader.cross_checks();

  if (!cx.issues.empty()) throw StudyError(std::move(cx.issues));

  return st;
}

}  // namespace imr::engine
