#pragma once
// The MANO hand model's arrays (SPEC §2), loaded from a safetensors file with `mano.*` keys, an
// npz laid out like fixtures/mano_synth.npz, or an official MANO pickle. Every size comes from
// the arrays, so any vertex, joint, shape or fingertip count works; validate() checks that
// they agree with each other and that the model is usable (rows summing to 1, a parent table
// that is a tree in topological order, indices in range).
#include "model/io/array.h"

#include <cstdint>
#include <string>
#include <vector>

namespace haptic {

struct ManoModel {
  std::vector<float> v_template;   // (V, 3)
  std::vector<float> shapedirs;    // (V, 3, nb)
  std::vector<float> posedirs;     // (P, V*3), P = 9*(J-1); column = 3*vertex + xyz
  std::vector<float> J_regressor;  // (J, V) dense
  std::vector<float> lbs_weights;  // (V, J)
  std::vector<int32_t> parents;    // (J,), root -1, parents[j] < j
  std::vector<int32_t> faces;      // (F, 3)
  std::vector<int32_t> fingertips; // vertex ids appended after the J posed joints
  std::vector<int32_t> joint_map;  // output joint k = (posed joints ++ fingertip vertices)[map[k]]
  int V = 0, J = 0, nb = 0, F = 0;
  std::string source;  // where it came from, for messages

  int P() const { return 9 * (J - 1); }
  int num_out_joints() const { return static_cast<int>(joint_map.size()); }

  // Throws InputError naming `source`, the field and what was expected.
  void validate() const;

  // The arrays under `prefix` + the checkpoint's names (v_template, shapedirs, posedirs,
  // J_regressor, lbs_weights, parents, faces_tensor, extra_joints_idxs, joint_map); integers
  // as int64 like the checkpoint's buffers.
  ArrayMap to_arrays(const std::string& prefix = "mano.") const;
};

// SPEC §2's fingertip vertices (thumb, index, middle, ring, pinky) and OpenPose joint map, used
// when a file does not carry them (an official MANO pickle has neither).
const std::vector<int32_t>& mano_default_fingertips();
const std::vector<int32_t>& mano_default_joint_map();

// Reads the model from arrays named `prefix` + key. Accepts the checkpoint's names
// (faces_tensor, extra_joints_idxs, joint_map) and the fixture npz's (faces,
// fingertip_vertex_ids, openpose_map); posedirs in the (P, V*3) layout or MANO's (V, 3, P).
// `where` names the file for messages. The result is validated.
ManoModel mano_from_arrays(const ArrayMap& arrays, const std::string& prefix,
                           const std::string& where);

// Chooses the format by content: safetensors (with or without the `mano.` prefix), npz, or a
// MANO pickle.
ManoModel load_mano(const std::string& path);

// An official MANO_RIGHT.pkl-structured pickle (numpy arrays, chumpy objects, a scipy CSC
// J_regressor), read with the restricted unpickler; no Python involved.
ManoModel load_mano_pkl(const std::string& path);
// The same from memory; `where` names the source in messages.
ManoModel load_mano_pkl_bytes(const uint8_t* data, size_t size, const std::string& where);

}  // namespace haptic
