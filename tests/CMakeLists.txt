find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tested folder; each subfolder lists its own sources.
foreach(part kernels plots engine)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt AND (TARGET imrobust_${part} OR part STREQUAL "kernels"))
    add_subdirectory(${part})
  endif()
endforeach()

# A toy observer from the test tree through run, linearize and bench
# (tests/toy_observer); not in a sanitized build.
if(TARGET imrobust AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
  add_subdirectory(toy_observer)
endif()

# The benchmarks' scalar C++ and numpy peers against the kernel (bench/README.md).
if(TARGET peer_check)
  add_test(NAME bench.peers_match_kernel
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bench/peers_match_kernel.sh $<TARGET_FILE:peer_check>
            ${PROJECT_SOURCE_DIR}/bench/numpy_peer.py)
endif()

# The estimator analysis of every gain design against a continuous-time
# numpy linearization written from the designs' formulas (and its
# convergence as Ts is halved).
if(TARGET imrobust)
  add_test(NAME peers.estimator_matches_numpy
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/kernels/estimator_peer.py $<TARGET_FILE:imrobust>)
  set_tests_properties(peers.estimator_matches_numpy PROPERTIES LABELS cli)
endif()
