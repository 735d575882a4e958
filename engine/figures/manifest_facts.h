// What the renderers need from a result directory's manifest.json, read in
// one place for both (engine/figures/render.cpp for imrobust run,
// engine/figures/linearize_render.cpp for imrobust linearize): the drive's lines, the
// study's name, the analysis, each observer's gains and the sampled errors.
// A missing or hand-made manifest gives the paper's values.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/figures/drive_lines.h"
#include "kernels/observers.h"

namespace imr::engine {

// Free text in a plots label: '_' and '^' would start a subscript or
// superscript (a study named deadtime_offset would print "deadtime" + "o").
inline std::string escaped_markup(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '_' || c == '^' || c == '{' || c == '}' || c == '\\') o += '\\';
    o += c;
  }
  return o;
}

namespace manifest_detail {

// An observer of the resolved study: its index in kernels/observers.h's list
// (-1: a kind this build does not know) and its key values as recorded
// (a key not recorded keeps its default; a hidden one, which the study
// records only where it is in force, is NaN).
inline int observer_keys_of(const nlohmann::json& o, ObserverKeyValues& v) {
  const int index = observer_index(o.value("kind", "afo"));
  if (index < 0) return index;
  with_observer(index, [&]<class O>() {
    v = default_keys<O>();
    for (std::size_t k = 0; k < O::keys.size(); ++k) {
      const ObserverKey& key = O::keys[k];
      const auto it = o.find(key.name);
      if (key.kind == KeyKind::hidden) v[k] = std::numeric_limits<double>::quiet_NaN();
      if (it == o.end()) continue;
      // Only what the study could have written: a choice by a name it has,
      // a sign as -1 or +1, a number in its range (a hand-made manifest's
      // other values keep the default).
      const bool named = key.kind == KeyKind::choice || key.kind == KeyKind::number_or_name;
      if (it->is_string() && named) {
        const int c = choice_index(key, it->get<std::string>());
        if (c >= 0) v[k] = key.kind == KeyKind::number_or_name ? -1.0 - c : double(c);
      } else if (it->is_number() && key.kind != KeyKind::choice) {
        const double x = it->get<double>();
        const bool ok = key.kind == KeyKind::sign ? (x == -1 || x == 1)
                                                  : std::isfinite(x) && x >= key.lo && x <= key.hi &&
                                                        (key.kind != KeyKind::number_or_name || x > 0);
        if (ok) v[k] = x;
      }
    }
  });
  return index;
}

// "k_c = 6, k_f = sgn(w^)" and the like: what tells apart two
// configurations of one observer (its `subtitle`); nothing for one without.
inline std::string gains_text(const nlohmann::json& o) {
  ObserverKeyValues v{};
  const int index = observer_keys_of(o, v);
  std::string t;
  if (index >= 0)
    with_observer(index, [&]<class O>() {
      if constexpr (requires { O::subtitle(v.data()); }) t = O::subtitle(v.data());
    });
  return t;
}

// One inverter or sensor quantity as the resolved study sets it: its nominal
// value and how the samples spread it ("90 ± 10 %"), "" when it is 0 and not
// sampled. scale 100 prints a p.u. or relative value as a percentage.
inline std::string setting_text(const nlohmann::json& nominal, const nlohmann::json& spread, const char* key,
                                double scale, const char* unit) {
  const auto number = [&](double v) {
    std::ostringstream t;
    t << scale * v;
    return t.str();
  };
  const double n = nominal.is_object() ? nominal.value(key, 0.0) : 0.0;
  const nlohmann::json d = spread.is_object() && spread.contains(key) ? spread.at(key) : nlohmann::json("none");
  const std::string kind = d.is_object() ? d.value("kind", "none") : "none";
  const std::string centre = n != 0 ? number(n) : "";
  if (kind == "uniform") return (n != 0 ? centre + " \u00b1 " : "\u00b1") + number(d.value("uniform", 0.0)) + unit;
  if (kind == "normal") return (n != 0 ? centre + ", " : "") + "\u03c3 " + number(d.value("normal", 0.0)) + unit;
  if (kind == "fixed") return d.value("fixed", 0.0) != 0 ? number(d.value("fixed", 0.0)) + unit : "";
  if (kind == "list" && d.contains("list") && d.at("list").is_array() && !d.at("list").empty()) {
    const std::vector<double> v = d.at("list").get<std::vector<double>>();
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return number(*lo) + "\u2026" + number(*hi) + unit;
  }
  return n != 0 ? centre + unit : "";
}

// A pair of per-phase settings: one text when the phases agree.
inline void add_phases(std::vector<std::string>& parts, const std::string& plural, const std::string& singular,
                       const std::string& a, const std::string& b) {
  if (a == b && !a.empty()) parts.push_back(plural + " " + a);
  else {
    if (!a.empty()) parts.push_back(singular + " a " + a);
    if (!b.empty()) parts.push_back(singular + " b " + b);
  }
}

// The inverter's and the current sensors' departures from ideal, one line
// each ("inverter: dead time 0.0092 p.u. (90 ± 10 % compensated), ..."); ""
// for an ideal inverter with ideal sensors.
inline std::string drive_errors_text(const nlohmann::json& s) {
  const nlohmann::json none = nlohmann::json::object();
  const nlohmann::json& inv = s.contains("inverter") ? s.at("inverter") : none;
  const nlohmann::json& sen = s.contains("sensors") ? s.at("sensors") : none;
  const nlohmann::json& u = s.contains("uncertainty") ? s.at("uncertainty") : none;
  const nlohmann::json& u_inv = u.contains("inverter") ? u.at("inverter") : none;
  const nlohmann::json& u_sen = u.contains("sensors") ? u.at("sensors") : none;
  std::vector<std::string> i, c;
  if (const std::string dead = setting_text(inv, u_inv, "dead_voltage", 1, " p.u."); !dead.empty()) {
    const std::string comp = setting_text(inv, u_inv, "compensation", 100, " %");
    i.push_back("dead time " + dead + " (" + (comp.empty() ? "uncompensated" : comp + " compensated") + ")");
  }
  if (const std::string t = setting_text(inv, u_inv, "threshold", 1, " p.u."); !t.empty()) i.push_back("threshold " + t);
  if (const std::string t = setting_text(inv, u_inv, "r_on", 1, " p.u."); !t.empty()) i.push_back("R_{on} " + t);
  if (const std::string t = setting_text(inv, u_inv, "dc_gain_error", 100, " %"); !t.empty())
    i.push_back("DC-link gain error " + t);
  add_phases(c, "offsets", "offset", setting_text(sen, u_sen, "offset_a", 100, " %"),
             setting_text(sen, u_sen, "offset_b", 100, " %"));
  add_phases(c, "gain errors", "gain error", setting_text(sen, u_sen, "gain_a", 100, " %"),
             setting_text(sen, u_sen, "gain_b", 100, " %"));
  if (const std::string t = setting_text(sen, none, "noise", 100, " %"); !t.empty()) c.push_back("noise \u03c3 " + t);
  if (const std::string t = setting_text(sen, none, "quantum", 100, " %"); !t.empty()) c.push_back("ADC step " + t);
  const auto joined = [](const char* head, const std::vector<std::string>& parts) {
    std::string t = head;
    for (std::size_t k = 0; k < parts.size(); ++k) t += (k ? ", " : "") + parts[k];
    return t;
  };
  std::string t;
  if (!i.empty()) t = joined("inverter: ", i);
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "literal" + std::string&&.
  if (!c.empty()) t.append(t.empty() ? "" : "\n").append(joined("current sensors: ", c));
  return t;
}

// One machine error as the resolved study samples it: ratios (every key but
// the temperature) as the percentage they are off ("+5 %", "{−10, 0, 10} %"),
// the temperature error in kelvin.
inline std::string machine_error_text(const nlohmann::json& d, bool ratio) {
  // A spread is relative already; a value is a ratio, off by (ratio - 1).
  const auto number = [&](double v, bool value, bool sign) {
    std::ostringstream t;
    const double x = ratio ? 100 * (value ? v - 1 : v) : v;
    t << (x < 0 ? "\u2212" : sign && x > 0 ? "+" : "") << std::abs(x);
    return t.str();
  };
  const std::string unit = ratio ? " %" : " K";
  const std::string kind = d.value("kind", "");
  if (kind == "uniform") return "\u00b1" + number(d.value("uniform", 0.0), false, false) + unit;
  if (kind == "normal") return "\u03c3 " + number(d.value("normal", 0.0), false, false) + unit;
  if (kind == "fixed") return number(d.value("fixed", ratio ? 1.0 : 0.0), true, true) + unit;
  if (kind == "list" && d.contains("list") && d.at("list").is_array()) {
    std::string t = "\\{";
    for (std::size_t k = 0; k < d.at("list").size(); ++k)
      t += (k ? ", " : "") + number(d.at("list").at(k).get<double>(), true, false);
    return t + "\\}" + unit;
  }
  return kind;
}

// "model errors: Rs ±10 %, Rr ±10 %, Lm ±3 % · 32 samples · 2 s" from the resolved study.
inline std::string error_set_text(const nlohmann::json& s) {
  std::ostringstream t;
  std::vector<std::string> parts;
  const nlohmann::json& u = s.at("uncertainty");
  for (const char* key : {"Rs", "Rr", "Lm", "Lsigma_s", "Lsigma_r", "J", "temperature"}) {
    if (!u.contains(key) || !u.at(key).is_object()) continue;
    const std::string name = std::string(key) == "Lsigma_s" ? "L_{\\sigma s}" : std::string(key) == "Lsigma_r" ? "L_{\\sigma r}"
                             : std::string(key) == "Rs" ? "R_s" : std::string(key) == "Rr" ? "R_r" : std::string(key) == "Lm" ? "L_m" : key;
    parts.push_back(name + " " + machine_error_text(u.at(key), std::string(key) != "temperature"));
  }
  const nlohmann::json& o = s.at("observer");
  t << "c_\\alpha = " << o.value("c_alpha", 1.0) << ", c_\\psi = " << o.value("c_psi", 0.2) << " \u00b7 ";
  // The machine model can be exact in a drive whose inverter and sensors are not.
  const bool plant = u.value("side", "model") == "plant";
  t << (!parts.empty() ? (plant ? "plant errors: " : "model errors: ")
        : drive_errors_text(s).empty() ? "exact model" : "exact machine parameters");
  for (std::size_t k = 0; k < parts.size(); ++k) t << (k ? ", " : "") << parts[k];
  // Sequential sampling: a cell stops at fewer samples once decided.
  const nlohmann::json adaptive = s.value("adaptive", nlohmann::json::object());
  const bool sequential = adaptive.value("sequential", false);
  t << " \u00b7 " << (sequential ? "up to " : "") << s.at("mc").value("samples", 0) << " samples";
  if (sequential) {
    const nlohmann::json levels = adaptive.value("levels", nlohmann::json::array({0.5}));
    t << " (sequential at p = ";
    for (std::size_t k = 0; k < levels.size(); ++k) t << (k ? ", " : "") << levels.at(k).get<double>();
    t << ")";
  }
  t << " \u00b7 " << s.at("run").value("duration", 0.0) << " s";
  return t.str();
}

// An observer's name from its kind and keys, whatever its label (its
// `title`, kernels/full_order.h for the paper's); an observer without one is
// named by its label.
inline std::string observer_name(const nlohmann::json& o) {
  ObserverKeyValues v{};
  const int index = observer_keys_of(o, v);
  std::string t = escaped_markup(o.value("label", o.value("kind", "afo")));
  if (index >= 0)
    with_observer(index, [&]<class O>() {
      if constexpr (requires { O::title(v.data()); }) t = O::title(v.data());
    });
  return t;
}

}  // namespace manifest_detail

// An observer's panel title: the shipped labels spelled out, others as given.
inline std::string observer_title(const std::string& label) {
  if (label == "afo_classical") return "classical AFO";
  if (label == "afo_robust") return "robust AFO";
  if (label == "nafo") return "NAFO";
  // studies/baselines.toml's gain designs; "rec." marks the reconstructions, H-L is Hinkkanen-Luomi (kernels/README.md).
  if (label == "afo_zero") return "AFO, no correction";
  if (label == "afo_kubota") return "AFO, Kubota";
  if (label == "afo_inverse_gamma") return "AFO, inverse-\\Gamma";
  if (label == "afo_hinkkanen_luomi" || label == "afo_hinkkanen_luomi_kc") return "AFO, H-L rec.";
  if (label == "afo_sangwongwanich") return "AFO, Sangwongwanich rec.";
  return escaped_markup(label);
}

struct ManifestFacts {
  DriveLines lines;                           // omega_s = 0 and the torque limit
  std::string study = "study";
  std::string analysis = "estimator";         // imrobust linearize's linear.analysis
  std::map<std::string, std::string> gains;   // observer label -> its gains, for panel titles
  std::map<std::string, std::string> names;   // observer label -> its name from kind and keys
  std::map<std::string, std::string> swept;   // observer label -> its [[sweep]] values ("k_c = 4"), if swept
  std::set<std::string> filtered;             // the labels of observers with Remark 4's filter (filter != "none")
  std::set<std::string> nafo;                 // the labels of NAFO observers (kind "nafo")
  std::string error_set;                      // the sampled errors, samples and horizon
  std::string drive_errors;                   // the inverter's and current sensors', "" when ideal
  std::string operating_point;                // imrobust simulate's cell ("\\omega = 0.05, T_L = -0.75 p.u."), else ""
};

// The facts of a manifest's text; what it lacks keeps the paper's values.
inline ManifestFacts manifest_facts(const std::string& text) {
  ManifestFacts f;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    f.study = j.value("study_name", f.study);
    if (j.contains("linear")) f.analysis = j["linear"].value("analysis", f.analysis);
    const nlohmann::json& s = j.at("study");
    f.lines.Rr = s.at("machine").at("per_unit").at("Rr").get<double>();
    f.lines.flux_ref = s.at("control").at("flux_ref").get<double>();
    f.lines.torque_limit = s.at("control").at("torque_limit").get<double>();
    f.lines.stator_frequency_axis = s.at("grid").at("speed_axis") == "stator_frequency";
    const nlohmann::json& grid = s.at("grid");
    f.lines.speed_unit = grid.value("speed_unit", f.lines.speed_unit);
    f.lines.torque_unit = grid.value("torque_unit", f.lines.torque_unit);
    if (grid.contains("per_pu")) {
      f.lines.speed_per_pu = grid["per_pu"].value("speed", 1.0);
      f.lines.torque_per_pu = grid["per_pu"].value("torque", 1.0);
      for (double* k : {&f.lines.speed_per_pu, &f.lines.torque_per_pu})
        if (!(*k > 0 && *k < 1e12)) *k = 1;  // a damaged manifest draws in p.u.
    }
    if (s.contains("observers"))
      for (const nlohmann::json& ob : s.at("observers"))
      {
        f.gains[ob.value("label", "")] = manifest_detail::gains_text(ob);
        f.names[ob.value("label", "")] = manifest_detail::observer_name(ob);
        if (ob.value("kind", "afo") == "nafo") f.nafo.insert(ob.value("label", ""));
        if (ob.contains("swept") && ob["swept"].is_string()) f.swept[ob.value("label", "")] = ob["swept"];
        if (ob.contains("filter") && ob["filter"].is_string() && ob["filter"] != "none")
          f.filtered.insert(ob.value("label", ""));
      }
    // A study of one [observer] table lists no "observers".
    if (!s.contains("observers") && s.contains("observer") && s["observer"].is_object()) {
      const nlohmann::json& ob = s["observer"];
      if (ob.contains("filter") && ob["filter"].is_string() && ob["filter"] != "none")
        f.filtered.insert(ob.value("label", ""));
    }
    f.error_set = manifest_detail::error_set_text(s);
    f.drive_errors = manifest_detail::drive_errors_text(s);
    if (j.contains("simulate")) {
      std::ostringstream t;
      // In the grid's units, as given on the command line.
      const bool pu = f.lines.speed_unit == "pu" && f.lines.torque_unit == "pu";
      const auto unit = [&](const std::string& u) {
        return pu ? std::string() : std::string(" ").append(unit_text(u));
      };
      t << "\\omega = " << j["simulate"].value("speed", 0.0) << unit(f.lines.speed_unit) << ", T_L = "
        << j["simulate"].value("torque", 0.0) << unit(f.lines.torque_unit) << (pu ? " p.u." : "");
      f.operating_point = t.str();
    }
  } catch (const std::exception&) {
    // An old or hand-made manifest: draw with the paper's values.
  }
  return f;
}

inline ManifestFacts read_manifest_facts(const std::filesystem::path& dir) {
  std::ifstream in(dir / "manifest.json", std::ios::binary);
  if (!in) return ManifestFacts{};
  std::ostringstream text;
  text << in.rdbuf();
  return manifest_facts(text.str());
}

namespace manifest_detail {

// What was sampled; a non-ideal inverter and sensors on lines of their own
// (one line would run past a narrow image's edge).
inline std::string run_facts(const ManifestFacts& f) {
  return (f.error_set.empty() ? "" : " \u00b7 " + f.error_set) + (f.drive_errors.empty() ? "" : "\n" + f.drive_errors);
}

}  // namespace manifest_detail

// The subtitle of imrobust run's map.png: the study, its observers and what
// was sampled.
inline std::string run_map_subtitle(const ManifestFacts& f, std::size_t observers) {
  return escaped_markup(f.study) + ": " + std::to_string(observers) + " observer(s) on the same samples" +
         manifest_detail::run_facts(f);
}

// The subtitle of one observer's images (map_<label>_<quantity>.png): the
// study and the same facts as map.png's.
inline std::string run_observer_subtitle(const ManifestFacts& f) {
  return escaped_markup(f.study) + manifest_detail::run_facts(f);
}

// The subtitle of imrobust simulate's trace_<label>_<sample>.png (its title
// is trace_title, engine/figures/panels.h): the study, the cell and what was sampled.
inline std::string trace_subtitle(const ManifestFacts& f) {
  return escaped_markup(f.study) + (f.operating_point.empty() ? "" : " \u00b7 " + f.operating_point) +
         manifest_detail::run_facts(f);
}

}  // namespace imr::engine
