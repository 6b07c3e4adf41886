#!/usr/bin/env python3
"""Where a tracked sequence's joint error lies in depth, from `atu bench tracking --save-tracks DIR`.

    python3 tools/track_depth_errors.py DIR [METHOD]     (needs numpy: apt install python3-numpy)

For each DIR/<sequence>_<METHOD>.npz (METHOD: atu by default) it prints, with the joints taken
relative to the pelvis and the error rotated into the camera's axes (+z away from the camera):
MPJPE, the mean |depth| and image-plane parts (as the benchmark reports them), and the head's
mean signed depth error over the clip (> 0: the tracked head further from the camera than the
truth, i.e. the upper body leaning back relative to it) with its first frame's.
"""
import glob
import os
import sys

import numpy as np

HEAD = 15  # SMPL joint order, as the benchmark saves it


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


if __name__ == "__main__":
    main()
