# Benchmarks: kernel throughput, this machine's FMA peak, the scalar C++ and
# numpy peers. Run everything with bench/compare; see bench/README.md.
find_package(benchmark REQUIRED)

add_library(imrobust_bench_common STATIC counts.cpp)
target_include_directories(imrobust_bench_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(imrobust_bench_common PUBLIC imrobust_kernels)

add_executable(count_ops count_ops.cpp)
target_link_libraries(count_ops PRIVATE imrobust_bench_common)
