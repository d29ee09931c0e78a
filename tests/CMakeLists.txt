# Every tests/test_*.cpp is one GoogleTest program; every tests/py/test_*.py one Python test run
# with Debian's python3 (which has torch and numpy). All of them run with the Vulkan validation
# layer on: any message it prints fails the test that caused it (see test_main.cpp).
find_package(GTest REQUIRED)
include(GoogleTest)
set(HAPTIC_TEST_ENV
    "HAPTIC_VK_VALIDATE=1"
    "LP_NUM_THREADS=2"
    "HAPTIC_FIXTURES=${HAPTIC_FIXTURES_DIR}"
    "HAPTIC_SOURCE=${CMAKE_SOURCE_DIR}"
    "HAPTIC_BUILD=${CMAKE_BINARY_DIR}"
    "HAPTIC_CMAKE=${CMAKE_COMMAND}"
    "HAPTIC_CPACK=${CMAKE_CPACK_COMMAND}")
# These also run with the CPU kernels forced to the baseline level (model/ref/cpu_isa.h), as on
# a CPU without AVX2, against the same fixtures and tolerances.
set(HAPTIC_BASELINE_ISA_TESTS test_ops_ref test_graph_cpu test_cpu_isa)

add_library(haptic_testmain STATIC test_main.cpp testutil.cpp)
target_link_libraries(haptic_testmain PUBLIC GTest::gtest haptic_model)
target_include_directories(haptic_testmain PUBLIC "${CMAKE_SOURCE_DIR}")

file(GLOB HAPTIC_TESTS CONFIGURE_DEPENDS test_*.cpp)
list(REMOVE_ITEM HAPTIC_TESTS "${CMAKE_CURRENT_SOURCE_DIR}/test_main.cpp")
foreach(src IN LISTS HAPTIC_TESTS)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE haptic_testmain)
  if(TARGET haptic_host)
    target_link_libraries(${name} PRIVATE haptic_host)
  endif()
  # Each semicolon of the list must survive three rounds of list expansion (our call,
  # gtest_discover_tests' argument parsing, the PRE_TEST script), or only its first entry is
  # set: seven backslashes, written as a bracket argument so CMake takes them literally.
  string(REPLACE ";" [=[\\\\\\\;]=] env_escaped "${HAPTIC_TEST_ENV}")
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "${env_escaped}" TIMEOUT 1200)
  if(name IN_LIST HAPTIC_BASELINE_ISA_TESTS)
    string(REPLACE ";" [=[\\\\\\\;]=] env_baseline "${HAPTIC_TEST_ENV};HAPTIC_CPU_ISA=baseline")
    gtest_discover_tests(${name} TEST_PREFIX "isa_baseline." DISCOVERY_MODE PRE_TEST
                         DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${env_baseline}" TIMEOUT 1200)
  endif()
endforeach()

file(GLOB HAPTIC_PY_TESTS CONFIGURE_DEPENDS py/test_*.py)
foreach(src IN LISTS HAPTIC_PY_TESTS)
  get_filename_component(name "${src}" NAME_WE)
  add_test(NAME py_${name} COMMAND "${HAPTIC_PYTHON}" "${src}")
  set(env ${HAPTIC_TEST_ENV})
  if(TARGET haptic)
    list(APPEND env "HAPTIC_BIN=$<TARGET_FILE:haptic>")
  endif()
  if(TARGET haptic_bench)
    list(APPEND env "HAPTIC_BENCH_BIN=$<TARGET_FILE:haptic_bench>")
  endif()
  # The Python module (host/python), where it is built: a test that needs it fails without it.
  if(TARGET haptic_vk_py)
    list(APPEND env "HAPTIC_PYMODULE=$<TARGET_FILE:haptic_vk_py>")
  endif()
  # A Python test that prints "SKIP:" and exits 77 has skipped (e.g. fixtures absent).
  set_tests_properties(py_${name} PROPERTIES ENVIRONMENT "${env}" SKIP_RETURN_CODE 77 TIMEOUT 1200)
endforeach()

# The network on the kernel self-check's fallbacks (issue 17): the matmul and attention variants a
# device prefers (lanes / tiled / coop, rows) forced to disagree at set-up, so the model runs on
# the next ones (generic), and must still match the CPU reference (test_kernel_self_check proves
# the variable reaches the set-up's check).
if(TARGET test_network_vk)
  add_test(NAME network_vk_on_self_check_fallbacks
           COMMAND test_network_vk
                   --gtest_filter=Windows/NetworkVk.MatchesCpuReference/B1T1:Windows/NetworkVk.MatchesCpuReference/B1T4_f16)
  set(env ${HAPTIC_TEST_ENV}
      "HAPTIC_SELF_CHECK_FORCE_FAIL=matmul_lanes,matmul_lanes_f16w,matmul_tiled,matmul_tiled_f16w,matmul_coop,attention_rows")
  set_tests_properties(network_vk_on_self_check_fallbacks PROPERTIES ENVIRONMENT "${env}" TIMEOUT 1200)
endif()
