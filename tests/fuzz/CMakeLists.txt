# libFuzzer targets, one per parser (see targets.h); configured only with -DHAPTIC_FUZZ=ON and
# clang: CC=clang CXX=clang++ cmake -S . -B build-fuzz -DHAPTIC_FUZZ=ON, or tools/fuzz.sh.
# The parsers' library is instrumented as well, so coverage and the sanitizers see inside it.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HAPTIC_FUZZ needs clang (libFuzzer): CC=clang CXX=clang++")
endif()
set(HAPTIC_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)
target_compile_options(haptic_formats PRIVATE -fsanitize=fuzzer-no-link ${HAPTIC_SANITIZE})

# The boxes and keypoints parsers live in the host library, which needs OpenCV and Vulkan; their
# files are compiled here instead.
add_library(haptic_fuzz_boxes STATIC "${CMAKE_SOURCE_DIR}/host/boxes_file.cpp"
            "${CMAKE_SOURCE_DIR}/host/json_text.cpp" "${CMAKE_SOURCE_DIR}/host/refine/keypoints_file.cpp")
target_link_libraries(haptic_fuzz_boxes PUBLIC haptic_formats)
target_compile_options(haptic_fuzz_boxes PRIVATE -fsanitize=fuzzer-no-link ${HAPTIC_SANITIZE})

file(GLOB HAPTIC_FUZZERS CONFIGURE_DEPENDS fuzz_*.cpp)
foreach(src IN LISTS HAPTIC_FUZZERS)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_include_directories(${name} PRIVATE "${CMAKE_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${HAPTIC_SANITIZE})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${HAPTIC_SANITIZE})
  target_link_libraries(${name} PRIVATE haptic_fuzz_boxes haptic_formats)
endforeach()
