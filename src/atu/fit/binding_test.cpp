#include "atu/fit/binding.h"

#include <gtest/gtest.h>

#include "atu/body/body_model.h"
#include "atu/body/default_body.h"
#include "atu/geometry/subdivide.h"

namespace atu::fit {
namespace {

MatX3f vertices_of(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous();
  return Eigen::Map<const MatX3f>(c.data_ptr<float>(), c.size(0), 3);
}

TEST(Binding, IsExactAtRestAndCarriesTheMeshWithTheBody) {
  const body::BodyModel model(body::default_body());
  torch::NoGradGuard no_grad;
  const MatX3f rest = vertices_of(model.forward(model.zero_betas(1), model.zero_pose(1)).vertices[0]);
  geometry::TriangleMesh mesh{rest, model.data().faces};
  const geometry::TriangleMesh fine = geometry::subdivide_midpoint(mesh);
  // Lift the copy 5 mm off the body so offsets are not all zero.
  MatX3f lifted = fine.vertices;
  for (Eigen::Index v = 0; v < lifted.rows(); ++v) lifted(v, 2) += 0.005f;
  const Binding b = bind_mesh(lifted, fine.faces, rest, model.data().faces);
  EXPECT_EQ(b.face.size(), static_cast<size_t>(fine.vertices.rows()));
  EXPECT_EQ(b.filtered_distance, 0);
  EXPECT_LT((apply_binding(b, rest, model.data().faces) - lifted).cwiseAbs().maxCoeff(), 1e-5f);

  // Bend the body: the bound copy follows (compared with the subdivided posed body + lift
  // rotated with the surface, so only the vertices' own translation matters: a loose bound).
  torch::Tensor bent = model.zero_pose(1);
  bent[0][model.data().joint_index("left_knee")][0] = 1.0f;  // shin back 57 degrees
  bent[0][model.data().joint_index("right_shoulder")][2] = 0.5f;
  const MatX3f posed = vertices_of(model.forward(model.zero_betas(1), bent).vertices[0]);
  const MatX3f moved = apply_binding(b, posed, model.data().faces);
  const geometry::TriangleMesh posed_fine = geometry::subdivide_midpoint({posed, model.data().faces});
  const double mean = (moved - posed_fine.vertices).rowwise().norm().mean();
  EXPECT_LT(mean, 0.01);  // the 5 mm lift, turned with the surface, plus skinning differences
  // Differentiable in the body vertices.
  torch::Tensor body_t = torch::from_blob(const_cast<float*>(posed.data()), {1, posed.rows(), 3}).clone().requires_grad_(true);
  torch::AutoGradMode grad(true);
  apply_binding(b, body_t, model.data().faces).sum().backward();
  EXPECT_TRUE(body_t.grad().defined());
  EXPECT_GT(body_t.grad().abs().sum().item<float>(), 0.0f);
}

}  // namespace
}  // namespace atu::fit
