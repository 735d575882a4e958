// Draws one of each figure from made-up data into a directory and prints how
// long the first (cold) and a repeated (warm) map image take.
//
//   plots_example [OUT_DIR]      (default: the current directory)

#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "plots/renderer.h"

namespace plots = imr::plots;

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
  for (int i = -10; i <= 10; ++i) {
    if (std::abs(i) > 2) {
      panel.field.x.push_back(i * 0.1);
    } else if (i < 2) {
      for (int k = 0; k < 4; ++k) panel.field.x.push_back(i * 0.1 + k * 0.025);
    } else {
      panel.field.x.push_back(0.2);
    }
  }
  for (int j = -10; j <= 10; ++j) panel.field.y.push_back(j * 0.1);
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

// The same field for three observers, side by side on one scale.
plots::MapFigure example_panels() {
  plots::MapFigure figure = example_map();
  figure.title = "Probability of instability, regenerating quadrant";
  figure.subtitle = "classical AFO | robust AFO | NAFO · same gains and error set · 64 samples per cell";
  const plots::MapPanel base = figure.panels[0];
  figure.panels.clear();
  const char* names[] = {"classical AFO", "robust AFO", "NAFO"};
  const double shrink[] = {1.0, 0.6, 0.3};
  for (int k = 0; k < 3; ++k) {
    plots::MapPanel panel = base;
    panel.title = names[k];
    std::size_t i = 0;
    for (double t : panel.field.y)
      for (double w : panel.field.x) {
        const double margin = std::abs(w) * 3 / shrink[k] - 0.3 * std::max(0.0, -t) + 0.05;
        panel.field.values[i++] = 1 / (1 + std::exp(margin * 12));
      }
    panel.contours.resize(1);
    figure.panels.push_back(panel);
  }
  return figure;
}

plots::MapFigure example_linear_map() {
  plots::MapFigure figure = example_map();
  figure.title = "Linearized NAFO: largest real part of the closed-loop eigenvalues";
  figure.color_scale = {plots::ColormapKind::diverging, "max Re(\\lambda) (1/s)", plots::auto_limit,
                        plots::auto_limit, {}};
  plots::MapPanel& panel = figure.panels[0];
  std::size_t i = 0;
  for (double t : panel.field.y)
    for (double w : panel.field.x) panel.field.values[i++] = 40 * (0.3 * std::max(0.0, -t) - std::abs(w) * 3 - 0.05);
  panel.contours = {{0, {}, "max Re(\\lambda) = 0"}};
  return figure;
}

plots::MapFigure example_outcomes() {
  plots::MapFigure figure = example_map();
  figure.title = "Classical AFO: outcome per operating point";
  figure.color_scale = {plots::ColormapKind::categorical, "outcome", 0, 0,
                        {{"stable", plots::Color::from_hex(0x009E73), false},
                         {"steady-state error > 5 %", plots::Color::from_hex(0xE69F00), false},
                         {"unstable", plots::Color::from_hex(0xD55E00), false},
                         {"infeasible (current limit)", std::nullopt, true}}};
  plots::MapPanel& panel = figure.panels[0];
  std::size_t i = 0;
  for (double t : panel.field.y)
    for (double w : panel.field.x) {
      const double p = 1 / (1 + std::exp((std::abs(w) * 3 - 0.3 * std::max(0.0, -t) + 0.05) * 12));
      panel.field.values[i++] = std::abs(t) > 0.85 && std::abs(w) > 0.8 ? 3 : p > 0.5 ? 2 : p > 0.1 ? 1 : 0;
    }
  panel.contours.clear();
  return figure;
}

plots::SpectrumFigure example_spectrum() {
  plots::SpectrumFigure figure;
  figure.title = "Closed-loop eigenvalues as the speed sweeps through zero";
  figure.subtitle = "NAFO, T_L = \u22120.5 p.u., R_s error +20 %";
  figure.color_scale = {plots::ColormapKind::viridis, "rotor speed \\omega_m (p.u.)", plots::auto_limit, plots::auto_limit, {}};
  plots::SpectrumSeries series;
  for (int k = 0; k <= 40; ++k) {
    const double w = -0.2 + 0.01 * k;
    for (double base : {-20.0, -60.0, -140.0}) {
      const double re = base * (0.2 + std::abs(w) * 4) + (base == -20.0 ? 15 * std::exp(-w * w * 400) : 0);
      const double im = base == -140.0 ? 0 : (base == -20.0 ? 1 : 0.5) * (300 * w + 40);
      series.real.insert(series.real.end(), {re, re});
      series.imag.insert(series.imag.end(), {im, -im});
      series.parameter.insert(series.parameter.end(), {w, w});
    }
  }
  figure.series.push_back(series);
  return figure;
}

plots::TraceFigure example_traces() {
  plots::TraceFigure figure;
  figure.title = "Speed reversal under rated regenerating load";
  figure.subtitle = "NAFO, 10 kHz sampling";
  for (int i = 0; i <= 20000; ++i) figure.time.push_back(i * 1e-4);
  std::vector<double> speed, estimate, error, torque, load, s_omega;
  for (double t : figure.time) {
    const double w = t < 0.5 ? 0.5 : t < 1.5 ? 0.5 - (t - 0.5) : -0.5;
    const double e = 0.02 * std::sin(40 * t) * std::exp(-2 * std::abs(t - 1.0)) + 0.003 * std::sin(2000 * t);
    speed.push_back(w);
    estimate.push_back(w + e);
    error.push_back(e);
    load.push_back(t > 0.2 ? -1.0 : 0.0);
    torque.push_back((t > 0.2 ? -1.0 : 0.0) + 0.1 * std::exp(-10 * std::abs(t - 0.2)) + 0.02 * std::sin(300 * t));
    s_omega.push_back(0.2 * std::tanh(5 * (t - 1.0)));
  }
  const auto panel = [](std::string label, std::vector<plots::TraceCurve> curves) {
    plots::TracePanel p;
    p.y_axis.label = std::move(label);
    p.curves = std::move(curves);
    return p;
  };
  figure.panels.push_back(panel("speed (p.u.)", {{.label = "\\omega_m", .values = speed},
                                                 {.label = "\\hat{\\omega}_m", .values = estimate, .dash = plots::Dash::dashed}}));
  figure.panels.push_back(panel("error (p.u.)", {{.label = "\\hat{\\omega}_m \\minus \\omega_m", .values = error}}));
  figure.panels.push_back(panel("torque (p.u.)", {{.label = "T_e", .values = torque}, {.label = "T_L", .values = load}}));
  figure.panels.push_back(panel("s_\\omega", {{.label = "s_\\omega", .values = s_omega}}));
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

    // Warm: the best of a few repeats, since other work on the machine adds noise.
    double warm_render = 1e9, warm_png = 1e9;
    for (int repeat = 0; repeat < 5; ++repeat) {
      const auto render_start = std::chrono::steady_clock::now();
      rendered = renderer.render(map);
      warm_render = std::min(warm_render, seconds_since(render_start));
      const auto png_start = std::chrono::steady_clock::now();
      plots::write_png(out / "map.png", rendered.image);
      warm_png = std::min(warm_png, seconds_since(png_start));
    }

    plots::write_png(out / "panels.png", renderer.render(example_panels()).image);
    plots::write_png(out / "linear_map.png", renderer.render(example_linear_map()).image);
    plots::write_png(out / "outcomes.png", renderer.render(example_outcomes()).image);
    plots::write_png(out / "spectrum.png", renderer.render(example_spectrum()).image);
    plots::write_png(out / "traces.png", renderer.render(example_traces()).image);
    plots::write_png(out / "map@2x.png", renderer.render(map, {.scale = 2}).image);

    std::printf("backend %s (%s, %dx MSAA)\n", std::string(plots::to_string(renderer.backend())).c_str(),
                renderer.gl_renderer().c_str(), renderer.samples());
    std::printf("map %dx%d: cold %.3f s (context + shaders %.3f s, first frame %.3f s); "
                "warm %.3f s render + %.3f s PNG\n",
                rendered.image.width, rendered.image.height, cold_seconds, context_seconds,
                cold_seconds - context_seconds, warm_render, warm_png);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "plots_example: %s\n", error.what());
    return 1;
  }
  return 0;
}
