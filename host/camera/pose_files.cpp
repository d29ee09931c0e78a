#include "host/camera/pose_files.h"

#include "host/json_text.h"
#include "model/io/array.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <Eigen/LU>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace haptic {

namespace {

namespace fs = std::filesystem;
using Pose = std::optional<Eigen::Matrix4d>;

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError("--camera-poses " + path + ": cannot be opened (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// Lines without their end, numbered from 1.
std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(l);
  }
  return lines;
}

bool blank_or_comment(const std::string& l) {
  const size_t b = l.find_first_not_of(" \t");
  return b == std::string::npos || l[b] == '#';
}

// Whitespace-separated tokens.
std::vector<std::string> tokens(const std::string& l) {
  std::vector<std::string> t;
  std::istringstream in(l);
  std::string s;
  while (in >> s) t.push_back(s);
  return t;
}

// A finite number, or an error naming the place and the field.
double number(const std::string& s, const std::string& where, const char* field) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw InputError(where + ": " + field + " '" + s + "' is not a finite number");
  return v;
}

// A unit quaternion (w, x, y, z) checked and normalised.
Eigen::Matrix3d quaternion_rotation(double w, double x, double y, double z, const std::string& where) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (!(std::abs(n - 1.0) <= kQuaternionNormTolerance))
    throw InputError(where + ": quaternion (" + num(w) + ", " + num(x) + ", " + num(y) + ", " + num(z) +
                     ") has norm " + num(n) + ", expected a unit quaternion (norm 1 within " +
                     num(kQuaternionNormTolerance) + ")");
  return Eigen::Quaterniond(w / n, x / n, y / n, z / n).toRotationMatrix();
}

// A 4x4 world -> camera matrix checked and its rotation projected onto SO(3).
Eigen::Matrix4d rigid(const Eigen::Matrix4d& m, const std::string& where) {
  const Eigen::Vector4d last = m.row(3).transpose();
  if ((last - Eigen::Vector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw InputError(where + ": last row is (" + num(last[0]) + ", " + num(last[1]) + ", " + num(last[2]) + ", " +
                     num(last[3]) + "), expected (0, 0, 0, 1) of a rigid transform");
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(off <= kOrthonormalTolerance))
    throw InputError(where + ": the rotation (top-left 3x3) is not orthonormal: max |R^T R - I| = " + num(off) +
                     ", expected at most " + num(kOrthonormalTolerance) + " (a rotation without scale or shear)");
  if (!(R.determinant() > 0))
    throw InputError(where + ": the rotation (top-left 3x3) has determinant " + num(R.determinant()) +
                     ", expected +1 (a reflection is not a camera pose)");
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  out.topLeftCorner<3, 3>() = svd.matrixU() * svd.matrixV().transpose();
  out.topRightCorner<3, 1>() = m.topRightCorner<3, 1>();
  return out;
}

Eigen::Matrix4d from_rt(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = R;
  m.topRightCorner<3, 1>() = t;
  return m;
}

Eigen::Matrix4d inverse_rigid(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  return from_rt(R.transpose(), -R.transpose() * m.topRightCorner<3, 1>());
}

CameraTrajectory finish(const std::vector<Pose>& poses, const std::string& path, const char* source) {
  CameraTrajectory c = fill_pose_gaps(poses, path);
  c.source = source;
  c.file = path;
  return c;
}

std::string lower(std::string s) {
  for (char& ch : s) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

void check_scale(double scale, const std::string& path) {
  if (!(std::isfinite(scale) && scale > 0))
    throw InputError("--camera-poses-scale " + num(scale) + " for " + path + ": expected metres per unit > 0");
}

}  // namespace

CameraTrajectory fill_pose_gaps(const std::vector<Pose>& poses, const std::string& where) {
  const int64_t n = int64_t(poses.size());
  std::vector<int64_t> given;
  for (int64_t f = 0; f < n; ++f)
    if (poses[size_t(f)]) given.push_back(f);
  if (given.empty()) throw InputError(where + ": no pose matches any of the video's " + std::to_string(n) + " frames");
  CameraTrajectory c;
  c.cam_T_world.resize(size_t(n));
  c.support.assign(size_t(n), -1);
  c.filled.assign(size_t(n), 0);
  size_t next = 0;  // index into `given` of the first given frame >= f
  for (int64_t f = 0; f < n; ++f) {
    while (next < given.size() && given[next] < f) ++next;
    if (poses[size_t(f)]) {
      c.cam_T_world[size_t(f)] = *poses[size_t(f)];
      continue;
    }
    c.filled[size_t(f)] = 1;
    if (next == 0) {
      c.cam_T_world[size_t(f)] = *poses[size_t(given.front())];
    } else if (next == given.size()) {
      c.cam_T_world[size_t(f)] = *poses[size_t(given.back())];
    } else {
      // The camera's pose in the world is what moves smoothly: slerp its orientation and move
      // its centre linearly, then invert back to world -> camera.
      const int64_t a = given[next - 1], b = given[next];
      const double s = double(f - a) / double(b - a);
      const Eigen::Matrix4d wa = inverse_rigid(*poses[size_t(a)]), wb = inverse_rigid(*poses[size_t(b)]);
      const Eigen::Quaterniond qa(Eigen::Matrix3d(wa.topLeftCorner<3, 3>())),
          qb(Eigen::Matrix3d(wb.topLeftCorner<3, 3>()));
      const Eigen::Vector3d ca = wa.topRightCorner<3, 1>(), cb = wb.topRightCorner<3, 1>();
      const Eigen::Matrix4d w = from_rt(qa.slerp(s, qb).toRotationMatrix(), (1 - s) * ca + s * cb);
      c.cam_T_world[size_t(f)] = inverse_rigid(w);
    }
  }
  return c;
}

CameraTrajectory read_tum(const std::string& path, const PoseFrames& v, TumMatch match, double scale,
                          std::optional<double> t0_given) {
  check_scale(scale, path);
  const std::vector<std::string> lines = split_lines(read_text(path));
  struct Row {
    double t;
    Eigen::Matrix4d cam_T_world;
    size_t line;
  };
  std::vector<Row> rows;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (blank_or_comment(lines[i])) continue;
    const std::string where = path + " line " + std::to_string(i + 1);
    const auto tok = tokens(lines[i]);
    if (tok.size() != 8)
      throw InputError(where + ": " + std::to_string(tok.size()) +
                       " values, expected 8 (TUM: timestamp tx ty tz qx qy qz qw)");
    static const char* names[8] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    double x[8];
    for (int k = 0; k < 8; ++k) x[k] = number(tok[size_t(k)], where, names[k]);
    // TUM stores the camera in the world: world_T_cam; ours is its inverse.
    const Eigen::Matrix3d R = quaternion_rotation(x[7], x[4], x[5], x[6], where);
    const Eigen::Matrix4d world_T_cam = from_rt(R, scale * Eigen::Vector3d(x[1], x[2], x[3]));
    if (!rows.empty() && !(x[0] > rows.back().t))
      throw InputError(where + ": timestamp " + num(x[0]) + " is not after line " +
                       std::to_string(rows.back().line) + "'s " + num(rows.back().t) +
                       ", expected strictly increasing timestamps");
    rows.push_back({x[0], inverse_rigid(world_T_cam), i + 1});
  }
  const int64_t n = v.frames;
  std::vector<Pose> poses(static_cast<size_t>(n));
  if (match == TumMatch::Index) {
    if (int64_t(rows.size()) != n)
      throw InputError(path + ": " + std::to_string(rows.size()) + " poses for a video of " + std::to_string(n) +
                       " frames, expected one line per frame (--camera-poses-match index; "
                       "--camera-poses-match time matches by timestamp and fills gaps)");
    for (int64_t f = 0; f < n; ++f) poses[size_t(f)] = rows[size_t(f)].cam_T_world;
  } else {
    if (!(v.fps > 0)) throw InputError(path + ": matching poses by time needs the video's frame rate, which is unknown");
    if (rows.empty()) throw InputError(path + ": no poses (expected lines `timestamp tx ty tz qx qy qz qw`)");
    // Frame f is at t0 + f / fps; the nearest pose within half a frame is its pose.
    if (t0_given && !std::isfinite(*t0_given))
      throw InputError("--camera-poses-t0 " + num(*t0_given) + " for " + path + ": expected a finite timestamp");
    const double t0 = t0_given ? *t0_given : rows.front().t, half = 0.5 / v.fps;
    size_t r = 0;
    for (int64_t f = 0; f < n; ++f) {
      const double tf = t0 + double(f) / v.fps;
      while (r + 1 < rows.size() && rows[r + 1].t <= tf) ++r;
      size_t best = r;
      if (r + 1 < rows.size() && std::abs(rows[r + 1].t - tf) < std::abs(rows[r].t - tf)) best = r + 1;
      if (std::abs(rows[best].t - tf) <= half) poses[size_t(f)] = rows[best].cam_T_world;
    }
  }
  return finish(poses, path, "tum");
}

CameraTrajectory read_colmap_images(const std::string& path, const PoseFrames& v, double scale) {
  check_scale(scale, path);
  const std::vector<std::string> lines = split_lines(read_text(path));
  struct Row {
    std::string name;
    Eigen::Matrix4d cam_T_world;
    size_t line;
  };
  std::vector<Row> rows;
  bool points_line = false;  // every image line is followed by its 2D points' line
  for (size_t i = 0; i < lines.size(); ++i) {
    if (points_line) {
      // COLMAP writes two lines per image: this one holds its 2D points as (X, Y, POINT3D_ID)
      // triples of numbers, or is empty. A file without them would lose every second image.
      points_line = false;
      const auto tok = tokens(lines[i]);
      bool numbers = tok.size() % 3 == 0;
      for (const auto& t : tok) {
        char* end = nullptr;
        std::strtod(t.c_str(), &end);
        numbers = numbers && *end == '\0';
      }
      if (!numbers)
        throw InputError(path + " line " + std::to_string(i + 1) + ": expected the 2D points of the image on line " +
                         std::to_string(i) + " (X Y POINT3D_ID triples, or an empty line), as COLMAP writes "
                         "two lines per image");
      continue;
    }
    if (blank_or_comment(lines[i])) continue;
    const std::string where = path + " line " + std::to_string(i + 1);
    const auto tok = tokens(lines[i]);
    if (tok.size() < 10)
      throw InputError(where + ": " + std::to_string(tok.size()) +
                       " values, expected 10 (COLMAP images.txt: IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME)");
    static const char* names[7] = {"QW", "QX", "QY", "QZ", "TX", "TY", "TZ"};
    double x[7];
    for (int k = 0; k < 7; ++k) x[k] = number(tok[size_t(k) + 1], where, names[k]);
    const Eigen::Matrix3d R = quaternion_rotation(x[0], x[1], x[2], x[3], where);
    // NAME may hold spaces: everything after CAMERA_ID.
    std::string name = tok[9];
    for (size_t k = 10; k < tok.size(); ++k) name += " " + tok[k];
    rows.push_back({name, from_rt(R, scale * Eigen::Vector3d(x[4], x[5], x[6])), i + 1});
    points_line = true;
  }
  if (rows.empty()) throw InputError(path + ": no images (expected COLMAP images.txt lines `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`)");
  const int64_t n = v.frames;
  std::vector<Pose> poses(static_cast<size_t>(n));
  std::vector<size_t> from_line(static_cast<size_t>(n), 0);
  const auto place = [&](const Row& r, int64_t f, const std::string& rule) {
    const std::string where = path + " line " + std::to_string(r.line);
    if (f < 0 || f >= n)
      throw InputError(where + ": image '" + r.name + "' is frame " + std::to_string(f) + " (" + rule +
                       "), expected 0.." + std::to_string(n - 1) + " for a video of " + std::to_string(n) + " frames");
    if (poses[size_t(f)])
      throw InputError(where + ": image '" + r.name + "' is frame " + std::to_string(f) + ", which line " +
                       std::to_string(from_line[size_t(f)]) + " already gave a pose");
    poses[size_t(f)] = r.cam_T_world;
    from_line[size_t(f)] = r.line;
  };
  if (!v.images.empty()) {
    std::map<std::string, int64_t> by_name;
    for (size_t f = 0; f < v.images.size(); ++f) by_name[fs::path(v.images[f]).filename().string()] = int64_t(f);
    for (const Row& r : rows) {
      const std::string base = fs::path(r.name).filename().string();
      auto it = by_name.find(base);
      if (it == by_name.end())
        throw InputError(path + " line " + std::to_string(r.line) + ": image '" + r.name +
                         "' is not one of the video folder's " + std::to_string(v.images.size()) +
                         " images (matched by file name, e.g. '" +
                         fs::path(v.images.front()).filename().string() + "')");
      place(r, it->second, "by file name");
    }
  } else {
    // The last run of digits in each name is its frame number.
    std::vector<int64_t> number_of(rows.size());
    bool zero_based = false;
    for (size_t k = 0; k < rows.size(); ++k) {
      const std::string stem = fs::path(rows[k].name).stem().string();
      const size_t e = stem.find_last_of("0123456789");
      if (e == std::string::npos)
        throw InputError(path + " line " + std::to_string(rows[k].line) + ": image name '" + rows[k].name +
                         "' holds no frame number (the video is a file, so names are matched by the number "
                         "in them, e.g. frame_00001.png for frame 0)");
      size_t b = e;
      while (b > 0 && std::isdigit(static_cast<unsigned char>(stem[b - 1]))) --b;
      number_of[k] = std::stoll(stem.substr(b, e - b + 1));
      zero_based = zero_based || number_of[k] == 0;
    }
    const std::string rule = zero_based ? "numbered from 0, since some name has the number 0"
                                        : "numbered from 1, as ffmpeg numbers extracted frames";
    for (size_t k = 0; k < rows.size(); ++k) place(rows[k], number_of[k] - (zero_based ? 0 : 1), rule);
  }
  return finish(poses, path, "colmap");
}

CameraTrajectory read_pose_json(const std::string& path, const PoseFrames& v, double scale) {
  check_scale(scale, path);
  nlohmann::json j = parse_json_text(read_text(path), path);
  std::string key = "";
  if (j.is_object()) {
    if (!j.contains("cam_T_world"))
      throw InputError(path + ": an object without 'cam_T_world', expected a list of 4x4 world -> camera matrices "
                              "or {\"cam_T_world\": [...]}");
    j = j["cam_T_world"];
    key = "cam_T_world";
  }
  const std::string list = key.empty() ? std::string("the list") : "'" + key + "'";
  if (!j.is_array()) throw InputError(path + ": " + list + " is not a list, expected one 4x4 world -> camera matrix per frame");
  const int64_t n = v.frames;
  if (int64_t(j.size()) != n)
    throw InputError(path + ": " + list + " holds " + std::to_string(j.size()) + " poses for a video of " +
                     std::to_string(n) + " frames, expected one per frame (null for a frame without a pose)");
  std::vector<Pose> poses(static_cast<size_t>(n));
  for (int64_t f = 0; f < n; ++f) {
    const auto& e = j[size_t(f)];
    const std::string where = path + ": " + (key.empty() ? "" : key) + "[" + std::to_string(f) + "]";
    if (e.is_null()) continue;
    Eigen::Matrix4d m;
    bool ok = e.is_array() && e.size() == 4;
    for (int r = 0; ok && r < 4; ++r) {
      ok = e[size_t(r)].is_array() && e[size_t(r)].size() == 4;
      for (int c = 0; ok && c < 4; ++c) {
        const auto& x = e[size_t(r)][size_t(c)];
        ok = x.is_number() && std::isfinite(x.get<double>());
        if (ok) m(r, c) = x.get<double>();
      }
    }
    if (!ok) throw InputError(where + ": expected a 4x4 matrix of finite numbers (4 rows of 4) or null, got " + e.dump().substr(0, 80));
    m.topRightCorner<3, 1>() *= scale;
    poses[size_t(f)] = rigid(m, where);
  }
  return finish(poses, path, "json");
}

PoseFormat detect_pose_format(const std::string& path) {
  const fs::path p(path);
  const std::string ext = lower(p.extension().string());
  if (ext == ".json") return PoseFormat::Json;
  if (lower(p.filename().string()) == "images.txt") return PoseFormat::Colmap;
  // COLMAP writes a header naming its own format.
  std::ifstream f(path);
  std::string l;
  for (int i = 0; i < 4 && std::getline(f, l); ++i)
    if (l.find("IMAGE_ID, QW, QX, QY, QZ") != std::string::npos) return PoseFormat::Colmap;
  return PoseFormat::Tum;
}

CameraTrajectory read_camera_poses(const std::string& path, const PoseFrames& v, const PoseFileOptions& o) {
  const PoseFormat fmt = o.format == PoseFormat::Auto ? detect_pose_format(path) : o.format;
  switch (fmt) {
    case PoseFormat::Json: return read_pose_json(path, v, o.scale);
    case PoseFormat::Colmap: return read_colmap_images(path, v, o.scale);
    default: return read_tum(path, v, o.tum_match, o.scale, o.tum_t0);
  }
}

}  // namespace haptic
