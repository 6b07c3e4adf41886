// The reference generator (backend `mocap`): a body model performs a motion-capture clip and
// is rendered in the conditioning style, which gives a video a tracker can be run on and its
// exact ground truth (the paper's "Video Tracking" evaluation, on rendered untextured meshes).
//
// The clip is played as a video model would be asked to: it starts from the rest pose (the
// conditioning render, frame 0 exactly), blends into the motion over `blend_in_s`, faces the
// camera at its start, and its root stays in the frame (horizontal drift is squashed
// smoothly beyond `max_root_offset` body heights). Everything is deterministic.
//
// gt.npz (float32 unless noted; "model frame" = the body model's metres, +Y up):
//   vertices (F,V,3), faces (F_,3) int32, smpl_joints (F,24,3), blazepose (F,33,3): model frame
//   pose (F,J,3), global_rotation (F,3,3), translation (F,3), betas (S): body parameters
//   normalization_scale (), normalization_rotation (3,3), normalization_offset (3):
//     normalised = scale * rotation * model + offset (the camera's world frame)
//   camera_K (3,3), cam_from_world_R (3,3), cam_from_world_t (3), image_size (2) int32 (w, h)
//   fps () float64, model, source, joint_names (text)
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "atu/body/body_model.h"
#include "atu/body/body_motion.h"
#include "atu/geometry/normalize.h"
#include "atu/generate/video_generator.h"
#include "atu/render/camera.h"
#include "atu/render/shade.h"

namespace atu::generate {

// Where the motion starts when it is not the rest pose framed alone: a registered mesh's
// body (pose, and where it stands in the mesh's normalised frame) and the mesh's camera.
struct MocapStart {
  torch::Tensor pose;                     // (J,3) axis-angle, the registration's
  geometry::Normalization normalization;  // normalised = scale * rotation * model + offset
  render::Camera camera;                  // the conditioning camera, normalised frame
};

struct MocapReferenceOptions {
  std::optional<MocapStart> start;  // default: the rest pose, normalised and framed as atu render does
  double blend_in_s = 0.5;        // from the start pose into the clip
  double max_root_offset = 0.12;  // body heights of horizontal drift before it is squashed
  render::CameraSettings camera;  // front camera framing the rest pose, 768x1280
  render::ShadeOptions shade;
};

// The motion as it is played and the fixed view it is filmed from.
struct MocapReference {
  body::BodyMotion motion;                // played frames, model frame
  geometry::Normalization normalization;  // normalised from model frame
  render::Camera camera;                  // in the normalised frame
  // What is filmed: the body itself, or a surface it carries (the input mesh through its
  // binding): normalised body vertices (Vb,3) -> surface vertices (V,3), with its faces.
  std::function<MatX3f(const MatX3f&)> surface;
  MatX3i surface_faces;
};

// clip: the retargeted motion, already cut to the wanted start and duration.
MocapReference plan_mocap_reference(const body::BodyModel& model, const body::BodyMotion& clip,
                                    const MocapReferenceOptions& options = {});

// Renders frame k (RGB, the camera's size).
Image render_reference_frame(const body::BodyModel& model, const MocapReference& reference, int frame,
                             const render::ShadeOptions& shade = {});
// The conditioning image I_0: frame 0 (the rest or start pose).
Image render_conditioning(const body::BodyModel& model, const MocapReference& reference,
                          const render::ShadeOptions& shade = {});

// Writes the video (atomic) and, when gt_path is not empty, gt.npz (atomic).
void write_mocap_reference(const body::BodyModel& model, const MocapReference& reference,
                           const std::filesystem::path& video_path, const std::filesystem::path& gt_path,
                           const render::ShadeOptions& shade = {});

// The `mocap` backend behind the VideoGenerator interface: the prompt is recorded, not used;
// the conditioning image must be the reference's frame 0 at its size (checked).
class MocapGenerator : public VideoGenerator {
 public:
  MocapGenerator(const body::BodyModel& model, MocapReference reference, std::filesystem::path gt_path = {});
  std::string name() const override { return "mocap"; }
  GenerationResult generate(const GenerationRequest& request, const std::filesystem::path& video_path) override;
  const MocapReference& reference() const { return reference_; }

 private:
  const body::BodyModel& model_;
  MocapReference reference_;
  std::filesystem::path gt_path_;
};

}  // namespace atu::generate
