#!/usr/bin/env python3
"""Where a tracked sequence's joint error lies in depth, from `atu bench tracking --save-tracks DIR`.

    python3 tools/track_depth_errors.py DIR [METHOD]     (needs numpy: apt install python3-numpy)

For each DIR/<sequence>_<METHOD>.npz (METHOD: atu by default) it prints, with the joints taken
relative to the pelvis and the error rotated into the camera's axes (+z away from the camera):
MPJPE, the mean |depth| and image-plane parts (as the benchmark reports them), and the head's
mean signed depth error over the clip (> 0: the tracked head further from the camera than the
truth, i.e. the upper body leaning back relative to it) with its first frame's. Where the file
has the video's BlazePose metric landmarks (`world_landmarks`, with the truth's `gt_landmarks`)
it also prints their signed depth error, brought to the body's size by one scale fitted on
frame 0 as the tracker does, for the shoulders' and wrists' midpoints and the nose: at frame 0
and the mean over the other frames, and for the ankles' and toes' midpoints. It also prints the
range of the torso's twist (the angle about the spine from the hip line to the shoulder line, as
`body::torso_twist` measures it) in the truth and in the track, and how far the feet sink below
frame 0's floor (the lowest of the ankle and foot joints at frame 0, +y up, as the tracker's
`--floor-weight` term takes it): the frames whose lowest foot joint lies more than 2 cm below it
and the deepest, in the truth and in the track; and the acceleration error (as the benchmark
computes it, at 30 fps) beside the truth's own mean |acceleration| (the error of a track without
any), the track's, and the error the truth itself would have after the tracker's output filter
(a Gaussian of 0.05 s, 1.5 frames at 30 fps, the ends odd-reflected; `--output-smoothing`).
Then how much of the truth's depth motion the track has: for the knees, ankles, feet and wrists,
the slope of the least-squares line of the track's pelvis-relative depth on the truth's over the
frames after frame 0 (1: all of it; 0: a track whose depth does not follow the truth's), the
legs' mean and the wrists'. And how the feet slide where the truth plants them: over the frame
pairs in which the truth's ankle or foot joint moves less than 8 mm, its mean speed in the truth
and in the track (mm per frame) and the part of the track's along the camera's depth.
"""
import glob
import os
import sys

import numpy as np

HEAD, FEET = 15, [7, 8, 10, 11]  # SMPL joint order, as the benchmark saves it
NOSE, SHOULDERS, WRISTS, HIPS, FIRST_BODY = 0, (11, 12), (15, 16), (23, 24), 11  # BlazePose order
ANKLES, TOES = (27, 28), (31, 32)
LEGS, WRISTS_SMPL = [4, 5, 7, 8, 10, 11], [20, 21]  # SMPL knees, ankles, feet; wrists
PLANTED_MM = 8.0  # a joint moving less than this from one frame to the next is planted


def depth_slope(tracked, truth):
    """(T,) pelvis-relative depths -> the least-squares slope of the track on the truth, frame 0 left out."""
    a, b = tracked[1:] - tracked[1:].mean(), truth[1:] - truth[1:].mean()
    return (a * b).sum() / max((b * b).sum(), 1e-12)


def planted_sliding(d):
    """(truth mm/frame, track mm/frame, track's depth part mm/frame) over the truth's planted pairs of the feet's joints."""
    rotation = d["cam_from_world"]
    truth_step = np.diff(d["gt_joints"][:, FEET], axis=0)  # (T-1,4,3) world axes
    track_step = np.diff(d["joints"][:, FEET], axis=0)
    planted = np.linalg.norm(truth_step, axis=2) * 1000 < PLANTED_MM
    if not planted.any():
        return 0.0, 0.0, 0.0
    track_depth = np.abs((track_step @ rotation.T)[..., 2])
    return (1000 * np.linalg.norm(truth_step, axis=2)[planted].mean(), 1000 * np.linalg.norm(track_step, axis=2)[planted].mean(),
            1000 * track_depth[planted].mean())


def gaussian_smooth(x, sigma):
    """x (T,...) through a Gaussian of sigma frames along time, the ends odd-reflected as the tracker's filter does."""
    r = int(3 * sigma) + 1
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    padded = np.concatenate([2 * x[:1] - x[r:0:-1], x, 2 * x[-1:] - x[-2:-r - 2:-1]])
    flat = padded.reshape(len(padded), -1)
    return np.stack([np.convolve(flat[:, i], k, mode="valid") for i in range(flat.shape[1])], axis=1).reshape(x.shape)


def below_floor(joints):
    """(T,24,3) world joints (+y up) -> (T) metres the lowest foot joint lies below frame 0's lowest."""
    lowest = joints[:, FEET, 1].min(axis=1)
    return lowest[0] - lowest


def torso_twist_deg(joints):
    """(T,24,3) SMPL joints -> (T) degrees, the signed angle about pelvis->neck from hip line to shoulder line."""
    spine = joints[:, 12] - joints[:, 0]
    spine = spine / np.linalg.norm(spine, axis=1, keepdims=True)
    across = lambda v: v - (v * spine).sum(axis=1, keepdims=True) * spine
    hips, shoulders = across(joints[:, 1] - joints[:, 2]), across(joints[:, 16] - joints[:, 17])
    return np.degrees(np.arctan2((spine * np.cross(hips, shoulders)).sum(axis=1), (hips * shoulders).sum(axis=1)))


def blazepose_depth_errors(d):
    """Signed depth error (m) of the scaled BlazePose metric landmarks: {name: (frame 0, rest)}."""
    truth = d["gt_landmarks"] @ d["cam_from_world"].T
    truth = truth - truth[:, HIPS, :].mean(axis=1, keepdims=True)
    observed = d["world_landmarks"]
    weight = d["landmarks"][0, :, 2] * (np.arange(33) >= FIRST_BODY)  # frame 0's body points
    scale = (truth[0] * observed[0] * weight[:, None]).sum() / ((observed[0] ** 2) * weight[:, None]).sum()
    depth = (observed * scale - truth)[..., 2]  # (T,33)
    parts = {"shoulders": depth[:, SHOULDERS].mean(axis=1), "wrists": depth[:, WRISTS].mean(axis=1), "nose": depth[:, NOSE],
             "ankles": depth[:, ANKLES].mean(axis=1), "toes": depth[:, TOES].mean(axis=1)}
    return {name: (x[0], x[1:].mean()) for name, x in parts.items()}


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    method = sys.argv[2] if len(sys.argv) > 2 else "atu"
    files = sorted(glob.glob(os.path.join(sys.argv[1], f"*_{method}.npz")))
    if not files:
        sys.exit(f"no *_{method}.npz in {sys.argv[1]}")
    for path in files:
        d = np.load(path)
        tracked = d["joints"] - d["joints"][:, :1]
        truth = d["gt_joints"] - d["gt_joints"][:, :1]
        error = (tracked - truth) @ d["cam_from_world"].T  # (T,24,3) camera axes
        head = error[:, HEAD, 2]
        name = os.path.basename(path)[: -len(f"_{method}.npz")]
        print(f"{name:18s} MPJPE {np.linalg.norm(error, axis=2).mean():.4f}  depth {np.abs(error[..., 2]).mean():.4f}  "
              f"image plane {np.linalg.norm(error[..., :2], axis=2).mean():.4f}  "
              f"head depth mean {head.mean():+.3f} (frame 0 {head[0]:+.3f})")
        truth_twist, track_twist = torso_twist_deg(d["gt_joints"]), torso_twist_deg(d["joints"])
        print(f"{'':18s} torso twist, degrees: truth {truth_twist.min():+.0f} to {truth_twist.max():+.0f}, "
              f"track {track_twist.min():+.0f} to {track_twist.max():+.0f}")
        second = lambda x: (x[2:] - 2 * x[1:-1] + x[:-2]) * 30 ** 2
        a_track, a_truth = second(tracked), second(truth)
        a_filtered = second(gaussian_smooth(truth, 1.5))
        print(f"{'':18s} acceleration, m/s^2: error {np.linalg.norm(a_track - a_truth, axis=2).mean():.2f}, the truth's own "
              f"{np.linalg.norm(a_truth, axis=2).mean():.2f}, the track's {np.linalg.norm(a_track, axis=2).mean():.2f}; "
              f"the truth through the output filter: error {np.linalg.norm(a_filtered - a_truth, axis=2).mean():.2f}")
        sunk = {"truth": below_floor(d["gt_joints"]), "track": below_floor(d["joints"])}
        print(f"{'':18s} feet below frame 0's floor: " + ", ".join(
            f"{k} {(v > 0.02).sum()} frames beyond 0.02 m, deepest {max(v.max(), 0):.3f} m" for k, v in sunk.items()))
        depth_track, depth_truth = tracked @ d["cam_from_world"][2], truth @ d["cam_from_world"][2]  # (T,24)
        slope = lambda joints: np.mean([depth_slope(depth_track[:, j], depth_truth[:, j]) for j in joints])
        print(f"{'':18s} depth motion kept (slope of the track's on the truth's): legs {slope(LEGS):.2f}, wrists "
              f"{slope(WRISTS_SMPL):.2f}")
        truth_mm, track_mm, track_depth_mm = planted_sliding(d)
        print(f"{'':18s} planted feet's speed, mm/frame: truth {truth_mm:.1f}, track {track_mm:.1f} "
              f"(along the depth {track_depth_mm:.1f})")
        if "world_landmarks" in d and "gt_landmarks" in d:
            parts = blazepose_depth_errors(d)
            print(f"{'':18s} BlazePose 3D depth error, frame 0 / other frames: " +
                  ", ".join(f"{k} {a:+.3f} / {b:+.3f}" for k, (a, b) in parts.items()))


if __name__ == "__main__":
    main()
