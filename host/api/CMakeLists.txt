# haptic_api: haptic-vk as a library (libhaptic_vk), whose whole public interface is
# haptic_vk/api.h: standard C++ types only, so users need none of the project's dependencies'
# headers. Shared by default, as `cmake --install` and the package carry it (the Python module
# finds it through its $ORIGIN rpath); -DHAPTIC_API_SHARED=OFF links it into the module instead
# (then no C++ API is installed).
option(HAPTIC_API_SHARED "Build the haptic_vk library (target haptic_api) as a shared library" ON)
if(HAPTIC_API_SHARED)
  set(haptic_api_kind SHARED)
else()
  set(haptic_api_kind STATIC)
endif()
file(GLOB HAPTIC_API_SRC CONFIGURE_DEPENDS api_*.cpp)
add_library(haptic_api ${haptic_api_kind} ${HAPTIC_API_SRC})
set_target_properties(haptic_api PROPERTIES OUTPUT_NAME haptic_vk PUBLIC_HEADER haptic_vk/api.h)
target_include_directories(haptic_api PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                             $<INSTALL_INTERFACE:include>)
target_link_libraries(haptic_api PRIVATE haptic_host)
target_compile_features(haptic_api PUBLIC cxx_std_20)

# The header on its own (no include folder of the project or its dependencies): built with the
# library, so a header that needs more fails the build.
add_library(haptic_api_header_check OBJECT header_check.cpp)
target_include_directories(haptic_api_header_check PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(haptic_api_header_check PRIVATE cxx_std_20)
add_dependencies(haptic_api haptic_api_header_check)
