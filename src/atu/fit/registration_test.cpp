#include "atu/fit/registration.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

#include "atu/body/default_body.h"
#include "atu/body/joint_names.h"
#include "atu/body/retarget.h"
#include "atu/core/testing.h"
#include "atu/fit/binding.h"
#include "atu/geometry/normalize.h"
#include "atu/io/bvh.h"
#include "atu/vision/model_files.h"

namespace atu::fit {
namespace {

namespace fs = std::filesystem;

bool models_installed() {
  return fs::exists(vision::models_dir() / "pose_landmark_full.tflite") && fs::exists(vision::models_dir() / "pose_detection.tflite");
}

// Every triangle split in four at its edge midpoints: the same surface, another topology.
geometry::TriangleMesh subdivide(const geometry::TriangleMesh& m) {
  geometry::TriangleMesh out;
  std::vector<Eigen::RowVector3f> v(m.vertices.rows());
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i) v[i] = m.vertices.row(i);
  std::map<std::pair<int, int>, int> mid;
  const auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    const auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    v.push_back(0.5f * (v[a] + v[b]));
    return mid[key] = static_cast<int>(v.size()) - 1;
  };
  std::vector<Eigen::RowVector3i> f;
  for (Eigen::Index i = 0; i < m.faces.rows(); ++i) {
    const int a = m.faces(i, 0), b = m.faces(i, 1), c = m.faces(i, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    f.push_back({a, ab, ca});
    f.push_back({ab, b, bc});
    f.push_back({ca, bc, c});
    f.push_back({ab, bc, ca});
  }
  out.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) out.vertices.row(static_cast<Eigen::Index>(i)) = v[i];
  out.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) out.faces.row(static_cast<Eigen::Index>(i)) = f[i];
  return out;
}

TEST(Registration, RecoversShapeAndPoseOfARemeshedNoisyBody) {
  if (!models_installed()) GTEST_SKIP() << "BlazePose models not installed (run ./setup.sh)";
  const fs::path clip = atu::testing::assimp_models_dir() / "BVH" / "01_01.bvh";
  ATU_REQUIRE_FILE(clip);
  const body::BodyModel model(body::default_body());
  const body::BodyMotion motion = body::retarget_bvh(io::read_bvh(clip), model.data(), {30.0, 0.0, -1.0});
  vision::BlazePose pose;
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  double joint_sum = 0, vertex_sum = 0;
  const int cases = 2;
  for (int c = 0; c < cases; ++c) {
    // Ground truth: random shape within +-1.5 sigma, a CMU frame, turned 25 degrees.
    torch::Tensor betas = torch::zeros({1, model.num_shapes()});
    for (int s = 0; s < model.num_shapes(); ++s) betas[0][s] = std::clamp(normal(rng), -1.5f, 1.5f);
    const torch::Tensor frame_pose = motion.pose.slice(0, 100 + 200 * c, 101 + 200 * c);
    const float yaw = 0.45f * (c % 2 ? -1.0f : 1.0f);
    const torch::Tensor R = torch::tensor({std::cos(yaw), 0.0f, std::sin(yaw), 0.0f, 1.0f, 0.0f, -std::sin(yaw), 0.0f,
                                           std::cos(yaw)}).view({1, 3, 3});
    const body::BodyOutput truth = model.forward(betas, frame_pose, R);
    geometry::TriangleMesh mesh;
    const torch::Tensor tv = truth.vertices[0].contiguous();
    mesh.vertices = Eigen::Map<const MatX3f>(tv.data_ptr<float>(), model.num_vertices(), 3);
    mesh.faces = model.data().faces;
    mesh = subdivide(mesh);
    for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
      for (int a = 0; a < 3; ++a) mesh.vertices(v, a) += 0.002f * normal(rng);  // 2 mm noise
    }
    const geometry::Normalization norm = geometry::compute_normalization(mesh, geometry::UpAxis::kPosY);
    const MatX3f normalized = norm.apply(mesh.vertices);
    const vision::MultiViewLandmarks lm = vision::triangulate_mesh_landmarks(normalized, mesh.faces, pose);
    const Registration r = register_body(model, normalized, lm);
    // Errors in metres: the normalisation scale maps metres to body heights.
    const torch::Tensor gt_joints = model.smpl_joints(truth)[0].contiguous();
    const MatX3f gt = norm.apply(Eigen::Map<const MatX3f>(gt_joints.data_ptr<float>(), 24, 3));
    const double joint_error = (r.body_joints - gt).rowwise().norm().mean() / norm.scale;
    const MatX3f truth_normalized = norm.apply(Eigen::Map<const MatX3f>(tv.data_ptr<float>(), model.num_vertices(), 3));
    const double vertex_error = (r.body_vertices - truth_normalized).rowwise().norm().mean() / norm.scale;
    std::printf("case %d: %d of %zu views found the person; joints %.1f mm, vertices %.1f mm, surface %.1f mm\n", c,
                lm.views_with_person, lm.views.size(), 1000 * joint_error, 1000 * vertex_error,
                1000 * r.surface_error / norm.scale);
    joint_sum += joint_error;
    vertex_sum += vertex_error;

    // The binding reproduces the input exactly at t = 0.
    const Binding binding = bind_mesh(normalized, mesh.faces, r.body_vertices, model.data().faces);
    const MatX3f rebuilt = apply_binding(binding, r.body_vertices, model.data().faces);
    EXPECT_LT((rebuilt - normalized).cwiseAbs().maxCoeff(), 1e-5) << "case " << c;
  }
  std::printf("mean over %d cases: joints %.1f mm, vertices %.1f mm\n", cases, 1000 * joint_sum / cases,
              1000 * vertex_sum / cases);
  EXPECT_LT(joint_sum / cases, 0.04);
  EXPECT_LT(vertex_sum / cases, 0.04);
}

}  // namespace
}  // namespace atu::fit
