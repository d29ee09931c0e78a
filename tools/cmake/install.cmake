# `cmake --install build [--prefix P]`: the haptic program, the docs, the Python module (where it
# is built) in the interpreter's package folder for the prefix, and the C++ API (the shared
# haptic_api library, its header and a CMake package: find_package(haptic_vk) gives
# haptic_vk::haptic). Included last from the top CMakeLists.txt, so it sees every target.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
# Debian names a package's doc folder after the package.
set(HAPTIC_INSTALL_DOCDIR "${CMAKE_INSTALL_DATADIR}/doc/haptic-vk" CACHE PATH
    "docs, relative to the prefix")
set(HAPTIC_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/haptic_vk" CACHE PATH
    "the CMake package, relative to the prefix")

if(TARGET haptic)
  install(TARGETS haptic RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT haptic)
endif()
install(FILES README.md DESTINATION "${HAPTIC_INSTALL_DOCDIR}" COMPONENT haptic)
# README's links point into docs/, so the installed README keeps them.
install(DIRECTORY docs DESTINATION "${HAPTIC_INSTALL_DOCDIR}" COMPONENT haptic)
install(DIRECTORY docs/ DESTINATION "${HAPTIC_INSTALL_DOCDIR}" COMPONENT haptic)

# The Python module: relative to the prefix, so --prefix and the package's /usr both hold.
# Debian's interpreter looks in lib/python3/dist-packages under /usr (its own modules' folder)
# and lib/python3.X/dist-packages under /usr/local; any other interpreter in its own
# posix_prefix scheme's platlib (lib/python3.X/site-packages).
if(TARGET haptic_vk_py)
  if(NOT HAPTIC_INSTALL_PYTHONDIR)
    execute_process(
      COMMAND "${Python3_EXECUTABLE}" -c [=[
import sys, sysconfig
prefix = sys.argv[1]
if "deb_system" in sysconfig.get_scheme_names():
    print("lib/python3/dist-packages" if prefix == "/usr"
          else "lib/python%d.%d/dist-packages" % sys.version_info[:2])
else:
    print(sysconfig.get_path("platlib", "posix_prefix", vars={"platbase": ".", "base": "."}))
]=] "${CMAKE_INSTALL_PREFIX}"
      OUTPUT_VARIABLE pydir OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0 OR pydir STREQUAL "")
      message(FATAL_ERROR "install: cannot ask ${Python3_EXECUTABLE} for its package folder (${rc})")
    endif()
    string(REGEX REPLACE "^\\./" "" pydir "${pydir}")
    set(HAPTIC_INSTALL_PYTHONDIR "${pydir}" CACHE PATH
        "the Python module's folder, relative to the prefix (from ${Python3_EXECUTABLE})")
  endif()
  install(TARGETS haptic_vk_py LIBRARY DESTINATION "${HAPTIC_INSTALL_PYTHONDIR}" COMPONENT haptic)
endif()

if(TARGET haptic_api)
  get_target_property(HAPTIC_API_TYPE haptic_api TYPE)
endif()
if(TARGET haptic_vk_py AND HAPTIC_API_TYPE STREQUAL "SHARED_LIBRARY")
  # The installed module finds the installed libhaptic_vk.so wherever the prefix is.
  file(RELATIVE_PATH rel "/${HAPTIC_INSTALL_PYTHONDIR}" "/${CMAKE_INSTALL_LIBDIR}")
  set_target_properties(haptic_vk_py PROPERTIES INSTALL_RPATH "$ORIGIN/${rel}")
endif()

# The C++ API: libhaptic_vk.so, include/haptic_vk/api.h, lib/cmake/haptic_vk/. Only the shared
# build (HAPTIC_API_SHARED): the static one would need every internal library installed too.
if(HAPTIC_API_TYPE STREQUAL "STATIC_LIBRARY")
  message(STATUS "install: the C++ API is installed with -DHAPTIC_API_SHARED=ON only")
elseif(HAPTIC_API_TYPE STREQUAL "SHARED_LIBRARY")
  # libhaptic_vk.so.0 (the ABI of api.h), target haptic_vk::haptic for the users.
  set_target_properties(haptic_api PROPERTIES VERSION "${PROJECT_VERSION}" SOVERSION "${PROJECT_VERSION_MAJOR}"
                        EXPORT_NAME haptic
                        # absolute: install() resolves a relative one from this folder
                        PUBLIC_HEADER "${CMAKE_SOURCE_DIR}/host/api/haptic_vk/api.h")
  install(TARGETS haptic_api EXPORT haptic_vkTargets COMPONENT haptic
          LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}"
          ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
          RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}"
          PUBLIC_HEADER DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/haptic_vk"  # api.h
          INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
  install(EXPORT haptic_vkTargets NAMESPACE haptic_vk:: FILE haptic_vkTargets.cmake
          DESTINATION "${HAPTIC_INSTALL_CMAKEDIR}" COMPONENT haptic)
  configure_package_config_file("${CMAKE_SOURCE_DIR}/tools/cmake/haptic_vkConfig.cmake.in"
                                "${CMAKE_BINARY_DIR}/haptic_vkConfig.cmake"
                                INSTALL_DESTINATION "${HAPTIC_INSTALL_CMAKEDIR}")
  write_basic_package_version_file("${CMAKE_BINARY_DIR}/haptic_vkConfigVersion.cmake"
                                   VERSION "${PROJECT_VERSION}" COMPATIBILITY SameMinorVersion)
  install(FILES "${CMAKE_BINARY_DIR}/haptic_vkConfig.cmake"
                "${CMAKE_BINARY_DIR}/haptic_vkConfigVersion.cmake"
          DESTINATION "${HAPTIC_INSTALL_CMAKEDIR}" COMPONENT haptic)
endif()
