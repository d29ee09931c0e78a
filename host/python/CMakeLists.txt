# The Python module haptic_vk (pybind11, numpy arrays in and out) over the haptic_vk library.
# Built only where Python's headers and Debian's pybind11-dev are found; the module lands in
# build/python/, where the tests import it from.
find_package(pybind11 CONFIG QUIET)
if(NOT (Python3_Development.Module_FOUND AND pybind11_FOUND))
  message(STATUS "haptic_vk Python module: not built (needs python3-dev and pybind11-dev)")
  return()
endif()
pybind11_add_module(haptic_vk_py MODULE haptic_vk_module.cpp)
set_target_properties(haptic_vk_py PROPERTIES OUTPUT_NAME haptic_vk
                      LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/python")
target_link_libraries(haptic_vk_py PRIVATE haptic_api)
