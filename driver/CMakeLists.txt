# Layer 3: scenes, set-up, I/O and the command line.
add_library(jamdem_driver
  default_scene.cpp
  hdf5_out.cpp
  protocol.cpp
  run.cpp
  scene.cpp
  setup.cpp)
target_link_libraries(jamdem_driver PUBLIC jamdem_backends toml11::toml11 hdf5::hdf5)
target_compile_definitions(jamdem_driver PUBLIC JAMDEM_VERSION="${PROJECT_VERSION}")

add_executable(jamdem main.cpp)
target_link_libraries(jamdem PRIVATE jamdem_driver CLI11::CLI11)

# The picture of a packing (`--png`): the binary runs the copy next to itself.
configure_file(plot_packing.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/jamdem_plot.py COPYONLY)
