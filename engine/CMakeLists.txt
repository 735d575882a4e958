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

# The kernel's lane types, one translation unit each (a full instantiation of
# the time loop, slow to compile, so they build in parallel). A build may
# leave some out: a study asking for one it lacks is refused (engine/lanes.h).
set(IMROBUST_ALL_LANE_TYPES f64x16 f64x8 f64x1 f32x32 f32x16 f32x1)
set(IMROBUST_LANE_TYPES ${IMROBUST_ALL_LANE_TYPES} CACHE STRING "the kernel's lane types the engine is built with")

# imrobust_engine_library(NAME LANES OBSERVERS_HEADER): the engine library
# with the kernels of LANES and, if OBSERVERS_HEADER is not empty, the
# observers it registers beside kernels/observers.h's (tests/toy_observer).
function(imrobust_engine_library name lanes observers_header)
  set(dir ${PROJECT_SOURCE_DIR}/engine)
  set(lane_tus)
  foreach(lane ${lanes})
    list(APPEND lane_tus ${dir}/run_${lane}.cpp)
  endforeach()
  add_library(${name} STATIC
    ${dir}/study.cpp ${dir}/study_schema.cpp ${dir}/samples.cpp ${dir}/run.cpp ${dir}/sequential.cpp ${dir}/refine.cpp ${dir}/tolerance.cpp ${dir}/mc_tolerance.cpp ${dir}/sensitivity.cpp ${dir}/paired.cpp ${lane_tus}
    ${dir}/progress.cpp ${dir}/map.cpp ${dir}/output.cpp ${dir}/records.cpp ${dir}/record_lines.cpp
    ${dir}/durable.cpp ${dir}/out_dir.cpp ${dir}/pipeline.cpp
    ${dir}/cmd/commands.cpp ${dir}/cmd/images.cpp ${dir}/cmd/simulate.cpp ${dir}/cmd/linearize.cpp ${dir}/cmd/compare.cpp ${dir}/tune.cpp ${dir}/cmd/tune.cpp
    ${CMAKE_BINARY_DIR}/engine/default_study.cpp)
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC imrobust_kernels TBB::tbb nlohmann_json::nlohmann_json)
  target_link_libraries(${name} PRIVATE ZLIB::ZLIB NLopt::nlopt)
  target_compile_definitions(${name} PRIVATE
    IMROBUST_VERSION="${PROJECT_VERSION}"
    IMROBUST_FLAGS_STRING="${IMROBUST_FLAGS_STRING}")
  if(NOT "${lanes}" STREQUAL "${IMROBUST_ALL_LANE_TYPES}")
    target_compile_definitions(${name} PRIVATE IMROBUST_LANES_SELECTED)
    foreach(lane ${lanes})
      string(TOUPPER ${lane} upper)
      target_compile_definitions(${name} PRIVATE IMROBUST_LANES_${upper})
    endforeach()
  endif()
  # Every translation unit of the executable sees the same list of observers.
  if(observers_header)
    target_compile_definitions(${name} PUBLIC IMROBUST_EXTRA_OBSERVERS_HEADER="${observers_header}")
  endif()
  if(TARGET imrobust_plots)
    target_sources(${name} PRIVATE ${dir}/figures/render.cpp ${dir}/figures/linearize_render.cpp)
    target_link_libraries(${name} PRIVATE imrobust_plots)
  else()
    target_sources(${name} PRIVATE ${dir}/figures/render_none.cpp ${dir}/figures/linearize_render_none.cpp)
  endif()
endfunction()

imrobust_engine_library(imrobust_engine "${IMROBUST_LANE_TYPES}" "")

# The kernel instantiations: the sanitized build below leaves them as they are.
set(IMROBUST_KERNEL_TUS
  run_f64x16.cpp run_f64x8.cpp run_f64x1.cpp run_f32x32.cpp run_f32x16.cpp run_f32x1.cpp cmd/simulate.cpp)
# A sanitized build (CI's build-asan) leaves the kernel instantiations
# uninstrumented: each takes over 20 minutes to compile with ASan + UBSan on
# two cores, and the kernels are header-only math without allocation, checked
# bit for bit by the kernel tests. Everything around them (study loading,
# records, files, the command line) is instrumented.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
  set_source_files_properties(${IMROBUST_KERNEL_TUS} cmd/linearize.cpp tune.cpp
    PROPERTIES COMPILE_OPTIONS -fno-sanitize=all)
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

if(IMROBUST_PYTHON_MODULE)
  add_subdirectory(python)
endif()
