#pragma once
// A track's numbers as files (SPEC §5): `<id>.npz` with exactly the arrays and dtypes of the
// spec, `<id>.json` with the same per-frame values in a readable form, and `summary.json`.
// Each file appears whole or not at all (written under a temporary name, then renamed).
//
// The JSON layout:
//   {"id", "side", "num_frames", "intrinsics": {"fx","fy","cx","cy"}, "faces": [[a,b,c],...],
//    "camera": {"source", "units": "metres", "convention"},
//    "frames": [{"index", "valid", "box": [x1,y1,x2,y2], "transl": [x,y,z], "depth",
//                     "pred_cam": [s,tx,ty], "betas": [10], "joints": [[x,y,z] x K],
//                     "keypoints_2d": [[u,v] x K], "global_orient": [[3][3]],
//                     "hand_pose": [15][3][3], "vertices"?: [[x,y,z] x V],
//                     "cam_T_world": [4][4], "world_transl": [x,y,z],
//                     "world_joints": [[x,y,z] x K], "world_vertices"?: [[x,y,z] x V]}, ...]}
// World arrays (npz and json): world_joints (T,K,3), world_vertices (T,V,3), world_transl (T,3)
// float32 metres, x_world = R^T (x_cam - t) with cam_T_world (T,4,4) = [R t; 0 1] world ->
// camera; with no camera poses cam_T_world is the identity and the world arrays equal the
// camera ones. The npz's text member "camera_source" says where the poses came from.
// A frame without a result keeps its index, valid = false and its (gap-filled) box; its other
// values are null, since they would only repeat whatever placeholder the arrays hold.
// The text has one line per frame (and one for the faces), keys in the order above.
// Vertices are left out by default: they are 778 points a frame (about 20 kB of text each) and
// the npz has them exactly; `include_vertices` puts them in.
#include "host/outputs/track_result.h"
#include "model/io/array.h"

#include <nlohmann/json.hpp>

#include <map>
#include <string>

namespace haptic {

// Throws std::invalid_argument naming `where` and the field when a vector's size disagrees
// with frames, V and K (a bug in whoever filled the result, not a user error).
void check_track_result(const TrackResult& t, const std::string& where);

// The npz's arrays and its string members ("side"), the one definition of the file's keys and
// dtypes: the Python module returns exactly these. `where` names the track in errors.
ArrayMap track_npz_arrays(const TrackResult& t, const std::string& where);
std::map<std::string, std::string> track_npz_strings(const TrackResult& t);
void write_track_npz(const std::string& path, const TrackResult& t);

nlohmann::ordered_json track_json(const TrackResult& t, bool include_vertices = false);
void write_track_json(const std::string& path, const TrackResult& t, bool include_vertices = false);

// Pretty-printed with two-space indentation.
void write_summary_json(const std::string& path, const nlohmann::json& summary);

}  // namespace haptic
