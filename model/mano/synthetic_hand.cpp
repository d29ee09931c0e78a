#include "model/mano/synthetic_hand.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace haptic {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kV = 778, kF = 1538, kJ = 16, kBetas = 10;
constexpr int kSurfaceV = kV - kSyntheticHandSpareVertices;  // F = 2V - 4 for a closed sphere
constexpr int kFingerRing = 10;   // vertices per finger ring
constexpr int kFingerRings = 9;   // rings per finger (6 along the shaft, 3 rounding the tip)
constexpr int kPalmRing = 34;     // = 8h + 2 with h = 4 segments per finger side at the knuckles
constexpr int kKnuckleH = 4;
const int kParents[kJ] = {-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14};
const int kTipIds[5] = {744, 320, 443, 554, 671};  // thumb, index, middle, ring, pinky

struct V3 {
  double x = 0, y = 0, z = 0;
};
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double norm(V3 a) { return std::sqrt(dot(a, a)); }
V3 normalize(V3 a) { return a * (1.0 / norm(a)); }
V3 lerp(V3 a, V3 b, double t) { return a + (b - a) * t; }
double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// splitmix64: the same numbers on every platform and standard library.
struct Rng {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }
  double normal() {
    double u1 = std::max(uniform(), 1e-300), u2 = uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
  // A proportion jitter of about `rel`, never more than twice it.
  double jitter(double rel) { return 1.0 + rel * std::clamp(normal(), -2.0, 2.0); }
};

// A ring's placement: centre c, travel direction t, cross-section axes u, w with u × w = t, so
// a ring listed with increasing angle from u towards w runs counter-clockwise around t.
struct Frame {
  V3 c, t, u, w;
};

Frame make_frame(V3 c, V3 t) {
  t = normalize(t);
  V3 u = normalize(cross(V3{0, 0, 1}, t));
  return {c, t, u, cross(t, u)};
}

struct Mesh {
  std::vector<V3> p;
  std::vector<std::array<int, 3>> f;

  int add(V3 q) {
    p.push_back(q);
    return static_cast<int>(p.size()) - 1;
  }

  // Superellipse cross-section (exponent 2 = ellipse; larger is boxier); `shear` moves each
  // vertex along t in proportion to its offset along u, tilting the ring's plane.
  std::vector<int> ring(const Frame& fr, double ru, double rw, int n, double expo = 2.0,
                        double shear = 0.0) {
    std::vector<int> r(n);
    for (int k = 0; k < n; ++k) {
      double th = 2 * kPi * k / n, c = std::cos(th), s = std::sin(th);
      double cu = std::copysign(std::pow(std::abs(c), 2.0 / expo), c);
      double sw = std::copysign(std::pow(std::abs(s), 2.0 / expo), s);
      r[k] = add(fr.c + fr.u * (ru * cu) + fr.w * (rw * sw) + fr.t * (shear * ru * cu));
    }
    return r;
  }

  V3 centroid(const std::vector<int>& L) const {
    V3 c;
    for (int i : L) c = c + p[i];
    return c * (1.0 / L.size());
  }

  // Triangulates the band between loop A and loop B (B further along the frame's t, both
  // counter-clockwise around it), any sizes: walking both loops by angle gives |A| + |B|
  // triangles, every loop edge used once, A's edges forwards and B's backwards, so the band
  // closes up with whatever comes before A and after B.
  void stitch(const std::vector<int>& A, const std::vector<int>& B, const Frame& fr) {
    const V3 c = (centroid(A) + centroid(B)) * 0.5;
    auto walk = [&](const std::vector<int>& L, int& start) {
      const int n = static_cast<int>(L.size());
      std::vector<double> raw(n);
      for (int k = 0; k < n; ++k) {
        V3 d = p[L[k]] - c;
        double a = std::atan2(dot(d, fr.w), dot(d, fr.u));
        raw[k] = a < 0 ? a + 2 * kPi : a;
      }
      start = static_cast<int>(std::min_element(raw.begin(), raw.end()) - raw.begin());
      std::vector<double> phi(n + 1);
      phi[0] = raw[start];
      for (int k = 1; k <= n; ++k) {
        double d = raw[(start + k) % n] - raw[(start + k - 1) % n];
        while (d <= -kPi) d += 2 * kPi;
        while (d > kPi) d -= 2 * kPi;
        phi[k] = phi[k - 1] + d;
      }
      return phi;
    };
    int sa = 0, sb = 0;
    const std::vector<double> pa = walk(A, sa), pb = walk(B, sb);
    const int m = static_cast<int>(A.size()), n = static_cast<int>(B.size());
    int i = 0, j = 0;
    while (i < m || j < n) {
      const int ai = A[(sa + i) % m], an = A[(sa + i + 1) % m];
      const int bj = B[(sb + j) % n], bn = B[(sb + j + 1) % n];
      const bool advance_a = j == n || (i < m && pa[i + 1] <= pb[j + 1]);
      if (advance_a) {
        f.push_back({ai, an, bj});
        ++i;
      } else {
        f.push_back({ai, bn, bj});
        ++j;
      }
    }
  }

  void cap_tip(const std::vector<int>& L, int tip) {
    for (size_t k = 0; k < L.size(); ++k) f.push_back({L[k], L[(k + 1) % L.size()], tip});
  }
  void cap_base(const std::vector<int>& L, int centre) {
    for (size_t k = 0; k < L.size(); ++k) f.push_back({L[(k + 1) % L.size()], L[k], centre});
  }
};

// A finger's bone chain: three joints and the apex of the tip, each segment with its own
// direction (yaw in the palm plane, pitch towards the palm, which faces -z).
struct Finger {
  int joint0;            // MANO index of its first joint
  V3 pts[4];             // joints 0..2, apex
  double r0, r1, flat;   // radius at the base and tip, thickness / width
  double s[4];           // arc length of each point from pts[0]

  V3 dir(int k) const { return normalize(pts[k + 1] - pts[k]); }
  V3 at(double q) const {
    for (int k = 0; k < 3; ++k)
      if (q <= s[k + 1] || k == 2) return pts[k] + dir(k) * (q - s[k]);
    return pts[3];
  }
  // Direction blended over a few millimetres around each joint so rings do not cross.
  V3 tangent(double q) const {
    V3 t = dir(0);
    for (int k = 1; k < 3; ++k) t = lerp(t, dir(k), smoothstep((q - s[k] + 0.004) / 0.008));
    return normalize(t);
  }
  double radius(double q) const {
    double r = r0 + (r1 - r0) * std::clamp(q / s[3], 0.0, 1.0);
    for (int k = 1; k < 3; ++k) r *= 1.0 + 0.06 * std::exp(-std::pow((q - s[k]) / 0.005, 2));
    return r;
  }
};

Finger make_finger(int joint0, V3 base, double yaw_deg, const double pitch_deg[3],
                   const double len[3], double r0, double r1, double flat) {
  Finger f{};
  f.joint0 = joint0;
  f.pts[0] = base;
  double yaw = yaw_deg * kPi / 180;
  for (int k = 0; k < 3; ++k) {
    double pitch = pitch_deg[k] * kPi / 180;
    V3 d{std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch)};
    f.pts[k + 1] = f.pts[k] + d * len[k];
  }
  f.s[0] = 0;
  for (int k = 0; k < 3; ++k) f.s[k + 1] = f.s[k] + len[k];
  f.r0 = r0;
  f.r1 = r1;
  f.flat = flat;
  return f;
}

// Rings from arc length `q0` to the rounded tip, stitched to `base_loop`; returns the tip vertex.
int build_finger(Mesh& m, const Finger& fg, const std::vector<int>& base_loop, double q0) {
  const double S = fg.s[3], rc = fg.r1;
  std::vector<int> prev = base_loop;
  const int shaft = kFingerRings - 3;
  const double cap_deg[3] = {32, 57, 78};
  for (int k = 0; k < kFingerRings; ++k) {
    double q, r;
    if (k < shaft) {
      q = q0 + (S - rc - q0) * k / (shaft - 1);
      r = fg.radius(q);
    } else {
      double phi = cap_deg[k - shaft] * kPi / 180;
      q = S - rc + rc * std::sin(phi);
      r = rc * std::cos(phi);
    }
    Frame fr = make_frame(fg.at(q), fg.tangent(q));
    std::vector<int> cur = m.ring(fr, r, r * fg.flat, kFingerRing);
    m.stitch(prev, cur, fr);
    prev = cur;
  }
  int tip = m.add(fg.pts[3]);
  m.cap_tip(prev, tip);
  return tip;
}

double seg_dist2(V3 p, V3 a, V3 b) {
  V3 ab = b - a;
  double t = std::clamp(dot(p - a, ab) / std::max(dot(ab, ab), 1e-30), 0.0, 1.0);
  V3 d = p - (a + ab * t);
  return dot(d, d);
}

// Solves the 4x4 system M x = r in place (Gaussian elimination with partial pivoting).
bool solve4(double M[4][4], double r[4]) {
  for (int c = 0; c < 4; ++c) {
    int piv = c;
    for (int i = c + 1; i < 4; ++i)
      if (std::abs(M[i][c]) > std::abs(M[piv][c])) piv = i;
    if (std::abs(M[piv][c]) < 1e-300) return false;
    std::swap(M[c], M[piv]);
    std::swap(r[c], r[piv]);
    for (int i = c + 1; i < 4; ++i) {
      double f = M[i][c] / M[c][c];
      for (int k = c; k < 4; ++k) M[i][k] -= f * M[c][k];
      r[i] -= f * r[c];
    }
  }
  for (int c = 3; c >= 0; --c) {
    for (int k = c + 1; k < 4; ++k) r[c] -= M[c][k] * r[k];
    r[c] /= M[c][c];
  }
  return true;
}

// Weights over nearby surface vertices that sum to 1 and reproduce `target` exactly: Gaussian
// weights by distance, then the smallest change that satisfies the four linear constraints
// (sum and the three coordinates). Vertices whose weight would turn negative leave the support
// and the rest is solved again, so every weight ends up non-negative.
std::vector<std::pair<int, double>> regress_point(const std::vector<V3>& pts, int n_surface,
                                                  V3 target) {
  std::vector<int> order(n_surface);
  std::iota(order.begin(), order.end(), 0);
  auto d2 = [&](int a) { return dot(pts[a] - target, pts[a] - target); };
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return d2(a) != d2(b) ? d2(a) < d2(b) : a < b;
  });
  const int k = 40;
  const double sig = std::sqrt(d2(order[k / 2]));
  std::vector<int> sup(order.begin(), order.begin() + k);
  std::vector<std::pair<int, double>> out;
  for (int iter = 0; iter < 40; ++iter) {
    std::vector<double> w(sup.size());
    double sum = 0;
    for (size_t i = 0; i < sup.size(); ++i) sum += w[i] = std::exp(-d2(sup[i]) / (2 * sig * sig));
    for (double& x : w) x /= sum;
    // Coordinates centred on the target for conditioning, so the goal is (0, 0, 0, 1);
    // w += Cᵀ λ with (C Cᵀ) λ = goal - C w, rows of C being (x, y, z, 1).
    double M[4][4] = {}, r[4] = {0, 0, 0, 1};
    for (size_t i = 0; i < sup.size(); ++i) {
      V3 q = pts[sup[i]] - target;
      double c[4] = {q.x, q.y, q.z, 1.0};
      for (int a = 0; a < 4; ++a) {
        for (int b = 0; b < 4; ++b) M[a][b] += c[a] * c[b];
        r[a] -= c[a] * w[i];
      }
    }
    if (!solve4(M, r)) break;
    out.clear();
    std::vector<int> keep;
    for (size_t i = 0; i < sup.size(); ++i) {
      V3 q = pts[sup[i]] - target;
      double wi = w[i] + r[0] * q.x + r[1] * q.y + r[2] * q.z + r[3];
      out.emplace_back(sup[i], wi);
      if (wi > 0) keep.push_back(sup[i]);
    }
    if (keep.size() == sup.size() || keep.size() < 4) break;
    sup = keep;
  }
  return out;
}

}  // namespace

ArrayMap make_synthetic_hand(uint64_t seed) {
  Rng rng{seed * 0x2545f4914f6cdd1dULL + 0x1234567ULL};
  const double scale = rng.jitter(0.02);
  const V3 origin{0.012, 0.004, -0.006};  // MANO's wrist is not at the origin either
  auto P = [&](double x, double y, double z) { return origin + V3{x, y, z} * scale; };

  // ---- skeleton (rest pose, a relaxed flat right hand) ----
  struct FingerDef {
    int joint0;
    double mcp[3], yaw, len[3], r0, r1;
  };
  // index, middle, ring, pinky in palm order (from the thumb side, +y, to the little finger).
  const FingerDef defs[4] = {
      {1, {0.088, 0.024, 0.0}, 6.0, {0.040, 0.024, 0.021}, 0.0093, 0.0076},
      {4, {0.092, 0.004, 0.0}, 1.0, {0.045, 0.027, 0.022}, 0.0097, 0.0079},
      {10, {0.087, -0.015, 0.0}, -4.0, {0.041, 0.026, 0.021}, 0.0091, 0.0074},
      {7, {0.078, -0.032, 0.0}, -10.0, {0.032, 0.020, 0.019}, 0.0080, 0.0065},
  };
  const double finger_pitch[3] = {-4.0, -7.0, -6.0};
  std::vector<Finger> fingers;
  for (const FingerDef& d : defs) {
    double ls = rng.jitter(0.03), rs = rng.jitter(0.03);
    double len[3] = {d.len[0] * ls * scale, d.len[1] * ls * scale, d.len[2] * ls * scale};
    fingers.push_back(make_finger(d.joint0, P(d.mcp[0], d.mcp[1], d.mcp[2]), d.yaw, finger_pitch,
                                  len, d.r0 * rs * scale, d.r1 * rs * scale, 0.86));
  }
  Finger thumb;
  {
    double ls = rng.jitter(0.03), rs = rng.jitter(0.03);
    const double pitch[3] = {-12.0, -8.0, -5.0};
    const double len[3] = {0.040 * ls * scale, 0.032 * ls * scale, 0.027 * ls * scale};
    thumb = make_finger(13, P(0.020, 0.030, -0.004), 47.0, pitch, len, 0.0120 * rs * scale,
                        0.0088 * rs * scale, 0.9);
    // The thumb bends towards the fingers joint by joint.
    V3 d1 = normalize(V3{std::cos(36 * kPi / 180), std::sin(36 * kPi / 180), -0.14});
    V3 d2 = normalize(V3{std::cos(26 * kPi / 180), std::sin(26 * kPi / 180), -0.09});
    thumb.pts[2] = thumb.pts[1] + d1 * len[1];
    thumb.pts[3] = thumb.pts[2] + d2 * len[2];
  }

  std::vector<V3> joints(kJ);
  joints[0] = P(0, 0, 0);
  for (const Finger* f : {&fingers[0], &fingers[1], &fingers[2], &fingers[3], &thumb})
    for (int k = 0; k < 3; ++k) joints[f->joint0 + k] = f->pts[k];

  // ---- surface ----
  Mesh m;
  const V3 X{1, 0, 0};
  // Palm cross-sections from the wrist towards the knuckles: x, centre y, half-width,
  // half-thickness. One ring's vertex count is chosen so the whole surface has 771 vertices.
  struct PalmRing {
    double x, yc, a, b;
  };
  const PalmRing lower[3] = {{0.000, 0.000, 0.029, 0.019}, {0.014, 0.002, 0.034, 0.018},
                             {0.028, 0.004, 0.042, 0.017}};
  const PalmRing upper[4] = {{0.045, -0.005, 0.035, 0.0155}, {0.060, -0.004, 0.037, 0.0148},
                             {0.074, -0.003, 0.039, 0.0142}, {0.086, -0.003, 0.0395, 0.0135}};
  const int free_ring = 1;  // index into `upper`
  const int fixed = 1 /*cap centre*/ + kPalmRing /*cap ring*/ + 3 * kPalmRing + 3 * kPalmRing +
                    (8 * kKnuckleH + 2) + 5 * (kFingerRings * kFingerRing + 1);
  const int free_n = kSurfaceV - fixed;
  const double palm_b = rng.jitter(0.03), palm_a = rng.jitter(0.02);
  auto palm_frame = [&](const PalmRing& r) { return make_frame(P(r.x, r.yc, 0), X); };

  // Wrist cap: a flattened dome behind the wrist ring.
  const int cap_centre = m.add(P(-0.011, 0.0, 0.0));
  Frame cap_fr = make_frame(P(-0.007, 0.0, 0.0), X);
  std::vector<int> prev = m.ring(cap_fr, 0.022 * scale * palm_a, 0.014 * scale * palm_b, kPalmRing, 2.2);
  m.cap_base(prev, cap_centre);
  std::vector<int> split_ring;
  for (int k = 0; k < 3; ++k) {
    Frame fr = palm_frame(lower[k]);
    std::vector<int> cur = m.ring(fr, lower[k].a * scale * palm_a, lower[k].b * scale * palm_b,
                                  kPalmRing, 2.2);
    m.stitch(prev, cur, fr);
    prev = cur;
  }
  split_ring = prev;

  // Thumb split: the radial arc (angles within ±53° of +y) leaves as the thumb's base loop;
  // the chord between its ends is the web shared with the rest of the palm.
  const int half = 5;
  std::vector<int> thumb_loop, palm_loop;
  for (int k = -half; k <= half; ++k) thumb_loop.push_back(split_ring[(k + kPalmRing) % kPalmRing]);
  for (int k = half; k <= kPalmRing - half; ++k) palm_loop.push_back(split_ring[k % kPalmRing]);

  prev = palm_loop;
  const double knuckle_slope = 0.20;  // the knuckle line drops towards the little finger
  for (int k = 0; k < 4; ++k) {
    Frame fr = palm_frame(upper[k]);
    int n = k == free_ring ? free_n : kPalmRing;
    double frac = (upper[k].x - 0.028) / (0.086 - 0.028);
    std::vector<int> cur = m.ring(fr, upper[k].a * scale * palm_a, upper[k].b * scale * palm_b, n,
                                  2.6, knuckle_slope * frac);
    m.stitch(prev, cur, fr);
    prev = cur;
  }

  // Knuckle ring: per finger a dorsal arc and a palmar arc; neighbouring fingers share the web
  // vertices, and the vertical chords between them are the webs. Listed counter-clockwise
  // around +x: dorsal from the index side to the little-finger side, then palmar back.
  const int h = kKnuckleH, nk = 4 * h + 1;
  const double web_q[4] = {0.017, 0.018, 0.017, 0.015};
  std::vector<V3> web_c(4);
  for (int i = 0; i < 4; ++i) web_c[i] = fingers[i].at(web_q[i] * scale);
  std::vector<double> bnd(5);
  bnd[0] = web_c[0].y + fingers[0].r0 + 0.0015 * scale;
  bnd[4] = web_c[3].y - fingers[3].r0 - 0.0015 * scale;
  for (int i = 1; i < 4; ++i) bnd[i] = 0.5 * (web_c[i - 1].y + web_c[i].y);
  const double zt = 0.002 * scale;
  std::vector<int> dorsal(nk), palmar(nk);
  for (int k = 0; k < nk; ++k) {
    int i = std::min(k / h, 3), mm = k - i * h;
    double th = kPi * mm / h;
    double mid = 0.5 * (bnd[i] + bnd[i + 1]), hw = 0.5 * (bnd[i] - bnd[i + 1]);
    double amp = std::max(fingers[i].r0 * fingers[i].flat - zt, zt);
    V3 c = web_c[i];
    if (mm == 0 && i > 0) c = (web_c[i - 1] + web_c[i]) * 0.5;
    double y = mid + hw * std::cos(th);
    dorsal[k] = m.add({c.x, y, c.z + zt + amp * std::sin(th)});
    palmar[k] = m.add({c.x, y, c.z - zt - amp * std::sin(th)});
  }
  std::vector<int> knuckle(dorsal);
  for (int k = nk - 1; k >= 0; --k) knuckle.push_back(palmar[k]);
  m.stitch(prev, knuckle, make_frame(m.centroid(knuckle), X));

  // ---- fingers and thumb ----
  int tips[5];  // thumb, index, middle, ring, pinky
  const int finger_tip_slot[4] = {1, 2, 3, 4};  // index, middle, ring, pinky
  for (int i = 0; i < 4; ++i) {
    std::vector<int> loop;
    for (int k = i * h; k <= (i + 1) * h; ++k) loop.push_back(dorsal[k]);
    for (int k = (i + 1) * h; k >= i * h; --k) loop.push_back(palmar[k]);
    tips[finger_tip_slot[i]] = build_finger(m, fingers[i], loop, web_q[i] * scale + 0.007 * scale);
  }
  tips[0] = build_finger(m, thumb, thumb_loop, 0.013 * scale);

  if (static_cast<int>(m.p.size()) != kSurfaceV || static_cast<int>(m.f.size()) != kF)
    throw std::logic_error("synthetic hand: built " + std::to_string(m.p.size()) + " vertices and " +
                           std::to_string(m.f.size()) + " triangles, expected " +
                           std::to_string(kSurfaceV) + " and " + std::to_string(kF));
  for (int s = 0; s < kSyntheticHandSpareVertices; ++s) m.p.push_back(m.p[cap_centre]);

  // ---- skinning weights: Gaussian in the distance to each bone ----
  struct Bone {
    int joint;
    V3 a, b;
  };
  std::vector<Bone> bones;
  for (const Finger* f : {&fingers[0], &fingers[1], &fingers[2], &fingers[3], &thumb}) {
    bones.push_back({0, joints[0], f->pts[0]});
    for (int k = 0; k < 3; ++k) bones.push_back({f->joint0 + k, f->pts[k], f->pts[k + 1]});
  }
  bones.push_back({0, joints[0], P(-0.011, 0, 0)});
  const double sigma = 0.0075 * scale;
  std::vector<double> W(size_t(kV) * kJ, 0.0);
  for (int v = 0; v < kV; ++v) {
    std::vector<double> d2(kJ, 1e30);
    for (const Bone& b : bones) d2[b.joint] = std::min(d2[b.joint], seg_dist2(m.p[v], b.a, b.b));
    double dmin = *std::min_element(d2.begin(), d2.end()), sum = 0;
    for (int j = 0; j < kJ; ++j) {
      double w = std::exp(-(d2[j] - dmin) / (sigma * sigma));
      W[size_t(v) * kJ + j] = w < 1e-6 ? 0.0 : w;
      sum += W[size_t(v) * kJ + j];
    }
    for (int j = 0; j < kJ; ++j) W[size_t(v) * kJ + j] /= sum;
  }

  // ---- joint regressor: nearby surface vertices reproducing each rest joint ----
  std::vector<double> JR(size_t(kJ) * kV, 0.0);
  for (int j = 0; j < kJ; ++j)
    for (auto [v, w] : regress_point(m.p, kSurfaceV, joints[j])) JR[size_t(j) * kV + v] = w;

  // ---- vertex normals (area-weighted), for the pose correctives ----
  std::vector<V3> nrm(kV);
  for (auto& t : m.f) {
    V3 n = cross(m.p[t[1]] - m.p[t[0]], m.p[t[2]] - m.p[t[0]]);
    for (int i : t) nrm[i] = nrm[i] + n;
  }
  for (auto& n : nrm) n = norm(n) > 0 ? normalize(n) : V3{-1, 0, 0};

  // ---- shape basis (metres per unit beta): a few readable directions, then smooth fields ----
  std::vector<double> SD(size_t(kV) * 3 * kBetas, 0.0);
  auto sd = [&](int v, int c, int b) -> double& { return SD[(size_t(v) * 3 + c) * kBetas + b]; };
  for (int v = 0; v < kV; ++v) {
    V3 q = m.p[v], rel = q - joints[0];
    V3 d0 = rel * 0.02;  // overall size
    V3 d1;               // finger length
    for (const Finger* f : {&fingers[0], &fingers[1], &fingers[2], &fingers[3], &thumb}) {
      double wf = 0;
      for (int k = 0; k < 3; ++k) wf += W[size_t(v) * kJ + f->joint0 + k];
      V3 dir = normalize(f->pts[3] - f->pts[0]);
      d1 = d1 + dir * (0.05 * wf * std::max(dot(q - f->pts[0], dir), 0.0));
    }
    V3 d2{0, 0.04 * (q.y - joints[0].y), 0};  // width
    V3 d3{0, 0, 0.06 * (q.z - joints[0].z)};  // thickness
    const V3 ds[4] = {d0, d1, d2, d3};
    for (int b = 0; b < 4; ++b) {
      sd(v, 0, b) = ds[b].x;
      sd(v, 1, b) = ds[b].y;
      sd(v, 2, b) = ds[b].z;
    }
  }
  for (int b = 4; b < kBetas; ++b) {
    for (int c = 0; c < 3; ++c) {
      for (int wave = 0; wave < 3; ++wave) {
        V3 k = normalize(V3{rng.normal(), rng.normal(), rng.normal()}) * (2 * kPi / 0.16);
        double amp = 0.0008 * rng.normal(), phase = 2 * kPi * rng.uniform();
        for (int v = 0; v < kV; ++v) sd(v, c, b) += amp * std::sin(dot(k, m.p[v] - origin) + phase);
      }
    }
  }

  // ---- pose correctives: bulges along the normal around the joint each feature belongs to ----
  const int P_ = 9 * (kJ - 1);
  std::vector<double> PD(size_t(P_) * kV * 3, 0.0);
  const double reach = 0.012 * scale;
  for (int j = 1; j < kJ; ++j) {
    for (int e = 0; e < 9; ++e) {
      const int p = (j - 1) * 9 + e;
      const double kappa = 0.0012 * rng.normal();
      for (int v = 0; v < kV; ++v) {
        V3 d = m.p[v] - joints[j];
        double g = std::exp(-dot(d, d) / (2 * reach * reach));
        for (int c = 0; c < 3; ++c)
          PD[size_t(p) * kV * 3 + v * 3 + c] = kappa * g * (c == 0 ? nrm[v].x : c == 1 ? nrm[v].y : nrm[v].z);
      }
    }
  }
  // The spare vertices are exact copies of the cap centre in every basis too.
  for (int s = kSurfaceV; s < kV; ++s) {
    for (int j = 0; j < kJ; ++j) W[size_t(s) * kJ + j] = W[size_t(cap_centre) * kJ + j];
    for (int c = 0; c < 3; ++c) {
      for (int b = 0; b < kBetas; ++b) sd(s, c, b) = sd(cap_centre, c, b);
      for (int p = 0; p < P_; ++p)
        PD[size_t(p) * kV * 3 + s * 3 + c] = PD[size_t(p) * kV * 3 + cap_centre * 3 + c];
    }
  }

  // ---- renumber so the five tips land on MANO's fingertip ids ----
  std::vector<int> new_id(kV, -1);
  std::vector<bool> taken(kV, false);
  for (int t = 0; t < 5; ++t) {
    new_id[tips[t]] = kTipIds[t];
    taken[kTipIds[t]] = true;
  }
  for (int v = 0, slot = 0; v < kV; ++v) {
    if (new_id[v] >= 0) continue;
    while (taken[slot]) ++slot;
    new_id[v] = slot;
    taken[slot] = true;
  }

  std::vector<float> vt(kV * 3), sdf(size_t(kV) * 3 * kBetas), pdf(PD.size()), jrf(JR.size()),
      wf(W.size());
  for (int v = 0; v < kV; ++v) {
    const int n = new_id[v];
    vt[n * 3 + 0] = static_cast<float>(m.p[v].x);
    vt[n * 3 + 1] = static_cast<float>(m.p[v].y);
    vt[n * 3 + 2] = static_cast<float>(m.p[v].z);
    for (int c = 0; c < 3; ++c) {
      for (int b = 0; b < kBetas; ++b)
        sdf[(size_t(n) * 3 + c) * kBetas + b] = static_cast<float>(sd(v, c, b));
      for (int p = 0; p < P_; ++p)
        pdf[size_t(p) * kV * 3 + n * 3 + c] = static_cast<float>(PD[size_t(p) * kV * 3 + v * 3 + c]);
    }
    for (int j = 0; j < kJ; ++j) {
      jrf[size_t(j) * kV + n] = static_cast<float>(JR[size_t(j) * kV + v]);
      wf[size_t(n) * kJ + j] = static_cast<float>(W[size_t(v) * kJ + j]);
    }
  }
  std::vector<int64_t> faces(size_t(kF) * 3);
  for (int t = 0; t < kF; ++t)
    for (int c = 0; c < 3; ++c) faces[size_t(t) * 3 + c] = new_id[m.f[t][c]];

  ArrayMap out;
  out["mano.v_template"] = Array::f32({kV, 3}, vt);
  out["mano.shapedirs"] = Array::f32({kV, 3, kBetas}, sdf);
  out["mano.posedirs"] = Array::f32({P_, kV * 3}, pdf);
  out["mano.J_regressor"] = Array::f32({kJ, kV}, jrf);
  out["mano.lbs_weights"] = Array::f32({kV, kJ}, wf);
  out["mano.parents"] = Array::i64({kJ}, std::vector<int64_t>(kParents, kParents + kJ));
  out["mano.faces_tensor"] = Array::i64({kF, 3}, faces);
  out["mano.extra_joints_idxs"] = Array::i64({5}, std::vector<int64_t>(kTipIds, kTipIds + 5));
  out["mano.joint_map"] = Array::i64(
      {21}, {0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5, 6, 18, 10, 11, 12, 19, 7, 8, 9, 20});
  return out;
}

}  // namespace haptic
