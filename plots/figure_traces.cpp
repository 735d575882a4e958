#include "plots/renderer.h"
#include "plots/error.h"
namespace imrobust::plots {
RenderedFigure Renderer::render(const TraceFigure&, const ImageOptions&) {
  throw PlotError("trace figures are not drawn yet");
}
}  // namespace imrobust::plots
