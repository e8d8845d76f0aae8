# Layer 3: scenes, set-up, I/O and the command line.
add_library(jamdem_driver
  accuracy.cpp
  check.cpp
  checkpoint.cpp
  default_scene.cpp
  hdf5_out.cpp
  protocol.cpp
  run.cpp
  run_guard.cpp
  scene.cpp
  setup.cpp)
target_link_libraries(jamdem_driver PUBLIC jamdem_backends toml11::toml11 hdf5::hdf5)
target_compile_definitions(jamdem_driver PUBLIC JAMDEM_VERSION="${PROJECT_VERSION}")
target_compile_definitions(jamdem_driver PRIVATE
  JAMDEM_PLOT_ACCURACY="${PROJECT_SOURCE_DIR}/bench/plot_accuracy.py")

add_executable(jamdem main.cpp cli_stability.cpp)
target_link_libraries(jamdem PRIVATE jamdem_driver CLI11::CLI11)

# The picture of a packing (`--png`): the binary runs the copy next to itself.
configure_file(plot_packing.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_plot.py COPYONLY)
