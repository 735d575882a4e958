// Map images from map.csv (and trace images from trace.csv), drawn with
// plots/. Reads only the result directory: `imrobust render DIR` and the
// end of `imrobust run` go through the same function.
#include "engine/figures/render.h"
#include "engine/figures/write_image.h"
#include "engine/csv_table.h"
#include "engine/figures/drive_lines.h"
#include "engine/figures/manifest_facts.h"
#include "engine/figures/panels.h"
#include "engine/figures/trace_figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "plots/renderer.h"

namespace imr::engine {

namespace fs = std::filesystem;
namespace plots = imr::plots;

bool rendering_available() { return true; }

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Table = CsvTable;

struct ObserverMap {
  std::string label;
  std::map<std::pair<double, double>, std::vector<std::string>> cells;  // (torque, speed) -> row
};

plots::GridField field_of(const Table& t, const ObserverMap& m, const std::vector<double>& xs,
                          const std::vector<double>& ys, const std::string& column) {
  plots::GridField f{xs, ys, std::vector<double>(xs.size() * ys.size(), kNaN)};
  const int c = t.column(column);
  if (c < 0) return f;
  for (std::size_t iy = 0; iy < ys.size(); ++iy)
    for (std::size_t ix = 0; ix < xs.size(); ++ix) {
      const auto it = m.cells.find({ys[iy], xs[ix]});
      if (it != m.cells.end() && std::size_t(c) < it->second.size())
        f.values[iy * xs.size() + ix] = to_number(it->second[std::size_t(c)]);
    }
  return f;
}

// The NAFO's structural speed bias ((48) is the leaky AFO at its
// equilibrium, kernels/README.md "The NAFO"): a subtitle line per NAFO
// whose stable cells are biased beyond 1 %, from the map's own mean signed
// speed errors.
std::string nafo_bias_lines(const Table& t, const std::vector<ObserverMap>& maps, const ManifestFacts& ov) {
  const int c_err = t.column("err_signed_mean"), c_w = t.column("omega"), c_p = t.column("p_unstable");
  if (c_err < 0 || c_w < 0 || c_p < 0) return "";
  std::string out;
  for (const ObserverMap& m : maps) {
    if (!ov.nafo.count(m.label)) continue;
    double from = kNaN, worst = 0, worst_w = 0;
    for (const auto& [key, row] : m.cells) {
      if (std::size_t(std::max({c_err, c_w, c_p})) >= row.size() || to_number(row[std::size_t(c_p)]) != 0) continue;
      const double e = to_number(row[std::size_t(c_err)]), w = to_number(row[std::size_t(c_w)]);
      if (!(std::fabs(e) > 0.01)) continue;
      if (!(std::fabs(w) >= from)) from = std::fabs(w);
      if (std::fabs(e) > std::fabs(worst)) worst = e, worst_w = w;
    }
    if (std::isnan(from)) continue;
    char buf[200];
    std::snprintf(buf, sizeof buf, ": speed estimate biased beyond 1%% from |\\omega| = %.3g p.u. (%+.3g at \\omega = %.3g), (48)'s own bias",
                  from, worst, worst_w);
    out += "\n" + escaped_markup(m.label) + buf;
  }
  return out;
}

// Cell edges along one axis: halfway between centres, and as far again
// beyond the outermost ones (plots::GridField's cells).
std::vector<double> cell_edges(const std::vector<double>& c) {
  std::vector<double> e;
  if (c.size() < 2) return e;
  e.push_back(c[0] - 0.5 * (c[1] - c[0]));
  for (std::size_t i = 1; i < c.size(); ++i) e.push_back(0.5 * (c[i - 1] + c[i]));
  e.push_back(c.back() + 0.5 * (c.back() - c[c.size() - 2]));
  return e;
}

// Cells filled from a computed neighbour (adaptive.coarse, map.csv's
// computed = 0): one diagonal stroke across each.
void add_filled_hatch(plots::MapPanel& panel, const std::vector<double>& xs, const std::vector<double>& ys,
                      const plots::GridField& computed) {
  const std::vector<double> ex = cell_edges(xs), ey = cell_edges(ys);
  if (ex.empty() || ey.empty()) return;
  plots::PolylineOverlay hatch{{}, {}, "filled from the nearest computed cell, not computed",
                               {plots::colors::white, 1.5, plots::Dash::solid, plots::colors::black.with_alpha(0.5f)}};
  for (std::size_t iy = 0; iy < ys.size(); ++iy)
    for (std::size_t ix = 0; ix < xs.size(); ++ix) {
      if (computed.values[iy * xs.size() + ix] != 0) continue;
      hatch.x.insert(hatch.x.end(), {ex[ix], ex[ix + 1], kNaN});
      hatch.y.insert(hatch.y.end(), {ey[iy], ey[iy + 1], kNaN});
    }
  if (!hatch.x.empty()) panel.lines.push_back(std::move(hatch));
}

void add_overlays(plots::MapPanel& panel, const ManifestFacts& o, const std::vector<double>& xs,
                  const std::vector<double>& ys, const plots::GridField& feasible, const plots::GridField& computed) {
  add_drive_lines(panel, o.lines, xs, ys,
                  {plots::colors::white, 2.5, plots::Dash::dashed, plots::colors::black.with_alpha(0.6f)});
  add_filled_hatch(panel, xs, ys, computed);
  bool any_infeasible = false;
  for (double v : feasible.values) any_infeasible |= v == 0;
  if (any_infeasible && xs.size() > 1 && ys.size() > 1)
    panel.contours.push_back({0.5, feasible.values, "sensored drive reaches the point", {}});
}

}  // namespace

plots::TraceFigure trace_figure(const ManifestFacts& ov, const std::string& label, const std::string& sample,
                                const std::function<std::vector<double>(const char*)>& series, double frozen_at) {
  plots::TraceFigure f;
  f.title = trace_title(ov, label, sample);
  f.subtitle = trace_subtitle(ov);
  f.time = series("t");
  // Each row's extremes over its window, where trace.csv has them: the
  // curve runs min, max, max, min ... at each row's time, so a ripple
  // faster than the decimation is drawn as its band, not as an alias.
  const auto envelope = [&](plots::TraceCurve& c, const std::vector<double>& lo, const std::vector<double>& hi) {
    if (lo.size() != f.time.size() || hi.size() != f.time.size() || c.values.size() != f.time.size()) return;
    c.values.clear();
    for (std::size_t k = 0; k < f.time.size(); ++k) {
      const bool up = k % 2 == 0;
      c.time.insert(c.time.end(), {f.time[k], f.time[k]});
      c.values.insert(c.values.end(), {up ? lo[k] : hi[k], up ? hi[k] : lo[k]});
    }
  };
  // Member by member: brace-initialized panels and curves make GCC 12
  // warn (-Wmissing-field-initializers, -Wmaybe-uninitialized).
  using Curves = std::initializer_list<std::pair<const char*, const char*>>;  // label, column
  auto panel = [&](const char* axis, Curves curves) {
    plots::TracePanel p;
    p.y_axis.label = axis;
    for (const auto& [name, col] : curves) {
      plots::TraceCurve c;
      c.label = name;
      c.values = series(col);
      if (c.values.empty()) continue;
      envelope(c, series((std::string(col) + "_min").c_str()), series((std::string(col) + "_max").c_str()));
      p.curves.push_back(std::move(c));
    }
    return p;
  };
  // The sensored reference's drive uses the plant's state: the observer
  // that runs beside it only watches, so its estimates are not drawn as
  // the drive's. A filtered s_omega only where the observer filters it.
  if (label == "sensored") {
    f.panels.push_back(panel("speed (p.u.)", {{"\\omega", "omega"}, {"\\omega^*", "omega_ref"}}));
    f.panels.push_back(panel("torque (p.u.)", {{"T_e", "te"}}));
    f.panels.push_back(panel("|\\psi|^2 (p.u.)", {{"|\\psi|^2", "psi_sq"}}));
  } else {
    f.panels.push_back(
        panel("speed (p.u.)", {{"\\omega", "omega"}, {"\\hat{\\omega}", "omega_hat"}, {"\\omega^*", "omega_ref"}}));
    f.panels.push_back(panel("torque (p.u.)", {{"T_e", "te"}, {"\\hat{T}_e", "te_hat"}}));
    f.panels.push_back(panel("|\\psi|^2 (p.u.)", {{"|\\psi|^2", "psi_sq"}, {"|\\hat{\\psi}|^2", "psi_hat_sq"}}));
    if (ov.filtered.count(label))
      f.panels.push_back(panel("s_\\omega", {{"s_\\omega", "s_omega"}, {"s_{\\omega f}", "s_filt"}}));
    else
      f.panels.push_back(panel("s_\\omega", {{"s_\\omega", "s_omega"}}));
  }
  if (std::isfinite(frozen_at)) {
    // A vertical line over each panel's values at the freeze.
    for (std::size_t k = 0; k < f.panels.size(); ++k) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const plots::TraceCurve& c : f.panels[k].curves)
        for (double v : c.values)
          if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      if (!(lo <= hi)) continue;
      plots::TraceCurve mark;
      mark.label = k == 0 ? "lane frozen (diverged)" : "";
      mark.time = {frozen_at, frozen_at};
      mark.values = {lo, hi};
      mark.color = plots::colors::muted_text;
      mark.width = 1.2;
      mark.dash = plots::Dash::dashed;
      f.panels[k].curves.push_back(std::move(mark));
    }
    std::ostringstream t;
    t << frozen_at;
    f.subtitle += "\n\u00b7 diverged at t = " + t.str() + " s: the lane was frozen there, its trace ends";
  }
  return f;
}

std::vector<std::string> render_directory(const fs::path& dir, bool quiet) {
  std::vector<std::string> written;
  const bool have_map = fs::exists(dir / "map.csv"), have_trace = fs::exists(dir / "trace.csv");
  if (!have_map && !have_trace) return written;
  plots::Renderer renderer;
  const ManifestFacts ov = read_manifest_facts(dir);
  const auto save = [&](const plots::RenderedFigure& r, const std::string& name) { write_image(dir, name, r, written); };

  if (have_map) {
    const Table t = read_csv_table(dir / "map.csv");
    const int c_obs = t.column("observer"), c_speed = t.column("speed"), c_torque = t.column("torque");
    if (c_speed < 0 || c_torque < 0) throw std::runtime_error((dir / "map.csv").string() + ": no speed/torque columns");
    std::vector<ObserverMap> maps;
    std::vector<double> xs, ys;
    for (const auto& row : t.rows) {
      const std::string label = c_obs >= 0 && std::size_t(c_obs) < row.size() ? row[std::size_t(c_obs)] : "observer";
      auto it = std::find_if(maps.begin(), maps.end(), [&](const ObserverMap& m) { return m.label == label; });
      if (it == maps.end()) it = maps.insert(maps.end(), ObserverMap{label, {}});
      const double w = to_number(row[std::size_t(c_speed)]), tq = to_number(row[std::size_t(c_torque)]);
      it->cells[{tq, w}] = row;
      xs.push_back(w);
      ys.push_back(tq);
    }
    for (auto* v : {&xs, &ys}) {
      std::sort(v->begin(), v->end());
      v->erase(std::unique(v->begin(), v->end()), v->end());
    }
    // One cell is not a map (a single colour): `run` writes its traces and table.md instead.
    if (!maps.empty() && (xs.size() > 1 || ys.size() > 1)) {
      // The main image: every observer side by side on one colour scale.
      plots::MapFigure panels;
      panels.title = "Probability of instability";
      panels.subtitle = run_map_subtitle(ov, maps.size()) + nafo_bias_lines(t, maps, ov);
      panels.color_scale = {plots::ColormapKind::viridis, "p_{unstable}", 0, 1, {}};
      for (const ObserverMap& m : maps) {
        plots::MapPanel p;
        p.title = run_panel_title(ov, m.label);
        p.field = field_of(t, m, xs, ys, "p_unstable");
        add_overlays(p, ov, xs, ys, field_of(t, m, xs, ys, "feasible"), field_of(t, m, xs, ys, "computed"));
        panels.panels.push_back(std::move(p));
      }
      show_in_grid_units(panels, ov.lines);
      const plots::ImageOptions size = wrap_panels(panels);
      save(renderer.render(panels, size), "map.png");

      // p_unstable by kind: lost (diverged or at a limit) above, oscillating
      // below, one column per observer, on the main map's colour scale.
      if (t.column("p_lost") >= 0 && t.column("p_oscillating") >= 0) {
        plots::MapFigure kinds;
        kinds.title = "Lost and oscillating";
        kinds.subtitle = panels.subtitle;
        kinds.color_scale = {plots::ColormapKind::viridis, "probability", 0, 1, {}};
        for (const char* column : {"p_lost", "p_oscillating"})
          for (const ObserverMap& m : maps) {
            plots::MapPanel p;
            p.title = run_panel_title(ov, m.label) + (column == std::string("p_lost") ? ": lost" : ": oscillating");
            p.field = field_of(t, m, xs, ys, column);
            add_overlays(p, ov, xs, ys, field_of(t, m, xs, ys, "feasible"), field_of(t, m, xs, ys, "computed"));
            kinds.panels.push_back(std::move(p));
          }
        const int cols = int(std::min<std::size_t>(maps.size(), 6));
        const int rows = (int(kinds.panels.size()) + cols - 1) / cols;
        kinds.columns = cols;
        show_in_grid_units(kinds, ov.lines);
        save(renderer.render(kinds, panels_image(cols, rows)), "outcomes.png");
      }

      // One image per observer and quantity.
      struct Quantity {
        const char* column;
        const char* title;
        const char* bar;
        plots::ColormapKind kind;
        double lo, hi;
      };
      const Quantity quantities[] = {
          {"p_unstable", "probability of instability", "p_{unstable}", plots::ColormapKind::viridis, 0, 1},
          {"err_ss_mean", "mean steady-state speed error (max |\\hat{\\omega} \\minus \\omega| per sample)",
           "|\\hat{\\omega} \\minus \\omega| (p.u.)", plots::ColormapKind::cividis, 0, plots::auto_limit},
          {"err_signed_mean", "signed mean speed error", "\\hat{\\omega} \\minus \\omega (p.u.)",
           plots::ColormapKind::diverging, plots::auto_limit, plots::auto_limit},
      };
      for (const ObserverMap& m : maps)
        for (const Quantity& q : quantities) {
          plots::MapFigure f;
          f.title = run_panel_title(ov, m.label) + ": " + q.title;
          f.subtitle = run_observer_subtitle(ov);
          f.color_scale = {q.kind, q.bar, q.lo, q.hi, {}};
          plots::MapPanel p;
          p.field = field_of(t, m, xs, ys, q.column);
          bool any = false;
          for (double v : p.field.values) any |= !std::isnan(v);
          if (!any) continue;
          add_overlays(p, ov, xs, ys, field_of(t, m, xs, ys, "feasible"), field_of(t, m, xs, ys, "computed"));
          f.panels.push_back(std::move(p));
          show_in_grid_units(f, ov.lines);
          save(renderer.render(f, {.width = 900, .height = 650, .scale = 1}),
               "map_" + m.label + "_" + q.column + ".png");
        }
    }
  }

  if (have_trace) {
    // One figure per (observer, sample) run, the first few only.
    const Table t = read_csv_table(dir / "trace.csv");
    const int c_obs = t.column("observer"), c_smp = t.column("sample");
    using Run = std::pair<std::string, std::string>;  // observer label, sample
    std::vector<Run> runs;
    std::map<Run, std::vector<const std::vector<std::string>*>> rows_of;
    for (const auto& row : t.rows) {
      const Run key{row[std::size_t(c_obs)], row[std::size_t(c_smp)]};
      if (!rows_of.count(key)) runs.push_back(key);
      rows_of[key].push_back(&row);
    }
    // The runs whose lane froze (instances.csv, when written: outcome
    // diverged with a decided_at inside the horizon).
    std::map<Run, double> frozen;
    if (fs::exists(dir / "instances.csv")) {
      const Table in = read_csv_table(dir / "instances.csv");
      const int io = in.column("observer"), is = in.column("sample"), ix = in.column("outcome"),
                id = in.column("decided_at"), im = in.column("speed_err_mean");
      if (io >= 0 && is >= 0 && ix >= 0 && id >= 0 && im >= 0)
        for (const auto& row : in.rows)
          if (row[std::size_t(ix)] == "diverged" && row[std::size_t(im)].empty())  // a frozen lane's metrics are empty
            frozen[{row[std::size_t(io)], row[std::size_t(is)]}] = to_number(row[std::size_t(id)]);
    }
    const std::size_t max_runs = 12;
    for (std::size_t k = 0; k < runs.size() && k < max_runs; ++k) {
      const auto& rows = rows_of[runs[k]];
      auto series = [&](const char* col) {
        std::vector<double> v;
        const int c = t.column(col);
        if (c < 0) return v;  // an older trace.csv, or one without the column: not drawn
        for (const auto* r : rows) v.push_back(to_number((*r)[std::size_t(c)]));
        return v;
      };
      const auto fr = frozen.find(runs[k]);
      const plots::TraceFigure f =
          trace_figure(ov, runs[k].first, runs[k].second, series, fr == frozen.end() ? kNaN : fr->second);
      save(renderer.render(f, {.width = 1000, .height = 900, .scale = 1}), "trace_" + runs[k].first + "_" + runs[k].second + ".png");
    }
  }
  if (!quiet)
    std::cerr << "imrobust: drew " << written.size() << " image(s) in " << dir.string() << "\n";
  return written;
}

}  // namespace imr::engine
