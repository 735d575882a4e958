// Images of imrobust linearize, drawn from linear_map.csv and spectra.csv
// (the CSVs are the source of truth): the linear map with the diverging
// colour map centred on zero for max Re(s), the max Re = 0 contour, the
// omega_s = 0 line and the torque limit; spectra in the complex plane
// coloured by the swept parameter (the paper's Figs. 3-7); and imrobust
// tolerance's maps from tolerance.csv.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "engine/csv_table.h"
#include "engine/figures/drive_lines.h"
#include "engine/figures/linear_figures.h"
#include "engine/figures/manifest_facts.h"
#include "engine/figures/panels.h"
#include "engine/figures/render.h"
#include "engine/figures/write_image.h"
#include "kernels/linear_names.h"
#include "plots/renderer.h"

namespace imr::engine {

namespace fs = std::filesystem;
namespace plots = imr::plots;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string number_text_short(double x) {
  std::ostringstream o;
  o.precision(3);
  o << x;
  return o.str();
}

std::string param_label(const std::string& p) {
  static const std::map<std::string, std::string> m = {
      {"speed", "\\omega_r (p.u.)"}, {"torque", "T_L (p.u.)"}, {"k_c", "k_c"}, {"c_alpha", "c_\\alpha"},
      {"c_psi", "c_\\psi"}, {"gamma", "\\gamma"}, {"gamma1", "\\gamma_1"}, {"filter_bw", "1/T_i"},
      {"c_psi+k_c", "c_\\psi = k_c"}, {"k_c+c_psi", "c_\\psi = k_c"}};
  const auto it = m.find(p);
  return it == m.end() ? p : it->second;
}

// The sampled errors without their last part, the simulation horizon
// ("... · 1000 samples · 2 s"), which the linearization does not use.
std::string without_horizon(const std::string& error_set) {
  const std::string sep = " \u00b7 ";
  const std::size_t k = error_set.rfind(sep);
  return k == std::string::npos ? error_set : error_set.substr(0, k);
}

// The classes of kernels/linear.h in their order, as map categories.
constexpr const auto& kClassNames = kLinearClassNames;
double class_index(const std::string& cls) {
  for (int k = 0; k < kLinearClassCount; ++k)
    if (cls == kClassNames[k]) return k;
  return kNaN;
}
std::vector<plots::Category> class_categories() {
  return {{"stable", plots::Color::from_hex(0x4daf4a), false},
          {"marginal", plots::Color::from_hex(0xffd92f), false},
          {"unstable", plots::Color::from_hex(0xe41a1c), false},
          {"no equilibrium", plots::Color::from_hex(0x6a3d9a), false},
          {"on a sign discontinuity", plots::Color::from_hex(0x1f1f1f), false},
          {"beyond the limits", std::nullopt, true}};
}

void add_overlays(plots::MapPanel& panel, const ManifestFacts& o, const std::vector<double>& xs, const std::vector<double>& ys) {
  add_drive_lines(panel, o.lines, xs, ys,
                  {plots::colors::black, 2.0, plots::Dash::dashed, plots::colors::white.with_alpha(0.8f)});
}

// A table's rows grouped by the values of two columns, the groups in file
// order (a column the table lacks reads as empty).
struct RowGroups {
  std::vector<std::pair<std::string, std::string>> keys;
  std::map<std::pair<std::string, std::string>, std::vector<const std::vector<std::string>*>> rows;
};
RowGroups group_rows(const CsvTable& t, int a, int b) {
  RowGroups g;
  for (const auto& row : t.rows) {
    const auto key = std::make_pair(cell_text(row, a), cell_text(row, b));
    if (!g.rows.count(key)) g.keys.push_back(key);
    g.rows[key].push_back(&row);
  }
  return g;
}

std::string analysis_text(const std::string& analysis) {
  return analysis == "closed_loop" ? "closed loop (sampled)" : "estimator (sampled)";
}
std::string analysis_text(const ManifestFacts& facts) { return analysis_text(facts.analysis); }

// tolerance's image of one error: PREFIX_ERROR.png, the error's key with
// its dot (inverter.dead_voltage) as an underscore.
std::string error_image(const std::string& prefix, std::string error) {
  std::replace(error.begin(), error.end(), '.', '_');
  return prefix + "_" + error + ".png";
}

}  // namespace

std::vector<LinearFigure> linear_map_figures(const fs::path& dir) {
  std::vector<LinearFigure> figures;
  if (!fs::exists(dir / "linear_map.csv")) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const std::string analysis = analysis_text(facts);
  {
    const CsvTable t = read_csv_table(dir / "linear_map.csv");
    const int cs = t.column("speed"), ct = t.column("torque"), cm = t.column("max_real"), co = t.column("observer"),
              cc = t.column("class");
    std::vector<std::string> labels;
    std::set<double> xs_set, ys_set;
    std::map<std::string, std::map<std::pair<double, double>, double>> value, klass, mc;
    const int cmc = t.column("mc_not_stable");
    for (const auto& row : t.rows) {
      const std::string lab = co >= 0 ? row[co] : "observer";
      if (std::find(labels.begin(), labels.end(), lab) == labels.end()) labels.push_back(lab);
      const double x = cell_number(row, cs), y = cell_number(row, ct);
      xs_set.insert(x), ys_set.insert(y);
      double v = cell_number(row, cm);
      const std::string cls = cc >= 0 ? row[cc] : "";
      // No equilibrium, on a discontinuity, beyond the limits: no eigenvalue to show (grey).
      if (cls == "no_equilibrium" || cls == "discontinuity" || cls == "out_of_range") v = kNaN;
      value[lab][{y, x}] = v;
      klass[lab][{y, x}] = class_index(cls);
      if (cmc >= 0) mc[lab][{y, x}] = cell_number(row, cmc);
    }
    const std::vector<double> xs(xs_set.begin(), xs_set.end()), ys(ys_set.begin(), ys_set.end());
    if (xs.size() >= 2 && ys.size() >= 2) {
      // Symmetric limits from the growth rates of the unstable cells (twice
      // their upper quartile), so that slow instabilities (1e-2) stay visibly
      // red beside fast decay rates; beyond the limits the colour saturates.
      std::vector<double> pos;
      for (auto& [lab, m] : value)
        for (auto& [k, v] : m)
          if (std::isfinite(v) && v > 0) pos.push_back(v);
      std::sort(pos.begin(), pos.end());
      const double q75 = pos.empty() ? 0 : pos[std::min(pos.size() - 1, pos.size() * 3 / 4)];
      const double L = std::max(2 * q75, 1e-2);
      using Values = std::map<std::string, std::map<std::pair<double, double>, double>>;
      const auto field = [&](Values& from, const std::string& lab) {
        plots::GridField f{xs, ys, std::vector<double>(xs.size() * ys.size(), kNaN)};
        for (std::size_t iy = 0; iy < ys.size(); ++iy)
          for (std::size_t ix = 0; ix < xs.size(); ++ix) {
            const auto it = from[lab].find({ys[iy], xs[ix]});
            if (it != from[lab].end()) f.values[iy * xs.size() + ix] = it->second;
          }
        return f;
      };
      const auto panel_of = [&](const std::string& lab) {
        plots::MapPanel p;
        p.title = panel_title(facts, lab);
        p.field = field(value, lab);
        p.contours.push_back({0.0, {}, "max Re(s) = 0", {}});
        add_overlays(p, facts, xs, ys);
        return p;
      };
      // The class of every cell (the categories of kernels/linear.h), beside
      // the growth-rate map: marginal cells and cells without eigenvalues
      // are told apart here, not folded into grey.
      const auto class_figure = [&](const std::string& title, const std::vector<std::string>& labs) {
        plots::MapFigure f;
        f.title = title;
        f.subtitle = escaped_markup(facts.study) + " · " + analysis + " · marginal: |max Re(s)| within the tolerance";
        f.color_scale = {plots::ColormapKind::categorical, "class", kNaN, kNaN, class_categories()};
        for (const std::string& lab : labs) {
          plots::MapPanel p;
          p.title = labs.size() > 1 ? panel_title(facts, lab) : "";
          p.field = field(klass, lab);
          add_overlays(p, facts, xs, ys);
          f.panels.push_back(std::move(p));
        }
        return f;
      };
      // Parameter Monte Carlo: the fraction of samples not linearly stable.
      const auto mc_figure = [&](const std::string& title, const std::vector<std::string>& labs) {
        plots::MapFigure f;
        f.title = title;
        f.subtitle = escaped_markup(facts.study) + " · " + analysis + " · " +
                     (facts.error_set.empty() ? std::string("sampled model errors") : without_horizon(facts.error_set));
        f.color_scale = {plots::ColormapKind::viridis, "fraction of samples not stable", 0.0, 1.0, {}};
        for (const std::string& lab : labs) {
          plots::MapPanel p;
          p.title = labs.size() > 1 ? panel_title(facts, lab) : "";
          p.field = field(mc, lab);
          p.contours.push_back({0.5, {}, "half the samples", {plots::colors::white, 2.0, plots::Dash::solid, {}}});
          add_overlays(p, facts, xs, ys);
          f.panels.push_back(std::move(p));
        }
        return f;
      };
      // One observer fills a figure of its own size; several share the run map's grid of panels.
      const auto add = [&](plots::MapFigure f, const std::string& file) {
        const plots::ImageOptions size =
            f.panels.size() > 1 ? wrap_panels(f) : plots::ImageOptions{.width = 900, .height = 640, .scale = 1};
        show_in_grid_units(f, facts.lines);
        figures.push_back({file, std::move(f), size});
      };
      add(class_figure("Linearized stability: class of each cell", labels), "linear_class.png");
      if (!mc.empty()) add(mc_figure("Linearized stability under parameter Monte Carlo", labels), "linear_mc.png");
      const auto base = [&](const std::string& title) {
        plots::MapFigure f;
        f.title = title;
        f.subtitle = escaped_markup(facts.study) + " · " + analysis + " · colour clipped at ±" + number_text_short(L) +
                     " (1/p.u. time); grey: no equilibrium, discontinuity or beyond the limits";
        f.color_scale = {plots::ColormapKind::diverging, "max Re(s) (1/p.u. time)", -L, L, {}};
        return f;
      };
      if (labels.size() > 1) {
        plots::MapFigure f = base("Linearized stability: max Re(s) of the spectrum");
        for (const std::string& lab : labels) f.panels.push_back(panel_of(lab));
        add(std::move(f), "linear_map.png");
      }
      for (const std::string& lab : labels) {
        plots::MapFigure f = base(observer_title(lab) + ": linearized stability, max Re(s)");
        f.panels.push_back(panel_of(lab));
        f.panels.back().title.clear();
        add(std::move(f), labels.size() > 1 ? "linear_map_" + lab + ".png" : "linear_map.png");
      }
    }
  }
  return figures;
}

// The equilibrium's speed error against each model/plant ratio; points
// without an equilibrium leave a gap in both panels (their class is in the
// CSV; its max_real there is the warm start's).
std::vector<LinearTraceFigure> estimation_error_figures(const fs::path& dir) {
  std::vector<LinearTraceFigure> figures;
  if (!fs::exists(dir / "estimation_error.csv")) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const std::string analysis = analysis_text(facts);
  const CsvTable t = read_csv_table(dir / "estimation_error.csv");
  const int ck = t.column("mismatch"), co = t.column("observer"), cp = t.column("param"), cr = t.column("ratio"),
            cb = t.column("speed_bias"), cm = t.column("max_real"), cs = t.column("speed"), ctq = t.column("torque"),
            ce = t.column("equilibrium"), ca = t.column("analysis");
  auto [keys, rows] = group_rows(t, ck, co);
  static const std::map<std::string, std::string> names = {
      {"Rs_ratio", "R_s"}, {"Rr_ratio", "R_r"}, {"Lm_ratio", "L_m"}, {"Lsigma_ratio", "L_{\\sigma s}, L_{\\sigma r}"}};
  for (const auto& key : keys) {
    plots::TraceFigure f;
    const auto& first = *rows[key].front();
    int missing = 0;
    f.title = observer_title(key.second) + ": steady-state speed error under a model error";
    plots::TracePanel bias, growth;
    bias.y_axis.label = "\\hat{\\omega} - \\omega (p.u.)";
    growth.y_axis.label = "max Re(s) (1/p.u. time)";
    std::map<std::string, std::size_t> curve;
    for (const auto* r : rows[key]) {
      const std::string p = (*r)[cp];
      if (!curve.count(p)) {
        curve[p] = bias.curves.size();
        const auto it = names.find(p);
        const std::string nm = it == names.end() ? p : it->second;
        bias.curves.push_back({nm, {}, {}, {}, 1.8, plots::Dash::solid});
        growth.curves.push_back({nm, {}, {}, {}, 1.8, plots::Dash::solid});
      }
      const std::size_t c = curve[p];
      const double x = cell_number(*r, cr);
      const bool eq = ce >= 0 && std::size_t(ce) < r->size() && (*r)[std::size_t(ce)] == "1";
      missing += !eq;
      bias.curves[c].time.push_back(x), growth.curves[c].time.push_back(x);
      bias.curves[c].values.push_back(cell_number(*r, cb));
      // Without an equilibrium the CSV's max_real is the warm start's: no value here.
      growth.curves[c].values.push_back(eq ? cell_number(*r, cm) : std::numeric_limits<double>::quiet_NaN());
    }
    // The mismatch's own analysis (its key, closed loop by default).
    const std::string own = ca >= 0 && std::size_t(ca) < first.size()
                                ? analysis_text(first[std::size_t(ca)])
                                : analysis;
    f.subtitle = escaped_markup(facts.study) + " · \\omega_r = " + first[cs] + ", T_L = " + first[ctq] + " p.u. · " +
                 own + (missing ? " · gaps: no equilibrium (" + std::to_string(missing) + " points)" : "");
    f.time_axis.label = "model / plant ratio";
    f.panels = {bias, growth};
    figures.push_back({"estimation_error_" + key.first + "_" + key.second + ".png", std::move(f)});
  }
  return figures;
}

namespace {

// The two tolerance files' maps differ in their words and in what a cell
// without a tolerance is called.
struct ToleranceSource {
  const char* file;
  const char* image_prefix;
  const char* kept;                // "kept linearly stable"
  std::vector<std::string> blank;  // limits drawn grey
  const char* blank_label;
};

// PREFIX_<error>.png: per error, the largest deviation from nominal each
// way, observers side by side, the row below nominal over the row above
// (the box's scale: one row); one colour scale per error across observers
// (up to the farthest end searched), grey where there is no tolerance.
std::vector<LinearFigure> tolerance_maps(const fs::path& dir, const ToleranceSource& src) {
  std::vector<LinearFigure> figures;
  if (!fs::exists(dir / src.file)) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const CsvTable t = read_csv_table(dir / src.file);
  const int cs = t.column("speed"), ct = t.column("torque"), co = t.column("observer"), ce = t.column("error"),
            cu = t.column("unit"), ca = t.column("analysis"), clev = t.column("level"), coth = t.column("others");
  const int cl[2] = {t.column("lower"), t.column("upper")}, ck[2] = {t.column("lower_limit"), t.column("upper_limit")},
            cend[2] = {t.column("lower_end"), t.column("upper_end")};
  auto [keys, rows] = group_rows(t, ce, -1);
  for (const auto& key : keys) {
    const std::string& error = key.first;
    const auto& rs = rows[key];
    std::vector<std::string> labels;
    std::set<double> xs_set, ys_set;
    std::map<std::string, std::map<std::pair<double, double>, double>> value[2];
    double top = 0;
    bool drawn = false, two_sides = false;
    for (const auto* r : rs) {
      const std::string lab = cell_text(*r, co);
      if (std::find(labels.begin(), labels.end(), lab) == labels.end()) labels.push_back(lab);
      const double x = cell_number(*r, cs), y = cell_number(*r, ct);
      xs_set.insert(x), ys_set.insert(y);
      for (int side = 0; side < 2; ++side) {
        const std::string kind = cell_text(*r, ck[side]);
        if (kind.empty()) continue;  // the box has no lower side
        two_sides = two_sides || side == 0;
        drawn = drawn || kind != "not_linearizable";
        top = std::max(top, std::fabs(cell_number(*r, cend[side])));
        const bool blank = std::find(src.blank.begin(), src.blank.end(), kind) != src.blank.end();
        value[side][lab][{y, x}] = blank ? kNaN : std::fabs(cell_number(*r, cl[side]));
      }
    }
    const std::vector<double> xs(xs_set.begin(), xs_set.end()), ys(ys_set.begin(), ys_set.end());
    if (!drawn || xs.size() < 2 || ys.size() < 2) continue;
    const std::string unit = cell_text(*rs.front(), cu);
    const bool box = error == "box";
    plots::MapFigure f;
    // The linear limits have no "others": theirs are nominal.
    const std::string others = cell_text(*rs.front(), coth) == "sampled" ? "the other errors as sampled" : "the other errors nominal";
    f.title = box ? std::string("the largest scale of the whole error box ") + src.kept
                  : escaped_markup(error) + ": the largest error " + src.kept + ", " + others;
    const std::string how = ca >= 0 ? analysis_text(cell_text(*rs.front(), ca))
                                    : "Monte Carlo, p_{unstable} at most " + cell_text(*rs.front(), clev);
    f.subtitle = escaped_markup(facts.study) + " · " + how + " · the top of the scale: to the end searched (" +
                 number_text_short(top) + ")";
    const std::string what = box ? "tolerable scale of the box"
                             : unit == "relative" ? "tolerable relative error"
                                                  : "tolerable error" + (unit.empty() ? "" : " (" + unit + ")");
    f.color_scale = {plots::ColormapKind::viridis, what, 0.0, top > 0 ? top : 1.0, {}, src.blank_label};
    for (int side = two_sides ? 0 : 1; side < 2; ++side)
      for (const std::string& lab : labels) {
        plots::MapPanel p;
        // The gains are in the run's and linearize's titles; here the row's direction.
        p.title = observer_title(lab) + (box ? "" : side == 0 ? ": error below nominal" : ": error above nominal");
        p.field = plots::GridField{xs, ys, std::vector<double>(xs.size() * ys.size(), kNaN)};
        for (std::size_t iy = 0; iy < ys.size(); ++iy)
          for (std::size_t ix = 0; ix < xs.size(); ++ix) {
            const auto it = value[side][lab].find({ys[iy], xs[ix]});
            if (it != value[side][lab].end()) p.field.values[iy * xs.size() + ix] = it->second;
          }
        add_overlays(p, facts, xs, ys);
        f.panels.push_back(std::move(p));
      }
    f.columns = int(labels.size());
    show_in_grid_units(f, facts.lines);
    figures.push_back({error_image(src.image_prefix, error), std::move(f), panels_image(int(labels.size()), two_sides ? 2 : 1)});
  }
  return figures;
}

}  // namespace

std::vector<LinearFigure> tolerance_figures(const fs::path& dir) {
  std::vector<LinearFigure> figures = tolerance_maps(
      dir, {"tolerance.csv", "tolerance", "kept linearly stable", {"nominal", "not_linearizable"}, "not stable without error"});
  for (LinearFigure& f :
       tolerance_maps(dir, {"tolerance_mc.csv", "tolerance_mc", "tolerated in simulation", {"nominal", "infeasible"},
                            "not tolerated without error, or not reached"}))
    figures.push_back(std::move(f));
  return figures;
}

namespace {

// sensitivity.csv's `absent`, in words.
std::string absent_text(const std::string& why) {
  if (why == "infeasible") return "the sensored reference does not reach the cell";
  if (why == "not_linearizable") return "the drives cannot be linearized";
  if (why == "no_equilibrium") return "some drives have no equilibrium";
  if (why == "no_variance") return "every drive alike";
  return escaped_markup(why);
}

}  // namespace

std::vector<LinearFigure> dominant_error_figures(const fs::path& dir) {
  std::vector<LinearFigure> figures;
  if (!fs::exists(dir / "sensitivity.csv")) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const CsvTable t = read_csv_table(dir / "sensitivity.csv");
  const int cs = t.column("speed"), ct = t.column("torque"), co = t.column("observer"), cout_ = t.column("output"),
            ce = t.column("error"), ctot = t.column("total"), csig = t.column("significant"), cn = t.column("samples");
  for (const char* output : {"failure", "growth"}) {
    std::vector<std::string> labels, errors;
    std::set<double> xs_set, ys_set;
    // Per (observer, cell): the largest significant total index and its error.
    std::map<std::string, std::map<std::pair<double, double>, std::pair<double, std::string>>> best;
    std::string samples;
    for (const std::vector<std::string>& r : t.rows) {
      if (cell_text(r, cout_) != output) continue;
      const std::string lab = cell_text(r, co), err = cell_text(r, ce);
      if (std::find(labels.begin(), labels.end(), lab) == labels.end()) labels.push_back(lab);
      if (std::find(errors.begin(), errors.end(), err) == errors.end()) errors.push_back(err);
      const double x = cell_number(r, cs), y = cell_number(r, ct);
      xs_set.insert(x), ys_set.insert(y);
      samples = cell_text(r, cn);
      auto& b = best[lab][{y, x}];
      if (cell_text(r, csig) == "1" && (b.second.empty() || cell_number(r, ctot) > b.first)) b = {cell_number(r, ctot), err};
    }
    const std::vector<double> xs(xs_set.begin(), xs_set.end()), ys(ys_set.begin(), ys_set.end());
    if (labels.empty() || xs.size() < 2 || ys.size() < 2) continue;
    plots::MapFigure f;
    const bool failure = std::string(output) == "failure";
    f.title = std::string("the error that drives ") + (failure ? "the failures" : "the growth rate") +
              ": the largest total Sobol index";
    f.subtitle = escaped_markup(facts.study) + " \u00b7 " +
                 (failure ? "failure indicator (p_{unstable})" : "closed-loop max Re(s)") + " \u00b7 N = " + samples +
                 " \u00b7 blank: no significant index (its interval above 0)";
    std::vector<plots::Category> cats;
    for (const std::string& e : errors) cats.push_back({escaped_markup(e), std::nullopt, false});
    f.color_scale = {plots::ColormapKind::categorical, "dominant error", kNaN, kNaN, cats,
                     "no significant index, or none computed"};
    for (const std::string& lab : labels) {
      plots::MapPanel p;
      p.title = observer_title(lab);
      p.field = plots::GridField{xs, ys, std::vector<double>(xs.size() * ys.size(), kNaN)};
      for (const auto& [cell, b] : best[lab])
        if (!b.second.empty()) {
          const std::size_t ix = std::size_t(std::find(xs.begin(), xs.end(), cell.second) - xs.begin());
          const std::size_t iy = std::size_t(std::find(ys.begin(), ys.end(), cell.first) - ys.begin());
          p.field.values[iy * xs.size() + ix] =
              double(std::find(errors.begin(), errors.end(), b.second) - errors.begin());
        }
      add_overlays(p, facts, xs, ys);
      f.panels.push_back(std::move(p));
    }
    f.columns = int(labels.size());
    show_in_grid_units(f, facts.lines);
    figures.push_back({std::string("dominant_error_") + output + ".png", std::move(f), panels_image(int(labels.size()), 1)});
  }
  return figures;
}

std::vector<LinearBarFigure> tornado_figures(const fs::path& dir) {
  std::vector<LinearBarFigure> figures;
  if (!fs::exists(dir / "sensitivity.csv")) return figures;
  std::ifstream in(dir / "manifest.json");
  const nlohmann::json m = nlohmann::json::parse(in, nullptr, false);
  const nlohmann::json* cells = nullptr;
  if (m.is_object() && m.contains("tolerance") && m["tolerance"].is_object() && m["tolerance"].contains("sensitivity") &&
      m["tolerance"]["sensitivity"].is_object() && m["tolerance"]["sensitivity"].contains("tornado"))
    cells = &m["tolerance"]["sensitivity"]["tornado"];
  if (!cells || !cells->is_array()) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const CsvTable t = read_csv_table(dir / "sensitivity.csv");
  const int cs = t.column("speed"), ct = t.column("torque"), co = t.column("observer"), cout_ = t.column("output"),
            ce = t.column("error"), cn = t.column("samples"), cabs = t.column("absent");
  for (const nlohmann::json& c : *cells) {
    if (!c.is_array() || c.size() != 2 || !c[0].is_number() || !c[1].is_number()) continue;
    const double speed = c[0].get<double>(), torque = c[1].get<double>();
    std::vector<std::string> labels;
    for (const std::vector<std::string>& r : t.rows)
      if (cell_number(r, cs) == speed && cell_number(r, ct) == torque &&
          std::find(labels.begin(), labels.end(), cell_text(r, co)) == labels.end())
        labels.push_back(cell_text(r, co));
    for (const std::string& lab : labels) {
      // Per error: the four indices and their intervals.
      std::vector<std::string> errors;
      std::map<std::string, std::map<std::string, const std::vector<std::string>*>> row_of;  // output -> error -> row
      std::string samples, absent[2];
      for (const std::vector<std::string>& r : t.rows) {
        if (cell_number(r, cs) != speed || cell_number(r, ct) != torque || cell_text(r, co) != lab) continue;
        const std::string err = cell_text(r, ce), out = cell_text(r, cout_);
        if (std::find(errors.begin(), errors.end(), err) == errors.end()) errors.push_back(err);
        row_of[out][err] = &r;
        samples = cell_text(r, cn);
        absent[out == "failure" ? 0 : 1] = cell_text(r, cabs);
      }
      // Largest failure total first (a missing one last).
      const auto total_of = [&](const std::string& e) {
        const auto* r = row_of["failure"][e];
        const double v = r ? cell_number(*r, t.column("total")) : kNaN;
        return std::isfinite(v) ? v : -1e300;
      };
      std::stable_sort(errors.begin(), errors.end(), [&](const std::string& a, const std::string& b) {
        return total_of(a) > total_of(b);
      });
      plots::BarFigure f;
      f.title = "Sobol indices at (" + number_text_short(speed) + ", " + number_text_short(torque) + "): " +
                observer_title(lab);
      std::string sub = escaped_markup(facts.study) + " \u00b7 N = " + samples + " \u00b7 95 % bootstrap intervals";
      for (int k = 0; k < 2; ++k)
        if (!absent[k].empty())
          sub += std::string("\n") + (k == 0 ? "failure" : "growth rate") + ": no indices (" + absent_text(absent[k]) + ")";
      f.subtitle = sub;
      for (const std::string& e : errors) f.rows.push_back(escaped_markup(e));
      const std::pair<const char*, const char*> series[4] = {
          {"failure", "first"}, {"failure", "total"}, {"growth", "first"}, {"growth", "total"}};
      for (const auto& [out, which] : series) {
        plots::BarSeries b;
        b.label = std::string(out == std::string("failure") ? "failure" : "growth rate") +
                  (which == std::string("first") ? ", first order" : ", total");
        const int cv = t.column(which), clo = t.column(std::string(which) + "_lo"), chi = t.column(std::string(which) + "_hi");
        for (const std::string& e : errors) {
          const auto* r = row_of[out][e];
          b.values.push_back(r ? cell_number(*r, cv) : kNaN);
          b.low.push_back(r ? cell_number(*r, clo) : kNaN);
          b.high.push_back(r ? cell_number(*r, chi) : kNaN);
        }
        f.series.push_back(std::move(b));
      }
      f.value_axis.label = "Sobol index";
      std::string file = "tornado_" + lab + "_" + number_text_short(speed) + "_" + number_text_short(torque) + ".png";
      figures.push_back({std::move(file), std::move(f)});
    }
  }
  return figures;
}

std::vector<LinearFigure> compare_figures(const fs::path& dir) {
  std::vector<LinearFigure> figures;
  if (!fs::exists(dir / "compare.csv")) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  std::ifstream in(dir / "manifest.json");
  const nlohmann::json m = nlohmann::json::parse(in, nullptr, false);
  std::string a = "A", b = "B";
  if (m.is_object() && m.contains("observers") && m["observers"].is_array() && m["observers"].size() == 2 &&
      m["observers"][0].is_string() && m["observers"][1].is_string())
    a = m["observers"][0].get<std::string>(), b = m["observers"][1].get<std::string>();
  const CsvTable t = read_csv_table(dir / "compare.csv");
  const int cs = t.column("speed"), ct = t.column("torque"), cd = t.column("difference"), csig = t.column("significant");
  std::set<double> xs_set, ys_set;
  for (const auto& r : t.rows) xs_set.insert(cell_number(r, cs)), ys_set.insert(cell_number(r, ct));
  const std::vector<double> xs(xs_set.begin(), xs_set.end()), ys(ys_set.begin(), ys_set.end());
  if (xs.size() < 2 || ys.size() < 2) return figures;
  plots::MapPanel p;
  p.title = observer_title(a) + " minus " + observer_title(b);
  p.field = plots::GridField{xs, ys, std::vector<double>(xs.size() * ys.size(), kNaN)};
  std::vector<double> mask(xs.size() * ys.size(), 0.0);
  int significant = 0;
  for (const auto& r : t.rows) {
    const std::size_t ix = std::size_t(std::find(xs.begin(), xs.end(), cell_number(r, cs)) - xs.begin());
    const std::size_t iy = std::size_t(std::find(ys.begin(), ys.end(), cell_number(r, ct)) - ys.begin());
    p.field.values[iy * xs.size() + ix] = cell_number(r, cd);
    if (cell_text(r, csig) == "1") mask[iy * xs.size() + ix] = 1, ++significant;
  }
  if (significant > 0) p.contours.push_back({0.5, mask, "significant (Benjamini-Hochberg, FDR 0.05)"});
  add_overlays(p, facts, xs, ys);
  plots::MapFigure f;
  f.title = "paired difference of p_{unstable}: " + observer_title(a) + " minus " + observer_title(b);
  f.subtitle = escaped_markup(facts.study) + " \u00b7 the same machines in every cell \u00b7 exact McNemar test per cell";
  f.color_scale = {plots::ColormapKind::diverging, "p_{unstable} difference", -1.0, 1.0, {}, "not feasible in both"};
  f.panels.push_back(std::move(p));
  show_in_grid_units(f, facts.lines);
  figures.push_back({"compare.png", std::move(f), panels_image(1, 1)});
  return figures;
}

// tolerance_curve_<error>.png: the smallest stable |omega_s| at the
// headline's torque against each error's deviation, one curve per
// observer; a gap where the scan's first speed is already not stable.
std::vector<LinearTraceFigure> tolerance_curve_figures(const fs::path& dir) {
  std::vector<LinearTraceFigure> figures;
  if (!fs::exists(dir / "tolerance_curve.csv")) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const CsvTable t = read_csv_table(dir / "tolerance_curve.csv");
  const int ce = t.column("error"), co = t.column("observer"), cd = t.column("deviation"), cw = t.column("min_abs_omega_s"),
            cu = t.column("unit"), ctq = t.column("torque"), ca = t.column("analysis");
  auto [keys, rows] = group_rows(t, ce, -1);
  for (const auto& key : keys) {
    const auto& rs = rows[key];
    const auto& first = *rs.front();
    plots::TraceFigure f;
    f.title = "Smallest |\\omega_s| held linearly stable against the " + escaped_markup(key.first) + " error";
    f.subtitle = escaped_markup(facts.study) + " · T_L = " + first[std::size_t(ctq)] + " p.u. · " +
                 analysis_text(first[std::size_t(ca)]) +
                 " · the other errors nominal; gaps: not stable at the scan's first speed";
    const std::string unit = first[std::size_t(cu)];
    f.time_axis.label = escaped_markup(key.first) + " error" +
                        (unit == "relative" ? " (relative)" : unit.empty() ? "" : " (" + unit + ")");
    plots::TracePanel panel;
    panel.y_axis.label = "min |\\omega_s| (rad per p.u. time)";
    std::map<std::string, std::size_t> curve;
    for (const auto* r : rs) {
      const std::string lab = (*r)[std::size_t(co)];
      if (!curve.count(lab)) {
        curve[lab] = panel.curves.size();
        panel.curves.push_back({observer_title(lab), {}, {}, {}, 1.8, plots::Dash::solid});
      }
      auto& c = panel.curves[curve[lab]];
      c.time.push_back(cell_number(*r, cd));
      c.values.push_back(cell_number(*r, cw));  // empty (NaN) where nothing was stable
    }
    f.panels = {panel};
    figures.push_back({error_image("tolerance_curve", key.first), std::move(f)});
  }
  return figures;
}

std::vector<LinearTraceFigure> tune_figures(const fs::path& dir) {
  std::vector<LinearTraceFigure> figures;
  if (!fs::exists(dir / "tune.csv")) return figures;
  const ManifestFacts facts = read_manifest_facts(dir);
  const CsvTable t = read_csv_table(dir / "tune.csv");
  const int ce = t.column("evaluation"), co = t.column("objective"), cf = t.column("feasible");
  if (ce < 0 || co < 0 || cf < 0) throw CsvError((dir / "tune.csv").string() + ":1: not the header of tune.csv");
  plots::TraceCurve each{"each evaluation (feasible)", {}, {}, {}, 1.0, plots::Dash::solid};
  plots::TraceCurve best{"best so far", {}, {}, {}, 2.4, plots::Dash::solid};
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& r : t.rows) {
    const double e = cell_number(r, ce) + 1, v = cell_number(r, co);
    const bool feasible = r[std::size_t(cf)] == "1";
    each.time.push_back(e);
    each.values.push_back(feasible ? v : kNaN);
    if (feasible) lowest = std::min(lowest, v);
    best.time.push_back(e);
    best.values.push_back(std::isfinite(lowest) ? lowest : kNaN);
  }
  plots::TraceFigure f;
  f.title = "Tuning: the objective per evaluation";
  f.subtitle = escaped_markup(facts.study) + " \u00b7 closed-loop linearization over the error box; infeasible "
               "evaluations (a constraint broken) not drawn";
  f.time_axis.label = "evaluation";
  plots::TracePanel panel;
  panel.y_axis.label = "objective";
  panel.curves = {each, best};
  f.panels = {panel};
  figures.push_back({"tune_convergence.png", std::move(f)});
  return figures;
}

std::vector<std::string> render_linear_directory(const fs::path& dir, bool quiet) {
  std::vector<std::string> written;
  const bool have_map = fs::exists(dir / "linear_map.csv"), have_spectra = fs::exists(dir / "spectra.csv");
  if (!have_map && !have_spectra && !fs::exists(dir / "adaptation_tf.csv") && !fs::exists(dir / "estimation_error.csv") &&
      !fs::exists(dir / "tolerance.csv") && !fs::exists(dir / "compare.csv") && !fs::exists(dir / "tune.csv"))
    return written;
  const ManifestFacts facts = read_manifest_facts(dir);
  plots::Renderer renderer;
  const auto save = [&](const plots::RenderedFigure& r, const std::string& name) {
    write_image(dir, name, r, written);
    if (!quiet) std::cerr << "imrobust: drew " << (dir / name).string() << "\n";
  };
  const std::string analysis = analysis_text(facts);

  for (const LinearFigure& f : linear_map_figures(dir)) save(renderer.render(f.figure, f.options), f.file);
  for (const LinearFigure& f : tolerance_figures(dir)) save(renderer.render(f.figure, f.options), f.file);
  for (LinearTraceFigure& f : tolerance_curve_figures(dir))
    save(renderer.render(f.figure, {.width = 900, .height = 640, .scale = 1}), f.file);
  for (const LinearFigure& f : dominant_error_figures(dir)) save(renderer.render(f.figure, f.options), f.file);
  for (const LinearFigure& f : compare_figures(dir)) save(renderer.render(f.figure, f.options), f.file);
  for (const LinearBarFigure& f : tornado_figures(dir)) save(renderer.render(f.figure), f.file);
  for (LinearTraceFigure& f : tune_figures(dir))
    save(renderer.render(f.figure, {.width = 900, .height = 640, .scale = 1}), f.file);

  if (have_spectra) {
    const CsvTable t = read_csv_table(dir / "spectra.csv");
    const int cw = t.column("sweep"), co = t.column("observer"), cp = t.column("param"), cv = t.column("value"),
              cr = t.column("re_s"), ci = t.column("im_s"), csp = t.column("speed"), ctq = t.column("torque"),
              cmr = t.column("max_real"), ccl = t.column("class");
    auto [keys, rows] = group_rows(t, cw, co);  // (sweep, observer) in file order
    for (const auto& k : keys) {
      const auto& rs = rows[k];
      const std::string param = (*rs.front())[cp];
      plots::SpectrumSeries s;
      double vmin = 1e300, vmax = -1e300;
      int missing = 0;
      for (const auto* r : rs) {
        // A point without an equilibrium has the warm start's spectrum in the CSV: not drawn.
        const std::string cls = ccl >= 0 && std::size_t(ccl) < r->size() ? (*r)[std::size_t(ccl)] : "";
        if (cls == "no_equilibrium" || cls == "out_of_range") {
          ++missing;
          continue;
        }
        s.real.push_back(cell_number(*r, cr));
        s.imag.push_back(cell_number(*r, ci));
        s.parameter.push_back(cell_number(*r, cv));
        vmin = std::min(vmin, s.parameter.back()), vmax = std::max(vmax, s.parameter.back());
      }
      std::string where;
      if (param != "speed") where += "\\omega_r = " + (*rs.front())[csp] + ", ";
      if (param != "torque") where += "T_L = " + (*rs.front())[ctq] + " p.u., ";
      if (missing) where += std::to_string(missing) + " eigenvalues of points without an equilibrium left out, ";
      if (s.parameter.empty()) vmin = 0, vmax = 1;
      const auto fig = [&](bool zoom) {
        plots::SpectrumFigure f;
        f.title = observer_title(k.second) + ": spectrum along " + param_label(param);
        f.subtitle = escaped_markup(facts.study) + " · " + where + analysis + (zoom ? " · zoom near the imaginary axis" : "");
        f.real_axis.label = "Re(s) (1/p.u. time)";
        f.imag_axis.label = "Im(s) (rad/p.u. time)";
        f.color_scale = {plots::ColormapKind::viridis, param_label(param), vmin, vmax > vmin ? vmax : vmin + 1, {}};
        plots::SpectrumSeries z = s;
        if (zoom) {
          // The window: three times the spread of each point's rightmost
          // eigenvalue (max Re(s)) about the imaginary axis, at least 0.02.
          double w = 0.02;
          for (const auto* r : rs) {
            const double m = cell_number(*r, cmr);
            if (std::isfinite(m)) w = std::max(w, std::min(1.0, 3 * std::fabs(m)));
          }
          double re_hi = 0.25 * w, im = 0.02;
          for (std::size_t i = 0; i < s.real.size(); ++i)
            if (s.real[i] >= -w) re_hi = std::max(re_hi, 1.2 * s.real[i]), im = std::max(im, 1.1 * std::fabs(s.imag[i]));
          f.real_axis.min = -w, f.real_axis.max = re_hi;
          f.imag_axis.min = -im, f.imag_axis.max = im;
          z = {};
          for (std::size_t i = 0; i < s.real.size(); ++i)
            if (s.real[i] >= -w) z.real.push_back(s.real[i]), z.imag.push_back(s.imag[i]), z.parameter.push_back(s.parameter[i]);
        }
        f.series.push_back(z);
        return f;
      };
      const std::string base = "spectra_" + k.first + "_" + k.second;
      save(renderer.render(fig(false), {.width = 900, .height = 640, .scale = 1}), base + ".png");
      save(renderer.render(fig(true), {.width = 900, .height = 640, .scale = 1}), base + "_zoom.png");
    }
  }
  // The adaptation loop's frequency response: |G| and its phase against
  // log10 w, one curve per observer, one figure per [[linear.tf]] point.
  if (fs::exists(dir / "adaptation_tf.csv")) {
    const CsvTable t = read_csv_table(dir / "adaptation_tf.csv");
    const int ck = t.column("tf"), co = t.column("observer"), cw = t.column("w"), ca = t.column("abs_g"),
              cph = t.column("phase_deg"), cg = t.column("dc_gain"), cs = t.column("speed"), ctq = t.column("torque");
    std::vector<std::string> keys;
    std::map<std::string, std::vector<const std::vector<std::string>*>> rows;
    for (const auto& row : t.rows) {
      if (!rows.count(row[ck])) keys.push_back(row[ck]);
      rows[row[ck]].push_back(&row);
    }
    for (const std::string& k : keys) {
      plots::TraceFigure f;
      const auto& first = *rows[k].front();
      f.title = "Adaptation loop G(j\\omega): from the speed error to (\\hat{i} - i) \\times \\hat{\\psi}";
      f.subtitle = escaped_markup(facts.study) + " · \\omega_r = " + first[cs] + ", T_L = " + first[ctq] +
                   " p.u. · G(0) < 0: the real pole crosses into the right half-plane";
      f.time_axis.label = "log_{10} \\omega (rad per p.u. time)";
      plots::TracePanel mag, ph;
      mag.y_axis.label = "20 log_{10} |G|";
      ph.y_axis.label = "arg G (deg)";
      std::map<std::string, std::size_t> curve;
      for (const auto* r : rows[k]) {
        const std::string lab = (*r)[co];
        if (!curve.count(lab)) {
          curve[lab] = mag.curves.size();
          const double g0 = cell_number(*r, cg);
          mag.curves.push_back({observer_title(lab) + " (G(0) = " + number_text_short(g0) + ")", {}, {}, {}, 1.8, plots::Dash::solid});
          ph.curves.push_back({observer_title(lab), {}, {}, {}, 1.8, plots::Dash::solid});
        }
        const std::size_t c = curve[lab];
        const double lw = std::log10(cell_number(*r, cw));
        mag.curves[c].time.push_back(lw), ph.curves[c].time.push_back(lw);
        mag.curves[c].values.push_back(20 * std::log10(cell_number(*r, ca)));
        ph.curves[c].values.push_back(cell_number(*r, cph));
      }
      f.panels = {mag, ph};
      save(renderer.render(f, {.width = 900, .height = 640, .scale = 1}), "adaptation_tf_" + k + ".png");
    }
  }

  for (LinearTraceFigure& f : estimation_error_figures(dir))
    save(renderer.render(f.figure, {.width = 900, .height = 640, .scale = 1}), f.file);
  return written;
}

}  // namespace imr::engine
