cmake_minimum_required(VERSION 3.25)
project(imrobust VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# One -march for every translation unit: aligned simd types change ABI with it.
set(IMROBUST_MARCH "native" CACHE STRING "Value passed to -march for the whole project")
option(IMROBUST_MPI "Build the MPI scale-out (Open MPI)" OFF)
option(IMROBUST_TESTS "Build the GoogleTest suites" ON)
option(IMROBUST_BENCH "Build the Google Benchmark suites" ON)
option(IMROBUST_PLOTS "Build the off-screen renderer (OSMesa/EGL)" ON)
option(IMROBUST_PYTHON "Build the Python module where pybind11 and Python's headers are found" ON)

# Bit-identity across lane widths needs: no implicit contraction, no fast-math.
set(IMROBUST_FLAGS -march=${IMROBUST_MARCH} -ffp-contract=off -fno-fast-math)
add_compile_options(${IMROBUST_FLAGS} -Wall -Wextra)
string(TOUPPER "${CMAKE_BUILD_TYPE}" IMROBUST_BUILD_TYPE_UPPER)
string(JOIN " " IMROBUST_FLAGS_STRING ${IMROBUST_FLAGS} ${CMAKE_CXX_FLAGS_${IMROBUST_BUILD_TYPE_UPPER}})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
# imrobust tune's optimizer (engine/tune.cpp); linked by every engine library (the toy observer's too).
find_package(NLopt REQUIRED)
find_package(PkgConfig REQUIRED)
# The Python module (engine/python) for Debian's interpreter, whose numpy and
# OpenTURNS are Debian's; the engine's libraries go into it, so they are
# compiled position-independent when it is built. Not in a sanitized build:
# Python without the sanitizer's runtime cannot load it.
if(IMROBUST_PYTHON AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_Development.Module_FOUND AND pybind11_FOUND)
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
    set(IMROBUST_PYTHON_MODULE ON)
  else()
    message(STATUS "imrobust: no Python module (needs pybind11-dev and python3-dev: ./setup.sh --all)")
  endif()
endif()

include(GNUInstallDirs)
# `cmake --install build`: the imrobust executable (engine/) and the shipped
# studies with their README and reference images, in share/imrobust/studies.
install(DIRECTORY studies/ DESTINATION ${CMAKE_INSTALL_DATADIR}/imrobust/studies)

add_subdirectory(kernels)
if(IMROBUST_PLOTS)
  add_subdirectory(plots)
endif()
add_subdirectory(engine)
if(IMROBUST_BENCH)
  add_subdirectory(bench)
endif()
if(IMROBUST_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
