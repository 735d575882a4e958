#include "plots/gl_context.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "plots/error.h"

namespace imr::plots {

std::string_view to_string(GlBackend backend) {
  switch (backend) {
    case GlBackend::automatic: return "automatic";
    case GlBackend::osmesa: return "osmesa";
    case GlBackend::egl: return "egl";
  }
  return "unknown";
}

GlBackend parse_gl_backend(std::string_view name) {
  if (name == "osmesa") return GlBackend::osmesa;
  if (name == "egl") return GlBackend::egl;
  if (name == "auto" || name == "automatic" || name.empty()) return GlBackend::automatic;
  throw PlotError("IMROBUST_GL_BACKEND='" + std::string(name) +
                  "' is not a GL backend; use osmesa, egl or auto");
}

void check_gallium_driver_environment() {
  const char* value = std::getenv("GALLIUM_DRIVER");
  if (!value || !*value) return;
  const std::string driver = value;
  // Only the software rasterizers can serve a context with no GPU and no display.
  if (driver == "llvmpipe" || driver == "softpipe") return;
  throw PlotError("GALLIUM_DRIVER='" + driver +
                  "' cannot be used for off-screen rendering (Mesa would crash on it); "
                  "unset it or set GALLIUM_DRIVER=llvmpipe (or softpipe)");
}

void ensure_shader_cache_directory() {
  if (std::getenv("MESA_SHADER_CACHE_DIR")) return;
  std::filesystem::path base;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
    base = xdg;
  else if (const char* home = std::getenv("HOME"); home && *home)
    base = std::filesystem::path(home) / ".cache";
  else
    base = std::filesystem::temp_directory_path() / ("imrobust-" + std::to_string(::getuid()));
  const std::filesystem::path directory = base / "imrobust" / "mesa_shader_cache";
  std::error_code error;
  std::filesystem::create_directories(directory, error);
  // An unwritable cache only costs start-up time, so it is not an error.
  if (!error) ::setenv("MESA_SHADER_CACHE_DIR", directory.c_str(), 0);
}

std::unique_ptr<GlContext> GlContext::create(const ContextOptions& options) {
  check_gallium_driver_environment();
  ensure_shader_cache_directory();

  GlBackend wanted = options.backend;
  if (wanted == GlBackend::automatic) {
    if (const char* env = std::getenv("IMROBUST_GL_BACKEND")) wanted = parse_gl_backend(env);
  }
  switch (wanted) {
    case GlBackend::osmesa: return detail::create_osmesa_context(options.osmesa_library);
    case GlBackend::egl: return detail::create_egl_context(options.egl_library);
    case GlBackend::automatic: break;
  }
  try {
    return detail::create_osmesa_context(options.osmesa_library);
  } catch (const PlotError& osmesa_error) {
    try {
      return detail::create_egl_context(options.egl_library);
    } catch (const PlotError& egl_error) {
      throw PlotError(std::string("no GL backend available.\n  OSMesa: ") + osmesa_error.what() +
                      "\n  EGL: " + egl_error.what());
    }
  }
}

}  // namespace imr::plots
