#include "atu/body/body_model.h"

#include <gtest/gtest.h>

#include <random>

#include "atu/body/default_body.h"
#include "atu/body/rotation.h"
#include "atu/body/test_models.h"
#include "atu/core/error.h"

namespace atu::body {
namespace {

// Slow reference: the same LBS equations, one vertex at a time in double precision.
MatX3d reference_lbs(const BodyModelData& m, const Eigen::VectorXd& beta, const std::vector<Eigen::Matrix3d>& r,
                     const Eigen::Matrix3d& global, const Eigen::Vector3d& t, double s) {
  const int v = m.num_vertices(), nj = m.num_joints();
  MatX3d rest(v, 3);
  for (int i = 0; i < v; ++i) {
    for (int a = 0; a < 3; ++a) {
      double x = m.template_vertices(i, a);
      for (int k = 0; k < beta.size(); ++k) x += m.shape_directions(3 * i + a, k) * beta(k);
      rest(i, a) = x;
    }
  }
  const MatX3d joints = m.joint_regressor.cast<double>() * rest;
  MatX3d posed = rest;
  if (m.pose_correctives.size() > 0) {
    for (int i = 0; i < v; ++i) {
      for (int a = 0; a < 3; ++a) {
        for (int j = 1; j < nj; ++j) {
          const Eigen::Matrix3d d = r[j] - Eigen::Matrix3d::Identity();
          for (int e = 0; e < 9; ++e) posed(i, a) += m.pose_correctives(3 * i + a, 9 * (j - 1) + e) * d(e / 3, e % 3);
        }
      }
    }
  }
  std::vector<Eigen::Matrix3d> gr(nj);
  std::vector<Eigen::Vector3d> gt(nj);
  for (int j = 0; j < nj; ++j) {
    const int p = m.parents[j];
    const Eigen::Vector3d jj = joints.row(j).transpose();
    if (p < 0) {
      gr[j] = r[j];
      gt[j] = jj;
    } else {
      gr[j] = gr[p] * r[j];
      gt[j] = gt[p] + gr[p] * (jj - joints.row(p).transpose());
    }
  }
  MatX3d out(v, 3);
  for (int i = 0; i < v; ++i) {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int j = 0; j < nj; ++j) {
      const double w = m.skinning_weights(i, j);
      if (w == 0) continue;
      x += w * (gr[j] * (posed.row(i).transpose() - joints.row(j).transpose()) + gt[j]);
    }
    out.row(i) = (s * global * x + t).transpose();
  }
  return out;
}

torch::Tensor random_pose(int64_t b, int64_t j, double scale, torch::Dtype dtype = torch::kFloat32) {
  return torch::randn({b, j, 3}, torch::TensorOptions().dtype(dtype)) * scale;
}

TEST(BodyModel, RestPoseReproducesTheTemplateExactly) {
  const BodyModelData data = testing::chain_model();
  const BodyModel model(data);
  const BodyOutput out = model.forward(model.zero_betas(2), model.zero_pose(2));
  const torch::Tensor expected = torch::from_blob(const_cast<float*>(data.template_vertices.data()), {data.num_vertices(), 3});
  EXPECT_TRUE(torch::allclose(out.vertices[0], expected, 0, 1e-6));
  EXPECT_TRUE(torch::allclose(out.vertices[1], expected, 0, 1e-6));
}

TEST(BodyModel, RotatingOneJointMovesOnlyTheVerticesItWeights) {
  const BodyModelData data = testing::chain_model(4, 3, /*pose_correctives=*/false);
  const BodyModel model(data);
  torch::Tensor pose = model.zero_pose(1);
  pose[0][2][0] = 0.7f;  // joint 2 bends about x
  const torch::Tensor moved = model.forward(model.zero_betas(1), pose).vertices[0];
  const torch::Tensor rest = model.forward(model.zero_betas(1), model.zero_pose(1)).vertices[0];
  int still = 0, moving = 0;
  for (int v = 0; v < data.num_vertices(); ++v) {
    const bool influenced = data.skinning_weights(v, 2) > 0 || data.skinning_weights(v, 3) > 0;  // joint 2 or its child
    const float displacement = (moved[v] - rest[v]).norm().item<float>();
    if (influenced) {
      moving += displacement > 1e-4f;
    } else {
      EXPECT_LT(displacement, 1e-6f) << "vertex " << v;
      ++still;
    }
  }
  EXPECT_GT(still, 0);
  EXPECT_GT(moving, 0);
}

TEST(BodyModel, BatchedOutputEqualsNaivePerVertexLoop) {
  const BodyModelData data = testing::chain_model(5, 4, true, 11);
  const BodyModel model(data, torch::kFloat64);
  torch::manual_seed(3);
  const int64_t b = 3;
  const torch::Tensor betas = torch::randn({b, 4}, torch::kFloat64);
  const torch::Tensor pose = random_pose(b, 5, 0.5, torch::kFloat64);
  const torch::Tensor global = axis_angle_to_matrix(torch::randn({b, 3}, torch::kFloat64));
  const torch::Tensor trans = torch::randn({b, 3}, torch::kFloat64);
  const torch::Tensor scale = torch::rand({b}, torch::kFloat64) + 0.5;
  const BodyOutput out = model.forward(betas, pose, global, trans, scale);
  const torch::Tensor rot = axis_angle_to_matrix(pose);
  for (int64_t i = 0; i < b; ++i) {
    Eigen::VectorXd beta(4);
    for (int k = 0; k < 4; ++k) beta(k) = betas[i][k].item<double>();
    std::vector<Eigen::Matrix3d> r(5);
    for (int j = 0; j < 5; ++j)
      for (int x = 0; x < 3; ++x)
        for (int y = 0; y < 3; ++y) r[j](x, y) = rot[i][j][x][y].item<double>();
    Eigen::Matrix3d g;
    for (int x = 0; x < 3; ++x)
      for (int y = 0; y < 3; ++y) g(x, y) = global[i][x][y].item<double>();
    const Eigen::Vector3d t(trans[i][0].item<double>(), trans[i][1].item<double>(), trans[i][2].item<double>());
    const MatX3d expected = reference_lbs(data, beta, r, g, t, scale[i].item<double>());
    const torch::Tensor got = out.vertices[i].contiguous();
    const MatX3d actual = Eigen::Map<const MatX3d>(got.data_ptr<double>(), data.num_vertices(), 3);
    EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-10);
  }
}

TEST(BodyModel, AxisAngleAndMatrixPosesAgree) {
  const BodyModel model(testing::chain_model());
  const torch::Tensor pose = random_pose(2, 4, 0.6);
  const BodyOutput a = model.forward(model.zero_betas(2), pose);
  const BodyOutput b = model.forward(model.zero_betas(2), axis_angle_to_matrix(pose));
  EXPECT_TRUE(torch::allclose(a.vertices, b.vertices, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(a.joints, b.joints, 1e-5, 1e-6));
}

// Autograd against central finite differences for every input, in double precision.
TEST(BodyModel, GradientsMatchFiniteDifferences) {
  const BodyModel model(testing::chain_model(4, 3, true, 5), torch::kFloat64);
  torch::manual_seed(9);
  const auto o = torch::TensorOptions().dtype(torch::kFloat64);
  std::vector<torch::Tensor> inputs = {torch::randn({2, 3}, o), torch::randn({2, 4, 3}, o) * 0.4, torch::randn({2, 3}, o) * 0.5,
                                       torch::randn({2, 3}, o), torch::rand({2}, o) + 0.5};
  const torch::Tensor wv = torch::randn({2, model.num_vertices(), 3}, o), wj = torch::randn({2, 4, 3}, o);
  auto loss = [&](const std::vector<torch::Tensor>& x) {
    const BodyOutput out = model.forward(x[0], x[1], axis_angle_to_matrix(x[2]), x[3], x[4]);
    return (out.vertices * wv).sum() + (out.joints * wj).sum();
  };
  for (auto& x : inputs) x.requires_grad_(true);
  const torch::Tensor l = loss(inputs);
  const auto grads = torch::autograd::grad({l}, inputs);
  const char* names[] = {"betas", "pose", "global rotation", "translation", "scale"};
  for (size_t k = 0; k < inputs.size(); ++k) {
    const torch::Tensor flat = inputs[k].detach().reshape({-1});
    const torch::Tensor g = grads[k].reshape({-1});
    for (int64_t i = 0; i < flat.numel(); ++i) {
      std::vector<torch::Tensor> plus, minus;
      for (size_t m = 0; m < inputs.size(); ++m) {
        plus.push_back(inputs[m].detach().clone());
        minus.push_back(inputs[m].detach().clone());
      }
      const double h = 1e-6;
      plus[k].view({-1})[i] += h;
      minus[k].view({-1})[i] -= h;
      const double fd = (loss(plus).item<double>() - loss(minus).item<double>()) / (2 * h);
      const double ad = g[i].item<double>();
      EXPECT_NEAR(ad, fd, 1e-6 * std::max(1.0, std::abs(fd))) << names[k] << " element " << i;
    }
  }
}

// A chain model (with pose correctives, which the default body lacks) given small SMPL and
// BlazePose maps that read both joints and vertices.
BodyModelData chain_model_with_point_maps() {
  BodyModelData m = testing::chain_model(4, 3, /*pose_correctives=*/true, 13);
  const int v = m.num_vertices(), j = m.num_joints();
  const auto map_of = [&](int points) {
    PointMap map;
    for (int k = 0; k < points; ++k) map.names.push_back("p" + std::to_string(k));
    map.from_joints = MatXf::Zero(points, j);
    map.from_vertices = MatXf::Zero(points, v);
    map.valid.assign(static_cast<size_t>(points), 1);
    return map;
  };
  m.smpl_joints = map_of(3);
  m.smpl_joints.from_joints(0, 1) = 1;
  m.smpl_joints.from_vertices(1, 2) = 0.25f;
  m.smpl_joints.from_vertices(1, v - 1) = 0.75f;
  m.smpl_joints.from_joints(2, 3) = 0.5f;
  m.smpl_joints.from_vertices(2, v / 2) = 0.5f;
  m.blazepose = map_of(2);
  m.blazepose.from_vertices(0, 5) = 1;
  m.blazepose.from_joints(1, 0) = 1;
  return m;
}

// keypoints() skins a few vertices only; its points and their gradients are those of the
// whole mesh's forward pass.
void expect_keypoints_equal_the_full_forward_pass(const BodyModelData& data) {
  const BodyModel model(data, torch::kFloat64);
  torch::manual_seed(4);
  const auto o = torch::TensorOptions().dtype(torch::kFloat64);
  const int64_t b = 3;
  std::vector<torch::Tensor> inputs = {torch::randn({b, model.num_shapes()}, o), torch::randn({b, model.num_joints(), 3}, o) * 0.4,
                                       torch::randn({b, 3}, o) * 0.5, torch::randn({b, 3}, o), torch::rand({b}, o) + 0.5};
  for (auto& x : inputs) x.requires_grad_(true);
  const torch::Tensor rotation = axis_angle_to_matrix(inputs[2]);
  const BodyKeypoints full = model.keypoints_of(model.forward(inputs[0], inputs[1], rotation, inputs[3], inputs[4]));
  const BodyKeypoints fast = model.keypoints(inputs[0], inputs[1], rotation, inputs[3], inputs[4]);
  ASSERT_TRUE(fast.smpl.defined() && fast.blazepose.defined());
  EXPECT_TRUE(torch::allclose(fast.joints, full.joints, 0, 1e-10));
  EXPECT_TRUE(torch::allclose(fast.smpl, full.smpl, 0, 1e-10));
  EXPECT_TRUE(torch::allclose(fast.blazepose, full.blazepose, 0, 1e-10));
  const torch::Tensor w_smpl = torch::randn_like(full.smpl), w_blaze = torch::randn_like(full.blazepose);
  const auto grads_of = [&](const BodyKeypoints& k) {
    return torch::autograd::grad({(k.smpl * w_smpl).sum() + (k.blazepose * w_blaze).sum()}, inputs, {}, /*retain_graph=*/true);
  };
  const auto g_full = grads_of(full), g_fast = grads_of(fast);
  const char* names[] = {"betas", "pose", "global rotation", "translation", "scale"};
  for (size_t k = 0; k < inputs.size(); ++k) {
    EXPECT_TRUE(torch::allclose(g_fast[k], g_full[k], 1e-9, 1e-9)) << names[k];
  }
}

TEST(BodyModel, KeypointsEqualTheFullForwardPassAndItsGradients) {
  const BodyModelData chain = chain_model_with_point_maps();
  EXPECT_EQ(BodyModel(chain).keypoint_vertices().size(0), 4);  // vertices 2, 5, v/2 and v-1
  expect_keypoints_equal_the_full_forward_pass(chain);

  const BodyModelData body = default_body();
  const BodyModel model(body);
  EXPECT_GT(model.keypoint_vertices().size(0), 0);
  EXPECT_LT(model.keypoint_vertices().size(0), model.num_vertices() / 50);
  expect_keypoints_equal_the_full_forward_pass(body);
}

TEST(BodyModel, BadShapesAreErrors) {
  const BodyModel model(testing::chain_model());
  EXPECT_THROW(model.forward(torch::zeros({1, 2}), model.zero_pose(1)), Error);
  EXPECT_THROW(model.forward(model.zero_betas(1), torch::zeros({1, 3, 3})), Error);
  EXPECT_THROW(model.forward(model.zero_betas(2), model.zero_pose(1)), Error);
  EXPECT_THROW(model.keypoints(model.zero_betas(2), model.zero_pose(1)), Error);
}

}  // namespace
}  // namespace atu::body
