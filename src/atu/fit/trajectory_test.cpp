#include "atu/fit/trajectory.h"

#include <gtest/gtest.h>

namespace atu::fit {
namespace {

constexpr int kFrames = 10, kJoints = 4;

TrajectoryOptions small_options(TrajectoryKind kind) {
  TrajectoryOptions o;
  o.kind = kind;
  o.encoding = 8;
  o.hidden = 16;
  return o;
}

// Every parameter moved off its initial value, so the MLPs' last layers are no longer zero.
void move_parameters(Trajectory& t) {
  torch::NoGradGuard no_grad;
  for (torch::Tensor& p : t->parameters()) p.add_(torch::randn_like(p) * 0.5);
}

TEST(Trajectory, EveryKindStartsAtTheRegistration) {
  for (TrajectoryKind kind : {TrajectoryKind::kMlp, TrajectoryKind::kPerFrame}) {
    Trajectory t(kFrames, kJoints, small_options(kind));
    const TrajectoryOutput out = t->forward(torch::arange(kFrames, torch::kInt64));
    EXPECT_EQ(out.pose_delta.sizes(), (std::vector<int64_t>{kFrames, kJoints, 3}));
    EXPECT_EQ(out.pose_delta.abs().max().item<float>(), 0.0f);
    EXPECT_EQ(out.rotation_delta.abs().max().item<float>(), 0.0f);
    EXPECT_EQ(out.translation_delta.abs().max().item<float>(), 0.0f);
  }
}

// Frame 0 is the conditioning render: whatever the parameters, its residuals stay zero, the
// other frames' move, and the root's pose row stays zero (the root turns through the rotation).
TEST(Trajectory, TheFirstFrameStaysTheRegistrationWhenTheParametersMove) {
  for (TrajectoryKind kind : {TrajectoryKind::kMlp, TrajectoryKind::kPerFrame}) {
    torch::manual_seed(3);
    Trajectory t(kFrames, kJoints, small_options(kind));
    move_parameters(t);
    const TrajectoryOutput out = t->forward(torch::tensor({0, 3, 9}, torch::kInt64));
    EXPECT_EQ(out.pose_delta[0].abs().max().item<float>(), 0.0f);
    EXPECT_EQ(out.rotation_delta[0].abs().max().item<float>(), 0.0f);
    EXPECT_EQ(out.translation_delta[0].abs().max().item<float>(), 0.0f);
    EXPECT_EQ(out.pose_delta.select(1, 0).abs().max().item<float>(), 0.0f);
    for (int64_t k = 1; k < 3; ++k) {
      EXPECT_GT(out.pose_delta[k].abs().max().item<float>(), 0.0f);
      EXPECT_GT(out.rotation_delta[k].abs().max().item<float>(), 0.0f);
      EXPECT_GT(out.translation_delta[k].abs().max().item<float>(), 0.0f);
    }
  }
}

// Without the pin frame 0 moves too (TrajectoryOptions::pin_first_frame).
TEST(Trajectory, WithoutThePinTheFirstFrameMovesToo) {
  for (TrajectoryKind kind : {TrajectoryKind::kMlp, TrajectoryKind::kPerFrame}) {
    torch::manual_seed(4);
    TrajectoryOptions o = small_options(kind);
    o.pin_first_frame = false;
    Trajectory t(kFrames, kJoints, o);
    move_parameters(t);
    const TrajectoryOutput out = t->forward(torch::tensor({0}, torch::kInt64));
    EXPECT_GT(out.pose_delta[0].abs().max().item<float>(), 0.0f);
  }
}

}  // namespace
}  // namespace atu::fit
