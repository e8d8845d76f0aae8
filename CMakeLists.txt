cmake_minimum_required(VERSION 3.25)
project(jamdem VERSION 0.1.0 LANGUAGES C CXX)  # C: FindHDF5 probes with a C compiler

# Release is the default: physics runs are long and Debug is 20x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Determinism rule (docs/ARCHITECTURE.md): no contraction to FMA, no fast-math, on every
# target. -O3 alone never reassociates floating-point sums, so it is safe.
add_compile_options(-ffp-contract=off -fno-fast-math -Wall -Wextra)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(xtl REQUIRED)
find_package(xsimd REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(toml11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

enable_testing()

add_subdirectory(kernels)
add_subdirectory(backends)
add_subdirectory(driver)
add_subdirectory(tests)
add_subdirectory(bench)
