#include "atu/pipeline/registration_stage.h"

#include <gtest/gtest.h>

#include "atu/body/default_body.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/geometry/primitives.h"
#include "atu/vision/model_files.h"

namespace atu::pipeline {
namespace {
namespace fs = std::filesystem;

InputMesh input_of(geometry::TriangleMesh mesh) {
  InputMesh input;
  input.path = "test.obj";
  input.normalization = geometry::compute_normalization(mesh, geometry::UpAxis::kPosY);
  input.normalized = {input.normalization.apply(mesh.vertices), mesh.faces};
  input.mesh = std::move(mesh);
  return input;
}

TEST(RegistrationStage, TwoPeopleStandingApartAreRefusedByName) {
  if (!fs::exists(vision::models_dir() / "pose_landmark_full.tflite")) GTEST_SKIP() << "BlazePose models not installed";
  const body::BodyModel model(body::default_body());
  geometry::TriangleMesh one{model.data().template_vertices, model.data().faces};
  geometry::TriangleMesh other = one;
  other.vertices.col(0).array() += 1.5f;
  vision::BlazePose pose;
  try {
    register_input_mesh(input_of(geometry::concatenate(one, other)), model, pose);
    FAIL() << "two figures were registered as one";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNoResult);
    EXPECT_NE(std::string(e.what()).find("2 separate figures"), std::string::npos) << e.what();
  }
}

TEST(RegistrationStage, WrittenRegistrationLoadsBackAndRebuildsTheMesh) {
  const body::BodyModel model(body::default_body());
  RegisteredMesh r;
  torch::manual_seed(3);
  r.registration.betas = torch::randn({model.num_shapes()}) * 0.5;
  r.registration.pose = torch::randn({model.num_joints(), 3}) * 0.2;
  r.registration.pose[0].zero_();
  r.registration.global_rotation = torch::eye(3);
  r.registration.translation = torch::tensor({0.01f, -0.02f, 0.03f});
  r.registration.scale = 0.58;
  const body::BodyOutput out = model.forward(r.registration.betas.unsqueeze(0), r.registration.pose.unsqueeze(0), {},
                                             r.registration.translation.unsqueeze(0), torch::full({1}, 0.58f));
  const torch::Tensor v = out.vertices[0].contiguous();
  r.registration.body_vertices = Eigen::Map<const MatX3f>(v.data_ptr<float>(), v.size(0), 3);
  // The "input" is the body itself pushed 5 mm outwards along its normals.
  geometry::TriangleMesh mesh{r.registration.body_vertices, model.data().faces};
  mesh.vertices += 0.005f * geometry::vertex_normals(mesh.vertices, mesh.faces);
  InputMesh input = input_of(mesh);
  input.normalized = mesh;  // already in the body's frame
  r.binding = fit::bind_mesh(input.normalized.vertices, mesh.faces, r.registration.body_vertices, model.data().faces);
  r.report = {{"test", true}};
  const fs::path dir = testing::fresh_temp_dir("registration_stage") / "out";
  write_registration(dir, input, model, r);
  for (const char* file : {"registration.json", "registration.npz", "binding.npz", "body.ply", "overlay.png"}) {
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  }
  const LoadedRegistration back = load_registration(dir, model);
  EXPECT_NEAR(back.registration.scale, 0.58, 1e-6);
  EXPECT_LT((back.registration.body_vertices - r.registration.body_vertices).cwiseAbs().maxCoeff(), 1e-5);
  const MatX3f rebuilt = fit::apply_binding(back.binding, back.registration.body_vertices, model.data().faces);
  EXPECT_LT((rebuilt - input.normalized.vertices).cwiseAbs().maxCoeff(), 1e-5);
  // Another body model is refused by name.
  body::BodyModelData renamed = model.data();
  renamed.name = "other";
  EXPECT_THROW(load_registration(dir, body::BodyModel(renamed)), Error);
}

}  // namespace
}  // namespace atu::pipeline
