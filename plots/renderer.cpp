#include "plots/renderer.h"

#include <cstdlib>

#include "plots/gpu_state.h"
#include "plots/text.h"

namespace imr::plots {
namespace {

std::filesystem::path choose_font(const std::filesystem::path& requested) {
  if (!requested.empty()) return requested;
  if (const char* env = std::getenv("IMROBUST_FONT"); env && *env) return env;
  return default_font_path;
}

}  // namespace

Renderer::Renderer(const RendererOptions& options)
    // The font first: it is the cheaper thing to find missing.
    : font_(std::make_unique<Font>(choose_font(options.font_path))),
      gpu_(std::make_unique<detail::GpuState>(GlContext::create(options.context))) {}

Renderer::~Renderer() = default;

Canvas Renderer::canvas(int width, int height, Color background) {
  return Canvas(*gpu_, *font_, width, height, background);
}

GlBackend Renderer::backend() const { return gpu_->context->backend(); }
const std::string& Renderer::gl_renderer() const { return gpu_->renderer_name; }
int Renderer::samples() const { return gpu_->samples; }

}  // namespace imr::plots
