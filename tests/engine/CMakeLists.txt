add_executable(engine_test
  cli_support.cpp
  bad_study_test.cpp
  determinism_test.cpp
  sampling_test.cpp
  end_to_end_test.cpp
  study_test.cpp
  linearize_test.cpp
  reliability_test.cpp
  records_test.cpp
  paper_test.cpp
)
target_link_libraries(engine_test PRIVATE imrobust_engine GTest::gtest_main)
# The tests run the real command line, as a user would.
target_compile_definitions(engine_test PRIVATE
  IMROBUST_EXE="$<TARGET_FILE:imrobust>"
  IMROBUST_STUDIES="${PROJECT_SOURCE_DIR}/studies")
add_dependencies(engine_test imrobust)
if(TARGET imrobust_plots)
  target_sources(engine_test PRIVATE titles_test.cpp linear_figures_test.cpp image_write_test.cpp)
  target_link_libraries(engine_test PRIVATE imrobust_plots)
endif()
gtest_discover_tests(engine_test TEST_PREFIX "engine." DISCOVERY_TIMEOUT 60)

# The key reference of studies/README.md against the loader's defaults.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME engine.KeyReference.MatchesTheLoadersDefaults
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/key_reference.py $<TARGET_FILE:imrobust>
          ${PROJECT_SOURCE_DIR}/studies/README.md)

# Every shipped study at a reduced size, run twice by the same imrobust and
# compared file by file (tests/engine/same_outputs.py: the check a refactor
# of the engine must pass against the executable before it); and the
# checker's own test: an imrobust that changes one number must be caught.
add_test(NAME engine.SameOutputs.EveryShippedStudyAgainstItself
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/same_outputs.py $<TARGET_FILE:imrobust>
          $<TARGET_FILE:imrobust> --studies ${PROJECT_SOURCE_DIR}/studies -j 2)
add_test(NAME engine.SameOutputs.DetectsAChangedNumber
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/same_outputs.py --self-test $<TARGET_FILE:imrobust>
          --studies ${PROJECT_SOURCE_DIR}/studies)
set_tests_properties(engine.SameOutputs.EveryShippedStudyAgainstItself PROPERTIES PROCESSORS 2 TIMEOUT 300)
set_tests_properties(engine.SameOutputs.DetectsAChangedNumber PROPERTIES TIMEOUT 120)
