// The GL context backends: selection, fallback, identical output, and clear
// errors instead of crashes when the environment is wrong.

#include <gtest/gtest.h>

#include "plots/error.h"
#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

using testing::ScopedEnvironment;

std::string error_of(const std::function<void()>& action) {
  try {
    action();
  } catch (const PlotError& error) {
    return error.what();
  }
  return "";
}

MapFigure small_map() {
  MapFigure figure;
  figure.title = "\\hat{\\omega}_r vs T_L";
  figure.x_axis.label = "\\omega_s (p.u.)";
  figure.y_axis.label = "T_L (p.u.)";
  figure.color_scale.label = "p";
  MapPanel panel;
  for (int i = 0; i < 9; ++i) panel.field.x.push_back(-1 + 0.25 * i);
  for (int j = 0; j < 7; ++j) panel.field.y.push_back(-1 + j / 3.0);
  for (double y : panel.field.y)
    for (double x : panel.field.x) panel.field.values.push_back(x * x + y * y);
  panel.contours.push_back({0.5, {}, "r^2 = 0.5"});
  panel.lines.push_back({{-1, 1}, {1, -1}, "diagonal", {Color(0.8f, 0.2f, 0.1f), 2, Dash::dashed, std::nullopt}});
  figure.panels.push_back(panel);
  return figure;
}

RendererOptions with_backend(GlBackend backend) {
  RendererOptions options;
  options.context.backend = backend;
  return options;
}

TEST(Backend, OsmesaGivesACoreContext) {
  Renderer renderer(with_backend(GlBackend::osmesa));
  EXPECT_EQ(renderer.backend(), GlBackend::osmesa);
  EXPECT_FALSE(renderer.gl_renderer().empty());
}

TEST(Backend, EglSurfacelessGivesACoreContext) {
  Renderer renderer(with_backend(GlBackend::egl));
  EXPECT_EQ(renderer.backend(), GlBackend::egl);
}

TEST(Backend, OsmesaAndEglDrawIdenticalImages) {
  const MapFigure figure = small_map();
  Image from_osmesa, from_egl;
  {
    Renderer renderer(with_backend(GlBackend::osmesa));
    from_osmesa = renderer.render(figure, {500, 360, 1}).image;
  }
  {
    Renderer renderer(with_backend(GlBackend::egl));
    from_egl = renderer.render(figure, {500, 360, 1}).image;
  }
  ASSERT_EQ(from_osmesa.width, from_egl.width);
  ASSERT_EQ(from_osmesa.height, from_egl.height);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < from_osmesa.rgba.size(); ++i) differing += from_osmesa.rgba[i] != from_egl.rgba[i];
  EXPECT_EQ(differing, 0u);
}

TEST(Backend, EnvironmentVariableSelectsEgl) {
  ScopedEnvironment backend("IMROBUST_GL_BACKEND", "egl");
  Renderer renderer;
  EXPECT_EQ(renderer.backend(), GlBackend::egl);
}

TEST(Backend, UnknownBackendNameIsAClearError) {
  ScopedEnvironment backend("IMROBUST_GL_BACKEND", "vulkan");
  EXPECT_NE(error_of([] { Renderer renderer; }).find("IMROBUST_GL_BACKEND"), std::string::npos);
}

TEST(Backend, MissingOsmesaFallsBackToEgl) {
  ScopedEnvironment backend("IMROBUST_GL_BACKEND", nullptr);
  RendererOptions options;
  options.context.osmesa_library = "libOSMesa-not-installed.so.8";
  Renderer renderer(options);
  EXPECT_EQ(renderer.backend(), GlBackend::egl);
}

TEST(Backend, ExplicitlyRequestedMissingBackendIsAClearError) {
  RendererOptions options = with_backend(GlBackend::osmesa);
  options.context.osmesa_library = "libOSMesa-not-installed.so.8";
  const std::string message = error_of([&] { Renderer renderer(options); });
  EXPECT_NE(message.find("OSMesa"), std::string::npos) << message;
  EXPECT_NE(message.find("unavailable"), std::string::npos) << message;
}

TEST(Backend, NoBackendAtAllIsAClearError) {
  ScopedEnvironment backend("IMROBUST_GL_BACKEND", nullptr);
  RendererOptions options;
  options.context.osmesa_library = "libOSMesa-not-installed.so.8";
  options.context.egl_library = "libEGL-not-installed.so.1";
  const std::string message = error_of([&] { Renderer renderer(options); });
  EXPECT_NE(message.find("no GL backend"), std::string::npos) << message;
}

TEST(Backend, BadGalliumDriverIsAnErrorNotACrash) {
  ScopedEnvironment driver("GALLIUM_DRIVER", "no_such_driver");
  for (GlBackend backend : {GlBackend::osmesa, GlBackend::egl, GlBackend::automatic}) {
    const std::string message = error_of([&] { Renderer renderer(with_backend(backend)); });
    EXPECT_NE(message.find("GALLIUM_DRIVER"), std::string::npos) << message;
  }
}

TEST(Backend, SoftpipeIsAcceptedAsGalliumDriver) {
  ScopedEnvironment driver("GALLIUM_DRIVER", "softpipe");
  Renderer renderer(with_backend(GlBackend::osmesa));
  EXPECT_NE(renderer.gl_renderer().find("softpipe"), std::string::npos) << renderer.gl_renderer();
}

TEST(Backend, ShaderCacheDirectoryIsSetWhenUnset) {
  ScopedEnvironment cache("MESA_SHADER_CACHE_DIR", nullptr);
  ScopedEnvironment xdg("XDG_CACHE_HOME", testing::temp_path("cache").c_str());
  ensure_shader_cache_directory();
  const char* value = std::getenv("MESA_SHADER_CACHE_DIR");
  ASSERT_NE(value, nullptr);
  EXPECT_TRUE(std::filesystem::is_directory(value));
  std::filesystem::remove_all(testing::temp_path("cache"));
}

TEST(Backend, RepeatedRendersAreIdentical) {
  Renderer renderer;
  const MapFigure figure = small_map();
  const Image first = renderer.render(figure, {400, 300, 1}).image;
  const Image second = renderer.render(figure, {400, 300, 1}).image;
  EXPECT_EQ(first, second);
}

}  // namespace
}  // namespace imr::plots
