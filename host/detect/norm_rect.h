#pragma once
// MediaPipe's NormalizedRect and the rectangle arithmetic its hand graphs share: angle
// normalisation (NormalizeRadians), RectTransformationCalculator (scale, shift, square_long) and
// the axis-aligned IoU of util/rectangle_util.cc. Everything in float, as MediaPipe computes it.
namespace haptic::detect {

// A rotated rectangle in coordinates normalised by the image's width (x) and height (y):
// centre, size, and a rotation in radians (positive turns the x axis towards y, that is
// clockwise on screen since y points down).
struct NormRect {
  float cx = 0, cy = 0, w = 0, h = 0, rot = 0;
};

// a - 2 pi floor((a + pi) / 2 pi): an angle in [-pi, pi).
float normalize_radians(float a);

// RectTransformationCalculator::TransformNormalizedRect with shift_x = 0, square_long = true and
// scale_x = scale_y = scale: the centre moves by shift_y heights along the rectangle's own y axis,
// then the rectangle becomes a square (in pixels) of its long side, times scale.
NormRect transform_rect(const NormRect& r, int image_w, int image_h, float scale, float shift_y);

// An axis-aligned box [x1, x2] x [y1, y2] (any unit).
struct AaBox {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
};

// Intersection over union as util/rectangle_util.cc CalculateIou and the NMS calculator's
// INTERSECTION_OVER_UNION compute it: 0 when the boxes do not intersect (touching edges
// intersect with area 0), when one is empty (x2 < x1), or when the union has no area.
float box_iou(const AaBox& a, const AaBox& b);

// AssociationNormRectCalculator's rectangle of a NormRect: the axis-aligned box of its centre
// and size, rotation ignored.
AaBox unrotated_box(const NormRect& r);

}  // namespace haptic::detect
