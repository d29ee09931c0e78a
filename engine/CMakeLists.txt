# The Vulkan runtime. It knows Vulkan and nothing of HaPTIC.
file(GLOB HAPTIC_ENGINE_SRC CONFIGURE_DEPENDS *.cpp)
# volk loads Vulkan at run time, so the program starts (and can say so) on machines without it.
add_library(haptic_engine STATIC ${HAPTIC_ENGINE_SRC} /usr/include/volk.c)
set_source_files_properties(/usr/include/volk.c PROPERTIES LANGUAGE C)
target_include_directories(haptic_engine PUBLIC "${CMAKE_SOURCE_DIR}")
target_compile_definitions(haptic_engine PUBLIC VK_NO_PROTOTYPES)
target_link_libraries(haptic_engine PUBLIC Vulkan::Headers ${CMAKE_DL_LIBS})
