#include <gtest/gtest.h>

#include "atu/core/atomic_file.h"
#include "atu/core/error.h"
#include "atu/core/testing.h"
#include "atu/io/mesh_export.h"
#include "atu/io/mesh_import.h"

namespace atu::io {
namespace {
namespace fs = std::filesystem;

ErrorCode import_error(const fs::path& path) {
  try {
    import_mesh(path);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path.filename().string()), std::string::npos) << e.what();
    return e.code();
  }
  ADD_FAILURE() << "expected an error for " << path;
  return ErrorCode::kInternal;
}

TEST(MeshImport, ReadsDebianTestModels) {
  struct Case {
    const char* file;
    int min_faces;
  };
  for (const Case& c : {Case{"Collada/human.zae", 1000}, Case{"BLEND/HUMAN.blend", 1000}, Case{"X/BCN_Epileptic.X", 500}}) {
    const fs::path path = testing::assimp_models_dir() / c.file;
    ATU_REQUIRE_FILE(path);
    const RawMesh mesh = import_mesh(path);
    EXPECT_GT(mesh.faces.rows(), c.min_faces) << c.file;
    EXPECT_GT(mesh.vertices.rows(), 100) << c.file;
    EXPECT_TRUE(mesh.vertices.allFinite());
    EXPECT_GE(mesh.faces.minCoeff(), 0);
    EXPECT_LT(mesh.faces.maxCoeff(), mesh.vertices.rows());
  }
}

TEST(MeshImport, ReadsEveryAdvertisedFormat) {
  // One real file per format from Debian's assimp-testmodels.
  const char* files[] = {"FBX/box.fbx",
                         "glTF2/BoxTextured-glTF-Binary/BoxTextured.glb",
                         "glTF2/BoxTextured-glTF/BoxTextured.gltf",
                         "STL/Spider_binary.stl",
                         "STL/Spider_ascii.stl",
                         "PLY/cube.ply",
                         "OBJ/box.obj",
                         "Collada/duck.dae",
                         "3DS/fels.3ds"};
  for (const char* file : files) {
    const fs::path path = testing::assimp_models_dir() / file;
    if (!fs::exists(path)) {
      std::printf("skipping %s: not in this assimp-testmodels\n", file);
      continue;
    }
    const RawMesh mesh = import_mesh(path);
    EXPECT_GE(mesh.faces.rows(), 1) << file;
    EXPECT_TRUE(mesh.vertices.allFinite()) << file;
  }
}

TEST(MeshImport, AssimpsInvalidFilesGiveErrorsNotCrashes) {
  const fs::path dir = testing::assimp_models_dir() / "invalid";
  ATU_REQUIRE_FILE(dir);
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".txt") continue;
    try {
      const RawMesh mesh = import_mesh(entry.path());
      EXPECT_GT(mesh.faces.rows(), 0) << entry.path();  // if it loads, it has triangles
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(entry.path().filename().string()), std::string::npos) << e.what();
    }
  }
  // A glTF whose positions hold infinities.
  const fs::path infinite = testing::assimp_models_dir() / "glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb";
  if (fs::exists(infinite)) {
    EXPECT_EQ(import_error(infinite), ErrorCode::kBadFormat);
  }
}

TEST(MeshImport, ReadsSmplTopologyHuman) {
  const fs::path path = testing::shared_data_dir() / "meshes" / "human_man.obj";
  ATU_REQUIRE_FILE(path);
  const RawMesh mesh = import_mesh(path);
  EXPECT_EQ(mesh.faces.rows(), 13776);
}

TEST(MeshImport, PlyRoundTrip) {
  const auto dir = testing::fresh_temp_dir("ply_roundtrip");
  MatX3f v(4, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  MatX3i f(4, 3);
  f << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  for (const char* name : {"t.ply", "t.obj"}) {
    write_mesh(dir / name, v, f);
    const RawMesh back = import_mesh(dir / name);
    ASSERT_EQ(back.faces.rows(), 4) << name;
    // assimp may duplicate vertices per face; positions must survive.
    for (Eigen::Index i = 0; i < back.faces.rows(); ++i) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR((back.vertices.row(back.faces(i, k)) - v.row(f(i, k))).norm(), 0, 1e-6) << name;
      }
    }
  }
}

TEST(MeshImport, BadInputGivesTypedErrors) {
  const auto dir = testing::fresh_temp_dir("mesh_bad");
  EXPECT_EQ(import_error(dir / "missing.obj"), ErrorCode::kNotFound);
  write_file_atomic(dir / "notes.xyz123", "hello", "test");
  EXPECT_EQ(import_error(dir / "notes.xyz123"), ErrorCode::kUnsupported);
  write_file_atomic(dir / "garbage.ply", std::string(2000, '\x7f'), "test");
  EXPECT_EQ(import_error(dir / "garbage.ply"), ErrorCode::kBadFormat);
  write_file_atomic(dir / "garbage.fbx", "Kaydara FBX Binary  \x00\x1a\x00 truncated", "test");
  EXPECT_EQ(import_error(dir / "garbage.fbx"), ErrorCode::kBadFormat);
  write_file_atomic(dir / "empty.obj", "", "test");
  EXPECT_EQ(import_error(dir / "empty.obj"), ErrorCode::kBadFormat);
  write_file_atomic(dir / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "test");
  EXPECT_EQ(import_error(dir / "points.obj"), ErrorCode::kBadFormat);
  write_file_atomic(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "test");
  EXPECT_EQ(import_error(dir / "nan.obj"), ErrorCode::kBadFormat);
  write_file_atomic(dir / "inf.obj", "v 0 0 0\nv 1e40 0 0\nv 0 1 0\nf 1 2 3\n", "test");
  EXPECT_EQ(import_error(dir / "inf.obj"), ErrorCode::kBadFormat);
}

TEST(MeshExport, RefusesUnknownExtensionAndNonFinite) {
  const auto dir = testing::fresh_temp_dir("mesh_export_bad");
  MatX3f v(3, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  MatX3i f(1, 3);
  f << 0, 1, 2;
  EXPECT_THROW(write_mesh(dir / "x.stl", v, f), Error);
  v(1, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(write_mesh(dir / "x.ply", v, f), Error);
  EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace
}  // namespace atu::io
