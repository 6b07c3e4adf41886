// Video tracking and motion transfer (the paper's "Video Tracking and Motion Transfer"):
// the deformer
//   D(S, Theta_t) = Gamma(R_t Body(beta, theta_t) + T_t) + Delta_t
// with scale s and shape beta fixed from the registration, Gamma the binding, theta_t, R_t,
// T_t from a Trajectory (MLPs of the frame index, or per-frame parameters), Delta_t per-vertex
// offsets; fitted to a video's smoothed landmarks and silhouettes by Adam over batches of
// consecutive frames:
//   L = w_j L_j (Geman-McClure reprojection) + w_sil L_sil (the silhouette against the video's:
//       squared error on the hard mask's values with the soft silhouette's gradient)
//     + w_3d L_3d (Geman-McClure on hip-centred 3D landmarks vs BlazePose's metric ones, in
//       camera axes, scaled to the body on frame 0; not in the paper)
//     + w_shade L_shade (Charbonnier on the grey levels of the mesh rendered in the
//       conditioning look vs the frames', inside the silhouettes; not in the paper)
//     + w_phi L_phi (dense features, pluggable, off by default)
//     + w_temp L_temp (first differences of T, R, theta and 3D joints within a batch)
//     + w_acc L_acc (second differences of 3D joints and T within a batch; not in the paper)
//     + w_bend L_ex.ben. + w_theta L_theta (prior latent norm, or |theta - theta_0|^2)
//     + w_limit L_limits (joint-angle limits, as in registration)
//     + w_floor L_floor (the feet's joints below frame 0's floor; not in the paper)
//     + w_still L_still (foot points the video shows planted, held still; not in the paper)
//     + w_arap ARAP(D(S)) + w_offset |Delta|^2
// The trajectory's output is smoothed along time before it is returned (not in the paper).
// With refine_iterations, per-frame parameters started at the MLPs' trajectory are fitted to
// the same loss after the MLPs' fit (not in the paper).
// Every term is logged and timed; a checkpoint (parameters, Adam's state, the log) is written
// every N iterations and a run resumes from it; batches are drawn from the iteration number,
// so a resumed run repeats an uninterrupted one (and a fit that had converged is not iterated
// further).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "atu/body/body_model.h"
#include "atu/body/pose_prior.h"
#include "atu/core/timer.h"
#include "atu/fit/binding.h"
#include "atu/fit/foot_contacts.h"
#include "atu/fit/landmark_fit.h"
#include "atu/fit/registration.h"
#include "atu/fit/shading_term.h"
#include "atu/fit/trajectory.h"
#include "atu/render/camera.h"
#include "atu/render/soft_silhouette.h"

namespace atu::fit {

// What the tracker fits to, at the working size.
struct TrackingObservations {
  render::Camera camera;    // normalised frame, working width x height (384x640 by default)
  torch::Tensor landmarks;  // (T,33,3) float32: x, y in pixels of `camera`, confidence (0: not seen)
  torch::Tensor silhouettes;  // (T,h,w) float32 in [0,1], any h x w with the camera's aspect
  // (T,33,3) float32: BlazePose's metric landmarks (metres, camera axes, centred between the
  // hips), One-Euro smoothed like the image landmarks; undefined when the source has none.
  // Their confidence is `landmarks`'.
  torch::Tensor world_landmarks;
  // (T,h,w) float32 in [0,1]: the frames' grey levels at the silhouettes' size, for the
  // shading term; undefined when the source has none.
  torch::Tensor intensity;
  double fps = 30;
  int frames() const { return static_cast<int>(landmarks.size(0)); }
};

// A dense-feature term (L_phi) plugged in by a feature source (DINOv2 in a later issue):
// given the batch's frame indices (B) and deformed input vertices (B,V,3), its loss.
using FeatureTerm = std::function<torch::Tensor(const torch::Tensor& frames, const torch::Tensor& vertices)>;

struct TrackerOptions {
  TrajectoryOptions trajectory;
  // The paper: up to 4000. 2400 tracked the benchmark better than 1600 (mean MPJPE 0.0519 ->
  // 0.0499 m at seed 0 on the third machine; four sequences better, one level, one 0.5 mm worse),
  // as 1600 had than 1200 and 1200 than 600; the README's Runtime says what a 5-s sequence costs.
  int iterations = 2400;
  // Before those iterations, a warm-up on the landmark terms alone (2D and 3D, with the
  // temporal, pose and limit terms; nothing rendered, so a step costs a small fraction of a full one;
  // not in the paper). Its length is in visits per frame (ceil(epochs * frames / batch)
  // iterations), which is what a quick, frame-local motion needs: a knee lifted to hip height
  // for 10 frames was not followed at 40 visits per frame and was at 130 (README, Tracking).
  // 0: no warm-up.
  double warmup_epochs = 100;
  int batch = 8;                 // consecutive frames per step
  double learning_rate = 1e-2;   // for the MLPs (the paper's 1e-3 needs its 4000 iterations)
  double per_frame_learning_rate = 3e-3;  // for TrajectoryKind::kPerFrame and the offsets (1e-2 drifts)
  // Every learning rate follows a cosine from 1 to this fraction over `iterations` (1:
  // constant); with 0.1 the development set's MPJPE fell from 0.089 to 0.078 m (README, Tracking).
  double learning_rate_end = 0.1;
  // The trajectory returned is the average of its parameters over the full fit's last fraction
  // of iterations (Polyak-Ruppert tail averaging; 0: the last iterate). Each step fits 8 of the
  // clip's frames, and the MLPs' shared weights move every frame with it, so the last iterate
  // carries the last batches' pull; the average does not. Not in the paper; off, since 0.25 took
  // the walk's and the jump's MPJPE 0.5 mm up (docs/tracking-history.md): the fit still improves
  // over that quarter, so the mean carries older, worse iterates.
  double average_tail = 0.0;
  // After the MLPs' fit, a per-frame refinement (not in the paper; 0: none, -1: as many as
  // `iterations`): per-frame parameters start at the MLPs' trajectory (before the output filter)
  // and are fitted for this many more iterations at refine_learning_rate with every term kept
  // (the temporal ones included), its own cosine schedule and convergence rule, no warm-up; the
  // output filter then applies as without it. A frame's own parameters follow a quick motion that
  // the MLPs' shared weights hold back; fitted from the registration they need 5x the iterations
  // to track better than the MLPs, from the MLPs' trajectory they start close. 2400 + 2400 took
  // the benchmark's mean MPJPE from 0.0499 to 0.0448 m at seed 0, every sequence better; with
  // the shading term's and the binding's hand-written kernels the walk takes 9 min 34 s on 2
  // cores with it (README), within the 10-minute goal, so it is on by default. Its checkpoint is
  // `checkpoint` with ".refine" appended.
  int refine_iterations = -1;
  // The refinement's learning rate (its per-frame parameters' and, with offsets, theirs), apart
  // from per_frame_learning_rate, which the per-frame baselines take: 1.5e-3 tracked the
  // benchmark's six at a mean MPJPE of 0.0448 m against 3e-3's 0.0453, five of six better or
  // level; 6e-3 was worse (README, Tracking).
  double refine_learning_rate = 1.5e-3;
  bool offsets = false;           // per-vertex offsets Delta_t with ARAP (the paper's; ARAP doubles a step's time)
  double joint_weight = 1.0;
  // BlazePose's metric 3D landmarks, a depth cue the 2D term lacks (not in the paper). Their
  // depth is biased by pose, so the term is weak near its targets and reaches far (sigma):
  // on the development set (README, Tracking; before the silhouette term had a gradient)
  // sigma 0.2 gave MPJPE 0.066 m at weight 0.2 against 0.074 m at the previous 0.1 and 0.3;
  // weight 0.1 gave 0.064 there but let the 5-s boxing's arms swing behind the head.
  double world_weight = 0.2;
  double world_sigma = 0.2;       // Geman-McClure scale of that term, body heights
  // Distance, body heights (0.03: about 5 cm), within which that term does not pull: BlazePose's
  // depth bias (its knees and ankles 5-12 cm behind the truth relative to the hips over the
  // benchmark's frames) then no longer drags the legs back, while forks far off are still
  // pulled; on the development set MPJPE 0.0625 -> 0.0586 m, on the whole benchmark 0.0663 ->
  // 0.0652 m, five sequences better and the jump 10 mm worse (its BlazePose legs are nearly
  // unbiased, so the zone drops real information there; README, Tracking). Half the zone,
  // 0.015, took the whole jump to 0.0588 m but the boxing from 0.0533 to 0.0619 m.
  double world_dead_zone = 0.03;
  // The same zone for the legs' points (knees to toes, BlazePose 25-32) alone, body heights;
  // negative: world_dead_zone. 0.015 took the benchmark's MPJPE from 0.0572 to 0.0571 m at seed 0
  // and four of its sequences 4.4 mm worse in sum at seed 1 (docs/tracking-history.md), so it
  // stays the others'.
  double world_leg_dead_zone = -1;
  // The same for the arms' points (elbows to finger tips, BlazePose 13-22); negative:
  // world_dead_zone. 0.06 was within a seed's spread (docs/tracking-history.md).
  double world_arm_dead_zone = -1;
  // Keep the depth part of frame 0's difference of the legs' 3D landmarks on every frame,
  // turned with the hip line's heading (fit/world_landmark_targets.h; not in the paper):
  // BlazePose's toes lie 0.15-0.21 m behind the truth at frame 0 and mostly stay there. On the
  // benchmark at seed 0 MPJPE 0.0588 -> 0.0572 m, five of six sequences better (README, Tracking).
  bool world_leg_depth = true;
  // The fraction of frame 0's difference of the 3D landmarks along the spine kept on every frame
  // (fit/world_landmark_targets.h; not in the paper; 0: it fades with the pose like the rest).
  // 0.5 took the walk's MPJPE from 0.0573 to 0.0553 m and the default dance's from 0.0722 to
  // 0.0779 m at seed 1 (docs/tracking-history.md), so it stays off; for trials.
  double world_spine_keep = 0.0;
  // Two torso angles against the 3D landmarks' (fit/world_angle_targets.h; not in the paper):
  // the twist (hip line against shoulder line, body::blazepose_torso_twist) and the hip line's
  // heading about the camera's vertical, each a median over world_angle_window frames, pulled
  // on beyond world_angle_zone_deg by Geman-McClure of the excess (fit::angle_beyond_zone, sigma
  // kWorldAngleSigmaDeg in tracker.cpp). The 3D term cannot turn the
  // pelvis: its hips lie within the dead zone of the hip-centred targets' origin. On the
  // development set (the excess squared, before its Geman-McClure) the two took MPJPE from
  // 0.0564 to 0.0557 m, PA-MPJPE 0.0462 -> 0.0431, PVE 0.0559 -> 0.0530 (the 2-s jump 0.0550 ->
  // 0.0472 m, the boxing 0.0465 -> 0.0530); the twist alone 0.0566 m (README, Tracking).
  double world_twist_weight = 1.0;
  double world_heading_weight = 1.0;
  double world_angle_zone_deg = 8.0;
  int world_angle_window = 9;
  double silhouette_weight = 1.0;
  // The frames' shading against the mesh's in the conditioning look (fit/shading_term.h);
  // on by default: without it the development set's walk has MPJPE 0.080 m instead of
  // 0.050 m (README, Tracking, ablations). Weight 2 with the occlusion edges left out (below);
  // without them 1, since at 2 a fist before the face was pulled off its 2D targets.
  double shading_weight = 2.0;
  // How much more the shading residual counts on the legs (not in the paper; 1: as everywhere):
  // each mesh vertex's weight is 1 + (shading_leg_weight - 1) times the share of its body
  // point skinned to the hips and the joints below them. The legs' swing in depth barely
  // changes their silhouette or BlazePose's 3D landmarks, but it tilts their surface towards
  // or away from the conditioning light, which comes from above.
  double shading_leg_weight = 1.0;
  // The term's options; the tracker leaves out 1/160 of the render's height (2 pixels of the
  // working resolution's 320-pixel silhouettes) each side of the render's occlusion edges, where
  // a limb a few pixels off its place in the video puts the shading of one surface on the other.
  ShadingTermOptions shading = [] {
    ShadingTermOptions s;
    s.occlusion_margin = 1.0 / 160;
    return s;
  }();
  double feature_weight = 0.0;
  double temporal_weight = 0.1;
  // Second differences of the 3D joints and the translation within a batch, scaled to 30 fps
  // (not in the paper): the encoding reaches the frame rate's Nyquist frequency, so the MLPs
  // can follow the landmarks' jitter. 100 took the development set's acceleration error from 14.7
  // to 6.2 m/s^2 and MPJPE from 0.078 to 0.064 m (README, Tracking).
  double acceleration_weight = 100.0;
  double bending_weight = 1e-3;
  double pose_weight = 1e-3;
  double limit_weight = 1e-2;    // joint-angle limits (as in registration)
  // The torso's twist (body::torso_twist) beyond kMaxTorsoTwistDeg, in the limits term (not in
  // the paper): per-joint limits let a turning body keep its legs facing the camera while its
  // chest follows the landmarks round (README, Tracking).
  double twist_weight = 1.0;
  // The feet may not sink below the floor (not in the paper; off by default): the ankles' and
  // feet's joints more than floor_tolerance body heights below the lowest of them at frame 0
  // (the registration, standing on the floor; +y up) are penalised by the squared excess. A
  // single view cannot tell a foot set back along its camera ray from one in place, and a
  // camera above the feet sees a foot set back as one sunk into the floor: the benchmark's
  // tracks put feet up to 0.17 m below it. At 100 the development set's walk kept its feet
  // within 0.02 m of the floor (0.07 m below without) but its MPJPE rose from 0.0609 to
  // 0.0641 m and the dance's from 0.0612 to 0.0708 m: the body moved towards the camera rather
  // than its feet (README, Tracking). For exports where feet through the floor matter more.
  double floor_weight = 0.0;
  double floor_tolerance = 0.01;
  // Still feet (not in the paper): a heel or toe that the video shows planted from one frame to
  // the next (fit/foot_contacts.h: still in the image, at the feet's lowest) is held still in
  // 3D by the weighted squared displacement of the body's point between the two frames, in body
  // heights (fit::weighted_displacement). One view leaves a planted foot free to slide along its
  // camera ray, and the depth the 3D term gives it moves with BlazePose's error from frame to
  // frame. A temporal term: the per-frame baselines go without it.
  double still_feet_weight = 0.0;
  FootContactOptions foot_contacts;
  // The trajectory's residuals (pose, rotation, translation) are smoothed along time by a
  // Gaussian of this standard deviation, in seconds, before the output is evaluated (0: off;
  // not in the paper). The MLPs follow some of the landmarks' frame-to-frame jitter, which the
  // joints' acceleration error shows; the ends are reflected so that frame 0 stays the
  // registration and steady motion passes unchanged. 0.05 took the benchmark's acceleration
  // error from 8.1 to 6.8 m/s^2 at the same MPJPE (README, Tracking).
  double output_smoothing_s = 0.05;
  double arap_weight = 10.0;
  double offset_weight = 10.0;
  bool calibrate_landmarks = true;  // remove frame 0's landmark-vs-model bias from every frame
  // The limbs' landmarks' bias held in their limb's image frame rather than fixed in the image
  // (fit/landmark_calibration.h; not in the paper).
  bool landmark_bias_follows_limbs = true;
  double gm_sigma = 0.15;        // Geman-McClure scale, image heights (SMPLify: 100 px)
  // The silhouette term on the hard mask's values with the soft silhouette's gradient
  // (silhouette_mismatch); false: BCE of the soft silhouette, which shrinks a dense mesh.
  bool debias_silhouette = true;
  render::SoftSilhouetteOptions silhouette{1.0, 1e-4, 1e-3};  // sigma in px^2 at the silhouettes' size
  // The divergence guard (fit/landmark_fit.h; not in the paper). A frame is poorly fit when the
  // median distance between its confident landmarks and the body's projected ones exceeds
  // poor_fit_threshold image heights.
  double poor_fit_threshold = 0.05;
  // At the end of the warm-up, more than diverged_fraction of the frames poorly fit means the fit
  // has gone wrong (it rarely recovers: MakeHuman's walk, its mirrored frames left as BlazePose
  // read them, turned the body 100 degrees off the truth during the warm-up and ended at MPJPE
  // 0.19 m; README, Tracking); the warm-up then starts again from a fresh initialisation and
  // batch order, at most `restarts` times, and the best attempt goes on.
  double diverged_fraction = 0.25;
  int restarts = 2;
  // At the end of the fit, more than refit_fraction of the frames poorly fit (in the track as
  // returned, after the output filter) means the full fit went wrong after a sound warm-up
  // (MakeHuman's walk at seed 1 left 7 of 150 frames poorly fit after its warm-up and its last
  // 53 at the end, MPJPE 0.119 m; sound runs of the benchmark end with at most 7); the whole
  // fit, warm-up included, then starts again from a fresh initialisation and batch order, at
  // most `refits` times, and the fit with the fewest poorly fit frames is returned. Every fresh
  // start k draws with seed + 1000 k, so that the starts of seed 0 are not those of seed 1.
  double refit_fraction = 0.1;
  int refits = 1;
  // Stop when the mean loss of a window differs from the previous window's by less than 0.1%
  // (loss_window_converged), in the full fit's second half (schedule_lets_fit_stop); 0: never.
  int converge_window = 200;
  int log_every = 50;
  int checkpoint_every = 200;
  std::filesystem::path checkpoint;  // empty: no checkpoints
  bool resume = false;               // continue from `checkpoint` when it exists
  int stop_after = -1;               // testing: return after this many iterations (as if killed)
  uint64_t seed = 0;
};

// Whether a window's mean loss has settled: within `tolerance` (relative) of the previous
// window's, up or down. A window that rose by more has not settled: on the benchmark every early
// stop the older rule made on a rise (any rise counted) was a fit going wrong.
bool loss_window_converged(double previous_mean, double mean, double tolerance = 1e-3);

// Whether a settled window may end the fit after `done` of the full fit's `iterations`: from
// its second half on, once the cosine schedule has taken the learning rate at least half-way
// down (at once where the rate does not decay, learning_rate_end >= 1). Before that a flat
// window is Adam circling at a high rate, and a fit stopped there keeps it: on the benchmark
// every fit that stopped in the first half had gone wrong.
bool schedule_lets_fit_stop(int done, int iterations, double learning_rate_end);

struct TrackingLogEntry {
  int iteration = 0;
  std::vector<std::pair<std::string, double>> terms;  // weighted
  double total = 0;
};

struct TrackingResult {
  int frames = 0;
  torch::Tensor betas;            // (S)
  double scale = 1;
  torch::Tensor pose;             // (T,J,3)
  torch::Tensor global_rotation;  // (T,3,3)
  torch::Tensor translation;      // (T,3)
  torch::Tensor body_vertices;    // (T,Vb,3) normalised frame
  torch::Tensor body_joints;      // (T,24,3) normalised frame
  torch::Tensor mesh_vertices;    // (T,V,3) the deformed input, normalised frame
  torch::Tensor body_landmarks;   // (T,33,3) the tracked body's BlazePose points, normalised frame
  // (T,33,3) the image landmarks the 2D term pulled towards (pixels, confidence): the video's,
  // less frame 0's calibrated bias.
  torch::Tensor landmark_targets;
  std::vector<TrackingLogEntry> log;
  TimingTable timings;            // per loss term and per stage
  int iterations = 0;             // done by the fit returned (including before a resume; the refinement's included)
  int refine_iterations = 0;      // of those, the per-frame refinement's (0: none ran)
  // Iterations of a per-frame refinement the divergence guard did not keep (the MLPs' track is
  // returned; not in `iterations`); its time is timings' "refinement not kept".
  int refine_iterations_rejected = 0;
  int resumed_at = -1;            // the checkpoint's iteration, -1 when started fresh
  bool converged = false;
  double landmark_bias_px = 0;    // the largest frame-0 landmark bias removed
  // The output's landmark fit (every frame; the divergence guard's measure), and the warm-up's
  // (of the attempt kept; measured = 0 without a warm-up or when resumed past it).
  LandmarkFit landmark_fit, warmup_fit;
  int restarts = 0;               // warm-ups started again by the divergence guard (in the fit returned)
  int refits = 0;                 // whole fits started again by the divergence guard
  bool interrupted = false;       // stop_after reached
};

// The per-frame refinement's iterations that options ask for: refine_iterations, or with -1
// as many as the MLPs' fit's (iterations).
int refine_iterations_of(const TrackerOptions& options);

TrackingResult track(const body::BodyModel& model, const Registration& registration, const Binding& binding,
                     const MatX3f& mesh_vertices, const MatX3i& mesh_faces, const TrackingObservations& observations,
                     const body::PosePrior* prior = nullptr, const TrackerOptions& options = {},
                     const FeatureTerm& features = {});

}  // namespace atu::fit
