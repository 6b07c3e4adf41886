#include "atu/body/retarget.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include "atu/body/joint_names.h"
#include "atu/body/point_maps.h"
#include "atu/body/rotation.h"
#include "atu/core/error.h"

namespace atu::body {
namespace {

constexpr const char* kStage = "motion retarget";

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The name without an exporter's namespace ("mixamorig:LeftArm" -> "leftarm"), lower case.
std::string bare_name(const std::string& name) {
  const size_t colon = name.rfind(':');
  return lower(colon == std::string::npos ? name : name.substr(colon + 1));
}

bool has_joint(const io::BvhMotion& bvh, const char* name) {
  for (const io::BvhJoint& j : bvh.joints) {
    if (bare_name(j.name) == name) return true;
  }
  return false;
}

// How a skeleton names its joints: MotionBuilder/Mixamo skeletons call the collar
// "LeftShoulder" and the upper arm "LeftArm"; 3ds Max/Biovision ones (which have a
// "LeftCollar") call the upper arm "LeftShoulder". Spines differ in length.
struct Convention {
  bool smpl_names = false;     // pelvis, left_hip, ...
  bool collar_named = false;   // has LeftCollar
  bool has_lowerback = false;  // LowerBack, Spine, Spine1 (CMU MotionBuilder)
  bool has_chest2 = false;     // lowerback, Chest, Chest2 (CMU 3ds Max)
};

Convention convention_of(const io::BvhMotion& bvh) {
  Convention c;
  c.smpl_names = has_joint(bvh, "pelvis") && has_joint(bvh, "left_hip");
  c.collar_named = has_joint(bvh, "leftcollar");
  c.has_lowerback = has_joint(bvh, "lowerback");
  c.has_chest2 = has_joint(bvh, "chest2");
  return c;
}

int smpl_index_for(const std::string& raw, const Convention& c) {
  const std::string n = bare_name(raw);
  if (c.smpl_names) return smpl_joint_index(n);
  static const std::map<std::string, std::string> common = {
      {"hips", "pelvis"}, {"hip", "pelvis"}, {"pelvis", "pelvis"}, {"root", "pelvis"},
      {"leftupleg", "left_hip"}, {"lefthip", "left_hip"}, {"leftthigh", "left_hip"},
      {"rightupleg", "right_hip"}, {"righthip", "right_hip"}, {"rightthigh", "right_hip"},
      {"leftleg", "left_knee"}, {"leftknee", "left_knee"}, {"leftshin", "left_knee"},
      {"rightleg", "right_knee"}, {"rightknee", "right_knee"}, {"rightshin", "right_knee"},
      {"leftfoot", "left_ankle"}, {"leftankle", "left_ankle"},
      {"rightfoot", "right_ankle"}, {"rightankle", "right_ankle"},
      {"lefttoebase", "left_foot"}, {"lefttoe", "left_foot"}, {"lefttoes", "left_foot"},
      {"righttoebase", "right_foot"}, {"righttoe", "right_foot"}, {"righttoes", "right_foot"},
      {"lowerback", "spine1"}, {"ab", "spine1"}, {"abdomen", "spine1"}, {"chest2", "spine3"},
      {"neck", "neck"}, {"lowerneck", "neck"}, {"head", "head"},
      {"leftcollar", "left_collar"}, {"rightcollar", "right_collar"},
      {"leftclavicle", "left_collar"}, {"rightclavicle", "right_collar"},
      {"leftarm", "left_shoulder"}, {"leftuparm", "left_shoulder"},
      {"rightarm", "right_shoulder"}, {"rightuparm", "right_shoulder"},
      {"leftforearm", "left_elbow"}, {"leftelbow", "left_elbow"}, {"leftlowarm", "left_elbow"},
      {"rightforearm", "right_elbow"}, {"rightelbow", "right_elbow"}, {"rightlowarm", "right_elbow"},
      {"leftwrist", "left_wrist"}, {"rightwrist", "right_wrist"},
      {"leftfingerbase", "left_hand"}, {"lhand", "left_hand"},
      {"rightfingerbase", "right_hand"}, {"rhand", "right_hand"}};
  std::string smpl;
  if (n == "leftshoulder") {
    smpl = c.collar_named ? "left_shoulder" : "left_collar";
  } else if (n == "rightshoulder") {
    smpl = c.collar_named ? "right_shoulder" : "right_collar";
  } else if (n == "lefthand") {
    smpl = c.collar_named ? "left_hand" : "left_wrist";
  } else if (n == "righthand") {
    smpl = c.collar_named ? "right_hand" : "right_wrist";
  } else if (n == "spine") {
    smpl = c.has_lowerback ? "spine2" : "spine1";
  } else if (n == "spine1") {
    smpl = c.has_lowerback ? "spine3" : "spine2";
  } else if (n == "spine2") {
    smpl = "spine3";
  } else if (n == "chest") {
    smpl = c.has_chest2 ? "spine2" : "spine3";
  } else {
    const auto it = common.find(n);
    if (it == common.end()) return -1;
    smpl = it->second;
  }
  return smpl_joint_index(smpl);
}

Vec3 snap_to_axis(const Vec3& v) {
  int axis = 0;
  v.cwiseAbs().maxCoeff(&axis);
  Vec3 s = Vec3::Zero();
  s[axis] = v[axis] > 0 ? 1.0 : -1.0;
  return s;
}

std::string axis_name(const Vec3& a) {
  const char* names = "xyz";
  for (int i = 0; i < 3; ++i) {
    if (a[i] != 0.0) return std::string(a[i] > 0 ? "+" : "-") + names[i];
  }
  return "?";
}

// Orthonormal frame (columns) from a bone direction and a reference direction.
Mat3 bone_frame(const Vec3& direction, const Vec3& reference) {
  const Vec3 x = direction.normalized();
  const Vec3 y = (reference - reference.dot(x) * x).normalized();
  Mat3 f;
  f.col(0) = x;
  f.col(1) = y;
  f.col(2) = x.cross(y);
  return f;
}

Mat3 slerp(const Mat3& a, const Mat3& b, double t) {
  const Eigen::Quaterniond qa(a), qb(b);
  return qa.slerp(t, qb).toRotationMatrix();
}

// The preferred child of an SMPL joint for its bone direction (the chain towards the head,
// the hands and the feet); -1 for the ends.
int smpl_bone_child(int smpl) {
  static const std::array<int, kSmplJointCount> child = {3,  4,  5,  6,  7,  8,  9,  10, 11, 12, -1, -1,
                                                          15, 16, 17, -1, 18, 19, 20, 21, 22, 23, -1, -1};
  return child[smpl];
}

// Hips, knees, ankles, shoulders, elbows, wrists: the joints whose bones are aligned.
bool is_limb_joint(int smpl) {
  switch (smpl) {
    case 1: case 2: case 4: case 5: case 7: case 8: case 16: case 17: case 18: case 19: case 20: case 21:
      return true;
    default:
      return false;
  }
}

// What the transfer needs of both skeletons, built once.
struct Retargeter {
  const io::BvhMotion& bvh;
  const BodyModelData& model;
  std::vector<int> bvh_of_model;   // (J) BVH joint driving each model joint, -1 none
  std::vector<Mat3> alignment;     // (J) A_j
  Mat3 atu_from_bvh;               // C
  MatX3f model_rest_joints;        // (J,3)
  double metres_per_unit = 0.0;
  std::string bvh_up;

  Retargeter(const io::BvhMotion& b, const BodyModelData& m, RetargetReport* report) : bvh(b), model(m) {
    const int J = model.num_joints();
    model_rest_joints = model.joint_regressor * model.template_vertices;
    // Map model joints to BVH joints: by SMPL meaning, then by exact name.
    const Convention convention = convention_of(bvh);
    std::vector<int> bvh_of_smpl(kSmplJointCount, -1);
    for (int b = 0; b < bvh.num_joints(); ++b) {
      const int s = smpl_index_for(bvh.joints[b].name, convention);
      if (s >= 0 && bvh_of_smpl[s] < 0) bvh_of_smpl[s] = b;
    }
    bvh_of_model.assign(J, -1);
    std::vector<int> smpl_of_model(J, -1);
    for (int s = 0; s < kSmplJointCount; ++s) {
      const int j = model_joint_of_smpl(model, s);
      if (j >= 0) {
        smpl_of_model[j] = s;
        bvh_of_model[j] = bvh_of_smpl[s];
      }
    }
    std::vector<char> used(bvh.num_joints(), 0);
    for (int j = 0; j < J; ++j) {
      if (bvh_of_model[j] >= 0) used[bvh_of_model[j]] = 1;
    }
    for (int j = 0; j < J; ++j) {
      if (smpl_of_model[j] >= 0) continue;
      for (int b = 0; b < bvh.num_joints(); ++b) {
        if (!used[b] && bare_name(bvh.joints[b].name) == bare_name(model.joint_names[j])) {
          bvh_of_model[j] = b;
          used[b] = 1;
          break;
        }
      }
    }
    static const char* kRequired[] = {"pelvis", "left_hip", "right_hip", "left_knee", "right_knee",
                                      "left_ankle", "right_ankle", "left_shoulder", "right_shoulder",
                                      "left_elbow", "right_elbow"};
    std::string missing;
    for (const char* name : kRequired) {
      const int s = smpl_joint_index(name);
      if (bvh_of_smpl[s] < 0) missing += std::string(missing.empty() ? "" : ", ") + name;
    }
    if (!missing.empty()) {
      fail(ErrorCode::kNoResult, kStage, bvh.source,
           "no BVH joint could be matched to {} (expected CMU, MotionBuilder, 3ds Max, Mixamo or SMPL joint names)",
           missing);
    }
    if (model_joint_of_smpl(model, 0) != 0) {
      fail(ErrorCode::kBadValue, kStage, model.source, "the model's root joint is not its pelvis");
    }

    // Axes: up from the hips to the head (or neck), left from the right hip to the left.
    const io::BvhPose rest = bvh_pose(bvh, -1);
    const auto bvh_rest = [&](int smpl) { return rest.world_position[bvh_of_smpl[smpl]]; };
    const int top = bvh_of_smpl[15] >= 0 ? 15 : (bvh_of_smpl[12] >= 0 ? 12 : 9);
    if (bvh_of_smpl[top] < 0) fail(ErrorCode::kNoResult, kStage, bvh.source, "no head, neck or chest joint found");
    const Vec3 up = snap_to_axis(bvh_rest(top) - bvh_rest(0));
    Vec3 left = bvh_rest(1) - bvh_rest(2);
    left -= left.dot(up) * up;
    left = snap_to_axis(left);
    if (left.dot(up) != 0.0) fail(ErrorCode::kBadValue, kStage, bvh.source, "the rest pose's hips are not level");
    atu_from_bvh.row(0) = left.transpose();
    atu_from_bvh.row(1) = up.transpose();
    atu_from_bvh.row(2) = left.cross(up).transpose();
    bvh_up = axis_name(up);

    // Root translation scale from the legs.
    const auto model_rest = [&](int smpl) -> Vec3 {
      return model_rest_joints.row(model_joint_of_smpl(model, smpl)).cast<double>().transpose();
    };
    double bvh_leg = 0.0, model_leg = 0.0;
    for (int side = 0; side < 2; ++side) {
      const int hip = 1 + side, knee = 4 + side, ankle = 7 + side;
      bvh_leg += (bvh_rest(knee) - bvh_rest(hip)).norm() + (bvh_rest(ankle) - bvh_rest(knee)).norm();
      model_leg += (model_rest(knee) - model_rest(hip)).norm() + (model_rest(ankle) - model_rest(knee)).norm();
    }
    if (!(bvh_leg > 0.0)) fail(ErrorCode::kBadValue, kStage, bvh.source, "the rest pose has zero-length legs");
    metres_per_unit = model_leg / bvh_leg;

    // Rest alignment per joint from bone directions towards a mapped child.
    alignment.assign(J, Mat3::Identity());
    std::vector<std::vector<int>> children(J);
    for (int j = 1; j < J; ++j) children[model.parents[j]].push_back(j);
    // Only limb bones are aligned: the pelvis-to-hip links, spine, collars and neck are the
    // rigid frame of each skeleton (CMU's hips sit in front of its pelvis, its clavicles
    // rise), and turning a model's own to match would distort its torso.
    for (int j = 1; j < J; ++j) {
      alignment[j] = alignment[model.parents[j]];
      if (bvh_of_model[j] < 0 || smpl_of_model[j] < 0 || !is_limb_joint(smpl_of_model[j])) continue;
      // Aim along the SMPL chain's next mapped joint (knee for the hip, elbow for the shoulder).
      int target = -1;
      for (int c = smpl_bone_child(smpl_of_model[j]); c >= 0 && target < 0; c = smpl_bone_child(c)) {
        const int mj = model_joint_of_smpl(model, c);
        if (mj >= 0 && bvh_of_model[mj] >= 0) target = mj;
        if (!is_limb_joint(c)) break;
      }
      if (target < 0) continue;  // an end joint: keep the parent's alignment
      const Vec3 model_dir = (model_rest_joints.row(target) - model_rest_joints.row(j)).cast<double>().transpose();
      const Vec3 bvh_dir = atu_from_bvh * (rest.world_position[bvh_of_model[target]] - rest.world_position[bvh_of_model[j]]);
      if (model_dir.norm() < 1e-9 || bvh_dir.norm() < 1e-9) continue;
      const Vec3 forward(0, 0, 1);
      const bool along_forward = std::abs(model_dir.normalized().dot(forward)) > 0.8 ||
                                 std::abs(bvh_dir.normalized().dot(forward)) > 0.8;
      const Vec3 reference = along_forward ? Vec3(0, 1, 0) : forward;
      alignment[j] = bone_frame(bvh_dir, reference) * bone_frame(model_dir, reference).transpose();
    }

    if (report) {
      report->mapping.clear();
      report->unmapped_model_joints.clear();
      for (int j = 0; j < J; ++j) {
        if (bvh_of_model[j] >= 0) {
          report->mapping.emplace_back(model.joint_names[j], bvh.joints[bvh_of_model[j]].name);
        } else {
          report->unmapped_model_joints.push_back(model.joint_names[j]);
        }
      }
      report->metres_per_unit = metres_per_unit;
      report->bvh_up = bvh_up;
    }
  }

  // World rotations of the model joints (J) and the pelvis position for one BVH frame.
  void transfer(int frame, std::vector<Mat3>& world, Vec3& pelvis) const {
    const io::BvhPose pose = bvh_pose(bvh, frame);
    const int J = model.num_joints();
    world.assign(J, Mat3::Identity());
    for (int j = 0; j < J; ++j) {
      const int b = bvh_of_model[j];
      if (b < 0) {
        world[j] = j == 0 ? Mat3::Identity() : world[model.parents[j]];
      } else {
        world[j] = atu_from_bvh * pose.world_rotation[b] * atu_from_bvh.transpose() * alignment[j];
      }
    }
    pelvis = metres_per_unit * (atu_from_bvh * pose.world_position[bvh_of_model[0]]);
  }
};

}  // namespace

bool starts_with_calibration_frame(const io::BvhMotion& bvh) {
  if (bvh.num_frames() < 3) return false;
  const io::BvhPose f0 = bvh_pose(bvh, 0), f1 = bvh_pose(bvh, 1), f2 = bvh_pose(bvh, 2);
  // Relative to the root, so walking does not count; compared with the next step.
  double jump = 0.0, next = 0.0;
  for (int j = 1; j < bvh.num_joints(); ++j) {
    const Vec3 p0 = f0.world_position[j] - f0.world_position[0], p1 = f1.world_position[j] - f1.world_position[0],
               p2 = f2.world_position[j] - f2.world_position[0];
    jump = std::max(jump, (p1 - p0).norm());
    next = std::max(next, (p2 - p1).norm());
  }
  const io::BvhPose rest = bvh_pose(bvh, -1);
  double size = 0.0;
  for (int j = 1; j < bvh.num_joints(); ++j) size = std::max(size, (rest.world_position[j] - rest.world_position[0]).norm());
  return jump > 0.05 * size && jump > 10.0 * next;
}

int bvh_joint_smpl_index(const io::BvhMotion& bvh, int bvh_joint) {
  return smpl_index_for(bvh.joints.at(bvh_joint).name, convention_of(bvh));
}

BodyMotion retarget_bvh(const io::BvhMotion& bvh, const BodyModelData& model, const RetargetOptions& options,
                        RetargetReport* report) {
  const Retargeter r(bvh, model, report);
  const int J = model.num_joints();
  // CMU clips begin with the actor's calibration T-pose, then jump into the motion.
  const int first_frame = options.drop_calibration_frame && starts_with_calibration_frame(bvh) ? 1 : 0;
  if (report) report->dropped_calibration_frame = first_frame == 1;
  const double duration = (bvh.num_frames() - 1 - first_frame) * bvh.frame_time;
  if (options.start_s < 0.0 || options.start_s > duration) {
    fail(ErrorCode::kBadValue, kStage, bvh.source, "start {:.3f} s is outside the clip (0 to {:.3f} s)", options.start_s,
         duration);
  }
  const double fps = options.fps > 0.0 ? options.fps : bvh.fps();
  const double end_s = options.duration_s < 0.0 ? duration : std::min(duration, options.start_s + options.duration_s);
  // Rates written with few decimals (0.033333 s) must not lose the last frame to rounding.
  const int frames = std::max(1, static_cast<int>(std::floor((end_s - options.start_s) * fps + 1e-3)) +
                                     (options.duration_s < 0.0 ? 1 : 0));

  // Transferred source frames, cached (neighbouring output frames share them).
  std::map<int, std::pair<std::vector<Mat3>, Vec3>> cache;
  const auto source = [&](int f) -> const std::pair<std::vector<Mat3>, Vec3>& {
    auto it = cache.find(f);
    if (it == cache.end()) {
      std::pair<std::vector<Mat3>, Vec3> v;
      r.transfer(f, v.first, v.second);
      it = cache.emplace(f, std::move(v)).first;
      if (cache.size() > 4) cache.erase(cache.begin());
    }
    return it->second;
  };

  std::vector<float> local(static_cast<size_t>(frames) * J * 9);
  std::vector<Mat3> roots(frames);
  std::vector<Vec3> pelvis(frames);
  std::vector<std::vector<Vec3>> joint_positions(frames, std::vector<Vec3>(J));
  for (int k = 0; k < frames; ++k) {
    const double src = first_frame + (options.start_s + k / fps) * bvh.fps();
    const int f0 = std::min(bvh.num_frames() - 1, static_cast<int>(std::floor(src)));
    const int f1 = std::min(bvh.num_frames() - 1, f0 + 1);
    const double t = std::clamp(src - f0, 0.0, 1.0);
    std::vector<Mat3> w0 = source(f0).first;
    const Vec3 p0 = source(f0).second;
    const std::pair<std::vector<Mat3>, Vec3>& s1 = source(f1);
    std::vector<Mat3> world(J);
    for (int j = 0; j < J; ++j) world[j] = slerp(w0[j], s1.first[j], t);
    pelvis[k] = (1.0 - t) * p0 + t * s1.second;
    roots[k] = world[0];
    for (int j = 0; j < J; ++j) {
      const Mat3 l = j == 0 ? Mat3::Identity() : Mat3(world[model.parents[j]].transpose() * world[j]);
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) local[(static_cast<size_t>(k) * J + j) * 9 + a * 3 + b] = static_cast<float>(l(a, b));
      }
      // Posed joint positions relative to the pelvis (for the ground height).
      joint_positions[k][j] = j == 0 ? Vec3::Zero()
                                     : Vec3(joint_positions[k][model.parents[j]] +
                                            world[model.parents[j]] *
                                                (r.model_rest_joints.row(j) - r.model_rest_joints.row(model.parents[j]))
                                                    .cast<double>()
                                                    .transpose());
    }
  }
  // Feet on the ground: the lowest joint over the clip as high as the lowest rest joint.
  double lowest = 1e300;
  for (int k = 0; k < frames; ++k) {
    for (int j = 0; j < J; ++j) lowest = std::min(lowest, pelvis[k].y() + joint_positions[k][j].y());
  }
  const double rest_lowest = r.model_rest_joints.col(1).minCoeff();
  const Vec3 root_rest = r.model_rest_joints.row(0).cast<double>().transpose();

  BodyMotion motion;
  motion.model = model.name;
  motion.source = bvh.source;
  motion.fps = fps;
  motion.joint_names = model.joint_names;
  motion.betas = torch::zeros({model.num_shapes()});
  const torch::Tensor matrices = torch::from_blob(local.data(), {frames, J, 3, 3}, torch::kFloat32);
  motion.pose = matrix_to_axis_angle(matrices.to(torch::kFloat64)).to(torch::kFloat32).contiguous();
  motion.pose.select(1, 0).zero_();
  make_axis_angle_continuous(motion.pose);
  motion.global_rotation = torch::empty({frames, 3, 3});
  motion.translation = torch::empty({frames, 3});
  auto R = motion.global_rotation.accessor<float, 3>();
  auto T = motion.translation.accessor<float, 2>();
  for (int k = 0; k < frames; ++k) {
    Vec3 p = pelvis[k];
    p.y() += rest_lowest - lowest;
    const Vec3 t = p - roots[k] * root_rest;
    for (int a = 0; a < 3; ++a) {
      T[k][a] = static_cast<float>(t[a]);
      for (int b = 0; b < 3; ++b) R[k][a][b] = static_cast<float>(roots[k](a, b));
    }
  }
  return motion;
}

io::BvhMotion motion_to_bvh(const BodyMotion& motion, const BodyModelData& model) {
  constexpr double kCentimetres = 100.0;
  const int J = model.num_joints();
  if (motion.pose.size(1) != J) {
    fail(ErrorCode::kBadValue, "motion export", motion.source, "the motion has {} joints, the model {}", motion.pose.size(1), J);
  }
  const MatX3f rest = model.joint_regressor * model.template_vertices;
  io::BvhMotion bvh;
  bvh.source = motion.source;
  bvh.frame_time = 1.0 / motion.fps;
  std::vector<int> child_count(J, 0);
  for (int j = 1; j < J; ++j) ++child_count[model.parents[j]];
  int channel = 0;
  for (int j = 0; j < J; ++j) {
    io::BvhJoint joint;
    joint.name = model.joint_names[j];
    joint.parent = model.parents[j];
    if (j > 0) joint.offset = kCentimetres * (rest.row(j) - rest.row(joint.parent)).cast<double>().transpose();
    if (j == 0) {
      joint.channels = {io::BvhChannel::kXposition, io::BvhChannel::kYposition, io::BvhChannel::kZposition};
    }
    joint.channels.insert(joint.channels.end(),
                          {io::BvhChannel::kZrotation, io::BvhChannel::kYrotation, io::BvhChannel::kXrotation});
    joint.first_channel = channel;
    channel += static_cast<int>(joint.channels.size());
    if (child_count[j] == 0) {
      joint.end_site = j > 0 && joint.offset.norm() > 0 ? Vec3(0.5 * joint.offset) : Vec3(0, 5, 0);
    }
    bvh.joints.push_back(std::move(joint));
  }
  const int F = motion.num_frames();
  bvh.values.resize(F, channel);
  const torch::Tensor local = axis_angle_to_matrix(motion.pose.to(torch::kFloat64)).contiguous();
  const torch::Tensor R = motion.global_rotation.to(torch::kFloat64).contiguous();
  const torch::Tensor T = motion.translation.to(torch::kFloat64).contiguous();
  const auto L = local.accessor<double, 4>();
  const auto Ra = R.accessor<double, 3>();
  const auto Ta = T.accessor<double, 2>();
  const Vec3 root_rest = rest.row(0).cast<double>().transpose();
  std::vector<Vec3> previous(J, Vec3::Zero());
  for (int f = 0; f < F; ++f) {
    Mat3 root;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) root(a, b) = Ra[f][a][b];
    }
    const Vec3 pelvis = root * root_rest + Vec3(Ta[f][0], Ta[f][1], Ta[f][2]);
    for (int a = 0; a < 3; ++a) bvh.values(f, a) = kCentimetres * pelvis[a];
    for (int j = 0; j < J; ++j) {
      Mat3 l;
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) l(a, b) = L[f][j][a][b];
      }
      if (j == 0) l = root * l;
      const io::BvhJoint& joint = bvh.joints[j];
      const Vec3 angles = io::bvh_euler_angles(joint, l, previous[j]);
      previous[j] = angles;
      const int first_rotation = joint.first_channel + (j == 0 ? 3 : 0);
      for (int a = 0; a < 3; ++a) bvh.values(f, first_rotation + a) = angles[a];
    }
  }
  return bvh;
}

}  // namespace atu::body

