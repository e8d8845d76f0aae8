# Google Benchmark timings of the step, its phases and the kernels (docs/performance.md).
add_executable(jamdem_bench bench_kernels.cpp bench_machine.cpp machine_avx512.cpp)
target_link_libraries(jamdem_bench PRIVATE jamdem_driver benchmark::benchmark)
# The machine peaks (bench_machine.cpp) run on 512-bit vectors: only their loops' file gets
# the AVX-512 flags (as backends/lanes/lanes_avx512.cpp); bench_machine.cpp checks the CPU.
# (GCC 12's _mm512_sqrt_pd passes _mm512_undefined_pd () as a source, which it then warns of)
set_source_files_properties(machine_avx512.cpp PROPERTIES COMPILE_OPTIONS
  "-mavx512f;-mavx512dq;-Wno-maybe-uninitialized")

# Smoke test: every N = 1000 benchmark once, briefly (the trailing / keeps N:10000 out).
# Google Benchmark 1.7: --benchmark_min_time is a plain number of seconds.
add_test(NAME bench_smoke
  COMMAND jamdem_bench --benchmark_filter=/N:1000/ --benchmark_min_time=0.01)
set_tests_properties(bench_smoke PROPERTIES TIMEOUT 120 LABELS bench)

# First divergence between two backends or thread counts (driver/studies/divergence.hpp,
# docs/ARCHITECTURE.md "Finding the first divergence"): build/bin/jamdem_divergence.
add_executable(jamdem_divergence divergence_main.cpp)
target_link_libraries(jamdem_divergence PRIVATE jamdem_driver CLI11::CLI11)

# Every bench script at a tiny size (bench/smoke.sh): a script no test runs breaks unseen.
foreach(case determinism benchmarks lammps packing projection roofline)
  add_test(NAME bench_script_${case}
    COMMAND ${CMAKE_SOURCE_DIR}/bench/smoke.sh ${case} ${CMAKE_CURRENT_BINARY_DIR}/smoke_${case})
  set_tests_properties(bench_script_${case} PROPERTIES TIMEOUT 300 LABELS bench
    ENVIRONMENT "JAMDEM=$<TARGET_FILE:jamdem>;JAMDEM_BENCH=$<TARGET_FILE:jamdem_bench>")
endforeach()
set_tests_properties(bench_script_roofline PROPERTIES SKIP_RETURN_CODE 77)  # a CPU without AVX-512
