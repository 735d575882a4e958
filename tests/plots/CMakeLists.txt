add_executable(plots_test
  backend_test.cpp
  canvas_test.cpp
  colormap_test.cpp
  contour_test.cpp
  map_test.cpp
  spectrum_test.cpp
  traces_test.cpp
  bars_test.cpp
  png_io_test.cpp
  text_test.cpp
  ticks_test.cpp
)
target_link_libraries(plots_test PRIVATE imrobust_plots GTest::gtest_main)
# Every test creates a GL context; listing them must not time out on a busy machine.
gtest_discover_tests(plots_test TEST_PREFIX "plots." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS plots)
