#include "atu/io/mesh_import.h"

#include <assimp/importerdesc.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "atu/core/error.h"
#include "atu/core/log.h"

// Debian builds assimp with its internal assertions on, and a failed one aborts the process
// (seen with files from assimp-testmodels' own "invalid" folder). Defining the handler here
// interposes the library's: a failed assertion becomes an exception, which ReadFile turns
// into a failed import that atu reports as a bad file.
namespace Assimp {
void aiAssertViolation(const char* expression, const char* file, int line) {
  throw std::runtime_error(fmt::format("assimp internal check failed: {} ({}:{})", expression, file, line));
}
}  // namespace Assimp

namespace atu::io {
namespace fs = std::filesystem;

namespace {

constexpr const char* kStage = "mesh import";

// OFF and PLY headers declare element counts that assimp trusts and allocates for; a tiny
// file declaring billions of vertices keeps it busy for minutes (assimp-testmodels'
// invalid/OutOfMemory.off). Each element needs at least one byte per value in the file.
void check_declared_counts(const fs::path& path, const std::string& extension) {
  std::string lower = extension;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower != ".off" && lower != ".ply") return;
  std::ifstream in(path, std::ios::binary);
  std::string header(4096, '\0');
  in.read(header.data(), static_cast<std::streamsize>(header.size()));
  header.resize(static_cast<size_t>(in.gcount()));
  std::error_code ec;
  const double file_size = static_cast<double>(fs::file_size(path, ec));
  double declared = 0;  // minimal bytes the declared elements need
  std::istringstream lines(header);
  std::string line;
  if (lower == ".off") {
    std::getline(lines, line);  // "OFF"
    while (std::getline(lines, line) && (line.empty() || line[0] == '#')) {
    }
    std::istringstream counts(line);
    double vertices = 0, faces = 0;
    counts >> vertices >> faces;
    declared = vertices * 3 + faces * 4;
  } else {
    while (std::getline(lines, line) && line.rfind("end_header", 0) != 0) {
      std::istringstream words(line);
      std::string keyword, name;
      double count = 0;
      words >> keyword >> name >> count;
      if (keyword == "element") declared += count * (name == "face" ? 4 : 3);
    }
  }
  if (declared > file_size) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "header declares more elements than a {} byte file can hold",
         static_cast<long long>(file_size));
  }
}

}  // namespace

std::string supported_mesh_extensions() {
  Assimp::Importer importer;
  std::string list;
  importer.GetExtensionList(list);
  return list;
}

RawMesh import_mesh(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::kNotFound, kStage, path.string(), "no such file");
  if (fs::is_directory(path, ec)) fail(ErrorCode::kBadValue, kStage, path.string(), "is a folder, expected a mesh file");
  const std::string extension = path.extension().string();
  Assimp::Importer importer;
  if (extension.empty() || !importer.IsExtensionSupported(extension)) {
    fail(ErrorCode::kUnsupported, kStage, path.string(),
         "unknown mesh extension '{}' (supported: OBJ, PLY, STL, glTF/GLB, FBX, DAE/ZAE, BLEND, X and "
         "the rest of assimp's list: {})",
         extension, supported_mesh_extensions());
  }
  if (fs::file_size(path, ec) == 0) fail(ErrorCode::kBadFormat, kStage, path.string(), "file is empty");
  check_declared_counts(path, extension);

  // Lines and points are removed; the rest triangulated and flattened into world space.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_SortByPType;
  const aiScene* scene = nullptr;
  try {
    scene = importer.ReadFile(path.string(), flags);
  } catch (const std::exception& e) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "cannot parse: {}", e.what());
  }
  if (!scene || !scene->mRootNode) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "cannot parse as {}: {}", extension, importer.GetErrorString());
  }

  RawMesh raw;
  if (const aiImporterDesc* desc = importer.GetImporterInfo(importer.GetImporterIndex(extension.c_str()))) {
    raw.format = desc->mName;
  }
  // Every mesh instance in the node tree, with its node's global transform.
  std::vector<std::pair<const aiMesh*, aiMatrix4x4>> instances;
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack{{scene->mRootNode, scene->mRootNode->mTransformation}};
  while (!stack.empty()) {
    const auto [node, global] = stack.back();
    stack.pop_back();
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      if (node->mMeshes[i] < scene->mNumMeshes) instances.emplace_back(scene->mMeshes[node->mMeshes[i]], global);
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) {
      stack.emplace_back(node->mChildren[c], global * node->mChildren[c]->mTransformation);
    }
  }
  auto global_transform = [&](const aiNode* node) {
    aiMatrix4x4 m = node->mTransformation;
    for (const aiNode* p = node->mParent; p; p = p->mParent) m = p->mTransformation * m;
    return m;
  };

  size_t total_vertices = 0, total_faces = 0;
  for (const auto& [mesh, transform] : instances) {
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    total_vertices += mesh->mNumVertices;
    total_faces += mesh->mNumFaces;
  }
  if (total_faces == 0) {
    fail(ErrorCode::kBadFormat, kStage, path.string(), "contains no triangles ({} meshes, none with faces)",
         scene->mNumMeshes);
  }
  if (total_vertices > static_cast<size_t>(INT32_MAX)) {
    fail(ErrorCode::kUnsupported, kStage, path.string(), "{} vertices is more than atu handles", total_vertices);
  }
  raw.vertices.resize(static_cast<Eigen::Index>(total_vertices), 3);
  raw.faces.resize(static_cast<Eigen::Index>(total_faces), 3);
  Eigen::Index v_base = 0, f_out = 0;
  std::vector<aiVector3D> posed;
  std::vector<float> weight_sum;
  for (size_t m = 0; m < instances.size(); ++m) {
    const aiMesh* mesh = instances[m].first;
    const aiMatrix4x4& node_transform = instances[m].second;
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    ++raw.source_meshes;
    // Rigged meshes are placed by their bones (the pose the scene graph stores, which is
    // what viewers show), the rest by their node; unweighted remainders follow the node.
    posed.assign(mesh->mNumVertices, aiVector3D(0, 0, 0));
    weight_sum.assign(mesh->mNumVertices, 0.0f);
    for (unsigned b = 0; b < mesh->mNumBones; ++b) {
      const aiBone* bone = mesh->mBones[b];
      const aiNode* bone_node = scene->mRootNode->FindNode(bone->mName);
      if (!bone_node) continue;
      const aiMatrix4x4 skin = global_transform(bone_node) * bone->mOffsetMatrix;
      for (unsigned w = 0; w < bone->mNumWeights; ++w) {
        const aiVertexWeight& vw = bone->mWeights[w];
        if (vw.mVertexId >= mesh->mNumVertices || !(vw.mWeight > 0)) continue;
        posed[vw.mVertexId] += vw.mWeight * (skin * mesh->mVertices[vw.mVertexId]);
        weight_sum[vw.mVertexId] += vw.mWeight;
      }
    }
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& original = mesh->mVertices[v];
      if (!std::isfinite(original.x) || !std::isfinite(original.y) || !std::isfinite(original.z)) {
        fail(ErrorCode::kBadFormat, kStage, path.string(), "vertex {} of mesh {} has a non-finite coordinate ({}, {}, {})",
             v, m, original.x, original.y, original.z);
      }
      aiVector3D p = posed[v];
      const float rest = 1.0f - weight_sum[v];
      if (weight_sum[v] > 0 && std::abs(rest) > 1e-4f) p /= weight_sum[v];  // renormalise partial weights
      if (weight_sum[v] <= 0) p = node_transform * original;
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        fail(ErrorCode::kBadFormat, kStage, path.string(), "vertex {} of mesh {} is non-finite after its transform", v, m);
      }
      raw.vertices.row(v_base + v) << p.x, p.y, p.z;
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) {
        ++raw.skipped_primitives;
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= mesh->mNumVertices) {
          fail(ErrorCode::kBadFormat, kStage, path.string(), "face {} of mesh {} indexes vertex {} of {}", f, m,
               face.mIndices[k], mesh->mNumVertices);
        }
        raw.faces(f_out, k) = static_cast<int>(v_base + face.mIndices[k]);
      }
      ++f_out;
    }
    v_base += mesh->mNumVertices;
  }
  raw.vertices.conservativeResize(v_base, 3);
  raw.faces.conservativeResize(f_out, 3);
  if (f_out == 0) fail(ErrorCode::kBadFormat, kStage, path.string(), "contains no triangles");
  spdlog::debug("{}: {} vertices, {} triangles from {} meshes ({})", path.string(), raw.vertices.rows(),
                raw.faces.rows(), raw.source_meshes, raw.format);
  return raw;
}

}  // namespace atu::io
