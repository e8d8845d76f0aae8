# The Python module `jamdem` (docs/python.md), built when pybind11 (Debian pybind11-dev) and
# the headers of the Debian interpreter (python3-dev) are there. It is built for
# /usr/bin/python3, the interpreter that has Debian's numpy, h5py and matplotlib (another
# python3 may come first on PATH). The package lands in build/python/jamdem:
#   export PYTHONPATH=$PWD/build/python
# makes `import jamdem` work.
set(JAMDEM_PYTHON /usr/bin/python3 CACHE FILEPATH "The interpreter the Python module is built for")
set(Python_EXECUTABLE ${JAMDEM_PYTHON})
find_package(Python 3 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "jamdem: no Python module (needs pybind11-dev and python3-dev for ${JAMDEM_PYTHON})")
  return()
endif()
set(JAMDEM_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)
pybind11_add_module(_jamdem NO_EXTRAS module.cpp)  # NO_EXTRAS: no LTO, no stripping
target_link_libraries(_jamdem PRIVATE jamdem_driver)
set_target_properties(_jamdem PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${JAMDEM_PYTHON_DIR}/jamdem)
# the pure-Python part beside it (copied again whenever it changes)
configure_file(jamdem/__init__.py ${JAMDEM_PYTHON_DIR}/jamdem/__init__.py COPYONLY)
message(STATUS "jamdem: Python module for ${Python_EXECUTABLE} (${Python_VERSION}) in ${JAMDEM_PYTHON_DIR}")
