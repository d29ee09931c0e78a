# cmake -DLINKER= -DOBJCOPY= -DNM= -DREADELF= -DOUT= -DOBJECTS=a.o|b.o -P isa_unit_link.cmake
# One level's objects (isa_units.cmake) as one relocatable object whose only global definitions
# are its haptic_isa_* entry points: `ld -r --force-group-allocation` resolves the COMDAT
# groups (inline functions, templates) among the level's own objects and drops the grouping,
# so the final link cannot trade them for another level's copies; objcopy then makes every
# other definition local. The unit must also run nothing at load time (the CPU may lack its
# instructions): no static constructors.
string(REPLACE "|" ";" objs "${OBJECTS}")
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "isa unit ${OUT}: '${ARGN}' failed (${rc}): ${err}")
  endif()
  set(run_out "${out}" PARENT_SCOPE)
endfunction()
run("${LINKER}" -r --force-group-allocation -o "${OUT}.r" ${objs})
run("${OBJCOPY}" --wildcard "--keep-global-symbol=haptic_isa_*" "${OUT}.r" "${OUT}.tmp")
file(REMOVE "${OUT}.r")
run("${NM}" -g --defined-only "${OUT}.tmp")
string(REGEX MATCHALL "[^\n]+" globals "${run_out}")
foreach(line IN LISTS globals)
  if(NOT line MATCHES " haptic_isa_[A-Za-z0-9_]+$")
    message(FATAL_ERROR "isa unit ${OUT}: a global definition other than an entry point: ${line}")
  endif()
endforeach()
run("${READELF}" -SW "${OUT}.tmp")
if(run_out MATCHES "\\.(init_array|ctors|preinit_array)")
  message(FATAL_ERROR "isa unit ${OUT}: has static constructors, which would run at load time "
                      "on any CPU (no namespace-scope objects with dynamic initialisation)")
endif()
file(RENAME "${OUT}.tmp" "${OUT}")
