// Binding Γ (the paper's "SMPL as a Deformation Proxy"): every input vertex is attached to a
// face of the registered body by the barycentrics of its projection onto the face's plane and
// its signed distance along the face normal,
//   x = sum_i gamma_i v_i + d n_f,
// which reproduces the input exactly at t = 0 and carries it along when the body deforms.
//
// The face is the one holding the vertex's true closest point, unless the vertex is an
// outlier by one of the paper's criteria: (1) |d| beyond an absolute limit, (2) its normal
// more than 45 degrees from the face normal, (3) d far from the mean of its mesh neighbours
// (beyond mean + k std). Outliers take the face of the nearest inlier along the mesh graph
// (breadth first), re-projected onto that face, so every vertex still moves with the body.
#pragma once

#include <torch/torch.h>

#include "atu/core/matrix_types.h"

namespace atu::fit {

struct BindingOptions {
  float max_distance = 0.08f;     // criterion 1, in the mesh's units (normalised: body height 1)
  float max_normal_angle_deg = 45;
  float neighbour_sigmas = 3.0f;  // criterion 3
};

struct Binding {
  std::vector<int> face;           // (V) body face
  MatX3f barycentric;              // (V,3) of the projection on the face plane (may leave [0,1])
  std::vector<float> offset;       // (V) along the face's unit normal
  int filtered_distance = 0, filtered_normal = 0, filtered_neighbourhood = 0;
  int rebound = 0;                 // outliers re-attached through inlier neighbours
};

Binding bind_mesh(const MatX3f& mesh_vertices, const MatX3i& mesh_faces, const MatX3f& body_vertices,
                  const MatX3i& body_faces, const BindingOptions& options = {});

// The binding as tensors, made once for the many calls of a fit: corners (V,3) int64, the body
// vertices of each vertex's face; gamma (V,3) and offset (V) of the given dtype.
struct BindingTensors {
  torch::Tensor corners, gamma, offset;
};
BindingTensors binding_tensors(const Binding& binding, const MatX3i& body_faces, torch::ScalarType dtype = torch::kFloat32);

// The bound mesh for posed body vertices. body_vertices (B,Vb,3) float32 or float64 ->
// (B,V,3); differentiable in the body vertices (the tracker optimises through it). A
// hand-written autograd function: the libtorch expression of the same sum (a gather of the
// faces' corners, a cross product, a norm and their backward passes) ran on one thread and cost
// 17 ms a step for 8 frames of 15k vertices; the test holds that expression as its reference.
torch::Tensor apply_binding(const BindingTensors& binding, const torch::Tensor& body_vertices);
torch::Tensor apply_binding(const Binding& binding, const torch::Tensor& body_vertices, const MatX3i& body_faces);
MatX3f apply_binding(const Binding& binding, const MatX3f& body_vertices, const MatX3i& body_faces);

namespace kernels {
// body_vertices (B,Vb,3); corners (V,3) int64; gamma (V,3) and offset (V) of the body's dtype.
torch::Tensor apply_binding_forward_cpu(const torch::Tensor& body_vertices, const torch::Tensor& corners,
                                        const torch::Tensor& gamma, const torch::Tensor& offset);
// grad (B,V,3) of the bound mesh -> the body vertices' gradient (B,Vb,3).
torch::Tensor apply_binding_backward_cpu(const torch::Tensor& grad, const torch::Tensor& body_vertices,
                                         const torch::Tensor& corners, const torch::Tensor& gamma, const torch::Tensor& offset);
}  // namespace kernels

}  // namespace atu::fit
