# `cpack -G DEB` (in the build folder): one Debian package, haptic-vk, of what install.cmake
# installs, for /usr. Its Depends are the Debian packages of the shared libraries the
# program and the libraries link (dpkg-shlibdeps, from dpkg-dev), plus what dpkg-shlibdeps cannot
# see: the Vulkan loader, and the interpreter for the Python module (extension modules do not
# link libpython).
set(CPACK_PACKAGE_NAME "haptic-vk")
set(CPACK_PACKAGE_VENDOR "haptic-vk")
set(CPACK_PACKAGE_CONTACT "haptic-vk developers <dev@haptic-vk>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "4D hand trajectories from monocular video (HaPTIC) on Vulkan compute")
set(CPACK_PACKAGE_DESCRIPTION
    "haptic-vk runs HaPTIC (hand trajectories from monocular video) as a C++ inference engine on any\n"
    "Vulkan device, or on its CPU path without one: the haptic program, the haptic_vk Python\n"
    "module and a C++ API (find_package(haptic_vk)).")
string(REPLACE ";" "" CPACK_PACKAGE_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION}")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION "science")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# The Vulkan loader is opened at run time (volk), so no NEEDED entry names it.
set(HAPTIC_DEB_DEPENDS "libvulkan1")
# A Vulkan driver for the GPU path (Mesa's covers AMD, Intel and lavapipe); the CPU path runs
# without one.
# BLIS is one of the CPU path's GEMM libraries, opened at run time where installed
# (model/ref/gemm_blis.cpp).
# npm: `haptic models fetch` takes the hand tracker's models from the npm registry with it.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "mesa-vulkan-drivers, libblis4-openmp, npm")
if(TARGET haptic_vk_py)
  # The module is built for this interpreter's minor version.
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import sys; print('%d.%d' % sys.version_info[:2])"
                  OUTPUT_VARIABLE py OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REGEX MATCH "^([0-9]+)\\.([0-9]+)$" _ "${py}")
  math(EXPR next "${CMAKE_MATCH_2} + 1")
  string(APPEND HAPTIC_DEB_DEPENDS ", python3 (>= ${py}), python3 (<< ${CMAKE_MATCH_1}.${next}), python3-numpy")
endif()
set(CPACK_DEBIAN_PACKAGE_DEPENDS "${HAPTIC_DEB_DEPENDS}")
include(CPack)
