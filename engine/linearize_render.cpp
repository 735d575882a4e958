// Images of imrobust linearize, drawn from linear_map.csv and spectra.csv
// (the CSVs are the source of truth): the linear map with the diverging
// colour map centred on zero for max Re(s), the max Re = 0 contour, the
// omega_s = 0 line and the torque limit; spectra in the complex plane
// coloured by the swept parameter (the paper's Figs. 3-7).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "engine/csv_table.h"
#include "engine/drive_lines.h"
#include "engine/linearize.h"
#include "plots/renderer.h"

namespace imr::engine {

namespace fs = std::filesystem;
namespace plots = imrobust::plots;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Facts {
  double Rr = 0.032, flux_ref = 1.0, torque_limit = 0.9;
  bool stator_axis = false;
  std::string study = "study", analysis = "estimator";
  std::vector<std::string> observers;
};

Facts read_facts(const fs::path& dir) {
  Facts f;
  std::ifstream in(dir / "manifest.json");
  if (!in) return f;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    f.study = j.value("study_name", f.study);
    if (j.contains("linear")) f.analysis = j["linear"].value("analysis", f.analysis);
    const nlohmann::json& s = j.at("study");
    f.Rr = s.at("machine").at("per_unit").at("Rr").get<double>();
    f.flux_ref = s.at("control").at("flux_ref").get<double>();
    f.torque_limit = s.at("control").at("torque_limit").get<double>();
    f.stator_axis = s.at("grid").at("speed_axis") == "stator_frequency";
  } catch (const std::exception&) {
  }
  return f;
}

// Free text in a label: '_' and '^' would start a subscript/superscript.
std::string escaped(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '_' || c == '^' || c == '{' || c == '}' || c == '\\') o += '\\';
    o += c;
  }
  return o;
}

std::string pretty(const std::string& label) {
  if (label == "afo_classical") return "classical AFO";
  if (label == "afo_robust") return "robust AFO";
  if (label == "nafo") return "NAFO";
  return escaped(label);
}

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

void add_overlays(plots::MapPanel& panel, const Facts& o, const std::vector<double>& xs, const std::vector<double>& ys) {
  add_drive_lines(panel, {o.Rr, o.flux_ref, o.torque_limit, o.stator_axis}, xs, ys,
                  {plots::colors::black, 2.0, plots::Dash::dashed, plots::colors::white.with_alpha(0.8f)});
}

}  // namespace

std::vector<std::string> render_linear_directory(const fs::path& dir, bool quiet) {
  std::vector<std::string> written;
  const bool have_map = fs::exists(dir / "linear_map.csv"), have_spectra = fs::exists(dir / "spectra.csv");
  if (!have_map && !have_spectra) return written;
  const Facts facts = read_facts(dir);
  plots::Renderer renderer;
  const auto save = [&](const plots::RenderedFigure& r, const std::string& name) {
    plots::write_png(dir / name, r.image);
    written.push_back(name);
    if (!quiet) std::cerr << "imrobust: drew " << (dir / name).string() << "\n";
  };
  const std::string analysis = facts.analysis == "closed_loop" ? "closed loop (sampled)" : "estimator (sampled)";

  if (have_map) {
    const CsvTable t = read_csv_table(dir / "linear_map.csv");
    const int cs = t.column("speed"), ct = t.column("torque"), cm = t.column("max_real"), co = t.column("observer"),
              cc = t.column("class");
    std::vector<std::string> labels;
    std::set<double> xs_set, ys_set;
    std::map<std::string, std::map<std::pair<double, double>, double>> value;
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
      const auto field = [&](const std::string& lab) {
        plots::GridField f{xs, ys, std::vector<double>(xs.size() * ys.size(), kNaN)};
        for (std::size_t iy = 0; iy < ys.size(); ++iy)
          for (std::size_t ix = 0; ix < xs.size(); ++ix) {
            const auto it = value[lab].find({ys[iy], xs[ix]});
            if (it != value[lab].end()) f.values[iy * xs.size() + ix] = it->second;
          }
        return f;
      };
      const auto panel_of = [&](const std::string& lab) {
        plots::MapPanel p;
        p.title = pretty(lab);
        p.field = field(lab);
        p.contours.push_back({0.0, {}, "max Re(s) = 0", {}});
        add_overlays(p, facts, xs, ys);
        return p;
      };
      const auto base = [&](const std::string& title) {
        plots::MapFigure f;
        f.title = title;
        f.subtitle = escaped(facts.study) + " · " + analysis + " · colour clipped at ±" + number_text_short(L) +
                     " (1/p.u. time); grey: no equilibrium, discontinuity or beyond the limits";
        f.x_axis.label = facts.stator_axis ? "stator frequency \\omega_s (p.u.)" : "rotor speed \\omega_r (p.u.)";
        f.y_axis.label = "torque T_L (p.u.)";
        f.color_scale = {plots::ColormapKind::diverging, "max Re(s) (1/p.u. time)", -L, L, {}};
        return f;
      };
      if (labels.size() > 1) {
        plots::MapFigure f = base("Linearized stability: max Re(s) of the spectrum");
        for (const std::string& lab : labels) f.panels.push_back(panel_of(lab));
        save(renderer.render(f, {.width = int(360 * labels.size() + 220), .height = 640, .scale = 1}),
             "linear_map.png");
      }
      for (const std::string& lab : labels) {
        plots::MapFigure f = base(pretty(lab) + ": linearized stability, max Re(s)");
        f.panels.push_back(panel_of(lab));
        f.panels.back().title.clear();
        save(renderer.render(f, {.width = 900, .height = 640, .scale = 1}),
             labels.size() > 1 ? "linear_map_" + lab + ".png" : "linear_map.png");
      }
    }
  }

  if (have_spectra) {
    const CsvTable t = read_csv_table(dir / "spectra.csv");
    const int cw = t.column("sweep"), co = t.column("observer"), cp = t.column("param"), cv = t.column("value"),
              cr = t.column("re_s"), ci = t.column("im_s"), csp = t.column("speed"), ctq = t.column("torque"),
              cmr = t.column("max_real");
    // (sweep, observer) in file order.
    std::vector<std::pair<std::string, std::string>> keys;
    std::map<std::pair<std::string, std::string>, std::vector<const std::vector<std::string>*>> rows;
    for (const auto& row : t.rows) {
      const auto k = std::make_pair(row[cw], row[co]);
      if (!rows.count(k)) keys.push_back(k);
      rows[k].push_back(&row);
    }
    for (const auto& k : keys) {
      const auto& rs = rows[k];
      const std::string param = (*rs.front())[cp];
      plots::SpectrumSeries s;
      double vmin = 1e300, vmax = -1e300;
      for (const auto* r : rs) {
        s.real.push_back(cell_number(*r, cr));
        s.imag.push_back(cell_number(*r, ci));
        s.parameter.push_back(cell_number(*r, cv));
        vmin = std::min(vmin, s.parameter.back()), vmax = std::max(vmax, s.parameter.back());
      }
      std::string where;
      if (param != "speed") where += "\\omega_r = " + (*rs.front())[csp] + ", ";
      if (param != "torque") where += "T_L = " + (*rs.front())[ctq] + " p.u., ";
      const auto fig = [&](bool zoom) {
        plots::SpectrumFigure f;
        f.title = pretty(k.second) + ": spectrum along " + param_label(param);
        f.subtitle = escaped(facts.study) + " · " + where + analysis + (zoom ? " · zoom near the imaginary axis" : "");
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
  return written;
}

}  // namespace imr::engine
