// No X11: this backend never touches a display server.
#define EGL_NO_X11 1
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <array>
#include <cstdlib>
#include <string>

#include "plots/dynamic_library.h"
#include "plots/error.h"
#include "plots/gl_context.h"

namespace imr::plots::detail {
namespace {

std::string egl_error_name(EGLint code) {
  switch (code) {
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    default: return "EGL error " + std::to_string(code);
  }
}

class EglContext final : public GlContext {
 public:
  explicit EglContext(const std::string& library_name)
      : GlContext(GlBackend::egl), library_(library_name, "the EGL GL backend") {
    get_proc_address_ = library_.symbol<PFNEGLGETPROCADDRESSPROC>("eglGetProcAddress");
    get_error_ = library_.symbol<PFNEGLGETERRORPROC>("eglGetError");
    auto initialize = library_.symbol<PFNEGLINITIALIZEPROC>("eglInitialize");
    auto bind_api = library_.symbol<PFNEGLBINDAPIPROC>("eglBindAPI");
    auto choose_config = library_.symbol<PFNEGLCHOOSECONFIGPROC>("eglChooseConfig");
    auto create_context = library_.symbol<PFNEGLCREATECONTEXTPROC>("eglCreateContext");
    make_current_ = library_.symbol<PFNEGLMAKECURRENTPROC>("eglMakeCurrent");
    destroy_context_ = library_.symbol<PFNEGLDESTROYCONTEXTPROC>("eglDestroyContext");
    auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        get_proc_address_("eglGetPlatformDisplayEXT"));
    if (!get_platform_display)
      throw PlotError("the EGL GL backend is unavailable: no eglGetPlatformDisplayEXT");

    // Software rendering keeps the EGL image identical to OSMesa's (and to
    // every other machine's); a user who wants a GPU can set the variable.
    ::setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);

    display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display_ == EGL_NO_DISPLAY) fail("no surfaceless Mesa display");
    EGLint major = 0, minor = 0;
    if (!initialize(display_, &major, &minor)) fail("eglInitialize failed");
    if (!bind_api(EGL_OPENGL_API)) fail("eglBindAPI(EGL_OPENGL_API) failed");

    const std::array<EGLint, 5> config_attributes = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                                     EGL_SURFACE_TYPE, 0, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint config_count = 0;
    if (!choose_config(display_, config_attributes.data(), &config, 1, &config_count) ||
        config_count < 1)
      fail("no EGL config for desktop OpenGL");

    const std::array<EGLint, 7> context_attributes = {
        EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
        EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ = create_context(display_, config, EGL_NO_CONTEXT, context_attributes.data());
    if (context_ == EGL_NO_CONTEXT) fail("could not create a GL 3.3 core context");
    make_current();
  }

  ~EglContext() override {
    if (context_ != EGL_NO_CONTEXT) destroy_context_(display_, context_);
    // The display stays initialised: terminating it would pull contexts from
    // under any other EglContext in this process (displays are shared).
  }

  void make_current() override {
    if (!make_current_(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      fail("eglMakeCurrent (surfaceless) failed");
  }

  void* proc_address(const char* name) override {
    return reinterpret_cast<void*>(get_proc_address_(name));
  }

 private:
  [[noreturn]] void fail(const std::string& what) {
    throw PlotError("the EGL GL backend is unavailable: " + what + " (" +
                    egl_error_name(get_error_()) + ")");
  }

  DynamicLibrary library_;
  PFNEGLGETPROCADDRESSPROC get_proc_address_ = nullptr;
  PFNEGLGETERRORPROC get_error_ = nullptr;
  PFNEGLMAKECURRENTPROC make_current_ = nullptr;
  PFNEGLDESTROYCONTEXTPROC destroy_context_ = nullptr;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

}  // namespace

std::unique_ptr<GlContext> create_egl_context(const std::string& library) {
  return std::make_unique<EglContext>(library);
}

}  // namespace imr::plots::detail
