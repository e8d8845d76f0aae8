# Layer 3: scenes, set-up, I/O and the command line.
add_library(jamdem_driver
  accuracy.cpp
  atomic_file.cpp
  check.cpp
  checkpoint.cpp
  default_scene.cpp
  divergence.cpp
  figures.cpp
  guard_words.cpp
  hdf5_out.cpp
  protocol.cpp
  run.cpp
  run_guard.cpp
  scene.cpp
  setup.cpp
  spawn.cpp
  sweep.cpp
  sweep_h5.cpp)
target_link_libraries(jamdem_driver PUBLIC jamdem_backends toml11::toml11 hdf5::hdf5 Threads::Threads)

# `mpirun -np K jamdem sweep` (docs/sweep.md) when Open MPI is there at build time
# (Debian libopenmpi-dev); without it sweeps run in threads only.
find_package(MPI COMPONENTS CXX)
if(MPI_CXX_FOUND)
  target_sources(jamdem_driver PRIVATE sweep_mpi.cpp)
  target_link_libraries(jamdem_driver PUBLIC MPI::MPI_CXX)
  target_compile_definitions(jamdem_driver PUBLIC JAMDEM_HAVE_MPI=1 JAMDEM_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  message(STATUS "jamdem: MPI found (${MPIEXEC_EXECUTABLE}): jamdem sweep runs under mpirun")
else()
  message(STATUS "jamdem: MPI not found: jamdem sweep runs in threads only (libopenmpi-dev adds mpirun)")
endif()
target_compile_definitions(jamdem_driver PUBLIC JAMDEM_VERSION="${PROJECT_VERSION}")
target_compile_definitions(jamdem_driver PRIVATE
  JAMDEM_PLOT_ACCURACY="${PROJECT_SOURCE_DIR}/bench/plot_accuracy.py")

add_executable(jamdem main.cpp cli_figures.cpp cli_stability.cpp)
target_link_libraries(jamdem PRIVATE jamdem_driver CLI11::CLI11)

# The picture of a packing (`--png`): the binary runs the copy next to itself.
configure_file(plot_packing.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_plot.py COPYONLY)

# The figures of `jamdem figures` (driver/figures.py): also run from next to the binary.
configure_file(figures.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_figures.py COPYONLY)
