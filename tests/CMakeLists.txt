find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tested folder; each subfolder lists its own sources.
foreach(part kernels plots engine)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt AND (TARGET imrobust_${part} OR part STREQUAL "kernels"))
    add_subdirectory(${part})
  endif()
endforeach()
