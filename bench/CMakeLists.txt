# Benchmarks need only Vulkan and the CPU path (no OpenCV), so they build on a bare GPU machine.
file(GLOB HAPTIC_BENCH_SRC CONFIGURE_DEPENDS *.cpp)
if(HAPTIC_BENCH_SRC)
  add_executable(haptic_bench ${HAPTIC_BENCH_SRC})
  target_link_libraries(haptic_bench PRIVATE haptic_model)
endif()
