# Benchmarks: kernel throughput, this machine's FMA peak, the scalar C++ and
# numpy peers. Run everything with bench/compare; see bench/README.md.
find_package(benchmark REQUIRED)

add_library(imrobust_bench_common STATIC counts.cpp)
target_include_directories(imrobust_bench_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(imrobust_bench_common PUBLIC imrobust_kernels)

add_executable(count_ops count_ops.cpp)
target_link_libraries(count_ops PRIVATE imrobust_bench_common)

add_executable(peer_check peer_check.cpp)
target_link_libraries(peer_check PRIVATE imrobust_bench_common)

# The timed loops live in their own object so their symbols are exactly the
# code that ran (bench/compare disassembles them from kernel_bench).
add_library(imrobust_bench_loops OBJECT hot_loops.cpp)
target_link_libraries(imrobust_bench_loops PUBLIC imrobust_bench_common)
add_executable(kernel_bench kernel_bench.cpp peak.cpp $<TARGET_OBJECTS:imrobust_bench_loops>)
target_link_libraries(kernel_bench PRIVATE imrobust_bench_common benchmark::benchmark TBB::tbb)
target_compile_options(kernel_bench PRIVATE -Wno-uninitialized)

# Dynamic instruction counts by single-stepping the same loop object.
add_executable(itrace itrace.cpp $<TARGET_OBJECTS:imrobust_bench_loops>)
target_link_libraries(itrace PRIVATE imrobust_bench_common)
