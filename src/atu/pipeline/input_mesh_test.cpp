#include "atu/pipeline/input_mesh.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/geometry/edge_topology.h"
#include "atu/geometry/primitives.h"
#include "atu/io/mesh_export.h"

namespace atu::pipeline {
namespace {
namespace fs = std::filesystem;

void expect_normalized(const InputMesh& input) {
  const Eigen::AlignedBox3f box = geometry::bounding_box(input.normalized.vertices);
  EXPECT_NEAR(box.sizes().y(), 1.0f, 1e-4) << input.path;
  EXPECT_NEAR(box.center().norm(), 0.0f, 1e-4) << input.path;
  // A standing person is taller than wide or deep (T-pose arms aside) once upright.
  EXPECT_LT(box.sizes().z(), 0.6f) << input.path;
}

TEST(InputMesh, RealHumansStandUpright) {
  struct Case {
    fs::path path;
    const char* up;
  };
  const Case cases[] = {
      {testing::assimp_models_dir() / "Collada/human.zae", "+y"},
      {testing::assimp_models_dir() / "BLEND/HUMAN.blend", "+z"},
      {testing::assimp_models_dir() / "X/BCN_Epileptic.X", "+y"},
      {testing::shared_data_dir() / "meshes/human_man.obj", "+y"},
  };
  for (const Case& c : cases) {
    if (!fs::exists(c.path)) {
      std::printf("skipping %s: not available here\n", c.path.c_str());
      continue;
    }
    const InputMesh input = load_input_mesh(c.path);
    EXPECT_EQ(geometry::up_axis_name(input.normalization.up), c.up) << c.path << ": " << input.normalization.up_reason;
    expect_normalized(input);
    // The same person stored upside down, Z-up, lying along X or along -Z is stood up again.
    for (geometry::UpAxis stored : {geometry::UpAxis::kNegY, geometry::UpAxis::kPosZ, geometry::UpAxis::kPosX,
                                    geometry::UpAxis::kNegZ}) {
      const Eigen::Matrix3f file_from_normalized = geometry::rotation_to_y_up(stored).transpose();
      const geometry::TriangleMesh turned{
          geometry::transform_vertices(input.normalized.vertices, file_from_normalized, 1.0f, Eigen::Vector3f::Zero()),
          input.normalized.faces};
      const geometry::UpAxisDetection d = geometry::detect_up_axis(turned);
      EXPECT_EQ(d.axis, stored) << c.path << " stored " << geometry::up_axis_name(stored) << ": " << d.reason;
    }
  }
}

TEST(InputMesh, SmplTopologyHumanIsOneWatertightComponent) {
  const fs::path path = testing::shared_data_dir() / "meshes/human_man.obj";
  ATU_REQUIRE_FILE(path);
  const InputMesh input = load_input_mesh(path);
  EXPECT_EQ(input.mesh.num_vertices(), 6890);
  EXPECT_EQ(input.mesh.num_faces(), 13776);
  const nlohmann::json info = describe_input_mesh(input);
  EXPECT_EQ(info["components"], 1);
  EXPECT_EQ(info["watertight"], true);
  EXPECT_EQ(info["up_axis"], "+y");
}

TEST(InputMesh, TwoMillionFacesLoadWithinMemory) {
  const fs::path dir = testing::fresh_temp_dir("big_mesh");
  const geometry::TriangleMesh sphere = geometry::make_uv_sphere({0, 0.9f, 0}, 0.9f, 1001, 1000);
  ASSERT_GE(sphere.num_faces(), 2000000);
  io::write_mesh(dir / "big.ply", sphere.vertices, sphere.faces);
  const InputMesh input = load_input_mesh(dir / "big.ply", geometry::UpAxis::kPosY);
  EXPECT_EQ(input.mesh.num_faces(), sphere.num_faces());
  EXPECT_TRUE(geometry::edge_topology(input.mesh.faces).watertight());
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  EXPECT_LT(usage.ru_maxrss / 1024, 3000) << "peak resident MiB";  // ru_maxrss is KiB on Linux
}

TEST(InputMesh, AllDegenerateFacesIsAnError) {
  const fs::path dir = testing::fresh_temp_dir("degenerate_mesh");
  MatX3f v(3, 3);
  v << 0, 0, 0, 1, 1, 1, 2, 2, 2;
  MatX3i f(1, 3);
  f << 0, 1, 2;
  io::write_mesh(dir / "line.ply", v, f);
  try {
    load_input_mesh(dir / "line.ply");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line.ply"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace atu::pipeline
