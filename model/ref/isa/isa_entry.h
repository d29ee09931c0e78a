#pragma once
// For a unit compiled once per instruction-set level (tools/cmake/isa_units.cmake defines
// HAPTIC_ISA, the level's name, and HAPTIC_ISA_ENUM, its CpuIsa enumerator):
// HAPTIC_ISA_ENTRY(ref_kernels) is the unit's exported name, haptic_isa_avx2_ref_kernels for
// the AVX2 build.
#ifndef HAPTIC_ISA
#error "compiled outside haptic_isa_units (tools/cmake/isa_units.cmake)"
#endif
#define HAPTIC_ISA_CAT2(a, b, c) a##b##c
#define HAPTIC_ISA_CAT(a, b, c) HAPTIC_ISA_CAT2(a, b, c)
#define HAPTIC_ISA_ENTRY(what) HAPTIC_ISA_CAT(haptic_isa_, HAPTIC_ISA, _##what)
