#include "plots/canvas.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "plots/error.h"
#include "plots/gpu_state.h"
#include "plots/text.h"

namespace imr::plots {
namespace detail {
namespace {

// Pixel coordinates (y down) to clip space; shared by every vertex shader.
constexpr const char* vertex_prelude = R"(#version 330 core
uniform vec2 viewport;
vec4 to_clip(vec2 p) {
  return vec4(p.x / viewport.x * 2.0 - 1.0, 1.0 - p.y / viewport.y * 2.0, 0.0, 1.0);
}
)";

// Clipping is done per pixel in the fragment shaders rather than with the
// scissor test: llvmpipe applies the scissor to multisampled targets with a
// half-pixel offset, which leaves half-covered pixels outside the clip.
constexpr const char* fragment_prelude = R"(#version 330 core
uniform vec2 viewport;
uniform vec4 clip_rect;  // x0, y0, x1, y1 in pixels, y down
void apply_clip() {
  vec2 p = vec2(gl_FragCoord.x, viewport.y - gl_FragCoord.y);
  if (p.x < clip_rect.x || p.x > clip_rect.z || p.y < clip_rect.y || p.y > clip_rect.w) discard;
}
)";

constexpr const char* fill_vertex = R"(
layout(location = 0) in vec2 position;
layout(location = 1) in vec4 color_in;
out vec4 color;
void main() { gl_Position = to_clip(position); color = color_in; }
)";
constexpr const char* fill_fragment = R"(
in vec4 color;
out vec4 frag;
void main() {
  apply_clip();
  frag = color;
}
)";

// Lines are quads around each segment; the fragment shader measures the
// distance to the segment (a capsule), which gives round joins and caps and
// a one-pixel analytic edge.
constexpr const char* line_vertex = R"(
layout(location = 0) in vec2 position;
layout(location = 1) in vec4 segment_in;
layout(location = 2) in vec2 params_in;  // half width, distance along the line at segment start
out vec2 pixel;
flat out vec4 segment;
flat out vec2 params;
void main() {
  gl_Position = to_clip(position);
  pixel = position;
  segment = segment_in;
  params = params_in;
}
)";
constexpr const char* line_fragment = R"(
uniform vec2 dash;  // on, off lengths in pixels; on == 0 means solid
in vec2 pixel;
flat in vec4 segment;
flat in vec2 params;
out vec4 frag;
void main() {
  apply_clip();
  vec2 a = segment.xy;
  vec2 ba = segment.zw - a;
  float length_squared = dot(ba, ba);
  float h = length_squared > 0.0 ? clamp(dot(pixel - a, ba) / length_squared, 0.0, 1.0) : 0.0;
  float distance_to_line = length(pixel - a - ba * h);
  float coverage = clamp(params.x + 0.5 - distance_to_line, 0.0, 1.0);
  if (dash.x > 0.0) {
    float along = mod(params.y + h * sqrt(length_squared), dash.x + dash.y);
    coverage *= clamp(min(along, dash.x - along) + 0.5, 0.0, 1.0);
  }
  frag = vec4(coverage, 0.0, 0.0, 1.0);
}
)";

// Second pass of a stroke: paint the colour through the coverage the
// segments left (blended with MAX), so overlapping segments never darken
// their anti-aliased edges twice.
constexpr const char* composite_vertex = R"(
layout(location = 0) in vec2 position;
void main() { gl_Position = to_clip(position); }
)";
constexpr const char* composite_fragment = R"(
uniform sampler2D coverage_map;
uniform vec4 color;
out vec4 frag;
void main() {
  apply_clip();
  float coverage = texelFetch(coverage_map, ivec2(gl_FragCoord.xy), 0).r;
  frag = vec4(color.rgb, color.a * coverage);
}
)";

constexpr const char* marker_vertex = R"(
layout(location = 0) in vec2 position;
layout(location = 1) in vec2 centre_in;
layout(location = 2) in vec4 fill_in;
layout(location = 3) in vec4 edge_in;
layout(location = 4) in vec3 params_in;  // radius, edge width, shape
out vec2 pixel;
flat out vec2 centre;
flat out vec4 fill;
flat out vec4 edge;
flat out vec3 params;
void main() {
  gl_Position = to_clip(position);
  pixel = position;
  centre = centre_in;
  fill = fill_in;
  edge = edge_in;
  params = params_in;
}
)";
constexpr const char* marker_fragment = R"(
in vec2 pixel;
flat in vec2 centre;
flat in vec4 fill;
flat in vec4 edge;
flat in vec3 params;
out vec4 frag;
// Signed distance to the marker outline (negative inside); p has y down.
float shape_distance(vec2 p, float r, float shape) {
  if (shape < 0.5) return length(p) - r;
  if (shape < 1.5) {
    vec2 q = abs(p) - vec2(r * 0.886);  // same area as the circle
    return length(max(q, 0.0)) + min(max(q.x, q.y), 0.0);
  }
  if (shape < 2.5) return (abs(p.x) + abs(p.y) - r * 1.25) * 0.70710678;
  const float k = 1.7320508;
  float side = r * 1.35;
  vec2 q = vec2(abs(p.x) - side, -p.y + side / k);
  if (q.x + k * q.y > 0.0) q = vec2(q.x - k * q.y, -k * q.x - q.y) / 2.0;
  q.x -= clamp(q.x, -2.0 * side, 0.0);
  return -length(q) * sign(q.y);
}
void main() {
  apply_clip();
  float d = shape_distance(pixel - centre, params.x, params.z);
  float outer = clamp(0.5 - (d - params.y), 0.0, 1.0);
  float inner = params.y > 0.0 ? clamp(0.5 - d, 0.0, 1.0) : 1.0;
  vec4 color = mix(edge, fill, inner);
  frag = vec4(color.rgb, color.a * outer);
}
)";

// Texel coordinates come in unnormalised so each screen pixel fetches
// exactly one glyph texel: text stays crisp and is never resampled.
constexpr const char* text_vertex = R"(
layout(location = 0) in vec2 position;
layout(location = 1) in vec2 texel_in;
out vec2 texel;
void main() { gl_Position = to_clip(position); texel = texel_in; }
)";
constexpr const char* text_fragment = R"(
uniform sampler2D glyphs;
uniform vec4 color;
in vec2 texel;
out vec4 frag;
void main() {
  apply_clip();
  float coverage = texelFetch(glyphs, ivec2(floor(texel)), 0).r;
  frag = vec4(color.rgb, color.a * coverage);
}
)";

struct FillVertex {
  float x, y, r, g, b, a;
};
struct LineVertex {
  float x, y, ax, ay, bx, by, half_width, distance;
};
struct CompositeVertex {
  float x, y;
};
struct MarkerVertex {
  float x, y, cx, cy, fill[4], edge[4], radius, edge_width, shape;
};
struct TextVertex {
  float x, y, u, v;
};

GLuint compile(GlApi& gl, GLenum kind, const std::string& source, const char* name) {
  const GLuint shader = gl.CreateShader(kind);
  const char* text = source.c_str();
  gl.ShaderSource(shader, 1, &text, nullptr);
  gl.CompileShader(shader);
  GLint ok = 0;
  gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    gl.GetShaderInfoLog(shader, sizeof log, nullptr, log);
    gl.DeleteShader(shader);
    throw PlotError(std::string("shader '") + name + "' does not compile: " + log);
  }
  return shader;
}

Program link(GlApi& gl, const char* vertex_body, const char* fragment, const char* name) {
  const GLuint vs = compile(gl, GL_VERTEX_SHADER, std::string(vertex_prelude) + vertex_body, name);
  const GLuint fs = compile(gl, GL_FRAGMENT_SHADER, std::string(fragment_prelude) + fragment, name);
  Program program;
  program.id = gl.CreateProgram();
  gl.AttachShader(program.id, vs);
  gl.AttachShader(program.id, fs);
  gl.LinkProgram(program.id);
  gl.DeleteShader(vs);
  gl.DeleteShader(fs);
  GLint ok = 0;
  gl.GetProgramiv(program.id, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    gl.GetProgramInfoLog(program.id, sizeof log, nullptr, log);
    throw PlotError(std::string("shader program '") + name + "' does not link: " + log);
  }
  program.viewport = gl.GetUniformLocation(program.id, "viewport");
  program.color = gl.GetUniformLocation(program.id, "color");
  program.dash = gl.GetUniformLocation(program.id, "dash");
  program.clip = gl.GetUniformLocation(program.id, "clip_rect");
  program.sampler = gl.GetUniformLocation(program.id, "glyphs");
  if (program.sampler < 0) program.sampler = gl.GetUniformLocation(program.id, "coverage_map");
  return program;
}

struct Attribute {
  GLuint location;
  GLint components;
  std::size_t offset_floats;
};

VertexStream make_stream(GlApi& gl, std::size_t stride_floats,
                         std::initializer_list<Attribute> attributes) {
  VertexStream stream;
  gl.GenVertexArrays(1, &stream.vertex_array);
  gl.GenBuffers(1, &stream.buffer);
  gl.BindVertexArray(stream.vertex_array);
  gl.BindBuffer(GL_ARRAY_BUFFER, stream.buffer);
  for (const Attribute& a : attributes) {
    gl.EnableVertexAttribArray(a.location);
    gl.VertexAttribPointer(a.location, a.components, GL_FLOAT, GL_FALSE,
                           static_cast<GLsizei>(stride_floats * sizeof(float)),
                           reinterpret_cast<const void*>(a.offset_floats * sizeof(float)));
  }
  gl.BindVertexArray(0);
  return stream;
}

template <typename Vertex>
void draw_triangles(GlApi& gl, const Program& program, const VertexStream& stream,
                    const std::vector<Vertex>& vertices, int width, int height, const Rect& clip) {
  if (vertices.empty()) return;
  gl.UseProgram(program.id);
  gl.Uniform2f(program.viewport, static_cast<float>(width), static_cast<float>(height));
  gl.Uniform4f(program.clip, static_cast<float>(clip.x0), static_cast<float>(clip.y0),
               static_cast<float>(clip.x1), static_cast<float>(clip.y1));
  gl.BindVertexArray(stream.vertex_array);
  gl.BindBuffer(GL_ARRAY_BUFFER, stream.buffer);
  gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)),
                vertices.data(), GL_STREAM_DRAW);
  gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(vertices.size()));
}

template <typename Vertex, typename Make>
void push_quad(std::vector<Vertex>& out, const Rect& r, Make make) {
  const Vertex a = make(r.x0, r.y0), b = make(r.x1, r.y0), c = make(r.x1, r.y1),
               d = make(r.x0, r.y1);
  out.insert(out.end(), {a, b, c, a, c, d});
}

}  // namespace

void GlApi::load(GlContext& context) {
#define IMROBUST_LOAD_GL(type, name)                                              \
  name = reinterpret_cast<type>(context.proc_address("gl" #name));                \
  if (!name)                                                                      \
    throw PlotError("the GL driver does not provide gl" #name                    \
                    " (needs OpenGL 3.3 core)");
  IMROBUST_GL_FUNCTIONS(IMROBUST_LOAD_GL)
#undef IMROBUST_LOAD_GL
}

GpuState::GpuState(std::unique_ptr<GlContext> owned_context) : context(std::move(owned_context)) {
  context->make_current();
  gl.load(*context);
  const auto* renderer = reinterpret_cast<const char*>(gl.GetString(GL_RENDERER));
  renderer_name = renderer ? renderer : "unknown";
  GLint max_samples = 0;
  gl.GetIntegerv(GL_MAX_SAMPLES, &max_samples);
  samples = max_samples >= 4 ? 4 : 1;
  create_programs();
  create_streams();
  gl.GenTextures(1, &text_texture);
  gl.BindTexture(GL_TEXTURE_2D, text_texture);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  check("initialisation");
}

GpuState::~GpuState() {
  try {
    context->make_current();
  } catch (...) {
    return;  // the context is gone; so are its objects
  }
  release_framebuffers();
  for (Program* p : {&fill, &line_coverage, &coverage_composite, &marker, &text})
    if (p->id) gl.DeleteProgram(p->id);
  for (VertexStream* s :
       {&fill_stream, &line_stream, &composite_stream, &marker_stream, &text_stream}) {
    gl.DeleteBuffers(1, &s->buffer);
    gl.DeleteVertexArrays(1, &s->vertex_array);
  }
  gl.DeleteTextures(1, &text_texture);
}

void GpuState::create_programs() {
  fill = link(gl, fill_vertex, fill_fragment, "fill");
  line_coverage = link(gl, line_vertex, line_fragment, "line coverage");
  coverage_composite = link(gl, composite_vertex, composite_fragment, "coverage composite");
  marker = link(gl, marker_vertex, marker_fragment, "marker");
  text = link(gl, text_vertex, text_fragment, "text");
}

void GpuState::create_streams() {
  fill_stream = make_stream(gl, 6, {{0, 2, 0}, {1, 4, 2}});
  line_stream = make_stream(gl, 8, {{0, 2, 0}, {1, 4, 2}, {2, 2, 6}});
  composite_stream = make_stream(gl, 2, {{0, 2, 0}});
  marker_stream = make_stream(gl, 15, {{0, 2, 0}, {1, 2, 2}, {2, 4, 4}, {3, 4, 8}, {4, 3, 12}});
  text_stream = make_stream(gl, 4, {{0, 2, 0}, {1, 2, 2}});
}

void GpuState::release_framebuffers() {
  if (multisample_framebuffer) gl.DeleteFramebuffers(1, &multisample_framebuffer);
  if (multisample_color) gl.DeleteRenderbuffers(1, &multisample_color);
  if (resolve_framebuffer) gl.DeleteFramebuffers(1, &resolve_framebuffer);
  if (resolve_color) gl.DeleteRenderbuffers(1, &resolve_color);
  if (coverage_framebuffer) gl.DeleteFramebuffers(1, &coverage_framebuffer);
  if (coverage_texture) gl.DeleteTextures(1, &coverage_texture);
  multisample_framebuffer = multisample_color = resolve_framebuffer = resolve_color = 0;
  coverage_framebuffer = coverage_texture = 0;
}

void GpuState::check(const char* where) {
  const GLenum error = gl.GetError();
  if (error != GL_NO_ERROR)
    throw PlotError(std::string("GL error 0x") + [&] {
      char hex[16];
      std::snprintf(hex, sizeof hex, "%04x", error);
      return std::string(hex);
    }() + " during " + where);
}

void GpuState::begin_frame(int frame_width, int frame_height) {
  context->make_current();
  if (frame_width <= 0 || frame_height <= 0)
    throw PlotError("image size must be positive, got " + std::to_string(frame_width) + "x" +
                    std::to_string(frame_height));
  if (frame_width != width || frame_height != height) {
    GLint max_size = 0;
    gl.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    if (frame_width > max_size || frame_height > max_size)
      throw PlotError("image " + std::to_string(frame_width) + "x" + std::to_string(frame_height) +
                      " exceeds the GL limit of " + std::to_string(max_size) + " pixels a side");
    release_framebuffers();
    width = frame_width;
    height = frame_height;

    gl.GenRenderbuffers(1, &resolve_color);
    gl.BindRenderbuffer(GL_RENDERBUFFER, resolve_color);
    gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    gl.GenFramebuffers(1, &resolve_framebuffer);
    gl.BindFramebuffer(GL_FRAMEBUFFER, resolve_framebuffer);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_color);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw PlotError("the GL driver cannot render into an RGBA8 framebuffer");

    if (samples > 1) {
      gl.GenRenderbuffers(1, &multisample_color);
      gl.BindRenderbuffer(GL_RENDERBUFFER, multisample_color);
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
      gl.GenFramebuffers(1, &multisample_framebuffer);
      gl.BindFramebuffer(GL_FRAMEBUFFER, multisample_framebuffer);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                                 multisample_color);
      if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        // Fall back to the shader's anti-aliasing alone.
        gl.DeleteFramebuffers(1, &multisample_framebuffer);
        gl.DeleteRenderbuffers(1, &multisample_color);
        multisample_framebuffer = multisample_color = 0;
        samples = 1;
      }
    }

    gl.GenTextures(1, &coverage_texture);
    gl.BindTexture(GL_TEXTURE_2D, coverage_texture);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R8, width, height, 0, GL_RED, GL_UNSIGNED_BYTE, nullptr);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    gl.GenFramebuffers(1, &coverage_framebuffer);
    gl.BindFramebuffer(GL_FRAMEBUFFER, coverage_framebuffer);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, coverage_texture, 0);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw PlotError("the GL driver cannot render into an R8 texture");
  }
  gl.BindFramebuffer(GL_FRAMEBUFFER, draw_framebuffer());
  gl.Viewport(0, 0, width, height);
  gl.Disable(GL_SCISSOR_TEST);
  gl.Enable(GL_BLEND);
  gl.BlendEquation(GL_FUNC_ADD);
  // Colour blends "over"; destination alpha stays 1 on an opaque background.
  gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  check("frame set-up");
}

}  // namespace detail

using detail::CompositeVertex;
using detail::FillVertex;
using detail::LineVertex;
using detail::MarkerVertex;
using detail::TextVertex;

Canvas::Canvas(detail::GpuState& gpu, Font& font, int width, int height, Color background)
    : gpu_(&gpu), font_(&font), width_(width), height_(height) {
  gpu_->begin_frame(width, height);
  gpu_->gl.ClearColor(background.r, background.g, background.b, background.a);
  gpu_->gl.Clear(GL_COLOR_BUFFER_BIT);
}

Canvas::Canvas(Canvas&&) noexcept = default;
Canvas::~Canvas() = default;

void Canvas::set_clip(const Rect& clip) {
  has_clip_ = true;
  clip_ = clip;
}

void Canvas::clear_clip() { has_clip_ = false; }

Rect Canvas::active_clip() const {
  return has_clip_ ? clip_ : Rect{-1e9, -1e9, 1e9, 1e9};
}

void Canvas::fill_rect(const Rect& rect, Color color) {
  const ColoredRect one{rect, color};
  fill_rects({&one, 1});
}

void Canvas::fill_rects(std::span<const ColoredRect> rects) {
  std::vector<FillVertex> vertices;
  vertices.reserve(rects.size() * 6);
  for (const ColoredRect& cell : rects) {
    const Color c = cell.color;
    detail::push_quad(vertices, cell.rect, [&](double x, double y) {
      return FillVertex{static_cast<float>(x), static_cast<float>(y), c.r, c.g, c.b, c.a};
    });
  }
  detail::draw_triangles(gpu_->gl, gpu_->fill, gpu_->fill_stream, vertices, width_, height_, active_clip());
}

void Canvas::fill_convex_polygon(std::span<const Point> corners, Color c) {
  std::vector<FillVertex> vertices;
  const auto vertex = [&](Point p) {
    return FillVertex{static_cast<float>(p.x), static_cast<float>(p.y), c.r, c.g, c.b, c.a};
  };
  for (std::size_t i = 1; i + 1 < corners.size(); ++i)
    vertices.insert(vertices.end(), {vertex(corners[0]), vertex(corners[i]), vertex(corners[i + 1])});
  detail::draw_triangles(gpu_->gl, gpu_->fill, gpu_->fill_stream, vertices, width_, height_, active_clip());
}

void Canvas::stroke_polyline(std::span<const Point> points, const Stroke& stroke) {
  const double half_width = std::max(0.25, stroke.width / 2);
  const double reach = half_width + 1.5;  // quad margin for the anti-aliased edge
  std::vector<LineVertex> vertices;
  Rect bounds{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
              std::numeric_limits<double>::lowest(), std::numeric_limits<double>::lowest()};
  const auto finite = [](Point p) { return std::isfinite(p.x) && std::isfinite(p.y); };

  const auto add_segment = [&](Point a, Point b, double distance_at_a) {
    double dx = b.x - a.x, dy = b.y - a.y;
    const double length = std::hypot(dx, dy);
    if (length > 0) {
      dx /= length, dy /= length;
    } else {
      dx = 1, dy = 0;
    }
    const double nx = -dy, ny = dx;
    const Point corners[4] = {{a.x - dx * reach + nx * reach, a.y - dy * reach + ny * reach},
                              {b.x + dx * reach + nx * reach, b.y + dy * reach + ny * reach},
                              {b.x + dx * reach - nx * reach, b.y + dy * reach - ny * reach},
                              {a.x - dx * reach - nx * reach, a.y - dy * reach - ny * reach}};
    const auto vertex = [&](Point p) {
      bounds.x0 = std::min(bounds.x0, p.x), bounds.y0 = std::min(bounds.y0, p.y);
      bounds.x1 = std::max(bounds.x1, p.x), bounds.y1 = std::max(bounds.y1, p.y);
      return LineVertex{static_cast<float>(p.x), static_cast<float>(p.y),
                        static_cast<float>(a.x), static_cast<float>(a.y),
                        static_cast<float>(b.x), static_cast<float>(b.y),
                        static_cast<float>(half_width), static_cast<float>(distance_at_a)};
    };
    vertices.insert(vertices.end(), {vertex(corners[0]), vertex(corners[1]), vertex(corners[2]),
                                     vertex(corners[0]), vertex(corners[2]), vertex(corners[3])});
  };

  std::size_t i = 0;
  while (i < points.size()) {
    while (i < points.size() && !finite(points[i])) ++i;
    if (i >= points.size()) break;
    std::size_t end = i;
    while (end < points.size() && finite(points[end])) ++end;
    if (end - i == 1) {
      add_segment(points[i], points[i], 0);
    } else {
      double distance = 0;
      for (std::size_t k = i; k + 1 < end; ++k) {
        add_segment(points[k], points[k + 1], distance);
        distance += std::hypot(points[k + 1].x - points[k].x, points[k + 1].y - points[k].y);
      }
    }
    i = end;
  }
  if (vertices.empty()) return;

  Rect area = bounds.intersected({0, 0, static_cast<double>(width_), static_cast<double>(height_)});
  if (has_clip_) area = area.intersected(clip_);
  if (area.empty()) return;

  auto& gl = gpu_->gl;
  const int x0 = static_cast<int>(std::floor(area.x0)), x1 = static_cast<int>(std::ceil(area.x1));
  const int y0 = static_cast<int>(std::floor(area.y0)), y1 = static_cast<int>(std::ceil(area.y1));
  // Only the stroke's area of the coverage texture needs clearing; it is
  // single-sampled, where the scissor is exact.
  gl.BindFramebuffer(GL_FRAMEBUFFER, gpu_->coverage_framebuffer);
  gl.Enable(GL_SCISSOR_TEST);
  gl.Scissor(x0, height_ - y1, x1 - x0, y1 - y0);
  gl.ClearColor(0, 0, 0, 0);
  gl.Clear(GL_COLOR_BUFFER_BIT);
  gl.Disable(GL_SCISSOR_TEST);
  gl.BlendEquation(GL_MAX);
  gl.UseProgram(gpu_->line_coverage.id);
  gl.Uniform2f(gpu_->line_coverage.dash, static_cast<float>(stroke.dash_on),
               static_cast<float>(stroke.dash_off));
  detail::draw_triangles(gl, gpu_->line_coverage, gpu_->line_stream, vertices, width_, height_, active_clip());

  gl.BindFramebuffer(GL_FRAMEBUFFER, gpu_->draw_framebuffer());
  gl.BlendEquation(GL_FUNC_ADD);
  std::vector<CompositeVertex> quad;
  detail::push_quad(quad, Rect{double(x0), double(y0), double(x1), double(y1)},
                    [](double x, double y) {
                      return CompositeVertex{static_cast<float>(x), static_cast<float>(y)};
                    });
  gl.UseProgram(gpu_->coverage_composite.id);
  gl.Uniform4f(gpu_->coverage_composite.color, stroke.color.r, stroke.color.g, stroke.color.b,
               stroke.color.a);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, gpu_->coverage_texture);
  gl.Uniform1i(gpu_->coverage_composite.sampler, 0);
  detail::draw_triangles(gl, gpu_->coverage_composite, gpu_->composite_stream, quad, width_, height_, active_clip());
}

void Canvas::stroke_rect(const Rect& r, const Stroke& stroke) {
  const Point corners[] = {{r.x0, r.y0}, {r.x1, r.y0}, {r.x1, r.y1}, {r.x0, r.y1}, {r.x0, r.y0}};
  stroke_polyline(corners, stroke);
}

void Canvas::markers(std::span<const Point> centres, std::span<const Color> fills, double radius,
                     MarkerShape shape, Color edge, double edge_width) {
  if (fills.size() != centres.size() && fills.size() != 1)
    throw PlotError("markers: need one fill colour, or one per marker");
  const double reach = radius * 1.4 + edge_width + 1.5;
  std::vector<MarkerVertex> vertices;
  vertices.reserve(centres.size() * 6);
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const Point c = centres[i];
    if (!std::isfinite(c.x) || !std::isfinite(c.y)) continue;
    const Color f = fills.size() == 1 ? fills[0] : fills[i];
    detail::push_quad(vertices, Rect{c.x - reach, c.y - reach, c.x + reach, c.y + reach},
                      [&](double x, double y) {
                        return MarkerVertex{static_cast<float>(x), static_cast<float>(y),
                                            static_cast<float>(c.x), static_cast<float>(c.y),
                                            {f.r, f.g, f.b, f.a}, {edge.r, edge.g, edge.b, edge.a},
                                            static_cast<float>(radius),
                                            static_cast<float>(edge_width),
                                            static_cast<float>(static_cast<int>(shape))};
                      });
  }
  detail::draw_triangles(gpu_->gl, gpu_->marker, gpu_->marker_stream, vertices, width_, height_, active_clip());
}

namespace {

// The screen box of a text bitmap placed as asked, snapped to whole pixels
// so glyph texels land on pixels one to one.
Rect place_text_box(const TextBitmap& bitmap, const TextPlacement& place) {
  const bool vertical = place.direction == TextDirection::vertical_up;
  const double box_width = vertical ? bitmap.height : bitmap.width;
  const double box_height = vertical ? bitmap.width : bitmap.height;
  double x0 = place.anchor.x, y0 = place.anchor.y;
  switch (place.horizontal) {
    case HorizontalAlign::left: break;
    case HorizontalAlign::centre: x0 -= box_width / 2; break;
    case HorizontalAlign::right: x0 -= box_width; break;
  }
  switch (place.vertical) {
    case VerticalAlign::top: break;
    case VerticalAlign::middle: y0 -= box_height / 2; break;
    case VerticalAlign::bottom: y0 -= box_height; break;
    case VerticalAlign::baseline:
      y0 -= vertical ? box_height / 2 : bitmap.baseline;
      break;
  }
  x0 = std::round(x0);
  y0 = std::round(y0);
  return {x0, y0, x0 + box_width, y0 + box_height};
}

}  // namespace

Rect Canvas::measure_text(std::string_view markup, double pixel_size, const TextPlacement& place) {
  return place_text_box(font_->rasterize(markup, pixel_size), place);
}

Rect Canvas::text(std::string_view markup, double pixel_size, Color color,
                  const TextPlacement& place) {
  const TextBitmap& bitmap = font_->rasterize(markup, pixel_size);
  const Rect box = place_text_box(bitmap, place);
  if (markup.empty()) return box;
  auto& gl = gpu_->gl;
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, gpu_->text_texture);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R8, bitmap.width, bitmap.height, 0, GL_RED, GL_UNSIGNED_BYTE,
                bitmap.alpha.data());

  const float w = static_cast<float>(bitmap.width), h = static_cast<float>(bitmap.height);
  const float x0 = static_cast<float>(box.x0), y0 = static_cast<float>(box.y0);
  const float x1 = static_cast<float>(box.x1), y1 = static_cast<float>(box.y1);
  std::vector<TextVertex> vertices;
  if (place.direction == TextDirection::horizontal) {
    const TextVertex a{x0, y0, 0, 0}, b{x1, y0, w, 0}, c{x1, y1, w, h}, d{x0, y1, 0, h};
    vertices = {a, b, c, a, c, d};
  } else {
    // Reading upwards: bitmap columns run up the screen, rows run rightwards.
    const TextVertex a{x0, y1, 0, 0}, b{x1, y1, 0, h}, c{x1, y0, w, h}, d{x0, y0, w, 0};
    vertices = {a, b, c, a, c, d};
  }
  gl.UseProgram(gpu_->text.id);
  gl.Uniform4f(gpu_->text.color, color.r, color.g, color.b, color.a);
  gl.Uniform1i(gpu_->text.sampler, 0);
  detail::draw_triangles(gl, gpu_->text, gpu_->text_stream, vertices, width_, height_, active_clip());
  return box;
}

Image Canvas::finish() {
  auto& gl = gpu_->gl;
  gl.Disable(GL_SCISSOR_TEST);
  if (gpu_->samples > 1) {
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, gpu_->multisample_framebuffer);
    gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, gpu_->resolve_framebuffer);
    gl.BlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT,
                       GL_NEAREST);
  }
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, gpu_->resolve_framebuffer);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  std::vector<std::uint8_t> bottom_up(static_cast<std::size_t>(width_) * height_ * 4);
  gl.ReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  gpu_->check("read-back");
  // GL counts rows from the bottom, PNG from the top.
  Image image(width_, height_);
  const std::size_t row_bytes = static_cast<std::size_t>(width_) * 4;
  for (int y = 0; y < height_; ++y)
    std::copy_n(bottom_up.begin() + static_cast<std::ptrdiff_t>((height_ - 1 - y) * row_bytes),
                row_bytes, image.rgba.begin() + static_cast<std::ptrdiff_t>(y * row_bytes));
  gl.BindFramebuffer(GL_FRAMEBUFFER, gpu_->draw_framebuffer());
  return image;
}

}  // namespace imr::plots
