// Draws one of each figure from made-up data into a directory and prints how
// long the first (cold) and a repeated (warm) map image take.
//
//   plots_example [OUT_DIR]      (default: the current directory)

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "plots/renderer.h"

namespace plots = imrobust::plots;

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// A stability-map-like field over speed and torque: unstable in a wedge at
// low speed in the regenerating quadrant.
plots::MapFigure example_map() {
  plots::MapFigure figure;
  figure.title = "Classical AFO: probability of instability";
  figure.subtitle = "gains b_p = 0.5, b_i = 0.1 · errors: R_s ±20 %, R_r ±20 %, L_m ±10 % · 64 samples per cell";
  figure.x_axis.label = "stator frequency \\omega_s (p.u.)";
  figure.y_axis.label = "torque T_L (p.u.)";
  figure.color_scale = {plots::ColormapKind::viridis, "p_{unstable}", 0, 1, {}};
  plots::MapPanel panel;
  // Finer speed steps near zero, where the boundary is.
  for (double w = -1.0; w <= 1.0001; w += (std::abs(w) < 0.2 ? 0.025 : 0.1)) panel.field.x.push_back(w);
  for (double t = -1.0; t <= 1.0001; t += 0.1) panel.field.y.push_back(t);
  std::vector<double> max_real;
  for (double t : panel.field.y) {
    for (double w : panel.field.x) {
      const double margin = std::abs(w) * 3 - 0.3 * std::max(0.0, -t) + 0.05;
      panel.field.values.push_back(1 / (1 + std::exp(margin * 12)));
      max_real.push_back(-margin);
    }
  }
  panel.field.values[3] = std::nan("");  // a failed cell
  panel.contours.push_back({0.5, {}, "p_{unstable} = 0.5"});
  plots::ContourOverlay zero_real{0, max_real, "max Re(\\lambda) = 0"};
  zero_real.style = {plots::colors::white, 2, plots::Dash::dashed, plots::colors::black.with_alpha(0.6f)};
  panel.contours.push_back(zero_real);
  panel.lines.push_back({{-1, 1}, {0.5, -0.5}, "\\omega_{sync} = 0", {plots::Color::from_hex(0xD55E00), 2.2, plots::Dash::solid, plots::colors::white}});
  panel.lines.push_back({{-1, 1}, {-0.95, -0.95}, "torque limit", {plots::colors::black, 1.8, plots::Dash::dotted, plots::colors::white}});
  figure.panels.push_back(panel);
  return figure;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path out = argc > 1 ? argv[1] : ".";
  std::filesystem::create_directories(out);
  try {
    const auto cold_start = std::chrono::steady_clock::now();
    plots::Renderer renderer;
    const double context_seconds = seconds_since(cold_start);
    const plots::MapFigure map = example_map();
    auto rendered = renderer.render(map);
    const double cold_seconds = seconds_since(cold_start);
    plots::write_png(out / "map.png", rendered.image);

    const auto warm_start = std::chrono::steady_clock::now();
    rendered = renderer.render(map);
    plots::write_png(out / "map.png", rendered.image);
    const double warm_seconds = seconds_since(warm_start);

    std::printf("backend %s (%s, %dx MSAA)\n", std::string(plots::to_string(renderer.backend())).c_str(),
                renderer.gl_renderer().c_str(), renderer.samples());
    std::printf("map %dx%d: cold %.3f s (context + shaders %.3f s), warm %.3f s (render + PNG)\n",
                rendered.image.width, rendered.image.height, cold_seconds, context_seconds, warm_seconds);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "plots_example: %s\n", error.what());
    return 1;
  }
  return 0;
}
