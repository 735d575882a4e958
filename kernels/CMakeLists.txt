# Header-only: the math of the drive. Depends on Eigen only.
add_library(imrobust_kernels INTERFACE)
target_include_directories(imrobust_kernels INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(imrobust_kernels INTERFACE Eigen3::Eigen)
# GCC 12 clones stdx::simd's masked-assign helpers by IPA constant
# propagation / SRA before [[gnu::flatten]] can inline them, leaving calls in
# the hot loop; without these two passes the time loop is call-free. Copies of
# the per-block state structs (1-2 KB at 16 lanes) would otherwise become
# memcpy calls: -minline-all-stringops expands them in place.
#
# GCC 12's SLP vectorizer turns a scalar complex product (cmul in vec2.h)
# into vfmaddsub, a fused multiply-add, even under -ffp-contract=off: the
# scalar reference then differs from the SIMD lanes in the last bit. The
# kernels' SIMD code is explicit (stdx::simd) and does not need SLP.
target_compile_options(imrobust_kernels INTERFACE -fno-ipa-cp -fno-ipa-sra -minline-all-stringops
                       -fno-tree-slp-vectorize)
#
# GCC 12 reports its own AVX-512 intrinsics (avx512fintrin.h, reached
# through stdx::simd and Eigen) as reading an uninitialised value: the
# intrinsics pass `_mm512_undefined_*()` as the merge source of an unmasked
# operation, which GCC 12 takes for a real use once inlined (GCC bug 105593,
# fixed in GCC 13). Thousands of these in every SIMD translation unit hid
# real warnings; on GCC 12 the two uninitialised-value warnings are off
# where the kernels are included (clang, tests/fuzz, still gives them).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(imrobust_kernels INTERFACE -Wno-maybe-uninitialized -Wno-uninitialized)
endif()
