add_executable(kernels_test
  lane_test.cpp
  members_test.cpp
  machine_test.cpp
  drive_test.cpp
  observer_test.cpp
  identity_test.cpp
  linear_test.cpp
  gain_design_test.cpp
  control_design_test.cpp
  reduced_order_test.cpp
  mras_test.cpp
  generic_observer_test.cpp
  observer_step_test.cpp
  plant_step_test.cpp
  folded_test.cpp
  lane_transfer_test.cpp
  nafo_test.cpp
  outcome_test.cpp
)
target_link_libraries(kernels_test PRIVATE imrobust_kernels GTest::gtest_main)
gtest_discover_tests(kernels_test TEST_PREFIX "kernels." DISCOVERY_TIMEOUT 60)

# A sanitized build (CI's build-asan) compiles the kernel tests without the
# kernels' forced inlining: under ASan + UBSan, [[gnu::flatten]] and
# [[gnu::always_inline]] make each time loop one enormous function, and a
# test translation unit took over 20 minutes to compile; with plain inlining
# it compiles about as fast as the unsanitized build, and every kernel
# function is instrumented. The attribute names are redefined to
# [[gnu::unused]] (no effect), which also covers the kernels' own spelling
# of them; the bit-identity tests stay (SIMD = scalar does not depend on
# inlining: no contraction, no fast-math), the no-calls check does not (it is
# a property of the optimized build).
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
  target_compile_definitions(kernels_test PRIVATE always_inline=unused flatten=unused)
  return()
endif()

# The hot loop must contain no calls: disassemble an instantiation of the
# W=16 time loop and fail on any call instruction inside it.
add_library(hot_loop_probe OBJECT hot_loop_probe.cpp)
target_link_libraries(hot_loop_probe PRIVATE imrobust_kernels)
add_test(NAME kernels.hot_loop_has_no_calls
  COMMAND ${CMAKE_COMMAND} -DOBJ=$<TARGET_OBJECTS:hot_loop_probe> -DSYMBOLS=imr_probe_d16_afo,imr_probe_d16_nafo,imr_probe_f32_afo,imr_probe_d16_reduced_order_rs,imr_probe_d16_mras,imr_probe_f32_reduced_order_rs
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_calls.cmake)
