#include "atu/body/point_maps.h"

#include <algorithm>
#include <limits>

#include "atu/core/error.h"

namespace atu::body {
namespace {

PointMap empty_map(const BodyModelData& model, int k) {
  PointMap map;
  map.from_joints = MatXf::Zero(k, model.num_joints());
  map.from_vertices = MatXf::Zero(k, model.num_vertices());
  map.valid.assign(static_cast<size_t>(k), 0);
  return map;
}

// Vertices whose strongest skinning weight belongs to one of the given joints.
std::vector<int> vertices_of(const BodyModelData& model, const std::vector<int>& joints) {
  std::vector<int> out;
  for (int v = 0; v < model.num_vertices(); ++v) {
    Eigen::Index best;
    model.skinning_weights.row(v).maxCoeff(&best);
    if (std::find(joints.begin(), joints.end(), static_cast<int>(best)) != joints.end()) out.push_back(v);
  }
  return out;
}

// The candidate maximising score, or -1.
template <typename Score>
int best_vertex(const std::vector<int>& candidates, Score score) {
  int best = -1;
  float best_score = -std::numeric_limits<float>::infinity();
  for (int v : candidates) {
    const float s = score(v);
    if (s > best_score) {
      best_score = s;
      best = v;
    }
  }
  return best;
}

}  // namespace

int model_joint_of_smpl(const BodyModelData& model, int k) {
  if (k < 0 || model.smpl_joints.size() == 0 || !model.smpl_joints.valid[k]) return -1;
  Eigen::Index j;
  model.smpl_joints.from_joints.row(k).maxCoeff(&j);
  return model.smpl_joints.from_joints(k, j) > 0.5f ? static_cast<int>(j) : -1;
}

MatX3f rest_points(const BodyModelData& model, const PointMap& map) {
  const MatX3f joints = model.joint_regressor * model.template_vertices;
  return map.from_joints * joints + map.from_vertices * model.template_vertices;
}

PointMap smpl_joint_map(const BodyModelData& model, const std::array<std::string, kSmplJointCount>& model_joint) {
  PointMap map = empty_map(model, kSmplJointCount);
  for (int k = 0; k < kSmplJointCount; ++k) {
    map.names.push_back(kSmplJointNames[k]);
    const int j = model_joint[k].empty() ? -1 : model.joint_index(model_joint[k]);
    if (j < 0) continue;
    map.from_joints(k, j) = 1.0f;
    map.valid[k] = 1;
  }
  return map;
}

PointMap smpl_joint_map_by_name(const BodyModelData& model) {
  std::array<std::string, kSmplJointCount> names;
  for (int k = 0; k < kSmplJointCount; ++k) names[k] = kSmplJointNames[k];
  if (model.joint_index("left_hand") < 0 && model.joint_index("left_middle1") >= 0) {
    names[smpl_joint_index("left_hand")] = "left_middle1";
    names[smpl_joint_index("right_hand")] = "right_middle1";
  }
  return smpl_joint_map(model, names);
}

PointMap derive_blazepose_map(const BodyModelData& model) {
  if (model.smpl_joints.size() != kSmplJointCount) {
    fail(ErrorCode::kInternal, "body model", model.name, "the BlazePose map needs the SMPL joint map first");
  }
  PointMap map = empty_map(model, kBlazePoseLandmarkCount);
  for (const char* name : kBlazePoseLandmarkNames) map.names.push_back(name);
  const MatX3f smpl = rest_points(model, model.smpl_joints);
  const MatX3f& v = model.template_vertices;
  auto joint_of = [&](const char* smpl_name) {
    const int k = smpl_joint_index(smpl_name);
    for (int j = 0; j < model.num_joints(); ++j) {
      if (model.smpl_joints.from_joints(k, j) == 1.0f) return j;
    }
    return -1;
  };
  auto set_joint = [&](int landmark, const char* smpl_name) {
    const int k = smpl_joint_index(smpl_name);
    if (!model.smpl_joints.valid[k]) return;
    map.from_joints.row(landmark) = model.smpl_joints.from_joints.row(k);
    map.from_vertices.row(landmark) = model.smpl_joints.from_vertices.row(k);
    map.valid[landmark] = 1;
  };
  auto set_vertex = [&](int landmark, int vertex) {
    if (vertex < 0) return;
    map.from_vertices(landmark, vertex) = 1.0f;
    map.valid[landmark] = 1;
  };
  auto point = [&](const char* smpl_name) -> Eigen::Vector3f { return smpl.row(smpl_joint_index(smpl_name)).transpose(); };

  // Limbs: joints, in BlazePose's order.
  const char* joint_landmarks[][2] = {{"left_shoulder", "left_shoulder"}, {"right_shoulder", "right_shoulder"},
                                      {"left_elbow", "left_elbow"},       {"right_elbow", "right_elbow"},
                                      {"left_wrist", "left_wrist"},       {"right_wrist", "right_wrist"},
                                      {"left_hip", "left_hip"},           {"right_hip", "right_hip"},
                                      {"left_knee", "left_knee"},         {"right_knee", "right_knee"},
                                      {"left_ankle", "left_ankle"},       {"right_ankle", "right_ankle"}};
  for (const auto& [landmark, joint] : joint_landmarks) {
    const int index = static_cast<int>(std::find(map.names.begin(), map.names.end(), landmark) - map.names.begin());
    set_joint(index, joint);
  }

  // Head: nose tip on the midline in front; eyes, mouth and ears placed from it by average
  // adult facial proportions (scaled by the head's height) and snapped to the surface.
  const Eigen::Vector3f head = point("head"), neck = point("neck");
  std::vector<int> head_vertices;
  for (int i = 0; i < model.num_vertices(); ++i) {
    if (v(i, 1) > 0.5f * (head.y() + neck.y()) && std::abs(v(i, 0) - head.x()) < 0.15f && std::abs(v(i, 2) - head.z()) < 0.2f) {
      head_vertices.push_back(i);
    }
  }
  if (!head_vertices.empty()) {
    float top = -std::numeric_limits<float>::infinity();
    for (int i : head_vertices) top = std::max(top, v(i, 1));
    const float s = std::max(0.5f, (top - neck.y()) / 0.24f);  // 0.24 m: neck joint to crown, adult
    const int nose = best_vertex(head_vertices, [&](int i) {
      return v(i, 2) - 10.0f * std::max(0.0f, std::abs(v(i, 0) - head.x()) - 0.01f * s);
    });
    set_vertex(0, nose);
    const Eigen::Vector3f n = v.row(nose).transpose();
    // The frontmost head vertex near (x, y): the surface a camera in front sees there.
    auto front = [&](float x, float y) {
      return best_vertex(head_vertices, [&](int i) {
        const float dx = v(i, 0) - x, dy = v(i, 1) - y;
        return v(i, 2) - 4.0f * std::sqrt(dx * dx + dy * dy);
      });
    };
    const float eye_y = n.y() + 0.045f * s, mouth_y = n.y() - 0.03f * s;
    // BlazePose's "left" is the subject's left: +X for a model facing +Z.
    set_vertex(1, front(n.x() + 0.016f * s, eye_y));
    set_vertex(2, front(n.x() + 0.032f * s, eye_y));
    set_vertex(3, front(n.x() + 0.046f * s, eye_y));
    set_vertex(4, front(n.x() - 0.016f * s, eye_y));
    set_vertex(5, front(n.x() - 0.032f * s, eye_y));
    set_vertex(6, front(n.x() - 0.046f * s, eye_y));
    set_vertex(9, front(n.x() + 0.024f * s, mouth_y));
    set_vertex(10, front(n.x() - 0.024f * s, mouth_y));
    const float ear_y = n.y() + 0.015f * s;
    auto ear = [&](float side) {
      return best_vertex(head_vertices, [&](int i) {
        return side * (v(i, 0) - head.x()) - 3.0f * std::abs(v(i, 1) - ear_y) - 1.0f * std::abs(v(i, 2) - (head.z() - 0.0f));
      });
    };
    set_vertex(7, ear(1.0f));
    set_vertex(8, ear(-1.0f));
  }

  // Hands: along the wrist -> hand direction; index and pinky at the far end on the thumb
  // side (+Z, the thumb points forward in T- and A-pose) and the other; thumb: frontmost.
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const Eigen::Vector3f wrist = point(left ? "left_wrist" : "right_wrist");
    const Eigen::Vector3f hand = point(left ? "left_hand" : "right_hand");
    const Eigen::Vector3f along = (hand - wrist).normalized();
    std::vector<int> hand_vertices = vertices_of(model, {joint_of(left ? "left_wrist" : "right_wrist"), joint_of(left ? "left_hand" : "right_hand")});
    if (hand_vertices.empty()) continue;
    float reach = 0;
    for (int i : hand_vertices) reach = std::max(reach, (v.row(i).transpose() - wrist).dot(along));
    std::vector<int> tips;
    for (int i : hand_vertices) {
      if ((v.row(i).transpose() - wrist).dot(along) > 0.8f * reach) tips.push_back(i);
    }
    set_vertex(left ? 19 : 20, best_vertex(tips, [&](int i) { return v(i, 2); }));
    set_vertex(left ? 17 : 18, best_vertex(tips, [&](int i) { return -v(i, 2); }));
    set_vertex(left ? 21 : 22, best_vertex(hand_vertices, [&](int i) {
      return v(i, 2) - 0.3f * std::abs((v.row(i).transpose() - wrist).dot(along) - 0.5f * reach);
    }));
  }

  // Feet: heel = the rearmost low vertex, foot index = the frontmost (the toe tip).
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 0;
    const Eigen::Vector3f ankle = point(left ? "left_ankle" : "right_ankle");
    std::vector<int> foot_vertices = vertices_of(model, {joint_of(left ? "left_ankle" : "right_ankle"), joint_of(left ? "left_foot" : "right_foot")});
    std::vector<int> low;
    for (int i : foot_vertices) {
      if (v(i, 1) < ankle.y()) low.push_back(i);
    }
    if (low.empty()) low = foot_vertices;
    set_vertex(left ? 29 : 30, best_vertex(low, [&](int i) { return -v(i, 2) - 0.5f * v(i, 1) - 0.5f * std::abs(v(i, 0) - ankle.x()); }));
    set_vertex(left ? 31 : 32, best_vertex(low, [&](int i) { return v(i, 2) - 0.5f * v(i, 1); }));
  }
  return map;
}

}  // namespace atu::body
