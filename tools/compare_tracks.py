#!/usr/bin/env python3
"""Where two runs of the tracking benchmark differ, from two `atu bench tracking --save-tracks` folders.

    python3 tools/compare_tracks.py DIR_A DIR_B [METHOD_A [METHOD_B]] [--window N]
    (needs numpy: apt install python3-numpy)

For every sequence that both folders hold (DIR_A/<sequence>_<METHOD_A>.npz and
DIR_B/<sequence>_<METHOD_B>.npz; METHOD_A atu by default, METHOD_B METHOD_A's) it prints, for A and
for B:
  - MPJPE and PVE after subtracting the pelvis, in metres, as the benchmark computes them (the
    mean over frames of the mean joint or vertex distance);
  - the MPJPE of each window of N consecutive frames (15 by default), so that a run's gain or loss
    can be placed in time (a motion the track missed, a detector failure);
  - each of the 24 joints' mean error in centimetres;
  - the mean of the two tracks' pelvis-relative joints and vertices, scored the same way. Two
    seeds' tracks that are wrong in different ways average to a better one; if they are wrong in the
    same way (the error is the method's, not the seed's), the average gains little.
The two folders must hold tracks of the same sequences (the same truth): a sequence whose ground
truth differs between them is refused.
"""
import argparse
import glob
import os
import sys

import numpy as np

JOINTS = ["pelvis", "l_hip", "r_hip", "spine1", "l_knee", "r_knee", "spine2", "l_ankle", "r_ankle",
          "spine3", "l_foot", "r_foot", "neck", "l_collar", "r_collar", "head", "l_shoulder",
          "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_hand", "r_hand"]


def pelvis_relative(points, joints):
    """points (T,N,3) less the pelvis joint of joints (T,24,3)."""
    return points - joints[:, :1]


def errors(track, truth):
    """Per-frame, per-point distances (T,N) between pelvis-relative tracks."""
    return np.linalg.norm(track - truth, axis=-1)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dir_a")
    parser.add_argument("dir_b")
    parser.add_argument("method_a", nargs="?", default="atu")
    parser.add_argument("method_b", nargs="?")
    parser.add_argument("--window", type=int, default=15, help="frames per window of the per-window MPJPE")
    args = parser.parse_args()
    method_b = args.method_b or args.method_a
    if args.window < 1:
        sys.exit("--window must be at least 1")
    paths = sorted(glob.glob(os.path.join(args.dir_a, f"*_{args.method_a}.npz")))
    suffix = f"_{args.method_a}.npz"
    compared = 0
    for path_a in paths:
        sequence = os.path.basename(path_a)[: -len(suffix)]
        path_b = os.path.join(args.dir_b, f"{sequence}_{method_b}.npz")
        if not os.path.exists(path_b):
            print(f"{sequence}: not in {args.dir_b} ({os.path.basename(path_b)}), skipped")
            continue
        a, b = np.load(path_a), np.load(path_b)
        if a["gt_joints"].shape != b["gt_joints"].shape or not np.allclose(a["gt_joints"], b["gt_joints"], atol=1e-5):
            sys.exit(f"{sequence}: the two folders' ground truths differ (another sequence definition or --max-frames)")
        gt_joints = pelvis_relative(a["gt_joints"], a["gt_joints"])
        gt_vertices = pelvis_relative(a["gt_vertices"], a["gt_joints"])
        joints = [pelvis_relative(d["joints"], d["joints"]) for d in (a, b)]
        vertices = [pelvis_relative(d["vertices"], d["joints"]) for d in (a, b)]
        joint_errors = [errors(j, gt_joints) for j in joints]
        vertex_errors = [errors(v, gt_vertices) for v in vertices]
        mean_joints = errors(0.5 * (joints[0] + joints[1]), gt_joints).mean()
        mean_vertices = errors(0.5 * (vertices[0] + vertices[1]), gt_vertices).mean()
        frames = gt_joints.shape[0]
        print(f"{sequence} ({frames} frames): A {path_a}, B {path_b}")
        print(f"  MPJPE m   A {joint_errors[0].mean():.4f}  B {joint_errors[1].mean():.4f}  "
              f"mean of the two {mean_joints:.4f}")
        print(f"  PVE m     A {vertex_errors[0].mean():.4f}  B {vertex_errors[1].mean():.4f}  "
              f"mean of the two {mean_vertices:.4f}")
        print("  MPJPE cm per window of frames (A / B):")
        for start in range(0, frames, args.window):
            end = min(start + args.window, frames)
            ea, eb = (e[start:end].mean() * 100 for e in joint_errors)
            print(f"    {start:4d}-{end - 1:4d}  {ea:5.1f} / {eb:5.1f}  ({eb - ea:+5.1f})")
        print("  joint error cm (A / B):")
        per_joint = [e.mean(0) * 100 for e in joint_errors]
        cells = [f"{name} {x:.1f}/{y:.1f}" for name, x, y in zip(JOINTS, *per_joint)]
        for row in range(0, len(cells), 6):
            print("    " + "  ".join(cells[row:row + 6]))
        compared += 1
    if compared == 0:
        sys.exit(f"no sequence of {args.dir_a} (*_{args.method_a}.npz) is also in {args.dir_b}")


if __name__ == "__main__":
    main()
