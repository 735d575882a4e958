#pragma once
// Where GL comes from. Two backends give a GL 3.3 core context without a
// display: OSMesa (default) and EGL surfaceless. Both render with Mesa's
// llvmpipe here, so they produce the same pixels.
//
// Both libraries are dlopen'ed, not linked: Mesa 25.1 removed OSMesa, and a
// binary linked against it would fail to start where it is missing. Opened at
// run time, its absence is just a reason to fall back to EGL.

#include <memory>
#include <string>
#include <string_view>

namespace imr::plots {

enum class GlBackend {
  automatic,  // IMROBUST_GL_BACKEND if set, else OSMesa, else EGL
  osmesa,
  egl,
};

std::string_view to_string(GlBackend backend);
// Parses "osmesa", "egl", "auto"/"automatic" (case-sensitive); throws PlotError otherwise.
GlBackend parse_gl_backend(std::string_view name);

struct ContextOptions {
  GlBackend backend = GlBackend::automatic;
  // Library names for dlopen; tests point these at missing files to check errors.
  std::string osmesa_library = "libOSMesa.so.8";
  std::string egl_library = "libEGL.so.1";
};

class GlContext {
 public:
  virtual ~GlContext() = default;
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // Picks the backend as described on GlBackend, checks the environment
  // (GALLIUM_DRIVER), prepares the shader cache, and creates a current context.
  // Throws PlotError with the reason when no backend can be had.
  static std::unique_ptr<GlContext> create(const ContextOptions& options = {});

  virtual void make_current() = 0;
  virtual void* proc_address(const char* name) = 0;
  GlBackend backend() const { return backend_; }

 protected:
  explicit GlContext(GlBackend backend) : backend_(backend) {}

 private:
  GlBackend backend_;
};

// Throws PlotError when GALLIUM_DRIVER names a driver that cannot give a
// software context: Mesa crashes on such values instead of failing cleanly.
void check_gallium_driver_environment();

// Points MESA_SHADER_CACHE_DIR at a persistent directory when it is unset,
// so the second process start does not recompile every shader (~0.4 s).
void ensure_shader_cache_directory();

namespace detail {
std::unique_ptr<GlContext> create_osmesa_context(const std::string& library);
std::unique_ptr<GlContext> create_egl_context(const std::string& library);
}  // namespace detail

}  // namespace imr::plots
