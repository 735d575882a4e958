#pragma once
// GL objects that live as long as the context: compiled programs (built
// once, since the first compile costs ~0.4 s on llvmpipe), vertex arrays,
// and framebuffers resized only when the image size changes.

#include <memory>
#include <string>

#include "plots/gl_api.h"
#include "plots/gl_context.h"

namespace imr::plots::detail {

struct Program {
  GLuint id = 0;
  GLint viewport = -1;  // uniform: framebuffer size in pixels
  GLint color = -1;
  GLint dash = -1;
  GLint clip = -1;
  GLint sampler = -1;
};

struct VertexStream {
  GLuint vertex_array = 0;
  GLuint buffer = 0;
};

struct GpuState {
  std::unique_ptr<GlContext> context;
  GlApi gl;
  std::string renderer_name;  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  int samples = 1;            // 4 where the driver has multisampling

  Program fill, line_coverage, coverage_composite, marker, text;
  VertexStream fill_stream, line_stream, composite_stream, marker_stream, text_stream;

  int width = 0, height = 0;
  GLuint multisample_framebuffer = 0, multisample_color = 0;
  GLuint resolve_framebuffer = 0, resolve_color = 0;
  GLuint coverage_framebuffer = 0, coverage_texture = 0;
  GLuint text_texture = 0;

  explicit GpuState(std::unique_ptr<GlContext> context);
  ~GpuState();
  GpuState(const GpuState&) = delete;
  GpuState& operator=(const GpuState&) = delete;

  // Makes the context current and sizes the framebuffers for a new frame.
  void begin_frame(int frame_width, int frame_height);
  // The framebuffer primitives draw into (multisampled when available).
  GLuint draw_framebuffer() const {
    return samples > 1 ? multisample_framebuffer : resolve_framebuffer;
  }
  // Throws PlotError if GL recorded an error, naming where.
  void check(const char* where);

 private:
  void create_programs();
  void create_streams();
  void release_framebuffers();
};

}  // namespace imr::plots::detail
