#pragma once
// A synthetic MANO-structured right hand (SPEC §6), deterministic from a seed: MANO's sizes
// (778 vertices, 1538 triangles, 16 joints, 10 shape and 135 pose-corrective components), its
// parent table and fingertip ids, in metres, in a MANO-like frame (fingers along +x, thumb
// towards +y, palm facing -z, wrist near but not at the origin). Never a copy of MANO data.
//
// The surface is one closed, consistently (outward) oriented genus-0 triangle mesh: a tree of
// generalised-cylinder tubes (palm, thumb, four fingers) joined where a ring is split by web
// edges. A closed genus-0 mesh has F = 2V - 4, so 1538 triangles use 771 vertices; the other 7
// of MANO's 778 are copies of the wrist cap's centre that no triangle references (MANO itself
// avoids this with an open wrist; a closed surface keeps inside/outside well defined).
#include "model/io/array.h"

#include <cstdint>

namespace haptic {

// `mano.*` arrays: v_template, shapedirs, posedirs, J_regressor, lbs_weights, parents (int64),
// faces_tensor (int64), extra_joints_idxs, joint_map. The seed jitters proportions by a few
// per cent and draws the smooth shape and pose-corrective bases.
ArrayMap make_synthetic_hand(uint64_t seed);

// Number of vertices no triangle references (the copies described above).
constexpr int kSyntheticHandSpareVertices = 7;

}  // namespace haptic
