# Off-screen rendering of grids, curves and points to PNG.
#
# OSMesa and EGL are opened with dlopen at run time rather than linked:
# Mesa 25.1 removed OSMesa, so a binary linked against libOSMesa would not even
# start on newer systems, while a dlopen'ed one falls back to EGL and keeps
# working. pkg-config still supplies their headers and tells us at configure
# time whether they exist on the build machine.
pkg_check_modules(OSMESA IMPORTED_TARGET osmesa)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
find_package(Freetype REQUIRED)
find_package(PNG REQUIRED)

add_library(imrobust_plots STATIC
  axes.cpp
  canvas.cpp
  colormap.cpp
  colormap_tables.cpp
  contour.cpp
  figure_map.cpp
  figure_spectrum.cpp
  figure_traces.cpp
  figure_bars.cpp
  gl_context.cpp
  gl_context_egl.cpp
  gl_context_osmesa.cpp
  png_io.cpp
  renderer.cpp
  text.cpp
  ticks.cpp
)
# Users include "plots/figure.h" etc. from the project root.
target_include_directories(imrobust_plots PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_features(imrobust_plots PUBLIC cxx_std_20)
target_link_libraries(imrobust_plots
  PUBLIC PNG::PNG
  PRIVATE Freetype::Freetype ${CMAKE_DL_LIBS})
# Headers only: the libraries themselves are dlopen'ed (see above).
target_include_directories(imrobust_plots PRIVATE
  $<TARGET_PROPERTY:PkgConfig::EGL,INTERFACE_INCLUDE_DIRECTORIES>)
if(OSMESA_FOUND)
  target_include_directories(imrobust_plots PRIVATE
    $<TARGET_PROPERTY:PkgConfig::OSMESA,INTERFACE_INCLUDE_DIRECTORIES>)
  target_compile_definitions(imrobust_plots PRIVATE IMROBUST_HAVE_OSMESA_HEADERS=1)
endif()
target_compile_definitions(imrobust_plots PRIVATE
  IMROBUST_DEFAULT_FONT="/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")

add_executable(plots_example example.cpp)
target_link_libraries(plots_example PRIVATE imrobust_plots)
# Designated initializers that rely on default member initializers are the
# intended way to fill the figure structs; GCC's -Wextra warns about them anyway.
target_compile_options(plots_example PRIVATE -Wno-missing-field-initializers)
