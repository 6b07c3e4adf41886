#include "atu/fit/trajectory.h"

#include <gtest/gtest.h>

#include "atu/core/error.h"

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

// Per-frame parameters set to an MLP trajectory's residuals give those residuals back (the
// per-frame refinement's start); the root's pose row and frame 0 stay zero as before.
TEST(Trajectory, PerFrameParametersSetToAnMlpsResidualsGiveThemBack) {
  torch::manual_seed(5);
  Trajectory mlp(kFrames, kJoints, small_options(TrajectoryKind::kMlp));
  move_parameters(mlp);
  const torch::Tensor all = torch::arange(kFrames, torch::kInt64);
  TrajectoryOutput residuals;
  {
    torch::NoGradGuard no_grad;
    residuals = mlp->forward(all);
  }
  Trajectory table(kFrames, kJoints, small_options(TrajectoryKind::kPerFrame));
  table->set_per_frame(residuals);
  const TrajectoryOutput out = table->forward(all);
  // Frames 1.. exactly; frame 0 is the pin's zero, which the MLPs' f(0) - f(0) meets up to the
  // rounding of one batched product.
  const auto expect_same = [](const torch::Tensor& a, const torch::Tensor& b) {
    EXPECT_TRUE(torch::equal(a.slice(0, 1), b.slice(0, 1)));
    EXPECT_EQ(a[0].abs().max().item<float>(), 0.0f);
    EXPECT_LT(b[0].abs().max().item<float>(), 1e-6f);
  };
  expect_same(out.pose_delta, residuals.pose_delta);
  expect_same(out.rotation_delta, residuals.rotation_delta);
  expect_same(out.translation_delta, residuals.translation_delta);
  EXPECT_GT(out.pose_delta[3].abs().max().item<float>(), 0.0f);
  // Still parameters: a gradient reaches them.
  out.pose_delta.sum().backward();
  EXPECT_GT(table->parameters()[0].grad().abs().sum().item<float>(), 0.0f);
}

TEST(Trajectory, SettingPerFrameParametersRefusesOtherShapesAndMlps) {
  Trajectory table(kFrames, kJoints, small_options(TrajectoryKind::kPerFrame));
  TrajectoryOutput r{torch::zeros({kFrames - 1, kJoints, 3}), torch::zeros({kFrames, 3}), torch::zeros({kFrames, 3})};
  EXPECT_THROW(table->set_per_frame(r), Error);  // one frame short
  r.pose_delta = torch::zeros({kFrames, kJoints, 3});
  r.translation_delta = torch::Tensor();
  EXPECT_THROW(table->set_per_frame(r), Error);  // a part missing
  r.translation_delta = torch::zeros({kFrames, 3});
  table->set_per_frame(r);
  Trajectory mlp(kFrames, kJoints, small_options(TrajectoryKind::kMlp));
  EXPECT_THROW(mlp->set_per_frame(r), Error);
}

}  // namespace
}  // namespace atu::fit
