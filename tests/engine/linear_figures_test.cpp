// imrobust linearize's map figures for studies/baselines.toml (thirteen
// observers): every panel is titled apart, two gain designs that differ in
// k_c only included, and the panels wrap into rows whose text stays apart.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <filesystem>
#include <set>
#include <string>

#include "cli_support.h"
#include "test_studies.h"
#include "engine/figures/linear_figures.h"
#include "engine/figures/panels.h"
#include "engine/figures/trace_figures.h"
#include "plots/renderer.h"

namespace {

namespace fs = std::filesystem;
using imr::test::run_imrobust;
using imr::test::scratch_dir;

// The value of the field's cell at (speed, torque) as a CSV gives them; a
// point off the grid fails the test (and reads as +inf).
double cell_of(const imr::plots::GridField& field, const std::string& speed, const std::string& torque) {
  const auto ix = std::find(field.x.begin(), field.x.end(), std::stod(speed));
  const auto iy = std::find(field.y.begin(), field.y.end(), std::stod(torque));
  EXPECT_NE(ix, field.x.end()) << "speed " << speed;
  EXPECT_NE(iy, field.y.end()) << "torque " << torque;
  if (ix == field.x.end() || iy == field.y.end()) return INFINITY;
  return field.values[std::size_t(iy - field.y.begin()) * field.x.size() + std::size_t(ix - field.x.begin())];
}

// The two Hinkkanen-Luomi panels share a name and differ in k_c only.
TEST(LinearFigureTitles, GainDesignsDifferingInKcAloneAreTitledApart) {
  imr::engine::ManifestFacts facts;
  facts.gains["afo_hinkkanen_luomi"] = imr::engine::manifest_detail::gains_text(
      {{"kind", "afo"}, {"gain", "hinkkanen_luomi"}, {"lambda0", 1.0}, {"omega_lambda", 0.5}});
  facts.gains["afo_hinkkanen_luomi_kc"] = imr::engine::manifest_detail::gains_text(
      {{"kind", "afo"}, {"gain", "hinkkanen_luomi"}, {"lambda0", 1.0}, {"omega_lambda", 0.5}, {"k_c", 0.2}, {"k_f", "sign_hat"}});
  const std::string a = imr::engine::panel_title(facts, "afo_hinkkanen_luomi");
  const std::string b = imr::engine::panel_title(facts, "afo_hinkkanen_luomi_kc");
  EXPECT_EQ(imr::engine::observer_title("afo_hinkkanen_luomi"), imr::engine::observer_title("afo_hinkkanen_luomi_kc"));
  EXPECT_NE(a, b);
  EXPECT_EQ(b, a.substr(0, a.size() - 1) + ", k_c = 0.2 sgn \\hat{\\omega})") << a << " / " << b;
  // Without gains (another observer kind), the name alone.
  EXPECT_EQ(imr::engine::panel_title(facts, "reduced_order_rs"), "reduced\\_order\\_rs");
}

// studies/baselines.toml as it is, through the command line (its headline
// scan, not the grid, takes most of the time: one run for the one test).
// Every panel is titled apart, and the thirteen wrap into rows of five as
// imrobust run's map.png: no text box overlaps another or a panel, and
// every one is inside the image.
TEST(BaselinesLinearFigures, ThirteenPanelsTitledApartInRowsOfFiveWithoutOverlappingText) {
  const fs::path dir = scratch_dir();
  const auto r = run_imrobust({"linearize", std::string(IMROBUST_STUDIES) + "/baselines.toml", "--out",
                               (dir / "o").string(), "--quiet", "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::vector<imr::engine::LinearFigure> figures = imr::engine::linear_map_figures(dir / "o");
  imr::plots::Renderer renderer;
  for (const char* file : {"linear_map.png", "linear_class.png"}) {
    const auto f = std::find_if(figures.begin(), figures.end(), [&](const auto& g) { return g.file == file; });
    ASSERT_NE(f, figures.end()) << file;
    ASSERT_EQ(f->figure.panels.size(), 13u) << file;
    std::set<std::string> titles;
    for (const auto& p : f->figure.panels) titles.insert(p.title);
    EXPECT_EQ(titles.size(), 13u) << file;
    EXPECT_EQ(f->figure.columns, 5) << file;
    const imr::plots::RenderedFigure image = renderer.render(f->figure, f->options);
    const auto& plots = image.layout.plots;
    ASSERT_EQ(plots.size(), 13u);
    EXPECT_LT(plots[0].rect.y1, plots[5].rect.y0) << file;
    EXPECT_DOUBLE_EQ(plots[0].rect.x0, plots[5].rect.x0) << file;
    EXPECT_LT(plots[5].rect.y1, plots[10].rect.y0) << file;
    const auto& labels = image.layout.labels;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      EXPECT_GE(labels[i].box.x0, 0) << file << ": " << labels[i].text;
      EXPECT_LE(labels[i].box.x1, image.image.width) << file << ": " << labels[i].text;
      for (const auto& area : plots)
        EXPECT_TRUE(labels[i].box.intersected(area.rect).empty()) << file << ": " << labels[i].text;
      for (std::size_t j = i + 1; j < labels.size(); ++j)
        EXPECT_TRUE(labels[i].box.intersected(labels[j].box).empty())
            << file << ": " << labels[i].text << " / " << labels[j].text;
    }
  }
}


// imrobust tolerance's maps of the default study: one figure per error,
// observers side by side with the row below nominal over the row above,
// each panel's values the CSV's |lower| or upper (grey where the drive is
// not stable without error), one scale per error up to the farthest end
// searched, and no text over another or over a panel.
TEST(ToleranceFigures, DefaultStudyPanelsValuesAndLayout) {
  const fs::path dir = scratch_dir();
  const auto r = run_imrobust({"tolerance", std::string(IMROBUST_STUDIES) + "/default.toml", "--out",
                               (dir / "o").string(), "--quiet", "--no-render", "--set", "tolerance.curve_steps=3"});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::vector<imr::engine::LinearFigure> figures = imr::engine::tolerance_figures(dir / "o");
  ASSERT_EQ(figures.size(), 3u);
  EXPECT_EQ(figures[0].file, "tolerance_Rs.png");
  EXPECT_EQ(figures[2].file, "tolerance_Lm.png");
  const auto rows = imr::test::read_csv(dir / "o" / "tolerance.csv");
  for (const auto& f : figures) {
    ASSERT_EQ(f.figure.panels.size(), 6u) << f.file;
    EXPECT_EQ(f.figure.columns, 3) << f.file;
    EXPECT_EQ(f.figure.panels[0].title, "classical AFO: error below nominal");
    EXPECT_EQ(f.figure.panels[5].title, "NAFO: error above nominal");
    EXPECT_EQ(f.figure.color_scale.min, 0.0);
    EXPECT_EQ(f.figure.color_scale.max, f.file == "tolerance_Lm.png" ? 0.15 : 0.5) << f.file;
    EXPECT_EQ(f.figure.color_scale.missing, "not stable without error");
  }
  // Every row of the CSV is a cell of its panels.
  const std::vector<std::string> errors = {"Rs", "Rr", "Lm"}, labels = {"afo_classical", "afo_robust", "nafo"};
  int grey = 0;
  for (const auto& row : rows) {
    const std::size_t e = std::size_t(std::find(errors.begin(), errors.end(), row.at("error")) - errors.begin());
    const std::size_t o = std::size_t(std::find(labels.begin(), labels.end(), row.at("observer")) - labels.begin());
    ASSERT_LT(e, 3u);
    ASSERT_LT(o, 3u);
    for (int side = 0; side < 2; ++side) {
      const auto& field = figures[e].figure.panels[std::size_t(side) * 3 + o].field;
      const double v = cell_of(field, row.at("speed"), row.at("torque"));
      const std::string& kind = row.at(side == 0 ? "lower_limit" : "upper_limit");
      if (kind == "nominal") {
        EXPECT_TRUE(std::isnan(v));
        ++grey;
      } else {
        EXPECT_DOUBLE_EQ(v, std::fabs(std::stod(row.at(side == 0 ? "lower" : "upper"))));
      }
    }
  }
  EXPECT_GT(grey, 0);  // the classical AFO's band
  const auto curves = imr::engine::tolerance_curve_figures(dir / "o");
  ASSERT_EQ(curves.size(), 3u);
  EXPECT_EQ(curves[0].file, "tolerance_curve_Rs.png");
  for (const auto& c : curves) {
    ASSERT_EQ(c.figure.panels.size(), 1u);
    ASSERT_EQ(c.figure.panels[0].curves.size(), 3u) << c.file;
    for (const auto& k : c.figure.panels[0].curves) EXPECT_EQ(k.time.size(), 7u) << c.file;
  }
  imr::plots::Renderer renderer;
  const imr::plots::RenderedFigure image = renderer.render(figures[0].figure, figures[0].options);
  ASSERT_EQ(image.layout.plots.size(), 6u);
  const auto& labels_drawn = image.layout.labels;
  for (std::size_t i = 0; i < labels_drawn.size(); ++i) {
    EXPECT_GE(labels_drawn[i].box.x0, 0) << labels_drawn[i].text;
    EXPECT_LE(labels_drawn[i].box.x1, image.image.width) << labels_drawn[i].text;
    for (const auto& area : image.layout.plots)
      EXPECT_TRUE(labels_drawn[i].box.intersected(area.rect).empty()) << labels_drawn[i].text;
    for (std::size_t j = i + 1; j < labels_drawn.size(); ++j)
      EXPECT_TRUE(labels_drawn[i].box.intersected(labels_drawn[j].box).empty())
          << labels_drawn[i].text << " / " << labels_drawn[j].text;
  }
}
}  // namespace

namespace {

// [linear.mismatch] at the regenerating point, closed loop: model Rs below
// 0.95 of the plant's leaves no equilibrium, and the CSV's max_real there
// is the warm start's. The figure draws neither the bias nor max Re(s) at
// those ratios (a gap), and everything elsewhere.
TEST(LinearFigures, MismatchFigureLeavesAGapWhereThereIsNoEquilibrium) {
  const fs::path dir = scratch_dir();
  imr::test::write_file(dir / "study.toml", R"(
[study]
name = "mismatch_gaps"
[grid]
speed = [0.05]
torque = [-0.75]
[linear]
analysis = "closed_loop"
[linear.mismatch]
speed = 0.05
torque = -0.75
params = ["Rs_ratio"]
values = { from = 0.5, to = 1.5, steps = 21 }
[[observers]]
label = "afo_robust"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
)");
  const auto r = run_imrobust({"linearize", (dir / "study.toml").string(), "--out", (dir / "o").string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto figs = imr::engine::estimation_error_figures(dir / "o");
  ASSERT_EQ(figs.size(), 1u);
  ASSERT_EQ(figs[0].figure.panels.size(), 2u);
  const auto& bias = figs[0].figure.panels[0].curves.at(0);
  const auto& growth = figs[0].figure.panels[1].curves.at(0);
  ASSERT_EQ(growth.values.size(), 21u);
  int gaps = 0;
  for (std::size_t k = 0; k < growth.values.size(); ++k) {
    const bool none = !std::isfinite(growth.values[k]);
    EXPECT_EQ(none, !std::isfinite(bias.values[k])) << "ratio " << growth.time[k];
    gaps += none;
    if (growth.time[k] >= 0.95) {
      EXPECT_FALSE(none) << "ratio " << growth.time[k];
    }
  }
  EXPECT_GE(gaps, 5);
  EXPECT_NE(figs[0].figure.subtitle.find("gaps: no equilibrium (" + std::to_string(gaps) + " points)"), std::string::npos)
      << figs[0].figure.subtitle;
}


// The simulated tolerance's maps: one per error (below nominal over above)
// and the box's scale in one row; each cell the |deviation| of its row,
// grey where nothing is tolerated or the cell is not reached.
TEST(ToleranceFigures, MonteCarloMapsAndTheBoxRow) {
  const fs::path dir = scratch_dir();
  imr::test::write_file(dir / "t.toml",
                        "[grid]\nspeed = [0.05, 0.3]\ntorque = [-0.74, 0.5]\n[mc]\nsamples = 4\n[run]\nduration = 2.0\n"
                        "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nmonte_carlo = true\nsteps = 3\n"
                        "accuracy = 0.1\ncurve_steps = 0\n[[observers]]\nlabel = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n");
  const auto r = run_imrobust({"tolerance", (dir / "t.toml").string(), "--out", (dir / "o").string(), "--quiet", "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::vector<imr::engine::LinearFigure> figures = imr::engine::tolerance_figures(dir / "o");
  ASSERT_EQ(figures.size(), 3u);
  EXPECT_EQ(figures[0].file, "tolerance_Rs.png");
  EXPECT_EQ(figures[1].file, "tolerance_mc_Rs.png");
  EXPECT_EQ(figures[2].file, "tolerance_mc_box.png");
  ASSERT_EQ(figures[1].figure.panels.size(), 2u);
  ASSERT_EQ(figures[2].figure.panels.size(), 1u);
  EXPECT_EQ(figures[2].figure.panels[0].title, "classical AFO");
  EXPECT_EQ(figures[1].figure.color_scale.missing, "not tolerated without error, or not reached");
  EXPECT_EQ(figures[2].figure.color_scale.max, 5.0);
  const auto rows = imr::test::read_csv(dir / "o" / "tolerance_mc.csv");
  ASSERT_EQ(rows.size(), 8u);
  int grey = 0;
  for (const auto& row : rows) {
    const bool box = row.at("error") == "box";
    for (int side = box ? 1 : 0; side < 2; ++side) {
      const auto& field = figures[box ? 2 : 1].figure.panels[box ? 0 : std::size_t(side)].field;
      const double v = cell_of(field, row.at("speed"), row.at("torque"));
      const std::string& kind = row.at(side == 0 ? "lower_limit" : "upper_limit");
      if (kind == "nominal" || kind == "infeasible") {
        EXPECT_TRUE(std::isnan(v));
        ++grey;
      } else {
        EXPECT_DOUBLE_EQ(v, std::fabs(std::stod(row.at(side == 0 ? "lower" : "upper"))));
      }
    }
  }
  EXPECT_GT(grey, 0);  // the classical AFO regenerating at 0.05 p.u.
  imr::plots::Renderer renderer;
  EXPECT_EQ(renderer.render(figures[2].figure, figures[2].options).layout.plots.size(), 1u);
}

// The Sobol figures: the dominant-error map holds, per cell, the error with
// the largest significant total index of the CSV (blank where none is), and
// a grid of at most four cells draws each cell's tornado, its rows sorted
// by the failure's total index.
TEST(SensitivityFigures, DominantErrorMapAndTornadoCharts) {
  const fs::path dir = scratch_dir();
  imr::test::write_file(dir / "t.toml",
                        "[grid]\nspeed = [0.0, 0.05]\ntorque = [-0.75, -0.55]\n[mc]\nsamples = 4\n[run]\nduration = 2.0\n"
                        "[uncertainty]\nRs = { uniform = 0.1 }\nRr = { uniform = 0.1 }\n[tolerance]\nsobol_samples = 32\n"
                        "bootstrap = 50\ncurve_steps = 0\n" + std::string(imr::test::kRobustAfo));
  const auto r = run_imrobust({"tolerance", (dir / "t.toml").string(), "--out", (dir / "o").string(), "--quiet", "--no-render"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto maps = imr::engine::dominant_error_figures(dir / "o");
  ASSERT_EQ(maps.size(), 2u);
  EXPECT_EQ(maps[0].file, "dominant_error_failure.png");
  ASSERT_EQ(maps[0].figure.panels.size(), 1u);
  ASSERT_EQ(maps[0].figure.color_scale.categories.size(), 2u);
  EXPECT_EQ(maps[0].figure.color_scale.categories[0].label, "Rs");
  const auto& field = maps[0].figure.panels[0].field;
  std::map<std::pair<std::string, std::string>, std::pair<double, int>> want;  // cell -> (total, error index)
  int coloured = 0;
  for (const auto& row : imr::test::read_csv(dir / "o" / "sensitivity.csv")) {
    if (row.at("output") != "failure") continue;
    auto& w = want.try_emplace({row.at("speed"), row.at("torque")}, -1.0, -1).first->second;
    if (row.at("significant") == "1" && std::stod(row.at("total")) > w.first)
      w = {std::stod(row.at("total")), row.at("error") == "Rs" ? 0 : 1};
  }
  ASSERT_EQ(want.size(), 4u);
  for (const auto& [cell, w] : want) {
    const double v = cell_of(field, cell.first, cell.second);
    if (w.second < 0) {
      EXPECT_TRUE(std::isnan(v)) << cell.first << ", " << cell.second;
    } else {
      EXPECT_EQ(v, double(w.second)) << cell.first << ", " << cell.second;
      ++coloured;
    }
  }
  EXPECT_GT(coloured, 0);
  const auto tornados = imr::engine::tornado_figures(dir / "o");
  ASSERT_EQ(tornados.size(), 4u);
  EXPECT_EQ(tornados[0].file, "tornado_afo_robust_0_-0.75.png");
  for (const auto& t : tornados) {
    ASSERT_EQ(t.figure.rows.size(), 2u) << t.file;
    ASSERT_EQ(t.figure.series.size(), 4u) << t.file;
    const auto& total = t.figure.series[1].values;  // the failure's total
    if (std::isfinite(total[0]) && std::isfinite(total[1])) {
      EXPECT_GE(total[0], total[1]) << t.file;
    }
  }
  imr::plots::Renderer renderer;
  EXPECT_EQ(renderer.render(tornados[0].figure).layout.plots.size(), 1u);
}

// compare.png: each cell A's p_unstable minus B's as compare.csv has it,
// on a diverging scale from -1 to 1, the significant cells outlined; and
// render redraws it.
TEST(CompareFigure, DifferencePerCellAndTheSignificantOutlined) {
  const fs::path dir = scratch_dir();
  imr::test::write_file(dir / "t.toml",
                        "[grid]\nspeed = [0.0, 0.05, 0.3]\ntorque = [-0.55, 0.5]\n[mc]\nsamples = 12\n[run]\nduration = 1.0\n"
                        "[uncertainty]\nRs = { uniform = 0.1 }\n" + std::string(imr::test::kRobustAfo) +
                            "[[observers]]\nlabel = \"afo_classical\"\nkind = \"afo\"\nk_c = 0.0\n");
  ASSERT_EQ(run_imrobust({"run", (dir / "t.toml").string(), "--out", (dir / "r").string(), "--quiet", "--no-render"}).status, 0);
  const auto r = run_imrobust({"compare", (dir / "r").string(), "--observers", "afo_robust", "afo_classical", "--out",
                               (dir / "c").string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "c" / "compare.png"));
  const auto figures = imr::engine::compare_figures(dir / "c");
  ASSERT_EQ(figures.size(), 1u);
  const auto& f = figures[0].figure;
  ASSERT_EQ(f.panels.size(), 1u);
  EXPECT_EQ(f.color_scale.kind, imr::plots::ColormapKind::diverging);
  EXPECT_EQ(f.color_scale.min, -1.0);
  const auto& field = f.panels[0].field;
  int significant = 0;
  for (const auto& row : imr::test::read_csv(dir / "c" / "compare.csv")) {
    EXPECT_DOUBLE_EQ(cell_of(field, row.at("speed"), row.at("torque")), std::stod(row.at("difference")));
    significant += row.at("significant") == "1";
  }
  EXPECT_EQ(f.panels[0].contours.size(), significant > 0 ? 1u : 0u);
  fs::remove(dir / "c" / "compare.png");
  EXPECT_EQ(run_imrobust({"render", (dir / "c").string()}).status, 0);
  EXPECT_TRUE(fs::exists(dir / "c" / "compare.png"));
}
}  // namespace

namespace imr::engine {
namespace {

// A trace draws what the drive used: the sensored reference's run has no
// estimates (its observer only watches), and s_omega's filtered value is
// drawn only for an observer that filters it.
TEST(TraceFigure, SensoredRunsDrawNoEstimatesAndOnlyFiltersDrawTheFilteredSOmega) {
  const ManifestFacts facts = manifest_facts(R"({"study": {"machine": {"per_unit": {"Rr": 0.032}},
      "control": {"flux_ref": 1.0, "torque_limit": 0.9}, "grid": {"speed_axis": "rotor"},
      "uncertainty": {}, "mc": {"samples": 1}, "run": {"duration": 1.0}, "observer": {},
      "observers": [{"label": "filt", "kind": "afo", "filter": "s_omega"}, {"label": "plain", "kind": "afo", "filter": "none"}]}})");
  const auto series = [](const char*) { return std::vector<double>{0.0, 1.0}; };
  const auto labels = [](const plots::TraceFigure& f) {
    std::vector<std::vector<std::string>> out;
    for (const plots::TracePanel& p : f.panels) {
      out.emplace_back();
      for (const plots::TraceCurve& c : p.curves) out.back().push_back(c.label);
    }
    return out;
  };
  using L = std::vector<std::vector<std::string>>;
  EXPECT_EQ(labels(trace_figure(facts, "sensored", "nominal", series)),
            (L{{"\\omega", "\\omega^*"}, {"T_e"}, {"|\\psi|^2"}}));
  EXPECT_EQ(labels(trace_figure(facts, "filt", "0", series)).back(), (std::vector<std::string>{"s_\\omega", "s_{\\omega f}"}));
  EXPECT_EQ(labels(trace_figure(facts, "plain", "0", series)).back(), (std::vector<std::string>{"s_\\omega"}));
  EXPECT_EQ(labels(trace_figure(facts, "plain", "0", series)).front(),
            (std::vector<std::string>{"\\omega", "\\hat{\\omega}", "\\omega^*"}));
  // A frozen lane: every panel marks the time over its values, the first one
  // names it, and the subtitle says what the flat tail is.
  const plots::TraceFigure frozen = trace_figure(facts, "plain", "0", series, 1.5);
  for (std::size_t k = 0; k < frozen.panels.size(); ++k) {
    const plots::TraceCurve& mark = frozen.panels[k].curves.back();
    EXPECT_EQ(mark.time, (std::vector<double>{1.5, 1.5}));
    EXPECT_EQ(mark.values, (std::vector<double>{0.0, 1.0}));
    EXPECT_EQ(mark.label, k == 0 ? "lane frozen (diverged)" : "");
  }
  EXPECT_NE(frozen.subtitle.find("diverged at t = 1.5 s: the lane was frozen there"), std::string::npos)
      << frozen.subtitle;
  EXPECT_EQ(trace_figure(facts, "plain", "0", series).subtitle.find("frozen"), std::string::npos);
}

// A ripple faster than the decimation: trace.csv's rows keep one sample per
// window (here all 0: the alias of a ripple sampled at its own period) and
// each window's extremes; the figure draws the band, min and max at each
// row's time, alternating so the line stays connected.
TEST(TraceFigure, DrawsEachWindowsExtremesWhereTheTraceHasThem) {
  const ManifestFacts facts = manifest_facts(R"({"study": {"machine": {"per_unit": {"Rr": 0.032}},
      "control": {"flux_ref": 1.0, "torque_limit": 0.9}, "grid": {"speed_axis": "rotor"}}})");
  const auto with_envelope = [](const char* col) {
    const std::string c = col;
    if (c == "t") return std::vector<double>{0, 1, 2};
    if (c.ends_with("_min")) return std::vector<double>{-1, -1, -2};
    if (c.ends_with("_max")) return std::vector<double>{1, 1, 2};
    return std::vector<double>{0, 0, 0};
  };
  const plots::TraceFigure f = trace_figure(facts, "afo", "0", with_envelope);
  const plots::TraceCurve& omega = f.panels.at(0).curves.at(0);
  EXPECT_EQ(omega.time, (std::vector<double>{0, 0, 1, 1, 2, 2}));
  EXPECT_EQ(omega.values, (std::vector<double>{-1, 1, 1, -1, -2, 2}));
  // Without the columns (an older trace.csv): the samples as they are, and
  // a series the file lacks is left out, not read past its row.
  const auto plain = [](const char* col) {
    const std::string c = col;
    if (c.ends_with("_min") || c.ends_with("_max") || c == "te_hat") return std::vector<double>{};
    return c == "t" ? std::vector<double>{0, 1, 2} : std::vector<double>{0, 0.5, 0};
  };
  const plots::TraceFigure g = trace_figure(facts, "afo", "0", plain);
  EXPECT_TRUE(g.panels.at(0).curves.at(0).time.empty());
  EXPECT_EQ(g.panels.at(0).curves.at(0).values, (std::vector<double>{0, 0.5, 0}));
  EXPECT_EQ(g.panels.at(1).curves.size(), 1u);  // T_e without its estimate
}

}  // namespace
}  // namespace imr::engine
