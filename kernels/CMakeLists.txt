# Header-only: the math of the drive. Depends on Eigen only.
add_library(imrobust_kernels INTERFACE)
target_include_directories(imrobust_kernels INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(imrobust_kernels INTERFACE Eigen3::Eigen)
