# Layer 3: scenes, set-up, the run, protocols, sweeps, studies, output and the command line.
# One library, in folders by job. driver/README.md lists them from the bottom up: a folder
# includes only itself and the folders before it (checked by the DriverLayers test).
add_library(jamdem_driver
  base/atomic_file.cpp
  base/errors.cpp
  base/h5_image.cpp
  base/sealed_file.cpp
  base/spawn.cpp
  base/toml_text.cpp
  scene/check.cpp
  scene/default_scene.cpp
  scene/memory.cpp
  scene/packing_file.cpp
  scene/projection.cpp
  scene/scene.cpp
  scene/scene_protocol.cpp
  scene/scene_reader.cpp
  scene/scene_sections.cpp
  scene/setup.cpp
  output/checkpoint.cpp
  output/checkpoint_file.cpp
  output/checkpoint_state.cpp
  output/hdf5_out.cpp
  output/snapshot.cpp
  output/trajectory.cpp
  output/output_policy.cpp
  output/quantities.cpp
  run/guard_words.cpp
  run/run_guard.cpp
  run/step_loop.cpp
  run/stop.cpp
  protocol/biaxial.cpp
  protocol/compact.cpp
  protocol/curve.cpp
  protocol/fits.cpp
  protocol/pressure_search.cpp
  protocol/protocol.cpp
  protocol/protocol_state.cpp
  protocol/relax.cpp
  protocol/path_quantities.cpp
  protocol/protocol_h5.cpp
  protocol/relaxed_quantities.cpp
  protocol/result_io.cpp
  protocol/stages.cpp
  sweep/sweep.cpp
  sweep/sweep_bytes.cpp
  sweep/sweep_h5.cpp
  sweep/sweep_plan.cpp
  sweep/sweep_spec.cpp
  sweep/sweep_task.cpp
  sweep/sweep_results.cpp
  studies/accuracy.cpp
  studies/accuracy_collisions.cpp
  studies/accuracy_common.cpp
  studies/accuracy_packings.cpp
  studies/divergence.cpp
  studies/divergence_report.cpp
  studies/figures.cpp
  cli/run.cpp
  cli/run_report.cpp)
target_link_libraries(jamdem_driver PUBLIC jamdem_backends toml11::toml11 hdf5::hdf5 Threads::Threads)

# `mpirun -np K jamdem sweep` (docs/sweep.md) when Open MPI is there at build time
# (Debian libopenmpi-dev); without it sweeps run in threads only.
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  target_sources(jamdem_driver PRIVATE sweep/sweep_mpi.cpp)
  target_link_libraries(jamdem_driver PUBLIC MPI::MPI_CXX)
  target_compile_definitions(jamdem_driver PUBLIC JAMDEM_HAVE_MPI=1 JAMDEM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  message(STATUS "jamdem: MPI found (${MPIEXEC_EXECUTABLE}): jamdem sweep runs under mpirun")
else()
  message(STATUS "jamdem: MPI not found: jamdem sweep runs in threads only (libopenmpi-dev adds mpirun)")
endif()
target_compile_definitions(jamdem_driver PUBLIC JAMDEM_VERSION="${PROJECT_VERSION}")
# The version and commit of the build (driver/base/build_info.hpp): generated at configure
# time and refreshed before every build, rewritten only when the commit changes.
set(JAMDEM_BUILD_INFO ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
set(JAMDEM_BUILD_INFO_ARGS -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${JAMDEM_BUILD_INFO} -DVERSION=${PROJECT_VERSION}
    -P ${PROJECT_SOURCE_DIR}/driver/base/build_info.cmake)
execute_process(COMMAND ${CMAKE_COMMAND} ${JAMDEM_BUILD_INFO_ARGS})
add_custom_target(jamdem_build_info COMMAND ${CMAKE_COMMAND} ${JAMDEM_BUILD_INFO_ARGS} BYPRODUCTS ${JAMDEM_BUILD_INFO})
target_sources(jamdem_driver PRIVATE ${JAMDEM_BUILD_INFO})
add_dependencies(jamdem_driver jamdem_build_info)
target_compile_definitions(jamdem_driver PRIVATE
  JAMDEM_PLOT_ACCURACY="${PROJECT_SOURCE_DIR}/bench/plot_accuracy.py")

add_executable(jamdem cli/main.cpp cli/cli_figures.cpp cli/cli_run.cpp cli/cli_stability.cpp)
target_link_libraries(jamdem PRIVATE jamdem_driver CLI11::CLI11)

# The picture of a packing (`--png`): the binary runs the copy next to itself.
configure_file(output/plot_packing.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_plot.py COPYONLY)

# The figures of `jamdem figures` (driver/studies/figures.py): also run from next to the binary.
configure_file(studies/figures.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_figures.py COPYONLY)
configure_file(studies/jamdem_files.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_files.py COPYONLY)
configure_file(studies/jamdem_style.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_style.py COPYONLY)

# `import jamdem` (docs/python.md): the Python module, when pybind11 is there.
add_subdirectory(python)
