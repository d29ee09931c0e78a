# Benchmarks need only Vulkan and the CPU path (no OpenCV), so they build on a bare GPU machine.
# The bench itself is a library: bench/haptic_bench here and `haptic bench` (host) both run it.
file(GLOB HAPTIC_BENCH_LIB_SRC CONFIGURE_DEPENDS lib/*.cpp)
add_library(haptic_bench_lib STATIC ${HAPTIC_BENCH_LIB_SRC})
target_link_libraries(haptic_bench_lib PUBLIC haptic_model OpenMP::OpenMP_CXX)
target_compile_definitions(haptic_bench_lib PRIVATE HAPTIC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(haptic_bench haptic_bench.cpp)
target_link_libraries(haptic_bench PRIVATE haptic_bench_lib)
