#!/usr/bin/env python3
"""Where a tracked sequence's image-plane error comes from, from `atu bench tracking --save-tracks DIR`.

    python3 tools/landmark_errors.py DIR [METHOD] [LANDMARK ...]   (needs numpy: apt install python3-numpy)

For each DIR/<sequence>_<METHOD>.npz (METHOD: atu by default) and each BlazePose landmark asked
for (by default the elbows 13, 14, wrists 15, 16, knees 25, 26 and ankles 27, 28) it splits the
tracked body's image error into two parts, in pixels of the conditioning camera (+x right, +y
down), as mean vectors and mean lengths over the frames after frame 0 in which the landmark was
seen (confidence > 0):
  - detection: the landmark the 2D term pulled towards (the video's, less frame 0's calibrated
    offset: `landmark_targets`) minus the truth's point projected (`gt_landmarks_px`);
  - fit: the tracked body's point projected (`body_landmarks_px`) minus that target;
  - total: their sum, the body's point minus the truth's.
Each is also given relative to the hips' midpoint (landmarks 23, 24), which is what the
pelvis-relative MPJPE sees. A detection part that dominates says BlazePose is wrong there in a
way frame 0's offset does not remove; a fit part says the other terms (silhouette, prior,
temporal, 3D landmarks) hold the body away from a target that is right.
"""
import glob
import os
import sys

import numpy as np

NAMES = {13: "left elbow", 14: "right elbow", 15: "left wrist", 16: "right wrist", 25: "left knee",
         26: "right knee", 27: "left ankle", 28: "right ankle", 0: "nose", 11: "left shoulder",
         12: "right shoulder", 23: "left hip", 24: "right hip", 19: "left index", 20: "right index"}
HIPS = (23, 24)


def summary(v):
    """'(mean x, mean y) |mean length|' of (N,2) vectors."""
    if len(v) == 0:
        return "      (no frames)      "
    m = v.mean(0)
    return f"({m[0]:6.1f},{m[1]:6.1f}) {np.linalg.norm(v, axis=1).mean():5.1f}"


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    directory = sys.argv[1]
    method = sys.argv[2] if len(sys.argv) > 2 else "atu"
    landmarks = [int(a) for a in sys.argv[3:]] or [13, 14, 15, 16, 25, 26, 27, 28]
    paths = sorted(glob.glob(os.path.join(directory, f"*_{method}.npz")))
    if not paths:
        sys.exit(f"no {method} tracks in {directory}")
    for path in paths:
        d = np.load(path)
        if "landmark_targets" not in d or "body_landmarks_px" not in d:
            print(f"{os.path.basename(path)}: no landmark_targets / body_landmarks_px (an older atu, or a filtered baseline)")
            continue
        target, conf = d["landmark_targets"][..., :2], d["landmark_targets"][..., 2]
        body, truth = d["body_landmarks_px"], d["gt_landmarks_px"]
        hips_seen = (conf[:, HIPS[0]] > 0) & (conf[:, HIPS[1]] > 0)
        def hips(a):
            return 0.5 * (a[:, HIPS[0]] + a[:, HIPS[1]])
        print(f"{os.path.basename(path)} ({len(body)} frames; px: mean (x, y) and mean length; "
              f"'rel.': relative to the hips' midpoint)")
        print(f"  {'landmark':15s} {'detection':>23s} {'fit':>23s} {'total':>23s} {'total rel.':>23s} {'detection rel.':>23s}")
        for k in landmarks:
            seen = conf[1:, k] > 0
            det = (target[1:, k] - truth[1:, k])[seen]
            fit = (body[1:, k] - target[1:, k])[seen]
            tot = (body[1:, k] - truth[1:, k])[seen]
            rel = seen & hips_seen[1:]
            tot_rel = ((body[1:, k] - hips(body)[1:]) - (truth[1:, k] - hips(truth)[1:]))[rel]
            det_rel = ((target[1:, k] - hips(target)[1:]) - (truth[1:, k] - hips(truth)[1:]))[rel]
            print(f"  {NAMES.get(k, str(k)):15s} {summary(det)} {summary(fit)} {summary(tot)} {summary(tot_rel)} {summary(det_rel)}")


if __name__ == "__main__":
    main()
