// Study names and observer labels are free text inside plots markup: an
// underscore must print as an underscore, not start a subscript.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <unistd.h>

#include "engine/figures/manifest_facts.h"
#include "engine/figures/panels.h"
#include "engine/study.h"
#include "plots/renderer.h"
#include "plots/text.h"
#include "tests/plots/test_support.h"

namespace {

using imr::plots::parse_markup;
using imr::plots::ScriptLevel;

std::u32string plain(const std::string& markup, bool& all_normal) {
  std::u32string out;
  all_normal = true;
  for (const auto& g : parse_markup(markup)) {
    out += g.codepoint;
    all_normal &= g.level == ScriptLevel::normal && !g.hat;
  }
  return out;
}

TEST(Titles, StudyNamesAndLabelsPrintLiterally) {
  for (const std::string s : {"deadtime_offset", "x^2 {a} \\b", "my_observer_2"}) {
    bool normal = false;
    const std::u32string got = plain(imr::engine::escaped_markup(s), normal);
    EXPECT_EQ(got, std::u32string(s.begin(), s.end())) << s;
    EXPECT_TRUE(normal) << s;
  }
  bool normal = false;
  EXPECT_EQ(plain(imr::engine::observer_title("my_obs"), normal), U"my_obs");
  EXPECT_EQ(imr::engine::observer_title("afo_robust"), "robust AFO");
  EXPECT_EQ(imr::engine::observer_title("afo_sangwongwanich"), "AFO, Sangwongwanich rec.");
  // Unescaped, the same name would have been set with a subscript.
  EXPECT_FALSE((plain("deadtime_offset", normal), normal));
}

// Another registered observer's panel is titled by its label alone: the
// paper's gamma is not one of its keys.
TEST(Titles, OtherObserversShowNoPaperGains) {
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "reduced_order_rs"}, {"k_rs", 0.3}}), "");
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "afo"}}), "\\gamma = 0.8");
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"label", "nafo"}, {"kind", "nafo"}, {"gamma", 1.0}}), "\\gamma = 1");
}

// The filter key's values are identifiers: "s_omega" is s with a subscript
// omega in the title, not s with a subscript o followed by "mega".
TEST(Titles, FilterNamesPrintAsSymbols) {
  bool normal = true;
  const std::string s = imr::engine::manifest_detail::gains_text({{"kind", "afo"}, {"filter", "s_omega"}});
  EXPECT_EQ(plain(s, normal), U"\u03b3 = 0.8, filter s\u03c9") << s;
  const std::string w = imr::engine::manifest_detail::gains_text({{"kind", "nafo"}, {"filter", "speed"}});
  EXPECT_EQ(plain(w, normal), U"\u03b3 = 0.8, filter \u03c9") << w;
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "afo"}, {"filter", "none"}}), "\\gamma = 0.8");
}

// The map subtitle of a study, through the manifest as imrobust run writes
// it (the resolved study) and engine/figures/render.cpp reads it.
imr::engine::ManifestFacts facts_of(const imr::engine::Study& st) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("imrobust_titles_" + std::to_string(::getpid()) + "_" + st.name);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "manifest.json") << nlohmann::json{{"study_name", st.name}, {"study", st.resolved}}.dump();
  const imr::engine::ManifestFacts facts = imr::engine::read_manifest_facts(dir);
  std::filesystem::remove_all(dir);
  return facts;
}

std::string map_subtitle(const std::string& file, const std::optional<std::string>& text = std::nullopt,
                         std::size_t observers = 0) {
  const imr::engine::Study st = imr::engine::load_study(file, {}, text);
  return imr::engine::run_map_subtitle(facts_of(st), observers ? observers : st.observers.size());
}

const std::string kStudies = IMROBUST_STUDIES;

// A map of a drive with dead time, threshold voltage and current-sensor
// errors must not read as an ideal drive's: the inverter and the sensors
// are named on a second line, with their nominal values and spreads.
TEST(Titles, MapSubtitleNamesTheInverterAndSensorErrors) {
  const std::string s = map_subtitle(kStudies + "/deadtime_offset.toml");
  EXPECT_EQ(s,
            "deadtime\\_offset: 5 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 "
            "exact machine parameters \u00b7 16 samples \u00b7 2 s\n"
            "inverter: dead time 0.0092 p.u. (90 \u00b1 10 % compensated), threshold 0.0025 p.u., "
            "DC-link gain error \u00b11 %\ncurrent sensors: offsets \u00b10.5 %, gain errors \u00b11 %, "
            "noise \u03c3 0.2 %, ADC step 0.1 %");
  EXPECT_EQ(s.find("exact model"), std::string::npos) << s;
  bool normal = false;
  EXPECT_NO_THROW(plain(s, normal));
}

// Ideal inverter and sensors: the text is what it was; "exact model" only
// when nothing at all is off.
TEST(Titles, IdealDriveSubtitlesAreUnchanged) {
  EXPECT_EQ(map_subtitle(kStudies + "/default.toml"),
            "default: 3 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 "
            "model errors: R_s \u00b110 %, R_r \u00b110 %, L_m \u00b13 % \u00b7 32 samples \u00b7 2 s");
  EXPECT_EQ(map_subtitle("exact.toml", "[study]\nname = \"exact\"\n"),
            "exact: 1 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 exact model "
            "\u00b7 16 samples \u00b7 2 s");
  // Uncompensated dead time, one sensor's offset drawn normally, a DC-link error without spread.
  EXPECT_EQ(map_subtitle("dead.toml", "[study]\nname = \"dead\"\n[inverter]\ndead_voltage = 0.01\ndc_gain_error = 0.02\n"
                                      "[uncertainty.sensors]\noffset_b = { normal = 0.003 }\n"),
            "dead: 1 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 exact machine "
            "parameters \u00b7 16 samples \u00b7 2 s\n"
            "inverter: dead time 0.01 p.u. (uncompensated), DC-link gain error 2 %\ncurrent sensors: "
            "offset b \u03c3 0.3 %");
}

// Sequential sampling: the samples are a bound, and the levels say when a
// cell stopped short of it.
TEST(Titles, SequentialSamplingSaysUpToAndItsLevels) {
  EXPECT_NE(map_subtitle(kStudies + "/full_plane.toml").find("up to 8 samples (sequential at p = 0.5) \u00b7 2 s"),
            std::string::npos)
      << map_subtitle(kStudies + "/full_plane.toml");
  EXPECT_NE(map_subtitle("two.toml", "[study]\nname = \"two\"\n[mc]\nsamples = 100\n[adaptive]\nsequential = true\n"
                                     "levels = [0.05, 0.5]\n")
                .find("up to 100 samples (sequential at p = 0.05, 0.5)"),
            std::string::npos);
}

// A study's per-observer images (map_<label>_<quantity>.png) carry the same
// facts as its map.png: the sampled errors, the inverter and the sensors.
TEST(Titles, ObserverImageSubtitleHasTheMapFacts) {
  const imr::engine::ManifestFacts facts = facts_of(imr::engine::load_study(kStudies + "/deadtime_offset.toml", {}, {}));
  EXPECT_EQ(imr::engine::run_observer_subtitle(facts),
            "deadtime\\_offset \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 exact machine parameters \u00b7 16 samples "
            "\u00b7 2 s\n"
            "inverter: dead time 0.0092 p.u. (90 \u00b1 10 % compensated), threshold 0.0025 p.u., "
            "DC-link gain error \u00b11 %\ncurrent sensors: offsets \u00b10.5 %, gain errors \u00b11 %, "
            "noise \u03c3 0.2 %, ADC step 0.1 %");
}

// A fixed or listed machine error prints its value(s): ratios as the
// percentage they are off, the temperature in kelvin.
TEST(Titles, FixedAndListedErrorsPrintTheirValues) {
  EXPECT_EQ(map_subtitle("fixed.toml", "[study]\nname = \"fixed\"\n[uncertainty]\nRs = 1.05\nRr = { fixed = 0.9 }\n"
                                       "Lm = { list = [0.9, 1.0, 1.1] }\ntemperature = { uniform = 20 }\n"
                                       "J = { list = [1.5] }\n"),
            "fixed: 1 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 model errors: "
            "R_s +5 %, R_r \u221210 %, L_m \\{\u221210, 0, 10\\} %, J \\{50\\} %, temperature \u00b120 K "
            "\u00b7 16 samples \u00b7 2 s");
  EXPECT_EQ(map_subtitle("temp.toml", "[study]\nname = \"temp\"\n[uncertainty]\ntemperature = { list = [0, 40] }\n"
                                      "Rr = { normal = 0.05 }\n"),
            "temp: 1 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 model errors: "
            "R_r \u03c3 5 %, temperature \\{0, 40\\} K \u00b7 16 samples \u00b7 2 s");
  bool normal = false;
  EXPECT_EQ(plain(map_subtitle("list.toml", "[study]\nname = \"list\"\n[uncertainty]\nRs = { list = [0.9, 1.1] }\n"),
                  normal),
            U"list: 1 observer(s) on the same samples \u00b7 c\u03b1 = 1, c\u03c8 = 0.2 \u00b7 model errors: "
            U"Rs {\u221210, 10} % \u00b7 16 samples \u00b7 2 s");
}

// Errors on the plant side are the machine's, not the drive model's.
TEST(Titles, PlantSideErrorsSayThePlantIsOff) {
  const std::string s = map_subtitle("plant.toml", "[study]\nname = \"plant\"\n[uncertainty]\nside = \"plant\"\n"
                                                   "Rs = { fixed = 2.85 }\n");
  EXPECT_EQ(s, "plant: 1 observer(s) on the same samples \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 plant errors: "
               "R_s +185 % \u00b7 16 samples \u00b7 2 s");
  EXPECT_EQ(s.find("model"), std::string::npos) << s;
}

// Panel titles come from the observer's kind and keys, whatever its label:
// studies/deadtime_offset.toml's unfiltered observers are a robust AFO and a
// NAFO like the filtered ones, and the filters' bandwidths tell them apart.
TEST(Titles, PanelTitlesFollowKindAndKeys) {
  const imr::engine::ManifestFacts f = facts_of(imr::engine::load_study(kStudies + "/deadtime_offset.toml", {}, {}));
  EXPECT_EQ(imr::engine::run_panel_title(f, "afo_classical"), "classical AFO (\\gamma = 0.8)");
  EXPECT_EQ(imr::engine::run_panel_title(f, "afo_robust"),
            "robust AFO (\\gamma = 0.8, k_c = 6 sgn \\hat{\\omega}, filter s_\\omega at 1/T_i = 0.0543)");
  EXPECT_EQ(imr::engine::run_panel_title(f, "nafo"),
            "NAFO (\\gamma = 1, k_c = 6 sgn \\hat{\\omega}, filter \\hat{\\omega} at 1/T_i = 0.01)");
  EXPECT_EQ(imr::engine::run_panel_title(f, "afo_robust_nofilt"), "robust AFO (\\gamma = 0.8, k_c = 6 sgn \\hat{\\omega})");
  EXPECT_EQ(imr::engine::run_panel_title(f, "nafo_nofilt"), "NAFO (\\gamma = 1, k_c = 6 sgn \\hat{\\omega})");
  // The gain designs of studies/baselines.toml and other kinds.
  using imr::engine::manifest_detail::observer_name;
  EXPECT_EQ(observer_name({{"label", "x"}, {"kind", "afo"}, {"gain", "kubota"}}), "AFO, Kubota");
  EXPECT_EQ(observer_name({{"label", "x"}, {"kind", "afo"}, {"gain", "zero"}}), "AFO, no correction");
  EXPECT_EQ(observer_name({{"label", "x"}, {"kind", "afo"}, {"gain", "inverse_gamma"}}), "AFO, inverse-\\Gamma");
  EXPECT_EQ(observer_name({{"label", "x"}, {"kind", "afo"}, {"gain", "hinkkanen_luomi"}, {"k_c", 0.2}}), "AFO, H-L rec.");
  EXPECT_EQ(observer_name({{"label", "x"}, {"kind", "afo"}, {"gain", "sangwongwanich"}}), "AFO, Sangwongwanich rec.");
  EXPECT_EQ(observer_name({{"label", "my_ro"}, {"kind", "reduced_order"}}), "my\\_ro");
  // A hand-made manifest's out-of-range values keep the defaults (no index out of a name table).
  EXPECT_EQ(observer_name({{"label", "x"}, {"kind", "afo"}, {"gain", 7}, {"k_f", 99}}), "classical AFO");
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "afo"}, {"k_f", "eq77"}, {"k_c", 2}, {"filter", 5}}),
            "\\gamma = 0.8, k_c = 2");
  // A hand-made manifest without observers: the label list.
  EXPECT_EQ(imr::engine::run_panel_title(imr::engine::ManifestFacts{}, "afo_robust"), "robust AFO");
}

// imrobust simulate's trace images name the observer by kind and keys and
// the sample (they read "trace: afo robust 0"), and the subtitle the cell
// and the study's error set, from the manifest simulate writes.
TEST(Titles, TraceHeadersNameObserverSampleAndCell) {
  const imr::engine::Study st = imr::engine::load_study(kStudies + "/default.toml", {}, {});
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("imrobust_titles_trace_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "manifest.json")
      << nlohmann::json{{"study_name", st.name}, {"study", st.resolved},
                        {"simulate", {{"sample", 3}, {"speed", 0.05}, {"torque", -0.75}}}}
             .dump();
  const imr::engine::ManifestFacts f = imr::engine::read_manifest_facts(dir);
  std::filesystem::remove_all(dir);
  EXPECT_EQ(imr::engine::trace_title(f, "afo_robust", "3"),
            "robust AFO (\\gamma = 0.8, k_c = 6 sgn \\hat{\\omega}, filter s_\\omega at 1/T_i = 0.0543), sample 3");
  EXPECT_EQ(imr::engine::trace_title(f, "sensored", "nominal"), "sensored drive (speed measured, exact model)");
  EXPECT_EQ(imr::engine::trace_subtitle(f),
            "default \u00b7 \\omega = 0.05, T_L = -0.75 p.u. \u00b7 c_\\alpha = 1, c_\\psi = 0.2 \u00b7 model errors: R_s \u00b110 %, R_r \u00b110 %, "
            "L_m \u00b13 % \u00b7 32 samples \u00b7 2 s");
  // A run's manifest has no cell: no operating point.
  EXPECT_TRUE(facts_of(st).operating_point.empty());
}

// A swept observer's panels say what was swept (the label's values, not
// its underscores), in run's maps and linearize's alike.
TEST(Titles, SweptObserversAreTitledByTheirValues) {
  const imr::engine::ManifestFacts f = facts_of(imr::engine::load_study(
      "sweep.toml", {},
      "[[observers]]\nlabel = \"afo_robust\"\nk_c = 6\nk_f = \"sign_hat\"\n[sweep]\nkey = [\"k_c\", \"c_alpha\"]\n"
      "values = [[0, 1], [4, 0.5]]\n"));
  EXPECT_EQ(imr::engine::run_panel_title(f, "afo_robust_k_c=0_c_alpha=1"), "classical AFO (k\\_c = 0, c\\_alpha = 1)");
  EXPECT_EQ(imr::engine::run_panel_title(f, "afo_robust_k_c=4_c_alpha=0.5"), "robust AFO (k\\_c = 4, c\\_alpha = 0.5)");
  EXPECT_EQ(imr::engine::panel_title(f, "afo_robust_k_c=4_c_alpha=0.5"), "robust AFO (k\\_c = 4, c\\_alpha = 0.5)");
}

// A shift-angle AFO is named for its law, the angle printed as given (the
// manifest keeps the keys' values: gamma unrotated, the sign rule in force).
TEST(Titles, ShiftAngleObserverShowsItsAngle) {
  const imr::engine::ManifestFacts f = facts_of(imr::engine::load_study(
      "shift.toml", {},
      "[[observers]]\nlabel = \"s\"\nshift_angle = 30\n[[observers]]\nlabel = \"c\"\nshift_angle = -15\nk_f = \"const\"\n"));
  EXPECT_EQ(imr::engine::run_panel_title(f, "s"), "AFO, shift angle (\\gamma = 0.8, \\phi = 30\\deg sgn \\hat{\\omega})");
  EXPECT_EQ(imr::engine::run_panel_title(f, "c"), "AFO, shift angle (\\gamma = 0.8, \\phi = -15\\deg)");
}

// The header's lines of a rendered map: every label above the panel titles
// (or above the plots, without them) but the title, top to bottom.
std::vector<imr::plots::LabelBox> header_labels(const imr::plots::RenderedFigure& r,
                                                     const imr::plots::MapFigure& f) {
  double below = r.layout.plots.front().rect.y0;
  for (const imr::plots::LabelBox& l : r.layout.labels)
    if (!f.panels.front().title.empty() && l.text == f.panels.front().title) below = std::min(below, l.box.y0);
  std::vector<imr::plots::LabelBox> out;
  for (const imr::plots::LabelBox& l : r.layout.labels)
    if (l.box.y1 <= below) out.push_back(l);
  std::sort(out.begin(), out.end(), [](const auto& x, const auto& y) { return x.box.y0 < y.box.y0; });
  return out;
}

// Every header line is drawn inside the image, one below the other, clear of
// the panel titles and the panels, and the lines read the header's text in
// order (a line is broken only between facts or words).
void expect_header_fits(const imr::plots::RenderedFigure& r, const imr::plots::MapFigure& f,
                        std::size_t& count) {
  const std::vector<imr::plots::LabelBox> h = header_labels(r, f);
  const std::string text = f.title + "\n" + f.subtitle;
  std::size_t at = 0;
  for (std::size_t k = 0; k < h.size(); ++k) {
    const std::size_t found = text.find(h[k].text, at);
    ASSERT_NE(found, std::string::npos) << h[k].text;
    for (char c : text.substr(at, found - at)) EXPECT_TRUE(c == ' ' || c == '\n' || c == '\xc2' || c == '\xb7') << h[k].text;
    at = found + h[k].text.size();
    EXPECT_GT(imr::plots::testing::count_ink(r.image, h[k].box), 100) << h[k].text;
    EXPECT_LE(h[k].box.x1, r.image.width) << h[k].text;
    EXPECT_GE(h[k].box.x0, 0) << h[k].text;
    if (k > 0) {
      EXPECT_GE(h[k].box.y0, h[k - 1].box.y1) << h[k].text;
    }
  }
  EXPECT_EQ(at, text.size()) << "the header's end is not drawn";
  for (const imr::plots::PlotArea& p : r.layout.plots) EXPECT_GE(p.rect.y0, h.back().box.y1);
  count = h.size();
}

// At the widths engine/figures/render.cpp gives five observers and one, the map's
// header lines fit: five panels' width holds the title and the three given
// lines as they are; one panel's (880 px) breaks the first line between facts.
TEST(Titles, SubtitleLinesAreDrawnApart) {
  namespace plots = imr::plots;
  for (int observers : {5, 1}) {
    plots::MapFigure f;
    f.title = "Probability of instability";
    f.subtitle = map_subtitle(kStudies + "/deadtime_offset.toml", std::nullopt, std::size_t(observers));
    ASSERT_EQ(std::count(f.subtitle.begin(), f.subtitle.end(), '\n'), 2) << f.subtitle;
    f.color_scale = {plots::ColormapKind::viridis, "p_{unstable}", 0, 1, {}};
    for (int k = 0; k < observers; ++k) {
      plots::MapPanel p;
      p.title = "NAFO (\\gamma = 1)";
      p.field = {{-0.1, 0.0, 0.1}, {-0.5, 0.5}, {0, 0.5, 1, 0.2, 0.4, 0.6}};
      f.panels.push_back(p);
    }
    plots::Renderer renderer;
    const plots::RenderedFigure r =
        renderer.render(f, {.width = std::min(4800, 420 + 460 * observers), .height = 620, .scale = 1});
    std::size_t lines = 0;
    expect_header_fits(r, f, lines);
    if (observers == 5) {
      EXPECT_EQ(lines, 4u);
    } else {
      EXPECT_GT(lines, 4u);
    }
  }
}

// One observer's image (900 px, as engine/figures/render.cpp draws it): its title
// with the observer's gains and its subtitle with the map's facts fit.
TEST(Titles, ObserverImageHeaderFits) {
  namespace plots = imr::plots;
  const imr::engine::ManifestFacts facts = facts_of(imr::engine::load_study(kStudies + "/deadtime_offset.toml", {}, {}));
  plots::MapFigure f;
  f.title = imr::engine::run_panel_title(facts, "afo_robust") +
            ": mean steady-state speed error (max |\\hat{\\omega} \\minus \\omega| per sample)";
  f.subtitle = imr::engine::run_observer_subtitle(facts);
  f.color_scale = {plots::ColormapKind::cividis, "|\\hat{\\omega} \\minus \\omega| (p.u.)", 0, 1, {}};
  plots::MapPanel p;
  p.field = {{-0.1, 0.0, 0.1}, {-0.5, 0.5}, {0, 0.5, 1, 0.2, 0.4, 0.6}};
  f.panels.push_back(p);
  plots::Renderer renderer;
  const plots::RenderedFigure r = renderer.render(f, {.width = 900, .height = 650, .scale = 1});
  std::size_t lines = 0;
  expect_header_fits(r, f, lines);
  EXPECT_GT(lines, 4u);
}

}  // namespace
