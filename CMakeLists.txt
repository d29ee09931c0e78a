cmake_minimum_required(VERSION 3.25)
project(haptic_vk VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# The build runs on any CPU of its architecture: the CPU path's hot kernels are compiled once per
# instruction-set level and pick the best one at run time (model/ref/cpu_isa.h), as OpenBLAS
# does. HAPTIC_NATIVE tunes everything else for the building machine too, for local builds
# only (the binary may then not run elsewhere; tools/bench_portable.sh compares the two).
option(HAPTIC_NATIVE "Compile everything with -march=native (local builds only)" OFF)
option(HAPTIC_BUILD_TESTS "Build the tests" ON)
option(HAPTIC_BUILD_HOST "Build the haptic program (needs OpenCV)" ON)
option(HAPTIC_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; see tools/fuzz.sh)" OFF)
if(HAPTIC_NATIVE)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-march=native>)
endif()
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wall> $<$<COMPILE_LANGUAGE:CXX>:-Wextra>)

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(OpenMP REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
# Debian's python3 (numpy, torch, OpenCV, pytest) runs the Python tests, and the haptic_vk
# module is built against its headers (host/python); another interpreter first on PATH (pyenv)
# would give a module that python cannot import.
set(HAPTIC_PYTHON "/usr/bin/python3" CACHE FILEPATH "python with numpy (and torch) for the tests and the haptic_vk module")
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS "${HAPTIC_PYTHON}")
  set(Python3_EXECUTABLE "${HAPTIC_PYTHON}")
endif()
find_package(Python3 COMPONENTS Interpreter OPTIONAL_COMPONENTS Development.Module)

# Test data from the official implementation is kept in tests/fixtures (the two files over
# 2 MB in parts) and assembled into the build folder; HAPTIC_FIXTURES_DIR may point elsewhere
# (e.g. a shared copy). A test whose fixture is missing fails.
set(HAPTIC_FIXTURES_BUILD_DIR "${CMAKE_BINARY_DIR}/fixtures")
include(tests/fixtures/assemble.cmake)
set(HAPTIC_FIXTURES_DIR "${HAPTIC_FIXTURES_BUILD_DIR}" CACHE PATH "fixtures folder (default: tests/fixtures assembled)")

add_subdirectory(kernels)
add_subdirectory(engine)
add_subdirectory(model)
if(HAPTIC_BUILD_HOST)
  add_subdirectory(host)
  add_subdirectory(tools)
endif()
# A fuzz build instruments the parsers' library for the fuzzers only; the bench would link it
# without the sanitizer runtime.
if(NOT HAPTIC_FUZZ)
  add_subdirectory(bench)
endif()
if(HAPTIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HAPTIC_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# cmake --install and cpack -G DEB (after every target exists).
include(tools/cmake/install.cmake)
include(tools/cmake/package.cmake)
