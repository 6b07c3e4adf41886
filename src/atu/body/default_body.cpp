#include "atu/body/default_body.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

#include "atu/body/joint_names.h"
#include "atu/body/joint_regressor.h"
#include "atu/body/point_maps.h"
#include "atu/body/skinning_weights.h"
#include "atu/core/error.h"
#include "atu/core/log.h"
#include "atu/core/parallel.h"
#include "atu/core/paths.h"
#include "atu/geometry/clean_mesh.h"
#include "atu/geometry/edge_topology.h"
#include "atu/geometry/self_intersection.h"
#include "atu/geometry/split_nonmanifold.h"
#include "atu/geometry/surface_nets.h"

namespace atu::body {
namespace {

using Vec3 = Eigen::Vector3f;

// Bump when the generated model changes, so stale caches are rebuilt.
constexpr int kDefaultBodyVersion = 11;
constexpr int kShapes = 10;
constexpr float kStature = 1.70f;
const char* const kShapeNames[kShapes] = {"height",     "weight",       "shoulder_width", "hip_width", "arm_length",
                                          "leg_length", "torso_length", "head_size",      "muscle",    "belly"};

enum Joint {
  kPelvis, kLHip, kRHip, kSpine1, kLKnee, kRKnee, kSpine2, kLAnkle, kRAnkle, kSpine3, kLFoot, kRFoot,
  kNeck, kLCollar, kRCollar, kHead, kLShoulder, kRShoulder, kLElbow, kRElbow, kLWrist, kRWrist, kLHand, kRHand
};

// Multipliers a shape vector applies (1 at beta = 0). One unit of beta is about one
// standard deviation of adults for that measure.
struct ShapeFactors {
  float stature, girth, shoulders, hips, arms, legs, torso, head, muscle, belly;
  explicit ShapeFactors(const float* beta)
      : stature(1 + 0.045f * beta[0]),
        girth(1 + 0.10f * beta[1]),
        shoulders(1 + 0.07f * beta[2]),
        hips(1 + 0.07f * beta[3]),
        arms(1 + 0.05f * beta[4]),
        legs(1 + 0.05f * beta[5]),
        torso(1 + 0.05f * beta[6]),
        head(1 + 0.05f * beta[7]),
        muscle(1 + 0.07f * beta[8]),
        belly(1 + 0.12f * beta[9]) {}
};

// Joint positions and each joint's segment end ("tip": its child, or the crown, finger tips
// and toe tips), T-pose, in metres.
struct Skeleton {
  std::array<Vec3, kSmplJointCount> joint;
  std::array<Vec3, kSmplJointCount> tip;
};

// Rest pose: A-pose, upper arms 45 degrees below horizontal. From there the common poses
// (arms by the side, arms out) are 45-degree rotations, which linear blend skinning handles
// without folding the armpit; a T-pose rest would need 80-90 degrees for arms down.
constexpr float kArmDrop = 0.785398f;

// Unit direction of the arm in the rest pose; side 0 is the left (+X).
Vec3 arm_direction(int side) {
  const float x = side == 0 ? 1.0f : -1.0f;
  return {x * std::cos(kArmDrop), -std::sin(kArmDrop), 0};
}

// Axes of the hand: x along the arm, y the back of the hand, z forward (the thumb side).
Eigen::Matrix3f hand_frame(int side) {
  const float x = side == 0 ? 1.0f : -1.0f;
  Eigen::Matrix3f m;
  m.col(0) = arm_direction(side);
  m.col(1) = Vec3(x * std::sin(kArmDrop), std::cos(kArmDrop), 0);
  m.col(2) = Vec3(0, 0, 1);
  return m;
}

Skeleton make_skeleton(const ShapeFactors& s) {
  const float f = kStature * s.stature;
  Skeleton k;
  auto& j = k.joint;
  const float ankle_y = 0.041f * f;
  const float knee_y = ankle_y + 0.236f * f * s.legs;
  const float hip_y = knee_y + 0.223f * f * s.legs;
  const float pelvis_y = hip_y + 0.053f * f;
  const float spine1_y = pelvis_y + 0.065f * f * s.torso;
  const float spine2_y = spine1_y + 0.076f * f * s.torso;
  const float spine3_y = spine2_y + 0.035f * f * s.torso;
  const float neck_y = spine3_y + 0.130f * f * s.torso;
  const float head_y = neck_y + 0.059f * f * s.head;
  const float shoulder_y = spine3_y + 0.089f * f * s.torso;
  j[kPelvis] = {0, pelvis_y, 0};
  j[kSpine1] = {0, spine1_y, -0.006f * f};
  j[kSpine2] = {0, spine2_y, -0.002f * f};
  j[kSpine3] = {0, spine3_y, -0.006f * f};
  j[kNeck] = {0, neck_y, -0.012f * f};
  j[kHead] = {0, head_y, -0.002f * f};
  for (int side = 0; side < 2; ++side) {
    const float x = side == 0 ? 1.0f : -1.0f;  // left is +X
    const int o = side;
    j[kLHip + o] = {x * 0.048f * f * s.hips, hip_y, 0.0f};
    j[kLKnee + o] = {x * 0.054f * f * s.hips, knee_y, 0.004f * f};
    j[kLAnkle + o] = {x * 0.058f * f * s.hips, ankle_y, -0.010f * f};
    j[kLFoot + o] = {x * 0.064f * f * s.hips, 0.012f * f, 0.066f * f};
    j[kLCollar + o] = {x * 0.047f * f * s.shoulders, spine3_y + 0.077f * f * s.torso, -0.004f * f};
    j[kLShoulder + o] = {x * 0.106f * f * s.shoulders, shoulder_y, -0.008f * f};
    const Vec3 arm = arm_direction(o);
    j[kLElbow + o] = j[kLShoulder + o] + 0.153f * f * s.arms * arm + Vec3(0, 0, -0.004f * f);
    j[kLWrist + o] = j[kLElbow + o] + 0.153f * f * s.arms * arm + Vec3(0, 0, 0.002f * f);
    j[kLHand + o] = j[kLWrist + o] + 0.047f * f * s.arms * arm;
  }
  for (int i = 0; i < kSmplJointCount; ++i) k.tip[i] = j[i];
  auto set_tip = [&](int joint, const Vec3& tip) { k.tip[joint] = tip; };
  set_tip(kPelvis, j[kSpine1]);
  set_tip(kSpine1, j[kSpine2]);
  set_tip(kSpine2, j[kSpine3]);
  set_tip(kSpine3, j[kNeck]);
  set_tip(kNeck, j[kHead]);
  set_tip(kHead, j[kHead] + Vec3(0, 0.085f * f * s.head, 0));
  for (int o = 0; o < 2; ++o) {
    set_tip(kLHip + o, j[kLKnee + o]);
    set_tip(kLKnee + o, j[kLAnkle + o]);
    set_tip(kLAnkle + o, j[kLFoot + o]);
    set_tip(kLFoot + o, j[kLFoot + o] + Vec3(0, -0.004f * f, 0.038f * f));
    set_tip(kLCollar + o, j[kLShoulder + o]);
    set_tip(kLShoulder + o, j[kLElbow + o]);
    set_tip(kLElbow + o, j[kLWrist + o]);
    set_tip(kLWrist + o, j[kLHand + o]);
    set_tip(kLHand + o, j[kLHand + o] + 0.047f * f * s.arms * arm_direction(o));
  }
  return k;
}

// --- Signed distance primitives (Inigo Quilez's formulas) -----------------------------------

float round_cone(const Vec3& p, const Vec3& a, const Vec3& b, float r1, float r2) {
  const Vec3 ba = b - a;
  const float l2 = ba.squaredNorm();
  const float rr = r1 - r2;
  const float a2 = l2 - rr * rr;
  const float il2 = 1.0f / l2;
  const Vec3 pa = p - a;
  const float y = pa.dot(ba);
  const float z = y - l2;
  const float x2 = (pa * l2 - ba * y).squaredNorm();
  const float y2 = y * y * l2;
  const float z2 = z * z * l2;
  const float k = (rr > 0 ? 1.0f : (rr < 0 ? -1.0f : 0.0f)) * rr * rr * x2;
  if ((z > 0 ? 1.0f : -1.0f) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - r2;
  if ((y > 0 ? 1.0f : -1.0f) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - r1;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

// frame: world_from_local rotation of the ellipsoid's axes.
float ellipsoid(const Vec3& p, const Vec3& centre, const Vec3& radii, const Eigen::Matrix3f& frame) {
  const Vec3 q = frame.transpose() * (p - centre);
  const float k0 = q.cwiseQuotient(radii).norm();
  const float k1 = q.cwiseQuotient(radii.cwiseProduct(radii)).norm();
  return k1 > 0 ? k0 * (k0 - 1.0f) / k1 : -radii.minCoeff();
}

float smooth_min(float a, float b, float k) {
  if (k <= 0) return std::min(a, b);
  const float h = std::max(k - std::abs(a - b), 0.0f) / k;
  return std::min(a, b) - h * h * k * 0.25f;
}

struct Primitive {
  enum Kind { kCone, kEllipsoid, kCarve } kind;
  Vec3 a, b;      // cone end points; ellipsoid / carve centre in a
  float r1, r2;   // cone radii; carve radius in r1
  Vec3 radii;     // ellipsoid radii
  Eigen::Matrix3f frame;  // ellipsoid axes (world_from_local)
  float blend;    // smooth-union (or carve) width with what came before in its group
  int joint;      // body part: the SMPL joint whose bone it belongs to
  int group;      // 0 torso; each limb and the head are their own group

  float distance(const Vec3& p) const {
    switch (kind) {
      case kCone: return round_cone(p, a, b, r1, r2);
      case kEllipsoid: return ellipsoid(p, a, radii, frame);
      case kCarve: return (p - a).norm() - r1;
    }
    return 1e9f;
  }
};

// Groups: torso, head (with neck), left arm, right arm, left leg, right leg.
constexpr int kGroups = 6;
// How widely each group blends into the torso, in metres for a 1.70 m body.
constexpr float kGroupBlend[kGroups] = {0, 0.05f, 0.04f, 0.04f, 0.05f, 0.05f};

class BodySdf {
 public:
  explicit BodySdf(const ShapeFactors& s) : s_(s), k_(make_skeleton(s)) { build(); }

  const Skeleton& skeleton() const { return k_; }

  // Each group is a smooth union of its primitives; head and arms then blend into the torso,
  // and the legs blend into each other narrowly before blending into the torso.
  float operator()(const Vec3& p) const {
    float group[kGroups];
    for (float& g : group) g = 1e9f;
    for (const Primitive& q : primitives_) {
      float& d = group[q.group];
      const float di = q.distance(p);
      d = q.kind == Primitive::kCarve ? -smooth_min(-d, di, q.blend) : smooth_min(d, di, q.blend);
    }
    const float scale = k_.joint[kPelvis].y() / 0.94f;
    float d = group[0];
    for (int g = 1; g <= 3; ++g) d = smooth_min(d, group[g], kGroupBlend[g] * scale);
    // The legs meet each other only in a narrow crease, so they stay apart below the crotch.
    return smooth_min(d, smooth_min(group[4], group[5], 0.012f * scale), kGroupBlend[4] * scale);
  }

  // The joint of the primitive nearest to p (carves excluded).
  int part(const Vec3& p) const {
    float best = 1e9f;
    int joint = 0;
    for (const Primitive& q : primitives_) {
      if (q.kind == Primitive::kCarve) continue;
      const float di = q.distance(p);
      if (di < best) {
        best = di;
        joint = q.joint;
      }
    }
    return joint;
  }

 private:
  void cone(const Vec3& a, const Vec3& b, float r1, float r2, float blend, int joint) {
    primitives_.push_back({Primitive::kCone, a, b, r1, r2, Vec3::Zero(), Eigen::Matrix3f::Identity(), blend, joint, group_});
  }
  void blob(const Vec3& centre, const Vec3& radii, float blend, int joint,
            const Eigen::Matrix3f& frame = Eigen::Matrix3f::Identity()) {
    primitives_.push_back({Primitive::kEllipsoid, centre, centre, 0, 0, radii, frame, blend, joint, group_});
  }
  void carve(const Vec3& centre, float radius, float blend) {
    primitives_.push_back({Primitive::kCarve, centre, centre, radius, 0, Vec3::Zero(), Eigen::Matrix3f::Identity(), blend, kHead, group_});
  }

  void build() {
    const auto& j = k_.joint;
    const float f = kStature * s_.stature;
    const float g = s_.girth, m = s_.muscle, h = s_.head;
    // Torso, bottom to top.
    blob(j[kPelvis] + Vec3(0, -0.012f, -0.004f) * f, Vec3(0.094f * s_.hips * g, 0.066f, 0.064f * g) * f, 0, kPelvis);
    for (int x : {1, -1}) {
      blob(Vec3(x * 0.046f * s_.hips * f, j[kLHip].y() + 0.018f * f, -0.036f * f * g), Vec3(0.052f, 0.056f, 0.05f) * f * g,
           0.03f * f, kPelvis);
    }
    blob(j[kSpine1] + Vec3(0, -0.004f, 0.006f) * f, Vec3(0.082f * g, 0.075f, 0.058f * g * s_.belly) * f, 0.045f * f, kSpine1);
    blob(j[kSpine2] + Vec3(0, 0.0f, 0.008f) * f, Vec3(0.086f * g, 0.07f, 0.06f * g * std::sqrt(s_.belly)) * f, 0.045f * f, kSpine2);
    blob(j[kSpine3] + Vec3(0, 0.018f, 0.006f) * f, Vec3(0.097f * g * std::sqrt(s_.shoulders), 0.085f, 0.064f * g * m) * f,
         0.045f * f, kSpine3);
    for (int o = 0; o < 2; ++o) {
      // Trapezius and shoulder girdle from the collar to the shoulder, then the deltoid.
      cone(j[kLCollar + o] + Vec3(0, 0.004f, -0.006f) * f, j[kLShoulder + o] + Vec3(0, 0.004f, -0.004f) * f, 0.042f * f * g,
           0.037f * f * m, 0.035f * f, kLCollar + o);
      blob(j[kLShoulder + o] + Vec3(o == 0 ? 0.006f : -0.006f, 0.0f, 0.0f) * f, Vec3(0.037f, 0.036f, 0.038f) * f * m, 0.02f * f,
           kLShoulder + o);
    }
    // Neck and head.
    group_ = 1;
    cone(j[kNeck] + Vec3(0, -0.012f, -0.004f) * f, j[kHead] + Vec3(0, 0.004f, 0.002f) * f, 0.036f * f * g, 0.031f * f,
         0.03f * f, kNeck);
    const Vec3 hc = j[kHead];
    auto head_point = [&](float x, float y, float z) { return Vec3(hc + Vec3(x, y, z) * f * h); };
    // Vertical layout after stature tables: crown +0.083, eyes +0.018, nose tip -0.010, mouth
    // -0.028, chin -0.05 (fractions of stature from the head joint).
    blob(head_point(0, 0.030f, -0.008f), Vec3(0.046f, 0.053f, 0.058f) * f * h, 0.02f * f, kHead);  // cranium
    blob(head_point(0, -0.005f, 0.014f), Vec3(0.040f, 0.046f, 0.046f) * f * h, 0.025f * f, kHead);  // face and jaw
    blob(head_point(0, -0.036f, 0.030f), Vec3(0.020f, 0.014f, 0.022f) * f * h, 0.015f * f, kHead);  // chin
    cone(head_point(0, 0.012f, 0.055f), head_point(0, -0.010f, 0.070f), 0.0055f * f * h, 0.0085f * f * h, 0.012f * f, kHead);
    for (float x : {1.0f, -1.0f}) {
      blob(head_point(x * 0.047f, 0.006f, -0.006f), Vec3(0.007f, 0.020f, 0.012f) * f * h, 0.008f * f, kHead);  // ears
      blob(head_point(x * 0.030f, -0.006f, 0.042f), Vec3(0.014f, 0.011f, 0.012f) * f * h, 0.015f * f, kHead);  // cheeks
    }
    blob(head_point(0, 0.031f, 0.053f), Vec3(0.036f, 0.008f, 0.011f) * f * h, 0.01f * f, kHead);  // brow ridge
    for (float x : {1.0f, -1.0f}) {
      blob(head_point(x * 0.008f, -0.009f, 0.062f), Vec3(0.006f, 0.005f, 0.006f) * f * h, 0.004f * f, kHead);  // nose wings
    }
    for (float x : {1.0f, -1.0f}) carve(head_point(x * 0.019f, 0.018f, 0.066f), 0.012f * f * h, 0.006f * f);  // eye sockets
    for (float x : {1.0f, -1.0f}) blob(head_point(x * 0.019f, 0.017f, 0.049f), Vec3(0.0105f, 0.0095f, 0.0105f) * f * h, 0.002f * f, kHead);
    blob(head_point(0, -0.022f, 0.058f), Vec3(0.016f, 0.0055f, 0.007f) * f * h, 0.006f * f, kHead);  // upper lip
    blob(head_point(0, -0.033f, 0.056f), Vec3(0.014f, 0.0055f, 0.007f) * f * h, 0.006f * f, kHead);  // lower lip
    carve(head_point(0, -0.028f, 0.066f), 0.0055f * f * h, 0.003f * f);  // mouth line
    // Arms and mitten hands (T-pose: along +-X, palms down, thumbs forward).
    for (int o = 0; o < 2; ++o) {
      group_ = 2 + o;
      cone(j[kLShoulder + o], j[kLElbow + o], 0.034f * f * g * m, 0.026f * f * g, 0.02f * f, kLShoulder + o);
      cone(j[kLElbow + o], j[kLWrist + o], 0.027f * f * g * m, 0.018f * f * g, 0.012f * f, kLElbow + o);
      const Vec3 w = j[kLWrist + o];
      const Eigen::Matrix3f hand = hand_frame(o);
      auto local = [&](float along, float up, float forward) { return Vec3(hand * Vec3(along, up, forward) * f); };
      blob(w + local(0.028f, -0.001f, 0.002f), Vec3(0.031f, 0.015f, 0.022f) * f * s_.arms, 0.012f * f, kLWrist + o, hand);
      blob(j[kLHand + o] + local(0.022f, -0.002f, -0.001f), Vec3(0.028f, 0.013f, 0.018f) * f * s_.arms, 0.01f * f,
           kLHand + o, hand);
      cone(w + local(0.014f, -0.004f, 0.016f), w + local(0.05f, -0.008f, 0.034f), 0.0095f * f, 0.0072f * f, 0.008f * f,
           kLWrist + o);
    }
    // Legs and feet.
    for (int o = 0; o < 2; ++o) {
      group_ = 4 + o;
      cone(j[kLHip + o] + Vec3(0, 0.02f, 0) * f, j[kLKnee + o], 0.050f * f * g, 0.035f * f * g, 0.03f * f, kLHip + o);
      cone(j[kLKnee + o], j[kLAnkle + o], 0.038f * f * g, 0.022f * f * g, 0.015f * f, kLKnee + o);
      blob(j[kLKnee + o] + Vec3(0, -0.092f, -0.010f) * f, Vec3(0.032f, 0.06f, 0.033f) * f * g * m, 0.025f * f, kLKnee + o);  // calf
      const Vec3 heel = j[kLAnkle + o] + Vec3(0, -0.021f, -0.024f) * f;
      cone(heel, j[kLFoot + o] + Vec3(0, 0.0f, 0) * f, 0.020f * f, 0.021f * f, 0.012f * f, kLAnkle + o);
      blob(j[kLFoot + o] + Vec3(0, 0.0f, 0.02f) * f, Vec3(0.027f, 0.011f, 0.025f) * f, 0.01f * f, kLFoot + o);
    }
  }

  ShapeFactors s_;
  Skeleton k_;
  std::vector<Primitive> primitives_;
  int group_ = 0;
};

// Moves v onto the zero level set of sdf by Newton steps along the numerical gradient.
Vec3 project_to_surface(const BodySdf& sdf, Vec3 v, float step) {
  for (int iteration = 0; iteration < 4; ++iteration) {
    const float d = sdf(v);
    Vec3 grad;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = step;
      grad[a] = (sdf(v + e) - sdf(v - e)) / (2 * step);
    }
    const float g2 = grad.squaredNorm();
    if (g2 < 1e-12f) break;
    v -= d * grad / g2;
    if (std::abs(d) < 1e-6f) break;
  }
  return v;
}

// Displacement of the template under a change of shape: each vertex follows the bones it is
// skinned to, keeping its axial position along the bone and scaling its radial offset.
MatX3f warp(const MatX3f& vertices, const MatXf& weights, const Skeleton& from, const Skeleton& to,
            const std::array<Vec3, kSmplJointCount>& radial_scale) {
  MatX3f out = MatX3f::Zero(vertices.rows(), 3);
  for (int j = 0; j < kSmplJointCount; ++j) {
    const Vec3 a0 = from.tip[j] - from.joint[j], a1 = to.tip[j] - to.joint[j];
    const float l0 = a0.norm(), l1 = a1.norm();
    const Vec3 d0 = a0 / l0, d1 = a1 / l1;
    const Eigen::Matrix3f r = Eigen::Quaternionf::FromTwoVectors(d0, d1).toRotationMatrix();
    for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
      const float w = weights(v, j);
      if (w == 0) continue;
      const Vec3 rel = vertices.row(v).transpose() - from.joint[j];
      const float u = rel.dot(d0) / l0;
      const Vec3 radial = rel - u * l0 * d0;
      const Vec3 moved = to.joint[j] + u * l1 * d1 + r * radial_scale[j].cwiseProduct(radial);
      out.row(v) += w * moved.transpose();
    }
  }
  return out;
}

std::array<Vec3, kSmplJointCount> radial_scales(const ShapeFactors& s) {
  std::array<Vec3, kSmplJointCount> g;
  const float u = s.stature;
  for (auto& v : g) v = Vec3::Constant(u * s.girth);
  g[kPelvis] = Vec3(u * s.girth * s.hips, u, u * s.girth);
  g[kSpine1] = Vec3(u * s.girth, u, u * s.girth * s.belly);
  g[kSpine2] = Vec3(u * s.girth, u, u * s.girth * std::sqrt(s.belly));
  g[kSpine3] = Vec3(u * s.girth * std::sqrt(s.shoulders), u, u * s.girth * s.muscle);
  g[kNeck] = Vec3(u * s.girth, u, u * s.girth);
  g[kHead] = Vec3::Constant(u * s.head);
  for (int o = 0; o < 2; ++o) {
    // Arms slope in the rest pose: scale their cross-section the same in every direction.
    g[kLShoulder + o] = g[kLElbow + o] = g[kLCollar + o] = Vec3::Constant(u * s.girth * s.muscle);
    g[kLWrist + o] = g[kLHand + o] = Vec3(u * s.arms, u * s.arms, u * s.arms);
    g[kLHip + o] = g[kLKnee + o] = Vec3(u * s.girth, u, u * s.girth);
    g[kLAnkle + o] = g[kLFoot + o] = Vec3::Constant(u);
  }
  return g;
}

}  // namespace

BodyModelData build_default_body(const DefaultBodyOptions& options) {
  const float zero[kShapes] = {0};
  const ShapeFactors mean(zero);
  const BodySdf sdf(mean);
  // Grid around the T-pose with two cells of margin.
  Eigen::AlignedBox3f box;
  for (int i = 0; i < kSmplJointCount; ++i) {
    box.extend(sdf.skeleton().joint[i]);
    box.extend(sdf.skeleton().tip[i]);
  }
  box.extend(Vec3(0, 0, 0));
  const Vec3 margin = Vec3::Constant(0.2f);  // the surface lies well inside: back, belly, head
  geometry::Grid3 grid;
  grid.cell = options.cell;
  grid.origin = box.min() - margin;
  const Vec3 size = box.sizes() + 2 * margin;
  grid.nx = static_cast<int>(std::ceil(size.x() / grid.cell)) + 1;
  grid.ny = static_cast<int>(std::ceil(size.y() / grid.cell)) + 1;
  grid.nz = static_cast<int>(std::ceil(size.z() / grid.cell)) + 1;
  // Surface nets join two sheets along an edge where the surface crosses a grid face twice
  // (a saddle: where the surface is tangent to a grid face, or a crease narrower than a
  // cell). Cutting those edges keeps the mesh a closed manifold, but at a tangency the two
  // copies then overlap once projected. Shifting the grid by a fraction of a cell moves the
  // tangencies, so a few deterministic offsets are tried and the first clean mesh is kept.
  geometry::TriangleMesh mesh;
  std::string problem = "no attempt";
  for (int attempt = 0; attempt < 16 && !problem.empty(); ++attempt) {
    geometry::Grid3 shifted = grid;
    shifted.origin += Vec3(0.137f, 0.291f, 0.413f) * (grid.cell * static_cast<float>(attempt) / 16.0f);
    mesh = geometry::surface_nets([&](const Vec3& p) { return sdf(p); }, shifted);
    geometry::SplitReport split;
    mesh = geometry::split_nonmanifold(mesh, &split);
    // Onto the surface, then a few rounds of moving each vertex to its neighbours' mean and
    // back onto the surface: evens out the triangles (no slivers to fold when posed).
    const geometry::VertexAdjacency ring = geometry::vertex_adjacency(mesh.faces, mesh.num_vertices());
    for (int round = 0; round < 4; ++round) {
      MatX3f next = mesh.vertices;
      parallel_for(0, mesh.vertices.rows(), 256, [&](int64_t b, int64_t e) {
        for (int64_t v = b; v < e; ++v) {
          Vec3 p = mesh.vertices.row(v).transpose();
          const int first = ring.offsets[v], last = ring.offsets[v + 1];
          if (round > 0 && last > first) {
            Vec3 mean = Vec3::Zero();
            for (int n = first; n < last; ++n) mean += mesh.vertices.row(ring.neighbors[n]).transpose();
            p = mean / static_cast<float>(last - first);
          }
          next.row(v) = project_to_surface(sdf, p, 0.25f * grid.cell).transpose();
        }
      });
      mesh.vertices.swap(next);
    }
    geometry::CleanOptions keep_apart;
    keep_apart.weld = false;
    mesh = geometry::clean_mesh(mesh, keep_apart);
    const geometry::EdgeTopology topo = geometry::edge_topology(mesh.faces);
    const int components = geometry::connected_components(mesh.faces, mesh.num_vertices());
    const int64_t crossings = geometry::count_self_intersections(mesh.vertices, mesh.faces);
    problem.clear();
    if (!topo.watertight() || components != 1 || crossings > 0) {
      problem = fmt::format("{} components, {} boundary, {} non-manifold edges, {} crossing face pairs", components,
                            topo.boundary_edges, topo.nonmanifold_edges, crossings);
    }
    spdlog::debug("default body: grid offset {}: {} saddle edges cut{}{}", attempt, split.cut_edges,
                  problem.empty() ? "" : "; ", problem);
  }
  if (!problem.empty()) fail(ErrorCode::kInternal, "default body", "", "generated surface is not one clean closed manifold ({})", problem);

  // Parts come from the SDF, so label before moving anything. Then stand the body on y = 0
  // (the smooth unions bulge a little below the soles).
  const Eigen::Index nv = mesh.vertices.rows();
  std::vector<int> part(static_cast<size_t>(nv));
  for (Eigen::Index v = 0; v < nv; ++v) part[v] = sdf.part(mesh.vertices.row(v).transpose());
  const float ground = -mesh.vertices.col(1).minCoeff();
  mesh.vertices.col(1).array() += ground;
  auto grounded = [ground](Skeleton k) {
    for (Vec3& p : k.joint) p.y() += ground;
    for (Vec3& p : k.tip) p.y() += ground;
    return k;
  };
  const Skeleton skeleton = grounded(sdf.skeleton());

  BodyModelData model;
  model.name = "default";
  model.source = "built-in (atu " + std::to_string(kDefaultBodyVersion) + ")";
  model.licence = "generated by atu's own code; same licence as atu";
  model.rest_pose = "apose";
  model.template_vertices = mesh.vertices;
  model.faces = mesh.faces;
  model.parents.assign(kSmplParents.begin(), kSmplParents.end());
  for (const char* name : kSmplJointNames) model.joint_names.push_back(name);
  for (const char* name : kShapeNames) model.shape_names.push_back(name);

  MatXf hard = MatXf::Zero(nv, kSmplJointCount);
  for (Eigen::Index v = 0; v < nv; ++v) hard(v, part[v]) = 1.0f;
  model.skinning_weights = smooth_skinning_weights(hard, model.parents, mesh.faces, options.weight_smoothing);

  // Shape directions: central differences of the warp at +-1 for each parameter.
  model.shape_directions.resize(3 * nv, kShapes);
  std::vector<MatX3f> samples{mesh.vertices};
  std::vector<MatX3f> sample_joints;
  auto joints_matrix = [](const Skeleton& k) {
    MatX3f m(kSmplJointCount, 3);
    for (int i = 0; i < kSmplJointCount; ++i) m.row(i) = k.joint[i].transpose();
    return m;
  };
  sample_joints.push_back(joints_matrix(skeleton));
  for (int k = 0; k < kShapes; ++k) {
    MatX3f displaced[2];
    for (int sign = 0; sign < 2; ++sign) {
      float beta[kShapes] = {0};
      beta[k] = sign == 0 ? 1.0f : -1.0f;
      const ShapeFactors factors(beta);
      const Skeleton target = grounded(make_skeleton(factors));
      displaced[sign] = warp(mesh.vertices, model.skinning_weights, skeleton, target, radial_scales(factors));
      samples.push_back(displaced[sign]);
      sample_joints.push_back(joints_matrix(target));
    }
    const MatX3f direction = 0.5f * (displaced[0] - displaced[1]);
    for (Eigen::Index v = 0; v < nv; ++v) {
      for (int a = 0; a < 3; ++a) model.shape_directions(3 * v + a, k) = direction(v, a);
    }
  }
  // Joints follow the surface: regress each from its 48 nearest template vertices.
  std::vector<std::vector<int>> candidates;
  for (int i = 0; i < kSmplJointCount; ++i) candidates.push_back(nearest_vertices(mesh.vertices, skeleton.joint[i], 48));
  model.joint_regressor = fit_joint_regressor(samples, sample_joints, candidates);

  model.smpl_joints = smpl_joint_map_by_name(model);
  model.blazepose = derive_blazepose_map(model);
  model.validate();
  spdlog::debug("default body: {} vertices, {} faces", model.num_vertices(), model.faces.rows());
  return model;
}

BodyModelData default_body() {
  const std::filesystem::path path = cache_dir() / "models" / ("default-body-v" + std::to_string(kDefaultBodyVersion) + ".npz");
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    try {
      return load_body_npz(path);
    } catch (const Error& e) {
      spdlog::warn("rebuilding the default body: cached {} is unreadable ({})", path.string(), e.what());
    }
  }
  BodyModelData model = build_default_body();
  try {
    save_body_npz(path, model);
  } catch (const Error& e) {
    spdlog::warn("cannot cache the default body at {}: {}", path.string(), e.what());
  }
  model.source = "built-in";
  return model;
}

}  // namespace atu::body
