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

add_library(haptic_testmain STATIC test_main.cpp testutil.cpp vk_harness.cpp)
target_link_libraries(haptic_testmain PUBLIC GTest::gtest haptic_model)
target_include_directories(haptic_testmain PUBLIC "${CMAKE_SOURCE_DIR}")

file(GLOB HAPTIC_TESTS CONFIGURE_DEPENDS test_*.cpp)
list(REMOVE_ITEM HAPTIC_TESTS "${CMAKE_CURRENT_SOURCE_DIR}/test_main.cpp")
# The device matrix (issue 23): every Vulkan test runs on the loader's default device (lavapipe on
# CI machines; a GPU where there is one) with labels "vulkan;lavapipe", and again on SwiftShader
# (another conformant CPU Vulkan, with the spec's minimum texel count and a subgroup of 4) with
# the suffix "_swiftshader" and labels "vulkan;swiftshader". The Vulkan programs and Python tests:
set(HAPTIC_VULKAN_GTESTS test_batch test_conv_vk test_device_profile test_engine test_engine_faults test_graph_vk
    test_kernel_self_check test_mano_vk test_memory_choice test_network_fixture test_network_vk test_ops_vk test_run_ux)
set(HAPTIC_VULKAN_PYTESTS test_batch_camera_cli test_batch_cli test_bench_peak test_camera_motion_cli
    test_demo_backends test_detect_cli test_detector_models_vk test_determinism test_faults
    test_mano_torch_ref test_python_module test_run_cli test_run_detect_cli test_world_cli)
# SwiftShader runs a subset, so the suite does not double: every kernel (the op, detector-op,
# MANO, engine and self-check programs), the network against the official fixtures, and the
# end-to-end demo against the CPU path (test_demo_backends). Not there: the detector graphs
# (test_graph_vk: its real MediaPipe models take minutes each on a CPU device; their ops are
# test_conv_vk's), the CLI, batch and Python-module tests (host code over the same kernels).
set(HAPTIC_SWIFTSHADER_GTESTS test_conv_vk test_device_profile test_engine test_engine_faults test_kernel_self_check
    test_mano_vk test_memory_choice test_network_fixture test_network_vk test_ops_vk)
set(HAPTIC_SWIFTSHADER_PYTESTS test_demo_backends test_mano_torch_ref)
# Two more rows on the default device (engine/device_profile.h). "_gpu_profile"
# (HAPTIC_VK_PROFILE=gpu, labels "vulkan;gpu_profile"): the choices of a discrete GPU (tiled
# and generic kernels, staging for every transfer, GPU batch sizes): every kernel program and
# the end-to-end tests (network against the official fixtures, the detector against the TFLite
# runner, the demo against the CPU path, batch). "_features_off" (HAPTIC_VK_DISABLE=all,
# labels "vulkan;features_off"): no fp16, cooperative matrix, subgroup arithmetic or texel
# buffers, so every fallback: the same end-to-end tests (the self-check with every feature off
# is test_device_profile's, on every row).
set(HAPTIC_GPU_PROFILE_GTESTS test_batch test_conv_vk test_engine test_engine_faults test_kernel_self_check
    test_mano_vk test_memory_choice test_network_fixture test_network_vk test_ops_vk)
set(HAPTIC_GPU_PROFILE_PYTESTS test_batch_cli test_demo_backends test_detector_models_vk)
set(HAPTIC_FEATURES_OFF_GTESTS test_batch test_network_fixture)
set(HAPTIC_FEATURES_OFF_PYTESTS test_batch_cli test_demo_backends test_detector_models_vk)
set(HAPTIC_GPU_PROFILE_ENV "HAPTIC_VK_PROFILE=gpu")
set(HAPTIC_FEATURES_OFF_ENV "HAPTIC_VK_DISABLE=all")
set(HAPTIC_SWIFTSHADER_ICD "/usr/lib/chromium/vk_swiftshader_icd.json" CACHE FILEPATH
    "SwiftShader's Vulkan ICD manifest (Debian's chromium-common); the _swiftshader tests use it")
set(HAPTIC_SWIFTSHADER_ENV "VK_ICD_FILENAMES=${HAPTIC_SWIFTSHADER_ICD}")
# Each row's Vulkan test programs append what they ran (shaders, staging, memory types, queues:
# engine/coverage.h) to build/coverage/<row>.jsonl; tools/vk_coverage.sh makes the table.
set(HAPTIC_COVERAGE_DIR "${CMAKE_BINARY_DIR}/coverage")
file(MAKE_DIRECTORY "${HAPTIC_COVERAGE_DIR}")
foreach(row IN ITEMS lavapipe swiftshader gpu_profile features_off)
  string(TOUPPER "${row}" ROW)
  list(APPEND HAPTIC_${ROW}_ENV "HAPTIC_COVERAGE_LOG=${HAPTIC_COVERAGE_DIR}/${row}.jsonl")
endforeach()
if(EXISTS "${HAPTIC_SWIFTSHADER_ICD}")
  set(HAPTIC_SWIFTSHADER ON)
elseif(DEFINED ENV{CI})
  # CI installs it (tools/setup.sh): a missing ICD is a broken set-up, so it fails rather than
  # quietly dropping the second device.
  set(HAPTIC_SWIFTSHADER OFF)
  add_test(NAME swiftshader_icd_present
           COMMAND sh -c "echo '${HAPTIC_SWIFTSHADER_ICD} is missing (Debian chromium-common, tools/setup.sh)'; exit 1")
  set_tests_properties(swiftshader_icd_present PROPERTIES LABELS "vulkan;swiftshader")
  message(WARNING "SwiftShader ICD ${HAPTIC_SWIFTSHADER_ICD} missing: test swiftshader_icd_present fails")
else()
  set(HAPTIC_SWIFTSHADER OFF)
  message(STATUS "SwiftShader ICD ${HAPTIC_SWIFTSHADER_ICD} missing: the _swiftshader tests are not registered")
endif()

# One gtest program's tests, discovered at test time, with an environment and labels. Each
# semicolon of a list must survive three rounds of list expansion (our call,
# gtest_discover_tests' argument parsing, the PRE_TEST script), or only its first entry is set:
# seven backslashes, written as a bracket argument so CMake takes them literally.
function(haptic_gtest name)
  cmake_parse_arguments(A "" "PREFIX;SUFFIX" "ENV;LABELS" ${ARGN})
  string(REPLACE ";" [=[\\\\\\\;]=] env "${A_ENV}")
  string(REPLACE ";" [=[\\\\\\\;]=] labels "${A_LABELS}")
  set(extra)
  if(A_PREFIX)
    list(APPEND extra TEST_PREFIX "${A_PREFIX}")
  endif()
  if(A_SUFFIX)
    list(APPEND extra TEST_SUFFIX "${A_SUFFIX}")
  endif()
  # Without labels, no LABELS at all: an empty value would take the next word ("TIMEOUT").
  if(labels)
    gtest_discover_tests(${name} ${extra} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "${env}" LABELS "${labels}" TIMEOUT 1200)
  else()
    gtest_discover_tests(${name} ${extra} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "${env}" TIMEOUT 1200)
  endif()
endfunction()

foreach(src IN LISTS HAPTIC_TESTS)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE haptic_testmain)
  if(TARGET haptic_host)
    target_link_libraries(${name} PRIVATE haptic_host)
  endif()
  set(labels)
  set(row_env)
  if(name IN_LIST HAPTIC_VULKAN_GTESTS)
    set(labels vulkan lavapipe)
    set(row_env ${HAPTIC_LAVAPIPE_ENV})
  endif()
  haptic_gtest(${name} ENV ${HAPTIC_TEST_ENV} ${row_env} LABELS ${labels})
  foreach(row IN ITEMS swiftshader gpu_profile features_off)
    string(TOUPPER "${row}" ROW)
    if(name IN_LIST HAPTIC_${ROW}_GTESTS AND (NOT row STREQUAL "swiftshader" OR HAPTIC_SWIFTSHADER))
      haptic_gtest(${name} SUFFIX "_${row}" ENV ${HAPTIC_TEST_ENV} ${HAPTIC_${ROW}_ENV} LABELS vulkan ${row})
    endif()
  endforeach()
  if(name IN_LIST HAPTIC_BASELINE_ISA_TESTS)
    haptic_gtest(${name} PREFIX "isa_baseline." ENV ${HAPTIC_TEST_ENV} "HAPTIC_CPU_ISA=baseline")
  endif()
endforeach()
# The CPU path's bf16 network again with each way of computing its products forced
# (model/ref/gemm_bf16.h: oneDNN on packed weights, or emulated on the float32 GEMM), so both are
# held to the same bars on every machine whichever one it would pick.
foreach(way IN ITEMS onednn emulated)
  haptic_gtest(test_network_bf16 PREFIX "bf16_${way}." ENV ${HAPTIC_TEST_ENV} "HAPTIC_BF16_GEMM=${way}")
endforeach()

file(GLOB HAPTIC_PY_TESTS CONFIGURE_DEPENDS py/test_*.py)
foreach(src IN LISTS HAPTIC_PY_TESTS)
  get_filename_component(name "${src}" NAME_WE)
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
  add_test(NAME py_${name} COMMAND "${HAPTIC_PYTHON}" "${src}")
  # A Python test that prints "SKIP:" and exits 77 has skipped (e.g. fixtures absent).
  set_tests_properties(py_${name} PROPERTIES ENVIRONMENT "${env}" SKIP_RETURN_CODE 77 TIMEOUT 1200)
  if(name IN_LIST HAPTIC_VULKAN_PYTESTS)
    set_tests_properties(py_${name} PROPERTIES LABELS "vulkan;lavapipe" ENVIRONMENT "${env};${HAPTIC_LAVAPIPE_ENV}")
  endif()
  foreach(row IN ITEMS swiftshader gpu_profile features_off)
    string(TOUPPER "${row}" ROW)
    if(name IN_LIST HAPTIC_${ROW}_PYTESTS AND (NOT row STREQUAL "swiftshader" OR HAPTIC_SWIFTSHADER))
      add_test(NAME py_${name}_${row} COMMAND "${HAPTIC_PYTHON}" "${src}")
      set_tests_properties(py_${name}_${row} PROPERTIES ENVIRONMENT "${env};${HAPTIC_${ROW}_ENV}"
                           SKIP_RETURN_CODE 77 TIMEOUT 1200 LABELS "vulkan;${row}")
    endif()
  endforeach()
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
  set_tests_properties(network_vk_on_self_check_fallbacks PROPERTIES ENVIRONMENT "${env}" TIMEOUT 1200
                       LABELS "vulkan;lavapipe")
endif()
