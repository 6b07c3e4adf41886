#include "atu/fit/tracking_losses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "atu/body/rotation.h"
#include "atu/fit/finite_differences_testing.h"
#include "atu/geometry/primitives.h"

namespace atu::fit {
namespace {

using testing::expect_gradient_matches_finite_differences;

TEST(TrackingLosses, GemanMcClureIsRobustAndIgnoresUnseenPoints) {
  const torch::Tensor observed = torch::zeros({1, 3, 2});
  torch::Tensor projected = torch::tensor({0.0f, 0.0f, 10.0f, 0.0f, 1000.0f, 0.0f}).view({1, 3, 2});
  const torch::Tensor conf = torch::tensor({1.0f, 1.0f, 0.0f}).view({1, 3});
  // rho(r) = r^2 / (r^2 + s^2) with r in image heights (100 px) and s = 0.1: point 2 unseen.
  const double expected = (0.0 + 0.01 / (0.01 + 0.01)) / 2;
  EXPECT_NEAR(geman_mcclure_landmarks(projected, observed, conf, 100, 0.1).item<double>(), expected, 1e-6);
  // A far outlier saturates at 1: robust.
  const torch::Tensor far = torch::tensor({1e5f, 0.0f}).view({1, 1, 2});
  EXPECT_NEAR(geman_mcclure_landmarks(far, torch::zeros({1, 1, 2}), torch::ones({1, 1}), 100, 0.1).item<double>(), 1.0, 1e-6);
  // Nothing observed: zero, finite gradient.
  projected.requires_grad_(true);
  const torch::Tensor none = geman_mcclure_landmarks(projected, observed, torch::zeros({1, 3}), 100, 0.1);
  none.backward();
  EXPECT_EQ(none.item<double>(), 0.0);
  EXPECT_TRUE(torch::isfinite(projected.grad()).all().item<bool>());
}

TEST(TrackingLosses, GemanMcClureGradientMatchesFiniteDifferences) {
  torch::manual_seed(1);
  const torch::Tensor p = (torch::randn({2, 5, 2}, torch::kFloat64) * 20).requires_grad_(true);
  const torch::Tensor o = torch::randn({2, 5, 2}, torch::kFloat64) * 20, c = torch::rand({2, 5}, torch::kFloat64);
  expect_gradient_matches_finite_differences([&](const torch::Tensor& x) { return geman_mcclure_landmarks(x, o, c, 64, 0.15); }, p);
}

TEST(TrackingLosses, CentredGemanMcClureIgnoresWhereTheHipsAreAndHasFiniteDifferenceGradients) {
  torch::manual_seed(3);
  const torch::Tensor observed = torch::randn({2, 6, 3}, torch::kFloat64) * 0.2;
  const torch::Tensor c = torch::rand({2, 6}, torch::kFloat64);
  // The same points elsewhere: zero. Points 0 and 1 are the "hips".
  const torch::Tensor moved = observed + torch::tensor({1.0, -2.0, 3.0}, torch::kFloat64);
  EXPECT_NEAR(geman_mcclure_centred_3d(moved, observed, c, 0, 1, 0.1).item<double>(), 0.0, 1e-12);
  // One point 0.1 off (sigma 0.1) with the hips fixed: rho = 1/2 at that point.
  torch::Tensor off = observed.clone();
  off[0][3][2] += 0.1;
  const torch::Tensor one = torch::zeros({2, 6}, torch::kFloat64);
  one[0][3] = 1;
  EXPECT_NEAR(geman_mcclure_centred_3d(off, observed, one, 0, 1, 0.1).item<double>(), 0.5, 1e-9);
  EXPECT_EQ(geman_mcclure_centred_3d(off, observed, torch::zeros({2, 6}, torch::kFloat64), 0, 1, 0.1).item<double>(), 0.0);

  const torch::Tensor p = (observed + torch::randn({2, 6, 3}, torch::kFloat64) * 0.1).requires_grad_(true);
  expect_gradient_matches_finite_differences(
      [&](const torch::Tensor& x) { return geman_mcclure_centred_3d(x, observed, c, 0, 1, 0.05); }, p);
}

TEST(TrackingLosses, CentredGemanMcClureDeadZoneIgnoresNearPointsAndShiftsFarOnes) {
  torch::manual_seed(4);
  const torch::Tensor observed = torch::randn({2, 6, 3}, torch::kFloat64) * 0.2;
  const torch::Tensor one = torch::zeros({2, 6}, torch::kFloat64);
  one[0][3] = 1;
  // 0.04 off inside a zone of 0.05: zero, and no gradient; 0.15 off: rho of 0.1 (sigma 0.1) = 1/2.
  torch::Tensor near = observed.clone();
  near[0][3][2] += 0.04;
  near.requires_grad_(true);
  const torch::Tensor inside = geman_mcclure_centred_3d(near, observed, one, 0, 1, 0.1, 0.05);
  EXPECT_NEAR(inside.item<double>(), 0.0, 1e-12);
  inside.backward();
  EXPECT_EQ(near.grad().abs().max().item<double>(), 0.0);
  torch::Tensor far = observed.clone();
  far[0][3][2] += 0.15;
  EXPECT_NEAR(geman_mcclure_centred_3d(far, observed, one, 0, 1, 0.1, 0.05).item<double>(), 0.5, 1e-9);
  // Exactly on the targets: finite, zero gradient (sqrt at 0 is clamped).
  const torch::Tensor same = observed.clone().requires_grad_(true);
  geman_mcclure_centred_3d(same, observed, one, 0, 1, 0.1, 0.05).backward();
  EXPECT_TRUE(torch::isfinite(same.grad()).all().item<bool>());

  const torch::Tensor c = torch::rand({2, 6}, torch::kFloat64);
  const torch::Tensor p = (observed + torch::randn({2, 6, 3}, torch::kFloat64) * 0.1).requires_grad_(true);
  expect_gradient_matches_finite_differences(
      [&](const torch::Tensor& x) { return geman_mcclure_centred_3d(x, observed, c, 0, 1, 0.05, 0.03); }, p);

  // A zone per point: point 3's own zone of 0.2 takes in the far point (0.15 off); 0.1 leaves
  // 0.05 of it, rho 1/5; the scalar zone is then not read.
  torch::Tensor zones = torch::full({6}, 0.05, torch::kFloat64);
  zones[3] = 0.2;
  EXPECT_NEAR(geman_mcclure_centred_3d(far, observed, one, 0, 1, 0.1, 0.05, zones).item<double>(), 0.0, 1e-12);
  zones[3] = 0.1;
  EXPECT_NEAR(geman_mcclure_centred_3d(far, observed, one, 0, 1, 0.1, 0.9, zones).item<double>(), 0.2, 1e-9);
  expect_gradient_matches_finite_differences(
      [&](const torch::Tensor& x) { return geman_mcclure_centred_3d(x, observed, c, 0, 1, 0.05, 0.0, zones * 0.3); },
      p.detach().clone().requires_grad_(true));
}

TEST(TrackingLosses, AngleBeyondZoneWrapsAndHasFiniteDifferenceGradients) {
  const torch::Tensor target = torch::tensor({0.0, 3.0, -0.5}, torch::kFloat64);
  const torch::Tensor one = torch::tensor({1.0, 0.0, 0.0}, torch::kFloat64);
  // Within the zone nothing; 0.5 rad off with a zone of 0.2: 0.3^2.
  EXPECT_EQ(angle_beyond_zone(torch::tensor({0.1, 0.0, 0.0}, torch::kFloat64), target, one, 0.2).item<double>(), 0.0);
  EXPECT_NEAR(angle_beyond_zone(torch::tensor({-0.5, 0.0, 0.0}, torch::kFloat64), target, one, 0.2).item<double>(), 0.09, 1e-12);
  // 3.0 against -3.0 is 0.283 rad apart across pi, not 6.
  const torch::Tensor second = torch::tensor({0.0, 1.0, 0.0}, torch::kFloat64);
  EXPECT_NEAR(angle_beyond_zone(torch::tensor({0.0, -3.0, 0.0}, torch::kFloat64), target, second, 0.2).item<double>(),
              std::pow(2 * M_PI - 6.0 - 0.2, 2.0), 1e-12);
  EXPECT_EQ(angle_beyond_zone(torch::tensor({2.0, 2.0, 2.0}, torch::kFloat64), target, torch::zeros({3}, torch::kFloat64), 0.2)
                .item<double>(), 0.0);
  const torch::Tensor a = torch::tensor({0.7, -2.5, 0.4}, torch::kFloat64).requires_grad_(true);
  const torch::Tensor c = torch::tensor({0.5, 1.0, 0.8}, torch::kFloat64);
  expect_gradient_matches_finite_differences([&](const torch::Tensor& x) { return angle_beyond_zone(x, target, c, 0.1); }, a);
  // Geman-McClure: 0.5 rad past the zone at sigma 0.5 gives 1/2; half a revolution off pulls far
  // less than a quarter of one.
  EXPECT_NEAR(angle_beyond_zone(torch::tensor({0.7, 0.0, 0.0}, torch::kFloat64), target, one, 0.2, 0.5).item<double>(), 0.5, 1e-12);
  const auto pull = [&](double off) {
    const torch::Tensor x = torch::tensor({off, 0.0, 0.0}, torch::kFloat64).requires_grad_(true);
    angle_beyond_zone(x, target, one, 0.14, 0.52).backward();
    return std::abs(x.grad()[0].item<double>());
  };
  EXPECT_LT(pull(3.0), 0.05 * pull(0.6));
  const torch::Tensor b = a.detach().clone().requires_grad_(true);  // a holds the first check's gradient
  expect_gradient_matches_finite_differences([&](const torch::Tensor& x) { return angle_beyond_zone(x, target, c, 0.1, 0.5); }, b);
}

TEST(TrackingLosses, WeightedDisplacementPullsOnlyStillPointsBetweenTheirFrames) {
  // Two points over three frames: point 0 moves 0.1 then 0.2 along x, point 1 0.3 along y then stays.
  const torch::Tensor p = torch::tensor({0.0, 0.0, 0.0, 1.0, 0.0, 0.0,  //
                                         0.1, 0.0, 0.0, 1.0, 0.3, 0.0,  //
                                         0.3, 0.0, 0.0, 1.0, 0.3, 0.0},
                                        torch::kFloat64)
                            .view({3, 2, 3});
  const torch::Tensor still = torch::tensor({1.0, 0.0, 1.0, 1.0}, torch::kFloat64).view({2, 2});
  // (1 * 0.01 + 0 * 0.09 + 1 * 0.04 + 1 * 0) / 4 pairs-and-points, at height 1; a height 2 quarters it.
  EXPECT_NEAR(weighted_displacement(p, still, 1.0).item<double>(), 0.05 / 4, 1e-12);
  EXPECT_NEAR(weighted_displacement(p, still, 2.0).item<double>(), 0.05 / 16, 1e-12);
  EXPECT_EQ(weighted_displacement(p, torch::zeros({2, 2}, torch::kFloat64), 1.0).item<double>(), 0.0);
  EXPECT_EQ(weighted_displacement(p.slice(0, 0, 1), still.slice(0, 0, 0), 1.0).item<double>(), 0.0);
  const torch::Tensor x = p.clone().requires_grad_(true);
  weighted_displacement(x, still, 1.0).backward();
  // Point 1 has weight 0 from frame 0 to 1, so nothing pulls its frame 0; point 0's middle frame
  // is pulled both ways, towards frame 2 harder (twice the distance).
  EXPECT_EQ(x.grad()[0][1].abs().sum().item<double>(), 0.0);
  EXPECT_LT(x.grad()[1][0][0].item<double>(), 0.0);
  torch::manual_seed(4);
  const torch::Tensor q = torch::randn({4, 3, 3}, torch::kFloat64).requires_grad_(true);
  const torch::Tensor w = torch::rand({3, 3}, torch::kFloat64);
  expect_gradient_matches_finite_differences([&](const torch::Tensor& y) { return weighted_displacement(y, w, 1.7); }, q);
}

TEST(TrackingLosses, FloorPenetrationPullsOnlyPointsBelowTheFloorBeyondTheTolerance) {
  // Heights 0.5 (above), -0.005 (within the tolerance of 0.01 of a height 1), -0.21 (0.2 past it).
  const torch::Tensor p = torch::tensor({0.0, 0.5, 0.0, 1.0, -0.005, 2.0, 0.3, -0.21, 0.1}, torch::kFloat64).view({1, 3, 3});
  EXPECT_NEAR(floor_penetration(p, 0.0, 1.0, 0.01).item<double>(), 0.04 / 3, 1e-12);
  // A taller body: the same 0.21 below is 0.105 heights, 0.095 past the tolerance.
  EXPECT_NEAR(floor_penetration(p, 0.0, 2.0, 0.01).item<double>(), 0.095 * 0.095 / 3, 1e-12);
  EXPECT_EQ(floor_penetration(p, -1.0, 1.0, 0.01).item<double>(), 0.0);
  // Another up axis: z.
  EXPECT_NEAR(floor_penetration(p, 0.0, 1.0, 0.0, 2).item<double>(), 0.0, 1e-12);
  const torch::Tensor x = p.clone().requires_grad_(true);
  floor_penetration(x, 0.0, 1.0, 0.01).backward();
  const torch::Tensor g = x.grad().view({3, 3});
  EXPECT_EQ(g[0][1].item<double>(), 0.0);
  EXPECT_EQ(g[1][1].item<double>(), 0.0);
  EXPECT_LT(g[2][1].item<double>(), 0.0);  // descent raises the sunk point
  EXPECT_EQ(g.select(1, 0).abs().sum().item<double>() + g.select(1, 2).abs().sum().item<double>(), 0.0);
  torch::manual_seed(3);
  const torch::Tensor q = (torch::randn({2, 4, 3}, torch::kFloat64) * 0.3).requires_grad_(true);
  expect_gradient_matches_finite_differences([&](const torch::Tensor& y) { return floor_penetration(y, 0.1, 1.7, 0.01); }, q);
}

TEST(TrackingLosses, SilhouetteBceAndTemporal) {
  const torch::Tensor target = torch::tensor({1.0f, 0.0f}).view({1, 1, 2});
  EXPECT_LT(silhouette_bce(target, target).item<double>(), 1e-3);
  EXPECT_GT(silhouette_bce(1 - target, target).item<double>(), 5.0);
  const torch::Tensor x = torch::tensor({0.0f, 1.0f, 3.0f}).view({3, 1});
  EXPECT_NEAR(temporal_difference(x).item<double>(), (1.0 + 4.0) / 2, 1e-6);
  EXPECT_EQ(temporal_difference(x.slice(0, 0, 1)).item<double>(), 0.0);
  EXPECT_NEAR(temporal_acceleration(x).item<double>(), 1.0, 1e-6);  // (3 - 2 + 0)^2
  EXPECT_EQ(temporal_acceleration(torch::arange(5, torch::kFloat32) * 0.3).item<double>(), 0.0);  // constant speed is free
  EXPECT_EQ(temporal_acceleration(x.slice(0, 0, 2)).item<double>(), 0.0);
}

TEST(TrackingLosses, SilhouetteMismatchPullsOnlyWhereTheHardMaskIsWrong) {
  // Pixels: right inside, false positive, false negative, right outside.
  const torch::Tensor target = torch::tensor({1.0, 0.0, 1.0, 0.0}, torch::kFloat64).view({1, 1, 4});
  const torch::Tensor hard = torch::tensor({1.0, 1.0, 0.0, 0.0}, torch::kFloat64).view({1, 1, 4});
  const torch::Tensor soft = torch::tensor({0.9, 0.6, 0.3, 0.1}, torch::kFloat64).view({1, 1, 4}).requires_grad_(true);
  const torch::Tensor loss = silhouette_mismatch(soft, hard, target);
  EXPECT_NEAR(loss.item<double>(), 2.0 / 4, 1e-12);  // the values are the hard mask's
  loss.backward();
  const torch::Tensor expected = torch::tensor({0.0, 0.5, -0.5, 0.0}, torch::kFloat64).view({1, 1, 4});  // 2 (hard - t) / 4
  EXPECT_LT((soft.grad() - expected).abs().max().item<double>(), 1e-12);
  // BCE on the same 0/1 values has no gradient at all (its clamp): why the tracker does not use it.
  const torch::Tensor straight = soft - soft.detach() + hard;
  soft.grad().zero_();
  silhouette_bce(straight, target).backward();
  EXPECT_EQ(soft.grad().abs().max().item<double>(), 0.0);
}

TEST(TrackingLosses, PolarRotationRecoversTheRotationOfAStretch) {
  torch::manual_seed(2);
  const torch::Tensor R = body::axis_angle_to_matrix(torch::randn({50, 3}));
  const torch::Tensor q = body::axis_angle_to_matrix(torch::randn({50, 3}));
  // m = R * (symmetric positive definite)
  const torch::Tensor spd = torch::matmul(torch::matmul(q, torch::diag_embed(torch::rand({50, 3}) + 0.5)), q.transpose(1, 2));
  const torch::Tensor got = polar_rotation(torch::matmul(R, spd));
  EXPECT_LT((got - R).abs().max().item<double>(), 1e-4);
}

TEST(TrackingLosses, ArapIsZeroForRigidMotionAndPositiveForAStretch) {
  const geometry::TriangleMesh box = geometry::make_uv_sphere({0, 0, 0}, 1.0f, 8, 12);
  const ArapEnergy arap(box.vertices, box.faces);
  const torch::Tensor rest = torch::from_blob(const_cast<float*>(box.vertices.data()), {1, box.vertices.rows(), 3}).clone();
  const torch::Tensor R = body::axis_angle_to_matrix(torch::tensor({{0.3f, -0.7f, 0.2f}}));
  const torch::Tensor moved = torch::matmul(rest, R.transpose(1, 2)) + torch::tensor({1.0f, 2.0f, 3.0f});
  EXPECT_LT(arap(moved).item<double>(), 1e-8);
  torch::Tensor stretched = rest.clone();
  stretched.select(2, 1).mul_(1.5f);
  EXPECT_GT(arap(stretched).item<double>(), 1e-3);
  // Gradient flows to the deformed positions.
  stretched.requires_grad_(true);
  arap(stretched).backward();
  EXPECT_GT(stretched.grad().abs().sum().item<double>(), 0.0);
}

}  // namespace
}  // namespace atu::fit
