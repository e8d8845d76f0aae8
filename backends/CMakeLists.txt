# Layer 2: execution strategies over the kernels, behind one interface (backend.hpp).
add_library(jamdem_backends
  backend.cpp
  observables.cpp
  scalar_backend.cpp)
target_link_libraries(jamdem_backends PUBLIC jamdem_kernels)
