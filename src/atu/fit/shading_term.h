// A shading data term (not in the paper; a dense cue in place of its DINOv2 features, which a
// fresh machine cannot get): the deformed mesh rendered with the conditioning render's
// Lambert headlight (render/shade.h) against the video frame's grey levels, inside the
// silhouettes. The video shows the mesh in that look (the conditioning frame asks the video
// model for it), and its shading carries what the 2D landmarks and the silhouette lack from
// one front view: which way each surface faces, so a torso that leans towards the camera or
// an arm that swings in depth changes the image. A per-frame gain and offset, fitted in
// closed form (no gradient), absorb the video's exposure; the residual goes through a
// Charbonnier (pseudo-Huber) penalty, robust to texture and noise the model adds.
//
// Differentiable through render::interpolate: the gradient reaches the vertices through the
// interpolated normals and the barycentrics (not across silhouette edges).
#pragma once

#include <torch/torch.h>

#include "atu/body/body_model_data.h"
#include "atu/fit/binding.h"
#include "atu/render/camera.h"
#include "atu/render/shade.h"

namespace atu::fit {

struct ShadingTermOptions {
  render::ShadeOptions shade;  // albedo, ambient, light direction: the conditioning render's
  double charbonnier = 0.02;   // sqrt(r^2 + c^2) - c, r in [0,1] grey levels
  double interior = 0.999;     // observed silhouette fraction above which a pixel is inside
  bool fit_gain = true;        // per-frame gain and offset of the rendered grey onto the video's
  // Pixels near an occlusion edge inside the render (a limb in front of the body, a fist before
  // the face) are left out of the term: those within this many image heights of the render,
  // rounded down to whole pixels (so a margin under one pixel leaves out the edge's own pixels;
  // 0: none). There a render a few pixels off the video puts one surface's shading on the
  // other's, and the residual turns the surfaces rather than moving them.
  double occlusion_margin = 0;
  double occlusion_step = 0.05;  // depth between neighbouring pixels that makes such an edge (the tracker's
                                 // units: body heights)
};

struct LambertRender {
  torch::Tensor intensity;  // (B,h,w) grey in [0,1], 0 where empty
  torch::Tensor mask;       // (B,h,w) bool: covered pixels (render::render_mask's, from the same rasterizer)
  torch::Tensor weight;     // (B,h,w) the vertices' weights interpolated, or undefined (every pixel 1)
};

// The conditioning look without antialiasing: smooth normals, two-sided (a face seen from
// behind is lit as its front), headlight in the camera frame. vertices (B,V,3) world;
// vertex_weight (V) float32 >= 0, when defined, is interpolated into the render's weight (how
// much each pixel's residual counts in shading_loss; no gradient). With
// options.occlusion_margin > 0 the weight is also 0 near the render's occlusion edges
// (occlusion_edge_weight, margin times height pixels).
LambertRender render_lambert(const torch::Tensor& vertices, const torch::Tensor& faces, const render::Camera& camera,
                             int height, int width, const ShadingTermOptions& options,
                             const torch::Tensor& vertex_weight = {});

// The Lambert grey of interpolated normals, render_lambert's last stage as one autograd
// function over a CPU loop: albedo (ambient + (1 - ambient) relu(side n.light / |n|)) where
// covered, 0 elsewhere. image (B,h,w,C) float32/float64 with C >= 3, its first 3 channels the
// normals (not unit; |n| clamped at 1e-8); side (B,h,w) of its type (+-1, which side of its
// face a pixel sees); covered (B,h,w) bool; light (3) unit. Returns (B,h,w); the gradient
// reaches the image's first 3 channels. It computes what the libtorch expression of it does,
// in its order (the test's reference), at a fraction of its cost: that expression made and
// kept ten (B,h,w) tensors for its backward pass at every step of the tracker.
torch::Tensor lambert_intensity(const torch::Tensor& image, const torch::Tensor& side, const torch::Tensor& covered,
                                const Eigen::Vector3f& light, float albedo, float ambient);

// 0 within margin pixels (a square of side 2 margin + 1, margin rounded down) of an occlusion
// edge, 1 elsewhere:
// (B,h,w) float32 of depth (B,h,w) float32, the camera-space depth of covered pixels, and
// covered (B,h,w) bool. An edge joins two covered 4-neighbours whose depths differ by more than
// step; the outline against the background is not one (the observed silhouette's interior
// already leaves it out). margin >= 0, step > 0.
torch::Tensor occlusion_edge_weight(const torch::Tensor& depth, const torch::Tensor& covered, double margin, double step);

// The term: mean Charbonnier residual over pixels covered by the render and inside the
// observed silhouette (each times the render's weight where it has one), frames with fewer
// than 16 such pixels left out. vertices (B,V,3)
// world; observed_intensity (B,h,w) and observed_silhouette (B,h,w) float32 in [0,1].
torch::Tensor shading_loss(const torch::Tensor& vertices, const torch::Tensor& faces, const render::Camera& camera,
                           const torch::Tensor& observed_intensity, const torch::Tensor& observed_silhouette,
                           const ShadingTermOptions& options = {});

// The same on a render made beforehand with options.shade (the tracker shares its raster with
// the silhouette term's debiasing).
torch::Tensor shading_loss(const LambertRender& render, const torch::Tensor& observed_intensity,
                           const torch::Tensor& observed_silhouette, const ShadingTermOptions& options = {});

// The tracker's weights of the shading residual per mesh vertex (TrackerOptions::
// shading_leg_weight): (V) float32, 1 + (leg_weight - 1) times the share of the vertex's bound
// body point skinned to the hips and the joints below them (the binding's barycentrics of its
// face's corners, the share clamped to [0,1]). leg_weight >= 0.
torch::Tensor leg_shading_weights(const body::BodyModelData& body, const Binding& binding, double leg_weight);

}  // namespace atu::fit
