# Kernels compiled once per instruction-set level and chosen at run time (model/ref/cpu_isa.h).
#
# haptic_isa_units(<target> <name> DEPS <targets...> SOURCES <files...>) compiles SOURCES once
# per level in HAPTIC_ISA_LEVELS with that level's flags and HAPTIC_ISA=<level>,
# HAPTIC_ISA_ENUM=<CpuIsa enumerator>, links each level's objects into one relocatable object
# and adds it to <target>. Only the level's entry points (haptic_isa_<level>_*) stay global in
# it: the inline functions and templates it instantiates (Eigen's, the standard library's) are
# otherwise shared by name across the program, and the linker could keep an AVX-512 copy for
# the baseline code's calls. DEPS give the units their include paths and definitions.
set(HAPTIC_ISA_LEVELS baseline)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(HAPTIC_ISA_LEVELS baseline avx2 avx512)
  # -march after the global options, so a HAPTIC_NATIVE build's units keep their own level.
  set(HAPTIC_ISA_FLAGS_baseline -march=x86-64 -mtune=generic)
  set(HAPTIC_ISA_FLAGS_avx2 -march=x86-64-v3 -mtune=generic)
  # GCC 12's avx512fintrin.h makes its "undefined" vectors as `__m512 __Y = __Y;`, which
  # -Wmaybe-uninitialized reports at every Eigen packet op inlined into the unit (220 times).
  set(HAPTIC_ISA_FLAGS_avx512 -march=x86-64-v4 -mtune=generic -Wno-maybe-uninitialized)
endif()
set(HAPTIC_ISA_ENUM_baseline Baseline)
set(HAPTIC_ISA_ENUM_avx2 Avx2)
set(HAPTIC_ISA_ENUM_avx512 Avx512)
if("avx2" IN_LIST HAPTIC_ISA_LEVELS)
  set(HAPTIC_ISA_X86 1)
else()
  set(HAPTIC_ISA_X86 0)
endif()
foreach(tool CMAKE_LINKER CMAKE_OBJCOPY CMAKE_NM CMAKE_READELF)
  if(NOT ${tool})
    message(FATAL_ERROR "haptic_isa_units needs ${tool} (GNU binutils)")
  endif()
endforeach()

function(haptic_isa_units target name)
  cmake_parse_arguments(PARSE_ARGV 2 U "" "" "DEPS;SOURCES")
  foreach(isa IN LISTS HAPTIC_ISA_LEVELS)
    set(lib "${target}_${name}_${isa}")
    add_library(${lib} OBJECT ${U_SOURCES})
    target_link_libraries(${lib} PRIVATE ${U_DEPS})
    target_include_directories(${lib} PRIVATE "${CMAKE_SOURCE_DIR}")
    # GCC marks the static locals of inline functions (Eigen's cache sizes, ...) STB_GNU_UNIQUE,
    # which objcopy cannot make local; plain weak symbols it can.
    target_compile_options(${lib} PRIVATE ${HAPTIC_ISA_FLAGS_${isa}} $<$<CXX_COMPILER_ID:GNU>:-fno-gnu-unique>)
    target_compile_definitions(${lib} PRIVATE HAPTIC_ISA=${isa} HAPTIC_ISA_ENUM=${HAPTIC_ISA_ENUM_${isa}}
                               HAPTIC_ISA_X86=${HAPTIC_ISA_X86})
    set(out "${CMAKE_CURRENT_BINARY_DIR}/${lib}.o")
    add_custom_command(
      OUTPUT "${out}"
      COMMAND "${CMAKE_COMMAND}" "-DLINKER=${CMAKE_LINKER}" "-DOBJCOPY=${CMAKE_OBJCOPY}"
              "-DNM=${CMAKE_NM}" "-DREADELF=${CMAKE_READELF}" "-DOUT=${out}"
              "-DOBJECTS=$<JOIN:$<TARGET_OBJECTS:${lib}>,|>"
              -P "${CMAKE_SOURCE_DIR}/tools/cmake/isa_unit_link.cmake"
      DEPENDS ${lib} $<TARGET_OBJECTS:${lib}> "${CMAKE_SOURCE_DIR}/tools/cmake/isa_unit_link.cmake"
      COMMENT "isa unit ${lib}.o"
      VERBATIM)
    set_source_files_properties("${out}" PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
    target_sources(${target} PRIVATE "${out}")
  endforeach()
  target_compile_definitions(${target} PRIVATE HAPTIC_ISA_X86=${HAPTIC_ISA_X86})
endfunction()
