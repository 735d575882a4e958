# The engine: studies -> samples -> blocks -> maps -> files, and the imrobust CLI.
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)

# studies/default.toml is the built-in study: embedded at configure time so
# `imrobust run` without a file runs exactly that file.
set(IMROBUST_DEFAULT_STUDY ${PROJECT_SOURCE_DIR}/studies/default.toml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${IMROBUST_DEFAULT_STUDY})
file(READ ${IMROBUST_DEFAULT_STUDY} IMROBUST_DEFAULT_STUDY_TEXT)
configure_file(default_study.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_study.cpp @ONLY)

add_library(imrobust_engine STATIC
  study.cpp
  study_schema.cpp
  samples.cpp
  run.cpp
  run_f64x16.cpp
  run_f64x8.cpp
  run_f64x1.cpp
  run_f32x32.cpp
  run_f32x16.cpp
  run_f32x1.cpp
  progress.cpp
  map.cpp
  output.cpp
  records.cpp
  record_lines.cpp
  durable.cpp
  out_dir.cpp
  pipeline.cpp
  cmd/commands.cpp
  cmd/images.cpp
  cmd/simulate.cpp
  cmd/linearize.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_study.cpp
)
target_include_directories(imrobust_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(imrobust_engine PUBLIC imrobust_kernels TBB::tbb nlohmann_json::nlohmann_json)
target_link_libraries(imrobust_engine PRIVATE ZLIB::ZLIB)
target_compile_definitions(imrobust_engine PRIVATE
  IMROBUST_VERSION="${PROJECT_VERSION}"
  IMROBUST_FLAGS_STRING="${IMROBUST_FLAGS_STRING}")

# The kernel instantiations: the sanitized build below leaves them as they are.
set(IMROBUST_KERNEL_TUS
  run_f64x16.cpp run_f64x8.cpp run_f64x1.cpp run_f32x32.cpp run_f32x16.cpp run_f32x1.cpp cmd/simulate.cpp)
# A sanitized build (CI's build-asan) leaves the kernel instantiations
# uninstrumented: each takes over 20 minutes to compile with ASan + UBSan on
# two cores, and the kernels are header-only math without allocation, checked
# bit for bit by the kernel tests. Everything around them (study loading,
# records, files, the command line) is instrumented.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
  set_source_files_properties(${IMROBUST_KERNEL_TUS} cmd/linearize.cpp
    PROPERTIES COMPILE_OPTIONS -fno-sanitize=all)
endif()

if(TARGET imrobust_plots)
  target_sources(imrobust_engine PRIVATE figures/render.cpp figures/linearize_render.cpp)
  target_link_libraries(imrobust_engine PRIVATE imrobust_plots)
else()
  target_sources(imrobust_engine PRIVATE figures/render_none.cpp figures/linearize_render_none.cpp)
endif()

add_executable(imrobust cmd/main.cpp)
target_link_libraries(imrobust PRIVATE imrobust_engine CLI11::CLI11)
# The default study is compiled in and the font is the system's
# (fonts-dejavu-core), so the installed executable needs no source tree.
install(TARGETS imrobust RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# -DIMROBUST_MPI=ON: `mpirun -np N imrobust run` shares the cells among
# ranks (engine/cmd/mpi_run.cpp). Only the executable knows MPI; the engine
# library, and so the kernels' translation units, are the same as without.
if(IMROBUST_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_sources(imrobust PRIVATE cmd/mpi_run.cpp)
  target_link_libraries(imrobust PRIVATE MPI::MPI_CXX)
  target_compile_definitions(imrobust PRIVATE IMROBUST_MPI=1)
endif()
