// Retargeting BVH motion capture onto a body model.
//
// Joints are matched by meaning, not spelling: each BVH joint is given an SMPL joint name
// through the naming conventions of the common exporters (CMU/MotionBuilder: LeftUpLeg,
// LeftArm, LeftShoulder = collar; CMU 3ds Max and Biovision: LeftHip, LeftShoulder = upper
// arm, LeftCollar; Mixamo: mixamorig:LeftArm; SMPL's own names), and each model joint gets
// one through the model's SMPL joint map. Model joints outside the 24 (MakeHuman's
// LHipJoint, Neck1) match BVH joints of the same name.
//
// Rotations are transferred in the world frame with a per-bone rest alignment: for model
// joint j driven by BVH joint b,
//   G_model(j) = C G_bvh(b) C^T A_j,   A_j = F_bvh(j) F_model(j)^T
// where C turns the BVH's world axes into atu's (+Y up, the rest pose facing +Z), G are
// world rotations relative to each skeleton's rest pose, and F are orthonormal frames built
// from each rest limb bone's direction (towards the next limb joint) and the body's forward
// axis; other joints (pelvis links, spine, collars, neck) inherit their parent's A. A BVH frame in its rest pose (often a T-pose) therefore poses the model with its
// bones along the BVH's rest bones, whatever the model's own rest pose (A or T). Unmapped
// BVH joints between mapped ones are accounted for because world rotations are used.
//
// The root translation is scaled by the ratio of leg lengths (hip-knee-ankle) and shifted
// vertically so the lowest joint over the clip is as high as the model's lowest rest joint
// (feet on the ground); frames are resampled to the target rate (slerp / lerp).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "atu/body/body_model_data.h"
#include "atu/body/body_motion.h"
#include "atu/io/bvh.h"

namespace atu::body {

struct RetargetOptions {
  double fps = 30.0;         // output frame rate; <= 0 keeps the BVH's
  double start_s = 0.0;      // first output time, seconds into the clip
  double duration_s = -1.0;  // < 0: to the end of the clip
  // Skip a first frame that is a calibration pose (starts_with_calibration_frame): times
  // then count from the second frame.
  bool drop_calibration_frame = true;
};

struct RetargetReport {
  std::vector<std::pair<std::string, std::string>> mapping;  // (model joint, BVH joint)
  std::vector<std::string> unmapped_model_joints;            // keep their rest rotation
  double metres_per_unit = 0.0;  // the root translation scale
  std::string bvh_up;            // which BVH axis was taken as up ("+y", ...)
  bool dropped_calibration_frame = false;
};

// Whether frame 0 is a calibration pose (CMU clips start with a T-pose): the skeleton jumps
// from it to frame 1 by more than 5% of its size and 10 times more than from frame 1 to 2.
bool starts_with_calibration_frame(const io::BvhMotion& bvh);

// SMPL joint index for a BVH joint name in the naming convention of `bvh` (-1: none).
int bvh_joint_smpl_index(const io::BvhMotion& bvh, int bvh_joint);

// Throws atu::Error (kNoResult) naming the BVH when too few joints match (pelvis, hips,
// knees, shoulders and elbows are needed), (kBadValue) for a start past the end.
BodyMotion retarget_bvh(const io::BvhMotion& bvh, const BodyModelData& model, const RetargetOptions& options = {},
                        RetargetReport* report = nullptr);

// The model's skeleton and a motion of it as BVH: centimetres, ZYX rotation channels, the
// model's rest pose as the BVH rest pose; retargeting it back onto the same model gives the
// motion back.
io::BvhMotion motion_to_bvh(const BodyMotion& motion, const BodyModelData& model);

}  // namespace atu::body
