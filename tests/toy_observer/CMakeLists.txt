# A toy observer registered from the test tree: the engine, its executable
# and the kernel benchmark built again with tests/toy_observer/toy_observer.h
# added to kernels/observers.h's list (IMROBUST_EXTRA_OBSERVERS_HEADER), then
# run, linearize and bench on it (toy_check.py). Two lane types keep the
# extra build short. Not in a sanitized build: its kernel instantiations
# would be instrumented (engine/CMakeLists.txt leaves only its own out).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
set(toy_header ${CMAKE_CURRENT_SOURCE_DIR}/toy_observer.h)
imrobust_engine_library(imrobust_engine_toy "f64x8;f64x1" ${toy_header})
add_executable(imrobust_toy ${PROJECT_SOURCE_DIR}/engine/cmd/main.cpp)
target_link_libraries(imrobust_toy PRIVATE imrobust_engine_toy CLI11::CLI11)

set(toy_bench)
if(TARGET kernel_bench)
  find_package(benchmark REQUIRED)
  set(bench ${PROJECT_SOURCE_DIR}/bench)
  add_executable(kernel_bench_toy ${bench}/kernel_bench.cpp ${bench}/peak.cpp ${bench}/counts.cpp ${bench}/hot_loops.cpp)
  target_include_directories(kernel_bench_toy PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(kernel_bench_toy PRIVATE imrobust_kernels benchmark::benchmark TBB::tbb)
  target_compile_definitions(kernel_bench_toy PRIVATE IMROBUST_EXTRA_OBSERVERS_HEADER="${toy_header}")
  target_compile_options(kernel_bench_toy PRIVATE -Wno-uninitialized)
  set(toy_bench --bench $<TARGET_FILE:kernel_bench_toy>)
endif()

add_test(NAME toy.ObserverRunsLinearizesAndBenchesWithoutEngineChanges
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/toy_check.py
          --toy $<TARGET_FILE:imrobust_toy> --imrobust $<TARGET_FILE:imrobust> ${toy_bench}
          --study ${CMAKE_CURRENT_SOURCE_DIR}/toy.toml)
set_tests_properties(toy.ObserverRunsLinearizesAndBenchesWithoutEngineChanges PROPERTIES TIMEOUT 600 LABELS cli)
