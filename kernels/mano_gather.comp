#version 450
// MANO output joints: the posed joints, then the fingertip vertices, in the model's joint
// order (OpenPose for MANO). One invocation per (item, output joint).
layout(local_size_x_id = 0) in;
layout(std430, binding = 0) readonly buffer JB { float joints16[]; };  // (N, J, 3)
layout(std430, binding = 1) readonly buffer VB { float verts[]; };     // (N, V, 3)
layout(std430, binding = 2) readonly buffer MB { int joint_map[]; };   // (K)
layout(std430, binding = 3) readonly buffer TB { int tips[]; };        // fingertip vertex ids
layout(std430, binding = 4) writeonly buffer OB { float outj[]; };     // (N, K, 3)
layout(push_constant) uniform P { uint N, V, J, K; } p;

void main() {
  uint idx = gl_GlobalInvocationID.x;
  if (idx >= p.N * p.K) return;
  uint n = idx / p.K, k = idx % p.K;
  int src = joint_map[k];
  uint base = src < int(p.J) ? (n * p.J + uint(src)) * 3 : (n * p.V + uint(tips[src - int(p.J)])) * 3;
  for (uint c = 0; c < 3; ++c)
    outj[idx * 3 + c] = src < int(p.J) ? joints16[base + c] : verts[base + c];
}
