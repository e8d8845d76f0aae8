# Layer 1: data and physics written once. No threads, no I/O.
add_library(jamdem_kernels
  cell_grid.cpp
  contact_history.cpp
  neighbor_list.cpp
  guards.cpp
  particles.cpp
  stability.cpp
  state_hash.cpp
  system.cpp
  measure.cpp)
target_include_directories(jamdem_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(jamdem_kernels PUBLIC Eigen3::Eigen)
