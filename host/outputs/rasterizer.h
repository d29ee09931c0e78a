#pragma once
// A small CPU triangle rasteriser for the overlay and side-view videos: z-buffer, smooth
// (per-vertex normal) Lambert shading plus ambient, lit from the viewer, two-sided so that a
// mesh seen from behind is still shaded. Points are already in the viewing camera's frame
// (x right, y down, z forward, metres). Pixel centres are at integer coordinates (OpenCV's
// convention, the same as u = f X / Z + c_x).
//
// Meshes are drawn into the rasteriser's own colour and depth buffers, so several meshes share
// one depth test; composite() then blends the covered pixels over a BGR frame.
#include <opencv2/core.hpp>

#include <cstdint>
#include <limits>
#include <vector>

namespace haptic {

struct Projection {
  // Perspective: u = f X / Z + cx, v = f Y / Z + cy (one focal for both axes, as the official
  // code uses f_x for both). Orthographic: u = f X + cx, v = f Y + cy, f in pixels per metre.
  bool orthographic = false;
  float f = 1, cx = 0, cy = 0;
};

// Triangles with a vertex nearer than this (perspective) are dropped rather than clipped.
constexpr float kNearPlane = 1e-3f;

class Rasterizer {
 public:
  Rasterizer(int width, int height);

  int width() const { return w_; }
  int height() const { return h_; }

  // Empties the colour and depth buffers.
  void clear();

  // xyz: V points; faces: F triangles of vertex ids; color: BGR in 0..255.
  void draw_mesh(const float* xyz, int V, const int64_t* faces, int64_t F, const Projection& proj,
                 const cv::Vec3f& color_bgr);

  // Blends every covered pixel over `bgr` (CV_8UC3, the rasteriser's size):
  // out = alpha * mesh + (1 - alpha) * frame.
  void composite(cv::Mat& bgr, float alpha) const;

  // Depth (Z) of the nearest surface at a pixel, +inf where nothing was drawn.
  float depth_at(int x, int y) const { return depth_[size_t(y) * w_ + x]; }
  bool covered(int x, int y) const { return depth_at(x, y) < kEmpty; }
  cv::Vec3f color_at(int x, int y) const { return color_[size_t(y) * w_ + x]; }

  // Shading constants: colour * (ambient + diffuse * |n . l|).
  static constexpr float kAmbient = 0.35f, kDiffuse = 0.65f;

 private:
  static constexpr float kEmpty = std::numeric_limits<float>::infinity();
  int w_, h_;
  std::vector<float> depth_;
  std::vector<cv::Vec3f> color_;
  // Per pixel, the triangle of the current draw_mesh call that is nearest there (valid when
  // its generation is the call's), so the shading pass shades each pixel once.
  struct Winner {
    uint64_t generation = 0;
    int64_t triangle = 0;
  };
  std::vector<Winner> winner_;
  uint64_t generation_ = 0;
};

// Area-weighted vertex normals of a triangle mesh, unit length; a vertex no triangle uses (or
// only degenerate ones) gets +z, since glTF requires every normal to be a unit vector.
std::vector<float> vertex_normals(const float* xyz, int V, const int64_t* faces, int64_t F);

}  // namespace haptic
