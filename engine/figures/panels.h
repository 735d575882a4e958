// Several observers side by side in one map figure: each panel's title and
// the grid of panels, the same for imrobust run's map.png (engine/figures/render.cpp)
// and imrobust linearize's linear_*.png (engine/figures/linearize_render.cpp).
#pragma once

#include <string>

#include "engine/figures/manifest_facts.h"
#include "plots/figure.h"

namespace imr::engine {

// The observer's name and, for the paper's kinds, its gains: two designs of
// one name (afo_hinkkanen_luomi and afo_hinkkanen_luomi_kc, which differ in
// k_c only) are told apart by them. An observer of a [[sweep]] is named by
// its swept values instead, which is what its panels differ in.
inline std::string panel_title(const ManifestFacts& facts, const std::string& label, const std::string& name) {
  std::string title = name;
  if (const auto w = facts.swept.find(label); w != facts.swept.end())
    title += " (" + escaped_markup(w->second) + ")";
  else if (const auto g = facts.gains.find(label); g != facts.gains.end() && !g->second.empty())
    title += " (" + g->second + ")";
  return title;
}
// A swept observer's label repeats its values: it is named by its kind and keys.
inline std::string panel_title(const ManifestFacts& facts, const std::string& label) {
  const auto n = facts.names.find(label);
  return panel_title(facts, label,
                     facts.swept.count(label) && n != facts.names.end() ? n->second : observer_title(label));
}

// imrobust run's panels (map.png and map_<label>_<quantity>.png) name the
// observer from its kind and keys (manifest_detail::observer_name), so a
// study's own labels (deadtime_offset's afo_robust_filt) read as what they
// are; a manifest without the observer gives observer_title(label).
// linearize's figures keep their labels' names (fig3a is the paper's panel).
inline std::string run_panel_title(const ManifestFacts& facts, const std::string& label) {
  const auto n = facts.names.find(label);
  return panel_title(facts, label, n != facts.names.end() ? n->second : observer_title(label));
}

// The title of imrobust simulate's trace_<label>_<sample>.png: the run's
// panel title and the sample (the draw of the study's error set it ran
// with; "nominal" is the sensored drive with the exact model).
inline std::string trace_title(const ManifestFacts& facts, const std::string& label, const std::string& sample) {
  if (label == "sensored") return "sensored drive (speed measured, exact model)";
  return run_panel_title(facts, label) + ", sample " + escaped_markup(sample);
}

// A panel's title needs its 460 px: more than six panels wrap into rows of
// equal length (studies/baselines.toml has thirteen: rows of five). Sets the figure's
// columns and returns the image size for its panels.
// The image size of a figure of `columns` x `rows` map panels.
inline imr::plots::ImageOptions panels_image(int columns, int rows) {
  return {.width = 420 + 460 * columns, .height = 620 + 540 * (rows - 1), .scale = 1};
}
inline imr::plots::ImageOptions wrap_panels(imr::plots::MapFigure& figure) {
  const int count = int(figure.panels.size()), rows = count > 6 ? (count + 5) / 6 : 1;
  figure.columns = (count + rows - 1) / rows;
  return panels_image(figure.columns, rows);
}

}  // namespace imr::engine
