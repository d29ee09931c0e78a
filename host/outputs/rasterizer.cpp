#include "host/outputs/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace haptic {

std::vector<float> vertex_normals(const float* p, int V, const int64_t* faces, int64_t F) {
  std::vector<float> n(size_t(V) * 3, 0.f);
  for (int64_t t = 0; t < F; ++t) {
    const int64_t a = faces[t * 3], b = faces[t * 3 + 1], c = faces[t * 3 + 2];
    const float e1[3] = {p[b * 3] - p[a * 3], p[b * 3 + 1] - p[a * 3 + 1], p[b * 3 + 2] - p[a * 3 + 2]};
    const float e2[3] = {p[c * 3] - p[a * 3], p[c * 3 + 1] - p[a * 3 + 1], p[c * 3 + 2] - p[a * 3 + 2]};
    // The cross product's length is twice the area, which gives the area weighting for free.
    const float cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                         e1[0] * e2[1] - e1[1] * e2[0]};
    for (int64_t v : {a, b, c})
      for (int k = 0; k < 3; ++k) n[v * 3 + k] += cr[k];
  }
  for (int v = 0; v < V; ++v) {
    float* q = &n[size_t(v) * 3];
    const float len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (len > 0) {
      for (int k = 0; k < 3; ++k) q[k] /= len;
    } else {
      q[0] = 0, q[1] = 0, q[2] = 1;
    }
  }
  return n;
}

Rasterizer::Rasterizer(int width, int height) : w_(width), h_(height) {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("rasteriser: size " + std::to_string(width) + "x" +
                                std::to_string(height) + ", expected positive");
  depth_.assign(size_t(w_) * h_, kEmpty);
  color_.assign(size_t(w_) * h_, cv::Vec3f(0, 0, 0));
}

void Rasterizer::clear() {
  std::fill(depth_.begin(), depth_.end(), kEmpty);
  std::fill(color_.begin(), color_.end(), cv::Vec3f(0, 0, 0));
}

void Rasterizer::draw_mesh(const float* xyz, int V, const int64_t* faces, int64_t F,
                           const Projection& proj, const cv::Vec3f& color) {
  const std::vector<float> normals = vertex_normals(xyz, V, faces, F);
  struct Screen {
    float u, v, z;
  };
  std::vector<Screen> s(V);
  for (int i = 0; i < V; ++i) {
    const float X = xyz[i * 3], Y = xyz[i * 3 + 1], Z = xyz[i * 3 + 2];
    if (proj.orthographic)
      s[i] = {proj.f * X + proj.cx, proj.f * Y + proj.cy, Z};
    else
      s[i] = {proj.f * X / Z + proj.cx, proj.f * Y / Z + proj.cy, Z};
  }
  // Two passes over the triangles: the first finds, per pixel, the nearest fragment of this
  // mesh (the depth test alone), the second shades only those winners. Shading (normal, light)
  // is most of a fragment's cost, and a hand seen from the camera covers most pixels 2-4 times,
  // so each pixel is shaded once instead of once per fragment that passes the test at its turn.
  // The winner is the fragment the one-pass loop would have left last (the first of equal
  // depths, by the strict test), computed with the same arithmetic: the pixels are the same.
  ++generation_;
  if (winner_.size() != depth_.size()) winner_.assign(depth_.size(), {0, 0});
  for (int pass = 0; pass < 2; ++pass)
    for (int64_t t = 0; t < F; ++t) {
      const int64_t id[3] = {faces[t * 3], faces[t * 3 + 1], faces[t * 3 + 2]};
      const Screen& a = s[id[0]];
      const Screen& b = s[id[1]];
      const Screen& c = s[id[2]];
      if (!proj.orthographic && (a.z <= kNearPlane || b.z <= kNearPlane || c.z <= kNearPlane))
        continue;
      const float area = (b.u - a.u) * (c.v - a.v) - (b.v - a.v) * (c.u - a.u);
      if (!(std::abs(area) > 1e-12f)) continue;  // degenerate or NaN
      // Clamped as floats first: a vertex just past the near plane can project far outside.
      const auto lo = [](float v, int n) { return int(std::ceil(std::clamp(v, -1.f, float(n)))); };
      const auto hi = [](float v, int n) { return int(std::floor(std::clamp(v, -1.f, float(n)))); };
      const int x0 = std::max(0, lo(std::min({a.u, b.u, c.u}), w_));
      const int x1 = std::min(w_ - 1, hi(std::max({a.u, b.u, c.u}), w_));
      const int y0 = std::max(0, lo(std::min({a.v, b.v, c.v}), h_));
      const int y1 = std::min(h_ - 1, hi(std::max({a.v, b.v, c.v}), h_));
      if (x0 > x1 || y0 > y1) continue;
      const float inv_area = 1.f / area;
      // Perspective-correct interpolation weighs the screen-space barycentrics by 1/Z.
      const float iz[3] = {proj.orthographic ? 1.f : 1.f / a.z, proj.orthographic ? 1.f : 1.f / b.z,
                           proj.orthographic ? 1.f : 1.f / c.z};
      for (int y = y0; y <= y1; ++y) {
        // The row's span inside the triangle: each barycentric is linear in x on a row, w = A + B x,
        // so w >= 0 bounds x on one side. Widened by a pixel for rounding, the exact test below
        // still decides every pixel; the span only skips the bounding box's empty parts, which
        // for long thin triangles (a hand's spikes from random weights, an edge-on finger) are
        // most of it.
        int xs = x0, xe = x1;
        {
          const float py = float(y);
          const float A0 = (b.u * (c.v - py) - (b.v - py) * c.u) * inv_area, B0 = (b.v - c.v) * inv_area;
          const float A1 = (c.u * (a.v - py) - (c.v - py) * a.u) * inv_area, B1 = (c.v - a.v) * inv_area;
          const float A[3] = {A0, A1, 1.f - A0 - A1}, B[3] = {B0, B1, -B0 - B1};
          for (int k = 0; k < 3; ++k) {
            if (!(std::abs(B[k]) > 1e-30f)) continue;
            const float root = -A[k] / B[k];
            if (!std::isfinite(root)) continue;
            const float r = std::clamp(root, float(x0) - 2.f, float(x1) + 2.f);
            if (B[k] > 0) xs = std::max(xs, int(std::floor(r)) - 1);
            else xe = std::min(xe, int(std::ceil(r)) + 1);
          }
        }
        for (int x = xs; x <= xe; ++x) {
          const size_t pix = size_t(y) * w_ + x;
          if (pass == 1 && (winner_[pix].generation != generation_ || winner_[pix].triangle != t)) continue;
          const float px = float(x), py = float(y);
          // Barycentrics from signed sub-areas; dividing by the signed area makes either winding
          // come out positive inside.
          const float w0 = ((b.u - px) * (c.v - py) - (b.v - py) * (c.u - px)) * inv_area;
          const float w1 = ((c.u - px) * (a.v - py) - (c.v - py) * (a.u - px)) * inv_area;
          const float w2 = 1.f - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const float q0 = w0 * iz[0], q1 = w1 * iz[1], q2 = w2 * iz[2];
          const float qs = q0 + q1 + q2;
          const float Z = proj.orthographic ? w0 * a.z + w1 * b.z + w2 * c.z : 1.f / qs;
          if (pass == 0) {
            float& zbuf = depth_[pix];
            if (!(Z < zbuf)) continue;
            zbuf = Z;
            winner_[pix] = {generation_, t};
            continue;
          }
          const float b0 = q0 / qs, b1 = q1 / qs, b2 = q2 / qs;
          float n[3];
          for (int k = 0; k < 3; ++k)
            n[k] = b0 * normals[id[0] * 3 + k] + b1 * normals[id[1] * 3 + k] +
                   b2 * normals[id[2] * 3 + k];
          const float nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
          // A headlight: the direction towards the viewer (for perspective, from the point).
          float l[3];
          if (proj.orthographic) {
            l[0] = 0, l[1] = 0, l[2] = -1;
          } else {
            const float X = (px - proj.cx) * Z / proj.f, Y = (py - proj.cy) * Z / proj.f;
            const float ll = std::sqrt(X * X + Y * Y + Z * Z);
            l[0] = -X / ll, l[1] = -Y / ll, l[2] = -Z / ll;
          }
          const float lambert =
              nl > 0 ? std::abs(n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) / nl : 0.f;
          color_[pix] = color * (kAmbient + kDiffuse * lambert);
        }
      }
    }
}

void Rasterizer::composite(cv::Mat& bgr, float alpha) const {
  if (bgr.type() != CV_8UC3 || bgr.cols != w_ || bgr.rows != h_)
    throw std::invalid_argument("rasteriser: composite onto a " + std::to_string(bgr.cols) + "x" +
                                std::to_string(bgr.rows) + " image of type " +
                                std::to_string(bgr.type()) + ", expected " + std::to_string(w_) +
                                "x" + std::to_string(h_) + " CV_8UC3");
  for (int y = 0; y < h_; ++y) {
    auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < w_; ++x) {
      if (!covered(x, y)) continue;
      const cv::Vec3f& c = color_[size_t(y) * w_ + x];
      for (int k = 0; k < 3; ++k)
        row[x][k] = cv::saturate_cast<uint8_t>(alpha * c[k] + (1.f - alpha) * row[x][k]);
    }
  }
}

}  // namespace haptic
