find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
# Debian ships tinygltf as a shared library holding the implementation (no TINYGLTF_IMPLEMENTATION).
find_package(TinyGLTF REQUIRED)
# The test-time optimisation of `haptic refine` (automatic differentiation through MANO).
find_package(Ceres REQUIRED)
# The program's pieces (everything but main.cpp and the cmd_*.cpp commands) form a library that
# the tests link; each command registers itself, so adding one touches no other file.
# api/ (the haptic_vk library) and python/ (its Python module) are targets of their own.
file(GLOB HAPTIC_HOST_SRC CONFIGURE_DEPENDS *.cpp */*.cpp)
list(FILTER HAPTIC_HOST_SRC EXCLUDE REGEX "/host/(api|python)/")
file(GLOB HAPTIC_CMD_SRC CONFIGURE_DEPENDS cmd_*.cpp)
list(REMOVE_ITEM HAPTIC_HOST_SRC "${CMAKE_CURRENT_SOURCE_DIR}/main.cpp" ${HAPTIC_CMD_SRC})
add_library(haptic_host STATIC ${HAPTIC_HOST_SRC})
target_link_libraries(haptic_host PUBLIC haptic_model ${OpenCV_LIBS} CLI11::CLI11 TinyGLTF::TinyGLTF Ceres::ceres)
target_include_directories(haptic_host PUBLIC ${OpenCV_INCLUDE_DIRS})

add_executable(haptic main.cpp ${HAPTIC_CMD_SRC})
target_link_libraries(haptic PRIVATE haptic_host haptic_bench_lib)

add_subdirectory(api)
add_subdirectory(python)
