#include <array>
#include <string>
#include <vector>

#include "plots/dynamic_library.h"
#include "plots/error.h"
#include "plots/gl_context.h"

#ifdef IMROBUST_HAVE_OSMESA_HEADERS
#include <GL/osmesa.h>
#endif

namespace imr::plots::detail {

#ifdef IMROBUST_HAVE_OSMESA_HEADERS
namespace {

class OsmesaContext final : public GlContext {
 public:
  explicit OsmesaContext(const std::string& library_name)
      : GlContext(GlBackend::osmesa), library_(library_name, "the OSMesa GL backend") {
    create_context_ = library_.symbol<decltype(&OSMesaCreateContextAttribs)>(
        "OSMesaCreateContextAttribs");
    destroy_context_ = library_.symbol<decltype(&OSMesaDestroyContext)>("OSMesaDestroyContext");
    make_current_ = library_.symbol<decltype(&OSMesaMakeCurrent)>("OSMesaMakeCurrent");
    get_proc_address_ = library_.symbol<decltype(&OSMesaGetProcAddress)>("OSMesaGetProcAddress");

    const std::array<int, 13> attributes = {
        OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_STENCIL_BITS, 0,
        OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
        OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    context_ = create_context_(attributes.data(), nullptr);
    if (!context_)
      throw PlotError("OSMesa could not create a GL 3.3 core context "
                      "(OSMesaCreateContextAttribs returned null)");
    make_current();
  }

  ~OsmesaContext() override {
    if (context_) destroy_context_(context_);
  }

  void make_current() override {
    // Drawing goes to our own framebuffer objects; OSMesa only insists on
    // some buffer being bound, so a single pixel does.
    if (!make_current_(context_, default_buffer_.data(), GL_UNSIGNED_BYTE, 1, 1))
      throw PlotError("OSMesaMakeCurrent failed");
  }

  void* proc_address(const char* name) override {
    return reinterpret_cast<void*>(get_proc_address_(name));
  }

 private:
  DynamicLibrary library_;
  decltype(&OSMesaCreateContextAttribs) create_context_ = nullptr;
  decltype(&OSMesaDestroyContext) destroy_context_ = nullptr;
  decltype(&OSMesaMakeCurrent) make_current_ = nullptr;
  decltype(&OSMesaGetProcAddress) get_proc_address_ = nullptr;
  OSMesaContext context_ = nullptr;
  std::array<unsigned char, 4> default_buffer_{};
};

}  // namespace

std::unique_ptr<GlContext> create_osmesa_context(const std::string& library) {
  return std::make_unique<OsmesaContext>(library);
}
#else
std::unique_ptr<GlContext> create_osmesa_context(const std::string&) {
  throw PlotError("the OSMesa GL backend is unavailable: built without OSMesa headers "
                  "(pkg-config osmesa was not found at configure time)");
}
#endif

}  // namespace imr::plots::detail
