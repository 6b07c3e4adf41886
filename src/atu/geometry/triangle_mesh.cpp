#include "atu/geometry/triangle_mesh.h"

namespace atu::geometry {

Eigen::AlignedBox3f bounding_box(const MatX3f& vertices) {
  Eigen::AlignedBox3f box;
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) box.extend(vertices.row(i).transpose());
  return box;
}

MatX3f face_normals(const MatX3f& vertices, const MatX3i& faces) {
  MatX3f normals(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3f a = vertices.row(faces(f, 0));
    const Eigen::Vector3f b = vertices.row(faces(f, 1));
    const Eigen::Vector3f c = vertices.row(faces(f, 2));
    Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    normals.row(f) = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
  }
  return normals;
}

MatX3f vertex_normals(const MatX3f& vertices, const MatX3i& faces) {
  MatX3f normals = MatX3f::Zero(vertices.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3f a = vertices.row(faces(f, 0));
    const Eigen::Vector3f b = vertices.row(faces(f, 1));
    const Eigen::Vector3f c = vertices.row(faces(f, 2));
    const Eigen::Vector3f n = (b - a).cross(c - a);  // length = 2 * area: area weighting
    for (int k = 0; k < 3; ++k) normals.row(faces(f, k)) += n.transpose();
  }
  for (Eigen::Index v = 0; v < normals.rows(); ++v) {
    const float len = normals.row(v).norm();
    if (len > 0) normals.row(v) /= len;
  }
  return normals;
}

Eigen::VectorXf face_areas(const MatX3f& vertices, const MatX3i& faces) {
  Eigen::VectorXf areas(faces.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3f a = vertices.row(faces(f, 0));
    const Eigen::Vector3f b = vertices.row(faces(f, 1));
    const Eigen::Vector3f c = vertices.row(faces(f, 2));
    areas(f) = 0.5f * (b - a).cross(c - a).norm();
  }
  return areas;
}

MatX3f transform_vertices(const MatX3f& vertices, const Eigen::Matrix3f& rotation, float scale,
                          const Eigen::Vector3f& offset) {
  MatX3f out(vertices.rows(), 3);
  const Eigen::Matrix3f m = scale * rotation;
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    out.row(i) = (m * vertices.row(i).transpose() + offset).transpose();
  }
  return out;
}

}  // namespace atu::geometry
