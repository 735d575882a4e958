#pragma once
// The entry point: a Renderer owns one GL context, its compiled shader
// programs and the font, so keep one around and reuse it (the first image
// pays for context creation and shader compilation; later ones do not).
//
//   imr::plots::Renderer renderer;
//   auto rendered = renderer.render(figure, {.width = 1000, .height = 700, .scale = 2});
//   imr::plots::write_png("map.png", rendered.image);

#include <filesystem>
#include <memory>
#include <string>

#include "plots/canvas.h"
#include "plots/figure.h"
#include "plots/gl_context.h"
#include "plots/png_io.h"

namespace imr::plots {

class Font;
namespace detail {
struct GpuState;
}

struct RendererOptions {
  ContextOptions context;
  // Empty: $IMROBUST_FONT if set, else DejaVu Sans from fonts-dejavu-core.
  std::filesystem::path font_path;
};

class Renderer {
 public:
  // Throws PlotError when the font or every GL backend is unavailable.
  explicit Renderer(const RendererOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  RenderedFigure render(const MapFigure& figure, const ImageOptions& options = {});
  RenderedFigure render(const SpectrumFigure& figure, const ImageOptions& options = {});
  RenderedFigure render(const TraceFigure& figure, const ImageOptions& options = {});
  RenderedFigure render(const BarFigure& figure, const ImageOptions& options = {});

  // A blank frame for drawing by hand; only one canvas may be in use at a time.
  Canvas canvas(int width, int height, Color background = colors::white);

  GlBackend backend() const;
  const std::string& gl_renderer() const;
  int samples() const;  // multisampling used (4, or 1 without MSAA)

 private:
  std::unique_ptr<Font> font_;
  std::unique_ptr<detail::GpuState> gpu_;
};

}  // namespace imr::plots
