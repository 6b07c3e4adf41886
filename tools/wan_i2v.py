#!/usr/bin/env python3
"""Image-to-video with Wan 2.1 through Hugging Face diffusers, for atu's `command` backend.

An example for the user's GPU machine; atu never runs it itself (it is not tested here: no
GPU, no PyPI). Install: pip install torch diffusers transformers accelerate ftfy imageio[ffmpeg]

    atu animate mesh.obj --prompt "dancing K-pop" -o work --backend command \
      --command 'python3 tools/wan_i2v.py --image {image} --prompt-file {prompt_file} --out {out} \
                 --frames {frames} --fps {fps} --width {width} --height {height} --seed {seed}'

Wan generates 4k+1 frames at 16 fps with sides divisible by 16; the video is written at
those settings and atu resizes it to first_frame.png's size (keep the aspect ratio).
"""
import argparse

import torch
from diffusers import AutoencoderKLWan, WanImageToVideoPipeline
from diffusers.utils import export_to_video, load_image
from transformers import CLIPVisionModel

MODEL = "Wan-AI/Wan2.1-I2V-14B-480P-Diffusers"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--image", required=True)
    p.add_argument("--prompt-file", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--frames", type=int, default=81)
    p.add_argument("--fps", type=float, default=16)
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=832)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--model", default=MODEL)
    a = p.parse_args()

    prompt = open(a.prompt_file, encoding="utf-8").read().strip()
    # 480P model: scale the longer side to 832, both sides to multiples of 16.
    scale = 832 / max(a.width, a.height)
    width, height = (max(16, round(a.width * scale / 16) * 16), max(16, round(a.height * scale / 16) * 16))
    frames = max(5, (min(a.frames, 81) - 1) // 4 * 4 + 1)

    image_encoder = CLIPVisionModel.from_pretrained(a.model, subfolder="image_encoder", torch_dtype=torch.float32)
    vae = AutoencoderKLWan.from_pretrained(a.model, subfolder="vae", torch_dtype=torch.float32)
    pipe = WanImageToVideoPipeline.from_pretrained(a.model, vae=vae, image_encoder=image_encoder,
                                                   torch_dtype=torch.bfloat16)
    pipe.to("cuda")
    image = load_image(a.image).resize((width, height))
    video = pipe(image=image, prompt=prompt, height=height, width=width, num_frames=frames, guidance_scale=5.0,
                 generator=torch.Generator("cuda").manual_seed(a.seed)).frames[0]
    export_to_video(video, a.out, fps=16)


if __name__ == "__main__":
    main()
