#include "plots/renderer.h"
#include "plots/error.h"
namespace imrobust::plots {
RenderedFigure Renderer::render(const SpectrumFigure&, const ImageOptions&) {
  throw PlotError("spectrum figures are not drawn yet");
}
}  // namespace imrobust::plots
