# libFuzzer targets, with ASan and UBSan: study_fuzz on the study loader and
# the --set parser, records_fuzz on the readers of the files the engine
# writes and reads back (cells.jsonl lines, the rendered CSVs, manifest.json). A project of its own because libFuzzer needs clang while the
# engine builds with GCC; .ci/run builds and runs it:
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14
#   cmake --build build-fuzz && build-fuzz/run_fuzz 90   (seconds per target)
cmake_minimum_required(VERSION 3.25)
project(imrobust_fuzz CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz target needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()

get_filename_component(IMROBUST_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(ZLIB REQUIRED)

# The built-in default study, embedded as engine/CMakeLists.txt does.
file(READ ${IMROBUST_ROOT}/studies/default.toml IMROBUST_DEFAULT_STUDY_TEXT)
configure_file(${IMROBUST_ROOT}/engine/default_study.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_study.cpp @ONLY)

# Only the loader and what it calls (the draws it validates, the memory
# estimate): the kernels' time loop is not reached from a study file.
add_executable(study_fuzz
  study_fuzz.cpp
  ${IMROBUST_ROOT}/engine/study.cpp
  ${IMROBUST_ROOT}/engine/study_schema.cpp
  ${IMROBUST_ROOT}/engine/samples.cpp
  ${IMROBUST_ROOT}/engine/map.cpp
  ${IMROBUST_ROOT}/engine/paired.cpp
  ${IMROBUST_ROOT}/engine/sequential.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_study.cpp)
target_include_directories(study_fuzz PRIVATE ${IMROBUST_ROOT})
target_link_libraries(study_fuzz PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
set(IMROBUST_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_compile_options(study_fuzz PRIVATE -g -O1 -include ${CMAKE_CURRENT_SOURCE_DIR}/toml_config.h ${IMROBUST_FUZZ_FLAGS})
target_link_options(study_fuzz PRIVATE ${IMROBUST_FUZZ_FLAGS})

# The record checks need the map's columns (map.cpp) and what it links
# (observers.csv's intervals: paired.cpp).
add_executable(records_fuzz
  records_fuzz.cpp
  ${IMROBUST_ROOT}/engine/record_lines.cpp
  ${IMROBUST_ROOT}/engine/study.cpp
  ${IMROBUST_ROOT}/engine/study_schema.cpp
  ${IMROBUST_ROOT}/engine/samples.cpp
  ${IMROBUST_ROOT}/engine/map.cpp
  ${IMROBUST_ROOT}/engine/paired.cpp
  ${IMROBUST_ROOT}/engine/sequential.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_study.cpp)
target_include_directories(records_fuzz PRIVATE ${IMROBUST_ROOT})
target_link_libraries(records_fuzz PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json ZLIB::ZLIB)
target_compile_options(records_fuzz PRIVATE -g -O1 -include ${CMAKE_CURRENT_SOURCE_DIR}/toml_config.h ${IMROBUST_FUZZ_FLAGS})
target_link_options(records_fuzz PRIVATE ${IMROBUST_FUZZ_FLAGS})

# Seeds: every shipped study, and the crafted inputs beside this file (bad
# values, --set overrides after NUL bytes). New inputs go to corpus/.
file(GLOB IMROBUST_FUZZ_SEEDS ${IMROBUST_ROOT}/studies/*.toml ${CMAKE_CURRENT_SOURCE_DIR}/seeds/*)
file(COPY ${IMROBUST_FUZZ_SEEDS} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/seeds)
# records_fuzz's: a record line of the study its shape is of (sealed, and
# unsealed for mode 1), a header, and the CSVs and manifest of that study's
# run, simulate and linearize, each behind its mode byte.
file(GLOB IMROBUST_RECORDS_SEEDS ${CMAKE_CURRENT_SOURCE_DIR}/seeds_records/*)
file(COPY ${IMROBUST_RECORDS_SEEDS} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/seeds_records)
configure_file(run_fuzz.in ${CMAKE_CURRENT_BINARY_DIR}/run_fuzz @ONLY FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
