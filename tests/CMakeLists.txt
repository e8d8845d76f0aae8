# Unit and physics tests (GoogleTest through ctest). Every tests/test_*.cpp goes into one
# executable; tests/long/*.cpp (slow physics validations) into a second one labelled
# "long", which the README's test command leaves out (ctest -LE long).
file(GLOB JAMDEM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(jamdem_tests ${JAMDEM_TEST_SOURCES})
target_link_libraries(jamdem_tests PRIVATE jamdem_driver GTest::gtest_main Threads::Threads)
target_compile_definitions(jamdem_tests PRIVATE
  JAMDEM_BIN="$<TARGET_FILE:jamdem>"
  JAMDEM_DIVERGENCE_BIN="$<TARGET_FILE:jamdem_divergence>"
  JAMDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(jamdem_tests jamdem jamdem_divergence)
include(GoogleTest)
# ctest -j2 runs two tests at once on two cores: with OpenMP's default busy-waiting, a
# threaded test whose partner thread is descheduled waits a time slice at every barrier.
# Passive waiting keeps the threaded tests fast on a shared machine. (The tests make their
# threaded backends split even small ranges themselves: test::threaded_paths().)
gtest_discover_tests(jamdem_tests DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

file(GLOB JAMDEM_LONG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/long/*.cpp)
if(JAMDEM_LONG_TEST_SOURCES)
  add_executable(jamdem_long_tests ${JAMDEM_LONG_TEST_SOURCES})
  target_link_libraries(jamdem_long_tests PRIVATE jamdem_driver GTest::gtest_main Threads::Threads)
  target_compile_definitions(jamdem_long_tests PRIVATE
    JAMDEM_BIN="$<TARGET_FILE:jamdem>" JAMDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(jamdem_long_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS long TIMEOUT 3600 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
endif()

# Adams predicts the next step inside the corrector (kernels/system.hpp, IntegratorState::
# pred); a writer of the state between steps must drop that prediction. These protocol,
# checkpoint, sweep and study tests run with every taken-over prediction compared bit for
# bit with the predictor pass (JAMDEM_VERIFY_PREDICTION): a writer that forgets to drop it
# fails here with "stale Adams prediction".
add_test(NAME PredictionCheckedInProtocols COMMAND jamdem_tests
         "--gtest_filter=Protocol.*:Protocols.*:CliProtocol.*:Interrupt.*:Checkpoint*:SweepCheckpoint.*:SweepRun.*:Extreme.*:Check.*:Accuracy*:Divergence.*")
set_tests_properties(PredictionCheckedInProtocols PROPERTIES TIMEOUT 900
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;JAMDEM_VERIFY_PREDICTION=1")

# Kill-and-resume trials (docs/checkpoint.md): SIGKILL at random moments, resume, compare
# the final state_hash with the uninterrupted run's. A few in the default suite, 20 in
# the long set.
add_test(NAME kill_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh
         --bin $<TARGET_FILE:jamdem> --trials 3 --seed 11 --every-steps 500)
add_test(NAME kill_resume_long COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh
         --bin $<TARGET_FILE:jamdem> --trials 20 --seed 7)
add_test(NAME interrupt_resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh
         --bin $<TARGET_FILE:jamdem> --trials 3 --seed 5 --every-steps 500 --signal INT)
set_tests_properties(kill_resume interrupt_resume PROPERTIES TIMEOUT 300 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
set_tests_properties(kill_resume_long PROPERTIES LABELS long TIMEOUT 1800 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# The driver's folders include only downward, in the order of driver/README.md.
add_test(NAME DriverLayers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/driver_layers.py ${PROJECT_SOURCE_DIR})

# What a protocol run's HDF5 file keeps (docs/hdf5.md): attributes on every dataset, every
# measured packing, the kept path of the time series, a restart from a stored packing.
foreach(case every_dataset_is_described every_measured_packing_is_stored final_keeps_only_the_final_packing
             time_series_follows_the_kept_path restart_from_a_stored_packing stored_packing_opens_as_a_dump)
  add_test(NAME Packings.${case} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_packings.py
           $<TARGET_FILE:jamdem> ${case})
endforeach()

# ParaView itself (pvbatch, Debian's paraview) opens a run's trajectory through its XDMF
# sidecar and finds the file's particles and contacts at the last time step
# (docs/trajectories.md); skipped without pvbatch.
add_test(NAME Viewer.ParaViewOpensTheTrajectory COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/paraview_open.py
         $<TARGET_FILE:jamdem>)
set_tests_properties(Viewer.ParaViewOpensTheTrajectory PROPERTIES LABELS viewer SKIP_RETURN_CODE 77 TIMEOUT 600
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# MDAnalysis (Debian's python3-mdanalysis) reads a run's LAMMPS dump to the run's final state
# (the reader analysis scripts use beside OVITO, which Debian does not package); skipped without it.
add_test(NAME Viewer.MDAnalysisReadsTheDump COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mdanalysis_open.py
         $<TARGET_FILE:jamdem>)
set_tests_properties(Viewer.MDAnalysisReadsTheDump PROPERTIES LABELS viewer SKIP_RETURN_CODE 77 TIMEOUT 600
                     ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# Every C++ file as clang-format-14 writes it (.clang-format); skipped without clang-format-14.
add_test(NAME FormatCheck COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/format_check.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(FormatCheck PROPERTIES SKIP_RETURN_CODE 77)

# Corruption fuzzer (docs/reliability.md): damaged checkpoints and sweep results, each read
# in a child under a time limit, every outcome a refusal or an exact read; then resumes from
# a damaged checkpoint beside a good FILE.prev. 300 cases here, 4000 in the long set.
add_executable(corruption_fuzz corruption_fuzz.cpp)
target_link_libraries(corruption_fuzz PRIVATE jamdem_driver)
add_test(NAME corruption_fuzz COMMAND corruption_fuzz --cases 300 --seed 1)
add_test(NAME corruption_fuzz_long COMMAND corruption_fuzz --cases 4000 --seed 2)
set_tests_properties(corruption_fuzz PROPERTIES TIMEOUT 600 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
set_tests_properties(corruption_fuzz_long PROPERTIES LABELS long TIMEOUT 3600 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# `import jamdem` (driver/python, docs/python.md): pytest under /usr/bin/python3 with the
# module the build made, and docs/python.md's examples run as written.
if(TARGET _jamdem)
  foreach(pyfile test_jamdem test_python_docs)
    add_test(NAME Python.${pyfile}
             COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/${pyfile}.py)
    set_tests_properties(Python.${pyfile} PROPERTIES TIMEOUT 900
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;JAMDEM_BIN=$<TARGET_FILE:jamdem>;JAMDEM_DOCS=${PROJECT_SOURCE_DIR}/docs;OMP_WAIT_POLICY=PASSIVE")
  endforeach()
endif()
