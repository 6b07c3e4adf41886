// The triangle mesh every layer passes around: vertex positions and faces, nothing else.
// Attributes (normals, features, colours) travel as separate matrices, libigl style.
#pragma once

#include "atu/core/matrix_types.h"

namespace atu::geometry {

struct TriangleMesh {
  MatX3f vertices;  // (V,3) float32
  MatX3i faces;     // (F,3) int32, counter-clockwise seen from outside

  int num_vertices() const { return static_cast<int>(vertices.rows()); }
  int num_faces() const { return static_cast<int>(faces.rows()); }
};

// Axis-aligned bounds of the vertices; empty box for no vertices.
Eigen::AlignedBox3f bounding_box(const MatX3f& vertices);

// Face normals (F,3), unit length; zero for degenerate faces.
MatX3f face_normals(const MatX3f& vertices, const MatX3i& faces);

// Area-weighted vertex normals (V,3), unit length; zero for isolated vertices.
MatX3f vertex_normals(const MatX3f& vertices, const MatX3i& faces);

// Face areas (F).
Eigen::VectorXf face_areas(const MatX3f& vertices, const MatX3i& faces);

// Applies x' = scale * rotation * x + offset to every vertex.
MatX3f transform_vertices(const MatX3f& vertices, const Eigen::Matrix3f& rotation, float scale,
                          const Eigen::Vector3f& offset);

}  // namespace atu::geometry
