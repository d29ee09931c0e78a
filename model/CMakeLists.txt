# Three layers, each its own library:
#   haptic_formats  file formats, weights, configuration, the hand-model data (no Eigen, no Vulkan)
#   haptic_ref      the CPU reference path (Eigen only, on top of the formats)
#   haptic_detector the detector graphs' plan and CPU executor (on haptic_ref; no Vulkan)
#   haptic_model    the network and MANO on Vulkan (engine + kernels), checked against haptic_ref
file(GLOB HAPTIC_FORMATS_SRC CONFIGURE_DEPENDS io/*.cpp mano/*.cpp)
# The TFLite reader's accessors and verifier come from our subset of the schema, compiled by
# Debian's flatc at build time (model/io/tflite_schema.fbs -> <build>/model/io/*_generated.h).
find_program(FLATC flatc REQUIRED)
find_package(FlatBuffers REQUIRED)
set(HAPTIC_TFLITE_SCHEMA "${CMAKE_CURRENT_SOURCE_DIR}/io/tflite_schema.fbs")
set(HAPTIC_TFLITE_GEN "${CMAKE_BINARY_DIR}/model/io/tflite_schema_generated.h")
add_custom_command(
  OUTPUT "${HAPTIC_TFLITE_GEN}"
  COMMAND ${FLATC} --cpp --scoped-enums -o "${CMAKE_BINARY_DIR}/model/io" "${HAPTIC_TFLITE_SCHEMA}"
  DEPENDS "${HAPTIC_TFLITE_SCHEMA}"
  COMMENT "flatc tflite_schema.fbs"
  VERBATIM)
add_library(haptic_formats STATIC config.cpp network_io.cpp ${HAPTIC_FORMATS_SRC} "${HAPTIC_TFLITE_GEN}")
# The generated header is public for the tests, which build hostile models with it.
target_include_directories(haptic_formats PUBLIC "${CMAKE_SOURCE_DIR}" "${CMAKE_BINARY_DIR}")
target_link_libraries(haptic_formats PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::LIBZIP yaml-cpp)

include("${CMAKE_SOURCE_DIR}/tools/cmake/isa_units.cmake")

file(GLOB HAPTIC_REF_SRC CONFIGURE_DEPENDS ref/*.cpp)
add_library(haptic_ref STATIC ${HAPTIC_REF_SRC})
# The hot kernels once per instruction-set level, chosen at run time (ref/cpu_isa.h).
file(GLOB HAPTIC_REF_ISA_SRC CONFIGURE_DEPENDS ref/isa/*.cpp)
haptic_isa_units(haptic_ref kernels DEPS haptic_formats Eigen3::Eigen OpenMP::OpenMP_CXX
                 SOURCES ${HAPTIC_REF_ISA_SRC})
# OpenBLAS by its own name: Debian's generic libblas.so.3 may be the netlib reference (~100x
# slower). model/ref/gemm.cpp checks at run time which kernels it uses.
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
# oneDNN's matmul is one of the GEMMs measured per shape (ref/gemm_table.h); BLIS is another,
# opened at run time (ref/gemm_blis.cpp: it exports OpenBLAS's names), from Debian's multiarch
# folder first.
find_package(dnnl REQUIRED CONFIG)
target_link_libraries(haptic_ref PUBLIC haptic_formats Eigen3::Eigen OpenMP::OpenMP_CXX
                      PRIVATE PkgConfig::OPENBLAS DNNL::dnnl ${CMAKE_DL_LIBS})
if(CMAKE_LIBRARY_ARCHITECTURE)
  set_source_files_properties(ref/gemm_blis.cpp PROPERTIES COMPILE_DEFINITIONS
                              "HAPTIC_LIBRARY_ARCH=\"${CMAKE_LIBRARY_ARCHITECTURE}\"")
endif()

add_library(haptic_detector STATIC detector/graph_plan.cpp detector/graph_cpu.cpp
            detector/gemm_epilogue.cpp detector/depthwise_cpu.cpp detector/detector_kernels.cpp
            detector/cpu_pool.cpp)
target_link_libraries(haptic_detector PUBLIC haptic_ref OpenMP::OpenMP_CXX)
file(GLOB HAPTIC_DETECTOR_ISA_SRC CONFIGURE_DEPENDS detector/isa/*.cpp)
haptic_isa_units(haptic_detector kernels DEPS haptic_ref SOURCES ${HAPTIC_DETECTOR_ISA_SRC})

file(GLOB HAPTIC_MODEL_SRC CONFIGURE_DEPENDS *.cpp ops/*.cpp)
list(REMOVE_ITEM HAPTIC_MODEL_SRC "${CMAKE_CURRENT_SOURCE_DIR}/config.cpp"
     "${CMAKE_CURRENT_SOURCE_DIR}/network_io.cpp")
add_library(haptic_model STATIC ${HAPTIC_MODEL_SRC})
target_link_libraries(haptic_model PUBLIC haptic_ref haptic_detector haptic_engine haptic_kernels)
# The detector graphs on Vulkan (on the plan of haptic_detector and the ops of haptic_model),
# and the hand models on either backend.
target_sources(haptic_model PRIVATE detector/graph_vk.cpp detector/hand_models_graph.cpp)

# SHA-256 (model/io/sha256.cpp) from OpenSSL's libcrypto, which libzip already brings in.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(haptic_formats PRIVATE OpenSSL::Crypto)
