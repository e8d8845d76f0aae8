# Layer 2: execution strategies over the kernels, behind one interface (backend.hpp).
#   scalar            the reference (plain loops, the oracle)
#   omp               OpenMP threads over the same per-element kernels (lanes_scalar.cpp)
#   simd, omp-simd    the kernels on xsimd batches: AVX2 and AVX-512 each in their own
#                     translation unit with their own flags, the best one picked at run time
option(JAMDEM_SIMD "Compile the AVX2 and AVX-512 lane kernels" ON)

add_library(jamdem_backends
  backend.cpp
  observables.cpp
  parallel_backend.cpp
  scalar_backend.cpp
  lanes/lanes_scalar.cpp)
target_link_libraries(jamdem_backends PUBLIC jamdem_kernels OpenMP::OpenMP_CXX)

if(JAMDEM_SIMD)
  target_sources(jamdem_backends PRIVATE lanes/lanes_avx2.cpp lanes/lanes_avx512.cpp)
  target_link_libraries(jamdem_backends PRIVATE xsimd)
  set_source_files_properties(lanes/lanes_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
  set_source_files_properties(lanes/lanes_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "-mavx512f;-mavx512dq;-mavx512bw;-mavx512vl;-mavx512cd;-Wno-maybe-uninitialized")
# (xsimd 8.1's AVX-512 gather passes an uninitialised source operand to the intrinsic)
  target_compile_definitions(jamdem_backends PRIVATE JAMDEM_HAVE_SIMD=1)
endif()
