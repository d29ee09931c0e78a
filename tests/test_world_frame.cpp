// The world frame of a run (issue 18): the camera-pose readers (TUM, COLMAP images.txt, JSON)
// with every kind of bad input, gap filling, the world arrays derived from given poses against
// the true world trajectory, the GLB's animated camera node, the world side view, and W-MPJPE
// on cases with a known answer. The whole `haptic run --camera-poses` on both backends is
// tests/py/test_world_cli.py.
#include "host/camera/pose_files.h"
#include "host/camera/world_frame.h"
#include "host/metrics/eval_files.h"
#include "host/metrics/trajectory_metrics.h"
#include "host/outputs/glb_writer.h"
#include "host/outputs/gltf.h"
#include "host/outputs/side_view.h"
#include "host/outputs/track_files.h"
#include "model/io/npz.h"
#include "tests/testutil.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

using namespace haptic;
namespace hm = haptic::metrics;

namespace {

void write_text(const std::string& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

std::string g17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

Eigen::Matrix4d rt(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = R;
  m.topRightCorner<3, 1>() = t;
  return m;
}

// A camera walking and turning: world_T_cam per frame (the camera's pose in the world).
std::vector<Eigen::Matrix4d> camera_path(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
  std::vector<Eigen::Matrix4d> out;
  for (int f = 0; f < n; ++f) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3 + 0.15 * f, axis).toRotationMatrix();
    out.push_back(rt(R, Eigen::Vector3d(0.2 * f + u(rng) * 0.01, -0.1 + 0.05 * f, 1.5 - 0.03 * f)));
  }
  return out;
}

Eigen::Matrix4d inv(const Eigen::Matrix4d& m) { return invert_rigid(m); }

std::string tum_line(double t, const Eigen::Matrix4d& world_T_cam) {
  const Eigen::Quaterniond q(Eigen::Matrix3d(world_T_cam.topLeftCorner<3, 3>()));
  const Eigen::Vector3d p = world_T_cam.topRightCorner<3, 1>();
  return g17(t) + " " + g17(p.x()) + " " + g17(p.y()) + " " + g17(p.z()) + " " + g17(q.x()) + " " + g17(q.y()) +
         " " + g17(q.z()) + " " + g17(q.w()) + "\n";
}

double max_diff(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) { return (a - b).cwiseAbs().maxCoeff(); }

PoseFrames frames(int64_t n, double fps = 10) { return {n, fps, {}}; }

// A minimal track that passes check_track_result: a cube of V = 8 vertices, K = 3 joints.
TrackResult small_track(int T, const std::vector<Eigen::Matrix4d>& cam_T_world, const Eigen::Matrix3Xd& world_vertices) {
  TrackResult t;
  t.id = "right";
  t.camera_source = "json";
  t.frames = T;
  t.V = int(world_vertices.cols());
  t.K = 3;
  t.intr = {500, 500, 160, 120};
  t.valid.assign(size_t(T), 1);
  t.boxes.assign(size_t(T) * 4, 10.f);
  t.global_orient.assign(size_t(T) * 9, 0.f);
  t.hand_pose.assign(size_t(T) * 135, 0.f);
  t.betas.assign(size_t(T) * 10, 0.f);
  t.pred_cam.assign(size_t(T) * 3, 1.f);
  t.depth.assign(size_t(T), 1.f);
  t.keypoints_2d.assign(size_t(T) * 6, 0.f);
  // Faces of a cube on vertices 0..7.
  t.faces = {0, 1, 2, 1, 3, 2, 4, 6, 5, 5, 6, 7, 0, 4, 1, 1, 4, 5, 2, 3, 6, 3, 7, 6, 0, 2, 4, 2, 6, 4, 1, 5, 3, 3, 5, 7};
  for (int f = 0; f < T; ++f) {
    const Eigen::Matrix4d& C = cam_T_world[size_t(f)];
    // The hand moves in the world: its vertices shift by a known path.
    const Eigen::Vector3d shift(0.01 * f, 0.02 * std::sin(0.5 * f), 0.0);
    for (int v = 0; v < t.V; ++v) {
      const Eigen::Vector3d w = world_vertices.col(v) + shift;
      const Eigen::Vector3d c = C.topLeftCorner<3, 3>() * w + C.topRightCorner<3, 1>();
      for (int k = 0; k < 3; ++k) t.vertices.push_back(float(c[k]));
    }
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) t.joints.push_back(t.vertices[(size_t(f) * t.V + j) * 3 + k]);
    for (int k = 0; k < 3; ++k) t.transl.push_back(t.vertices[size_t(f) * t.V * 3 + k]);
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) t.cam_T_world.push_back(C(r, k));
  }
  return t;
}

Eigen::Matrix3Xd cube(double side, const Eigen::Vector3d& centre) {
  Eigen::Matrix3Xd m(3, 8);
  for (int v = 0; v < 8; ++v)
    m.col(v) = centre + side * Eigen::Vector3d((v & 1) ? 0.5 : -0.5, (v & 2) ? 0.5 : -0.5, (v & 4) ? 0.5 : -0.5);
  return m;
}

}  // namespace

// ---- TUM ----

TEST(PoseFiles, TumByIndexIsTheInverseOfTheCameraInTheWorld) {
  test::TempDir tmp;
  const auto path = camera_path(6, 1);
  std::string text = "# timestamp tx ty tz qx qy qz qw\n";
  for (int f = 0; f < 6; ++f) text += tum_line(100 + 0.1 * f, path[size_t(f)]);
  write_text(tmp / "traj.txt", text);
  const CameraTrajectory c = read_tum(tmp / "traj.txt", frames(6), TumMatch::Index);
  EXPECT_EQ(c.source, "tum");
  EXPECT_EQ(c.file, tmp / "traj.txt");
  EXPECT_TRUE(c.translation_known);
  ASSERT_EQ(c.cam_T_world.size(), 6u);
  // %.17g round-trips doubles; the quaternion is renormalised (1e-16) and converted back.
  for (int f = 0; f < 6; ++f) EXPECT_LT(max_diff(c.cam_T_world[size_t(f)], inv(path[size_t(f)])), 1e-12) << f;
  for (int f = 0; f < 6; ++f) EXPECT_EQ(c.filled[size_t(f)], 0);
  for (int f = 0; f < 6; ++f) EXPECT_EQ(c.support[size_t(f)], -1);
  EXPECT_NO_THROW(check_camera_trajectory(c, 6, "test"));
  // --camera-poses-scale: centimetres in the file.
  const CameraTrajectory cm = read_tum(tmp / "traj.txt", frames(6), TumMatch::Index, 0.01);
  const Eigen::Vector3d centre = inv(cm.cam_T_world[3]).topRightCorner<3, 1>();
  EXPECT_LT((centre - 0.01 * path[3].topRightCorner<3, 1>()).norm(), 1e-14);
  EXPECT_EQ(detect_pose_format(tmp / "traj.txt"), PoseFormat::Tum);
}

TEST(PoseFiles, TumByTimeMatchesWithinHalfAFrameAndFillsGaps) {
  test::TempDir tmp;
  const auto path = camera_path(8, 2);
  std::string text;
  // 10 fps; frames 3 and 4 have no pose; frame 6's is 0.04 s late (within half a frame, 0.05);
  // a pose far past the video's end matches nothing.
  for (int f : {0, 1, 2, 5, 6, 7}) text += tum_line(1305031102.0 + 0.1 * f + (f == 6 ? 0.04 : 0.0), path[size_t(f)]);
  text += tum_line(1305031102.0 + 5.0, path[0]);
  write_text(tmp / "traj.txt", text);
  const CameraTrajectory c = read_tum(tmp / "traj.txt", frames(8, 10), TumMatch::Time);
  for (int f : {0, 1, 2, 5, 6, 7}) {
    EXPECT_LT(max_diff(c.cam_T_world[size_t(f)], inv(path[size_t(f)])), 1e-9) << f;
    EXPECT_EQ(c.filled[size_t(f)], 0) << f;
  }
  EXPECT_EQ(c.filled[3], 1);
  EXPECT_EQ(c.filled[4], 1);
  // Filled: the camera centre moves linearly and the orientation by slerp between frames 2 and 5.
  const Eigen::Matrix4d w3 = inv(c.cam_T_world[3]);
  const Eigen::Vector3d c2 = path[2].topRightCorner<3, 1>(), c5 = path[5].topRightCorner<3, 1>();
  EXPECT_LT((w3.topRightCorner<3, 1>() - (2.0 / 3 * c2 + 1.0 / 3 * c5)).norm(), 1e-12);
  const Eigen::Quaterniond q2(Eigen::Matrix3d(path[2].topLeftCorner<3, 3>())),
      q5(Eigen::Matrix3d(path[5].topLeftCorner<3, 3>()));
  EXPECT_LT((Eigen::Matrix3d(w3.topLeftCorner<3, 3>()) - q2.slerp(1.0 / 3, q5).toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NO_THROW(check_camera_trajectory(c, 8, "test"));

  // SLAM that starts late: the first pose is frame 2's (t0 given), so frames 0 and 1 are gaps
  // that take frame 2's pose.
  std::string late_start;
  for (int f = 2; f < 8; ++f) late_start += tum_line(7.0 + 0.1 * f, path[size_t(f)]);
  write_text(tmp / "late.txt", late_start);
  const CameraTrajectory ls = read_tum(tmp / "late.txt", frames(8, 10), TumMatch::Time, 1.0, 7.0);
  EXPECT_EQ(ls.filled[0] + ls.filled[1], 2);
  for (int f = 2; f < 8; ++f) EXPECT_LT(max_diff(ls.cam_T_world[size_t(f)], inv(path[size_t(f)])), 1e-9) << f;
  EXPECT_LT(max_diff(ls.cam_T_world[0], inv(path[2])), 1e-9);

  // A frame before the first pose and after the last takes the nearest.
  std::string late;
  for (int f = 0; f < 3; ++f) late += tum_line(50 + 0.1 * f, path[size_t(f)]);
  write_text(tmp / "short.txt", late);
  const CameraTrajectory s = read_tum(tmp / "short.txt", frames(5, 10), TumMatch::Time);
  EXPECT_EQ(s.filled[4], 1);
  EXPECT_LT(max_diff(s.cam_T_world[4], inv(path[2])), 1e-12);
}

TEST(PoseFiles, TumErrorsNameTheLineAndWhatWasExpected) {
  test::TempDir tmp;
  const auto err = [&](const std::string& text, int64_t n = 2, TumMatch m = TumMatch::Index) {
    write_text(tmp / "t.txt", text);
    return test::error_of([&] { read_tum(tmp / "t.txt", frames(n), m); });
  };
  const std::string good = "0 0 0 0 0 0 0 1\n";
  std::string e = err(good + "0.1 0 0 0 0 0 0.5 1\n");
  EXPECT_NE(e.find(tmp / "t.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("line 2"), std::string::npos) << e;
  EXPECT_NE(e.find("norm 1.118"), std::string::npos) << e;
  EXPECT_NE(e.find("expected a unit quaternion"), std::string::npos) << e;
  e = err(good + "0.2 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n", 3);
  EXPECT_NE(e.find("line 3: timestamp 0.1 is not after line 2's 0.2"), std::string::npos) << e;
  EXPECT_NE(e.find("strictly increasing"), std::string::npos) << e;
  e = err(good, 3);
  EXPECT_NE(e.find("1 poses for a video of 3 frames"), std::string::npos) << e;
  EXPECT_NE(e.find("one line per frame"), std::string::npos) << e;
  e = err(good + "0.1 0 0 0 0 0 1\n");
  EXPECT_NE(e.find("line 2: 7 values, expected 8 (TUM: timestamp tx ty tz qx qy qz qw)"), std::string::npos) << e;
  e = err(good + "0.1 0 abc 0 0 0 0 1\n");
  EXPECT_NE(e.find("line 2: ty 'abc' is not a finite number"), std::string::npos) << e;
  e = err(good + "0.1 0 0 nan 0 0 0 1\n");
  EXPECT_NE(e.find("tz 'nan' is not a finite number"), std::string::npos) << e;
  // Time matching with no pose near any frame.
  e = err("100 0 0 0 0 0 0 1\n", 1, TumMatch::Time);
  EXPECT_EQ(e, "<no InputError>");  // the first timestamp is frame 0's time
  e = test::error_of([&] { read_tum(tmp / "missing.txt", frames(2), TumMatch::Index); });
  EXPECT_NE(e.find("missing.txt: cannot be opened"), std::string::npos) << e;
  e = test::error_of([&] { read_tum(tmp / "t.txt", frames(2), TumMatch::Index, -1); });
  EXPECT_NE(e.find("--camera-poses-scale"), std::string::npos) << e;
}

// ---- COLMAP ----

namespace {

std::string colmap_line(int id, const Eigen::Matrix4d& cam_T_world, const std::string& name) {
  const Eigen::Quaterniond q(Eigen::Matrix3d(cam_T_world.topLeftCorner<3, 3>()));
  const Eigen::Vector3d t = cam_T_world.topRightCorner<3, 1>();
  return std::to_string(id) + " " + g17(q.w()) + " " + g17(q.x()) + " " + g17(q.y()) + " " + g17(q.z()) + " " +
         g17(t.x()) + " " + g17(t.y()) + " " + g17(t.z()) + " 1 " + name + "\n";
}

const char* kColmapHeader =
    "# Image list with two lines of data per image:\n"
    "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
    "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
    "# Number of images: 3, mean observations per image: 1\n";

}  // namespace

TEST(PoseFiles, ColmapIsWorldToCameraMatchedByNumberOrFileName) {
  test::TempDir tmp;
  const auto path = camera_path(5, 3);
  // ffmpeg numbering (frame_00001 = frame 0), out of order, frame 2 not registered, an empty
  // points line and one with points.
  std::string text = kColmapHeader;
  text += colmap_line(3, inv(path[3]), "frame_00004.png") + "\n";
  text += colmap_line(1, inv(path[0]), "frame_00001.png") + "10.5 20.5 7 11.0 3.0 -1\n";
  text += colmap_line(2, inv(path[1]), "frame_00002.png") + "\n";
  text += colmap_line(4, inv(path[4]), "frame_00005.png") + "\n";
  write_text(tmp / "model.txt", text);
  EXPECT_EQ(detect_pose_format(tmp / "model.txt"), PoseFormat::Colmap);
  const CameraTrajectory c = read_colmap_images(tmp / "model.txt", frames(5));
  EXPECT_EQ(c.source, "colmap");
  for (int f : {0, 1, 3, 4}) EXPECT_LT(max_diff(c.cam_T_world[size_t(f)], inv(path[size_t(f)])), 1e-12) << f;
  EXPECT_EQ(c.filled[2], 1);
  EXPECT_EQ(c.filled[1] + c.filled[3], 0);

  // A name numbered 0 makes the numbering 0-based.
  write_text(tmp / "images.txt", colmap_line(1, inv(path[0]), "img0.jpg") + "\n" + colmap_line(2, inv(path[1]), "img1.jpg") + "\n");
  EXPECT_EQ(detect_pose_format(tmp / "images.txt"), PoseFormat::Colmap);
  const CameraTrajectory z = read_colmap_images(tmp / "images.txt", frames(2));
  EXPECT_LT(max_diff(z.cam_T_world[1], inv(path[1])), 1e-12);

  // An image folder: names matched to its files (a sub-folder in NAME is ignored).
  PoseFrames folder{3, 30, {"/data/v/a.jpg", "/data/v/b.jpg", "/data/v/c.jpg"}};
  write_text(tmp / "f.txt", colmap_line(1, inv(path[2]), "cam0/c.jpg") + "\n" + colmap_line(2, inv(path[0]), "a.jpg") + "\n");
  const CameraTrajectory fo = read_colmap_images(tmp / "f.txt", folder);
  EXPECT_LT(max_diff(fo.cam_T_world[2], inv(path[2])), 1e-12);
  EXPECT_LT(max_diff(fo.cam_T_world[0], inv(path[0])), 1e-12);
  EXPECT_EQ(fo.filled[1], 1);
}

TEST(PoseFiles, ColmapErrorsNameTheLineAndWhatWasExpected) {
  test::TempDir tmp;
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  const auto err = [&](const std::string& text, const PoseFrames& v) {
    write_text(tmp / "images.txt", text);
    return test::error_of([&] { read_colmap_images(tmp / "images.txt", v); });
  };
  std::string e = err(colmap_line(1, I, "frame_00009.png") + "\n", frames(3));
  EXPECT_NE(e.find("images.txt line 1: image 'frame_00009.png' is frame 8"), std::string::npos) << e;
  EXPECT_NE(e.find("expected 0..2 for a video of 3 frames"), std::string::npos) << e;
  e = err(colmap_line(1, I, "a.png") + "\n" + colmap_line(2, I, "x/a.png") + "\n", {2, 30, {"/v/a.png", "/v/b.png"}});
  EXPECT_NE(e.find("line 3: image 'x/a.png' is frame 0, which line 1 already gave a pose"), std::string::npos) << e;
  e = err(colmap_line(1, I, "zzz.png") + "\n", {2, 30, {"/v/a.png", "/v/b.png"}});
  EXPECT_NE(e.find("'zzz.png' is not one of the video folder's 2 images"), std::string::npos) << e;
  e = err(colmap_line(1, I, "left.png") + "\n", frames(2));
  EXPECT_NE(e.find("image name 'left.png' holds no frame number"), std::string::npos) << e;
  e = err("1 0.5 0 0 0 0 0 0 1 frame_00001.png\n\n", frames(2));
  EXPECT_NE(e.find("line 1: quaternion (0.5, 0, 0, 0) has norm 0.5"), std::string::npos) << e;
  e = err("1 1 0 0 0 0 0\n", frames(2));
  EXPECT_NE(e.find("line 1: 7 values, expected 10"), std::string::npos) << e;
  e = err(colmap_line(1, I, "frame_00001.png") + colmap_line(2, I, "frame_00002.png"), frames(2));
  EXPECT_NE(e.find("images.txt line 2: expected the 2D points of the image on line 1"), std::string::npos) << e;
  e = err(kColmapHeader, frames(2));
  EXPECT_NE(e.find("no images"), std::string::npos) << e;
}

// ---- JSON ----

namespace {

std::string json_matrix(const Eigen::Matrix4d& m) {
  std::string s = "[";
  for (int r = 0; r < 4; ++r) {
    s += r ? ", [" : "[";
    for (int k = 0; k < 4; ++k) s += (k ? ", " : "") + g17(m(r, k));
    s += "]";
  }
  return s + "]";
}

}  // namespace

TEST(PoseFiles, JsonMatricesWithNullGaps) {
  test::TempDir tmp;
  const auto path = camera_path(4, 4);
  write_text(tmp / "poses.json", "[" + json_matrix(inv(path[0])) + ", null, " + json_matrix(inv(path[2])) + ", " +
                                     json_matrix(inv(path[3])) + "]");
  EXPECT_EQ(detect_pose_format(tmp / "poses.json"), PoseFormat::Json);
  const CameraTrajectory c = read_camera_poses(tmp / "poses.json", frames(4), {});
  EXPECT_EQ(c.source, "json");
  for (int f : {0, 2, 3}) EXPECT_LT(max_diff(c.cam_T_world[size_t(f)], inv(path[size_t(f)])), 1e-12) << f;
  EXPECT_EQ(c.filled[1], 1);
  // The object form.
  write_text(tmp / "o.json", "{\"cam_T_world\": [" + json_matrix(inv(path[1])) + "]}");
  EXPECT_LT(max_diff(read_pose_json(tmp / "o.json", frames(1)).cam_T_world[0], inv(path[1])), 1e-12);
}

TEST(PoseFiles, JsonErrorsNameTheEntryAndWhatWasExpected) {
  test::TempDir tmp;
  const auto err = [&](const std::string& text, int64_t n = 1) {
    write_text(tmp / "p.json", text);
    return test::error_of([&] { read_pose_json(tmp / "p.json", frames(n)); });
  };
  Eigen::Matrix4d scaled = Eigen::Matrix4d::Identity();
  scaled.topLeftCorner<3, 3>() *= 1.01;
  std::string e = err("[" + json_matrix(scaled) + "]");
  EXPECT_NE(e.find("p.json: [0]: the rotation (top-left 3x3) is not orthonormal: max |R^T R - I| = 0.0201"),
            std::string::npos) << e;
  EXPECT_NE(e.find("expected at most 0.0001"), std::string::npos) << e;
  Eigen::Matrix4d mirror = Eigen::Matrix4d::Identity();
  mirror(0, 0) = -1;
  e = err("[null, " + json_matrix(mirror) + "]", 2);
  EXPECT_NE(e.find("[1]: the rotation (top-left 3x3) has determinant -1, expected +1"), std::string::npos) << e;
  Eigen::Matrix4d last = Eigen::Matrix4d::Identity();
  last(3, 0) = 0.5;
  e = err("[" + json_matrix(last) + "]");
  EXPECT_NE(e.find("[0]: last row is (0.5, 0, 0, 1), expected (0, 0, 0, 1)"), std::string::npos) << e;
  e = err("[" + json_matrix(Eigen::Matrix4d::Identity()) + "]", 3);
  EXPECT_NE(e.find("the list holds 1 poses for a video of 3 frames, expected one per frame"), std::string::npos) << e;
  e = err("[[[1, 0, 0], [0, 1, 0], [0, 0, 1]]]");
  EXPECT_NE(e.find("[0]: expected a 4x4 matrix of finite numbers"), std::string::npos) << e;
  e = err("{\"poses\": []}");
  EXPECT_NE(e.find("without 'cam_T_world'"), std::string::npos) << e;
  e = err("[null, null]", 2);
  EXPECT_NE(e.find("p.json: no pose matches any of the video's 2 frames"), std::string::npos) << e;
  e = err("[1, 2");
  EXPECT_NE(e.find("p.json: malformed JSON"), std::string::npos) << e;
}

TEST(CameraTrajectory, TheSlotIsChecked) {
  CameraTrajectory c = identity_trajectory(3);
  EXPECT_EQ(c.source, "identity");
  EXPECT_FALSE(camera_moves(c));
  std::string e = test::error_of([&] { check_camera_trajectory(c, 4, "estimated"); });
  EXPECT_NE(e.find("estimated: camera trajectory field 'cam_T_world' has 3 entries, expected one per frame (4)"),
            std::string::npos) << e;
  c.cam_T_world[1](0, 0) = 2;
  e = test::error_of([&] { check_camera_trajectory(c, 3, "estimated"); });
  EXPECT_NE(e.find("camera pose of frame 1 is not a finite rigid transform"), std::string::npos) << e;
  c.cam_T_world[1] = rt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  EXPECT_TRUE(camera_moves(c));
}

// ---- World arrays ----

// The world trajectory from given poses equals the true one: the camera-space points are the true
// world points seen from known cameras, rounded to float as the network's outputs are. Each world
// coordinate then differs from the truth by the float rounding of the camera point (a rotation
// keeps its length: |e| <= sqrt(3) * 2^-24 * max|p_cam|) plus the final rounding (2^-24 |w|):
// below 2^-22 * (|p_cam| + |w|) per coordinate.
TEST(WorldArrays, GivenPosesGiveTheTrueWorldTrajectoryToFloatPrecision) {
  test::TempDir tmp;
  const int T = 9;
  const auto path = camera_path(T, 5);
  std::vector<Eigen::Matrix4d> poses;
  for (const auto& w : path) poses.push_back(inv(w));
  const Eigen::Matrix3Xd world = cube(0.08, Eigen::Vector3d(0.3, 0.2, 3.0));
  const TrackResult t = small_track(T, poses, world);
  write_track_npz(tmp / "right.npz", t);
  const ArrayMap a = read_npz(tmp / "right.npz");
  const std::vector<float> wv = require(a, "world_vertices", DType::F32, {T, 8, 3}, "t").to_f32();
  const std::vector<float> wj = require(a, "world_joints", DType::F32, {T, 3, 3}, "t").to_f32();
  const std::vector<float> wt = require(a, "world_transl", DType::F32, {T, 3}, "t").to_f32();
  const std::vector<float> ct = require(a, "cam_T_world", DType::F32, {T, 4, 4}, "t").to_f32();
  EXPECT_EQ(read_npz_strings(tmp / "right.npz").at("camera_source"), "json");
  double worst = 0;
  for (int f = 0; f < T; ++f) {
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) EXPECT_EQ(ct[size_t(f) * 16 + size_t(r) * 4 + size_t(k)], float(poses[size_t(f)](r, k)));
    const Eigen::Vector3d shift(0.01 * f, 0.02 * std::sin(0.5 * f), 0.0);
    for (int v = 0; v < 8; ++v) {
      const Eigen::Vector3d truth = world.col(v) + shift;
      const float* pc = &t.vertices[(size_t(f) * 8 + v) * 3];
      const double bound = std::ldexp(1.0, -22) * (Eigen::Vector3d(pc[0], pc[1], pc[2]).norm() + truth.norm());
      for (int k = 0; k < 3; ++k) {
        const double e = std::abs(double(wv[(size_t(f) * 8 + v) * 3 + k]) - truth[k]);
        worst = std::max(worst, e / bound);
        EXPECT_LE(e, bound) << "frame " << f << " vertex " << v;
        if (v < 3) {
          EXPECT_EQ(wj[(size_t(f) * 3 + v) * 3 + k], wv[(size_t(f) * 8 + v) * 3 + k]);
        }
        if (v == 0) {
          EXPECT_EQ(wt[size_t(f) * 3 + k], wv[size_t(f) * 8 * 3 + k]);
        }
      }
    }
  }
  RecordProperty("worst_error_over_bound", std::to_string(worst));
  // The readable file holds the same world values and every frame's pose.
  write_track_json(tmp / "right.json", t);
  std::ifstream in(tmp / "right.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("camera").at("units"), "metres");
  const auto& f4 = j.at("frames")[4];
  for (int k = 0; k < 3; ++k) EXPECT_EQ(f4.at("world_joints")[1][k].get<float>(), wj[(4 * 3 + 1) * 3 + k]);
  EXPECT_EQ(f4.at("cam_T_world")[1][3].get<float>(), float(poses[4](1, 3)));
  EXPECT_EQ(f4.at("world_transl").size(), 3u);
}

// ---- GLB ----

namespace {

template <class T>
const T* accessor_data(const tinygltf::Model& m, int accessor) {
  const auto& a = m.accessors.at(size_t(accessor));
  const auto& v = m.bufferViews.at(size_t(a.bufferView));
  return reinterpret_cast<const T*>(m.buffers.at(size_t(v.buffer)).data.data() + v.byteOffset + a.byteOffset);
}

std::vector<float> sample_step(const tinygltf::Model& m, const tinygltf::AnimationSampler& s, float time, int width) {
  const auto& in = m.accessors.at(size_t(s.input));
  const float* times = accessor_data<float>(m, s.input);
  const float* vals = accessor_data<float>(m, s.output);
  size_t k = 0;
  while (k + 1 < in.count && times[k + 1] <= time) ++k;
  return std::vector<float>(vals + k * size_t(width), vals + (k + 1) * size_t(width));
}

}  // namespace

// The scene is the world in glTF axes (G = diag(1, -1, -1)); the camera node, animated, is
// world_T_cam in the same axes, so a camera-space point p seen through the node at frame f
// lands where the mesh's world vertex is: node(f) * (G p) = G world(p).
TEST(WorldGlb, TheCameraIsAnAnimatedNodeInTheWorld) {
  test::TempDir tmp;
  const int T = 6;
  const float fps = 10;
  const auto path = camera_path(T, 6);
  std::vector<Eigen::Matrix4d> poses;
  for (const auto& w : path) poses.push_back(inv(w));
  const TrackResult t = small_track(T, poses, cube(0.1, Eigen::Vector3d(0.1, 0.0, 2.5)));
  write_track_glb(tmp / "right.glb", t, fps);
  tinygltf::Model m;
  std::string err, warn;
  tinygltf::TinyGLTF loader;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, tmp / "right.glb")) << err;
  EXPECT_EQ(warn, "");
  int cam_node = -1;
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (m.nodes[i].camera >= 0) cam_node = int(i);
  ASSERT_GE(cam_node, 0) << "a camera node";
  ASSERT_EQ(m.cameras.size(), 1u);
  EXPECT_EQ(m.cameras[0].type, "perspective");
  const tinygltf::AnimationSampler *rot = nullptr, *pos = nullptr;
  for (const auto& ch : m.animations.at(0).channels)
    if (ch.target_node == cam_node) {
      const auto* s = &m.animations[0].samplers.at(size_t(ch.sampler));
      EXPECT_EQ(s->interpolation, "STEP");
      (ch.target_path == "rotation" ? rot : pos) = s;
    }
  ASSERT_TRUE(rot && pos) << "the camera node's rotation and translation are animated";
  const Eigen::Matrix4d G = Eigen::Vector4d(1, -1, -1, 1).asDiagonal();
  const auto& prim = m.meshes.at(0).primitives.at(0);
  const float* base = accessor_data<float>(m, prim.attributes.at("POSITION"));  // frame 0's mesh
  for (int f = 0; f < T; ++f) {
    const std::vector<float> q = sample_step(m, *rot, float(f) / fps, 4), p = sample_step(m, *pos, float(f) / fps, 3);
    const Eigen::Matrix4d node =
        rt(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix(), Eigen::Vector3d(p[0], p[1], p[2]));
    // float storage of the node's pose: ~1e-7 relative, on coordinates of a few metres.
    EXPECT_LT(max_diff(node, G * path[size_t(f)] * G), 1e-6) << f;
    if (f == 0)
      for (int v = 0; v < t.V; ++v) {
        const float* pc = &t.vertices[size_t(v) * 3];
        const Eigen::Vector4d through = node * G * Eigen::Vector4d(pc[0], pc[1], pc[2], 1);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(through[k], base[v * 3 + k], 2e-6) << v;
      }
  }
  // The static pose (for viewers without animation) is frame 0's.
  ASSERT_EQ(m.nodes[size_t(cam_node)].translation.size(), 3u);
  const Eigen::Vector4d c0 = G * path[0].col(3);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(m.nodes[size_t(cam_node)].translation[size_t(k)], c0[k], 1e-12);
}

// ---- World side view ----

// A hand that stands still in the world, filmed by a moving camera: its camera-space points
// move, its world side view does not (frame 0's camera axes, within float rounding).
TEST(WorldSideView, AStillHandStaysStillWhileTheCameraMoves) {
  test::TempDir tmp;
  const int T = 5;
  const auto path = camera_path(T, 7);
  std::vector<Eigen::Matrix4d> poses;
  for (const auto& w : path) poses.push_back(inv(w));
  TrackResult t = small_track(T, poses, cube(0.1, Eigen::Vector3d(0.4, 0.1, 3.0)));
  // Undo small_track's world motion: the same world points on every frame.
  const Eigen::Matrix3Xd still = cube(0.1, Eigen::Vector3d(0.4, 0.1, 3.0));
  for (int f = 0; f < T; ++f)
    for (int v = 0; v < 8; ++v) {
      const Eigen::Vector3d c = poses[size_t(f)].topLeftCorner<3, 3>() * still.col(v) + poses[size_t(f)].topRightCorner<3, 1>();
      for (int k = 0; k < 3; ++k) t.vertices[(size_t(f) * 8 + v) * 3 + k] = float(c[k]);
    }
  for (int f = 0; f < T; ++f)
    for (int i = 0; i < 9; ++i) t.joints[size_t(f) * 9 + size_t(i)] = t.vertices[size_t(f) * 24 + size_t(i)];
  EXPECT_TRUE(track_camera_moves(t));
  const WorldSideView w = world_side_view(t);
  double cam_motion = 0, view_motion = 0;
  for (int f = 1; f < T; ++f)
    for (int i = 0; i < 24; ++i) {
      cam_motion = std::max(cam_motion, double(std::abs(t.vertices[size_t(f) * 24 + i] - t.vertices[size_t(i)])));
      view_motion = std::max(view_motion, double(std::abs(w.view.vertices[size_t(f) * 24 + i] - w.view.vertices[size_t(i)])));
    }
  EXPECT_GT(cam_motion, 0.1);
  EXPECT_LT(view_motion, 1e-5);  // float rounding of points ~3 m away (2^-24 * 3 * a few)
  // Frame 0's camera sits at the view's origin looking along +z; later ones where the path puts them.
  EXPECT_NEAR(w.centres[0], 0, 1e-12);
  EXPECT_NEAR(w.forward[2], 1, 1e-12);
  const Eigen::Vector4d c3 = poses[0] * path[3].col(3);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(w.centres[3 * 3 + k], c3[k], 1e-6);
  write_world_side_video(tmp / "right_world_side.mp4", t, 160, 120, 10.f);
  cv::VideoCapture cap(tmp / "right_world_side.mp4");
  ASSERT_TRUE(cap.isOpened());
  int n = 0;
  cv::Mat img;
  while (cap.read(img)) ++n;
  EXPECT_EQ(n, T);
}

// ---- W-MPJPE ----

namespace {

hm::Trajectory traj(const std::vector<Eigen::Matrix3Xd>& frames) {
  hm::Trajectory t;
  t.frames = int64_t(frames.size());
  t.joints = frames.at(0).cols();
  for (const auto& f : frames)
    for (Eigen::Index j = 0; j < f.cols(); ++j)
      for (int k = 0; k < 3; ++k) t.xyz.push_back(f(k, j));
  return t;
}

}  // namespace

// Ground truth: frame 0 joints a, -a; frame 1 joints b, -b (|a| = |b| = r, both orthogonal to u).
// Prediction: frame 0 shifted by +d u, frame 1 by -d u. The shifts add nothing to the
// cross-covariance and have zero mean, so the best similarity has no rotation or translation and
// scale s = r^2 / (r^2 + d^2); each joint's error |(s - 1) g + s d u| = r d / sqrt(r^2 + d^2).
TEST(WorldMetrics, WMpjpeHasItsClosedFormAnswer) {
  const double r = 0.1, d = 0.03;
  const Eigen::Vector3d a(r, 0, 0), b(0, r, 0), u(0, 0, 1);
  Eigen::Matrix3Xd g0(3, 2), g1(3, 2), p0(3, 2), p1(3, 2);
  g0 << a, -a;
  g1 << b, -b;
  p0 = g0.colwise() + d * u;
  p1 = g1.colwise() - d * u;
  const hm::Trajectory gw = traj({g0, g1}), pw = traj({p0, p1});
  // Camera-frame joints identical: GA-MPJPE 0, while the world is off.
  const hm::Trajectory cam = traj({g0 * 2, g1 * 2});
  const hm::TrackMetrics m = hm::evaluate_track(cam, cam, {.clip_length = 60}, nullptr, nullptr, &pw, &gw);
  ASSERT_EQ(m.clips.size(), 1u);
  EXPECT_TRUE(m.has_world);
  EXPECT_NEAR(m.clips[0].values.at(hm::kGa), 0, 1e-12);
  EXPECT_NEAR(m.clips[0].values.at(hm::kW), r * d / std::sqrt(r * r + d * d), 1e-12);
  // A prediction off by a similarity only scores 0.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const hm::Trajectory sim = traj({(1.3 * R * g0).colwise() + Eigen::Vector3d(1, -2, 0.5),
                                   (1.3 * R * g1).colwise() + Eigen::Vector3d(1, -2, 0.5)});
  const hm::TrackMetrics z = hm::evaluate_track(cam, cam, {.clip_length = 60}, nullptr, nullptr, &sim, &gw);
  EXPECT_NEAR(z.clips[0].values.at(hm::kW), 0, 1e-12);
  // Without world joints there is no W-MPJPE, and the summary says so.
  const hm::TrackMetrics none = hm::evaluate_track(cam, cam, {.clip_length = 60});
  EXPECT_FALSE(none.has_world);
  EXPECT_FALSE(none.clips[0].values.count(hm::kW));
  const hm::Summary s = hm::summarize({&m}, 1000.0);
  ASSERT_TRUE(s.means.at(hm::kW).has_value());
  EXPECT_NEAR(*s.means.at(hm::kW), 1000.0 * r * d / std::sqrt(r * r + d * d), 1e-9);
}

// eval's files: world joints from 'world_joints', or from 'cam_T_world' and 'joints'.
TEST(WorldMetrics, EvalFilesGiveWorldJointsEitherWay) {
  test::TempDir tmp;
  const int T = 4, J = 2;
  const auto path = camera_path(T, 8);
  std::vector<float> cam(size_t(T) * J * 3), world(cam.size()), poses;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  for (int f = 0; f < T; ++f) {
    const Eigen::Matrix4d C = inv(path[size_t(f)]);
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) poses.push_back(float(C(r, k)));
    for (int j = 0; j < J; ++j) {
      const Eigen::Vector3d w(u(rng), u(rng), 3 + u(rng));
      const Eigen::Vector3d c = C.topLeftCorner<3, 3>() * w + C.topRightCorner<3, 1>();
      for (int k = 0; k < 3; ++k) cam[(size_t(f) * J + j) * 3 + k] = float(c[k]), world[(size_t(f) * J + j) * 3 + k] = float(w[k]);
    }
  }
  write_npz(tmp / "pred.npz", {{"joints", Array::f32({T, J, 3}, cam)}, {"world_joints", Array::f32({T, J, 3}, world)}});
  write_npz(tmp / "gt.npz", {{"joints", Array::f32({T, J, 3}, cam)}, {"cam_T_world", Array::f32({T, 4, 4}, poses)}});
  const hm::TrackData d = hm::load_track({"right", tmp / "pred.npz", tmp / "gt.npz"});
  ASSERT_TRUE(d.pred_world && d.gt_world);
  // float32 poses and points: the two routes agree to ~1e-6 m on points 3 m away.
  for (size_t i = 0; i < world.size(); ++i) EXPECT_NEAR(d.gt_world->xyz[i], world[i], 2e-6) << i;
  // Ground truth without world joints: no W-MPJPE.
  write_npz(tmp / "gt_cam.npz", {{"joints", Array::f32({T, J, 3}, cam)}});
  EXPECT_FALSE(hm::load_track({"right", tmp / "pred.npz", tmp / "gt_cam.npz"}).gt_world);
  // A pose that is not rigid is named.
  std::vector<float> bad = poses;
  bad[16] = 3;
  write_npz(tmp / "gt_bad.npz", {{"joints", Array::f32({T, J, 3}, cam)}, {"cam_T_world", Array::f32({T, 4, 4}, bad)}});
  const std::string e = test::error_of([&] { hm::load_track({"right", tmp / "pred.npz", tmp / "gt_bad.npz"}); });
  EXPECT_NE(e.find("gt_bad.npz: array 'cam_T_world' frame 1 is not a rigid world -> camera transform"), std::string::npos) << e;
}
