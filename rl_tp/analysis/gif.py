"""A GIF of one rolled-out episode with the TP head's prediction as a bar beside each frame.

The bar fills from the bottom with the prediction in [0, 1] (red, the TP
colour), so one sees the head's sense of "how close is the end" rise as the
episode goes on. Long episodes are thinned to at most `MAX_FRAMES` frames.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from rl_tp._extras import require

require("analysis")

import numpy as np  # noqa: E402
from PIL import Image, ImageDraw

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.rollout import EpisodeRollout

MAX_FRAMES = 400
MIN_HEIGHT = 240
BAR_WIDTH = 48
FRAME_MS = 60
TP_RGB = (214, 39, 40)


def _with_bar(frame: np.ndarray, prediction: Optional[float]) -> Image.Image:
    image = Image.fromarray(np.asarray(frame, dtype=np.uint8)).convert("RGB")
    if image.height < MIN_HEIGHT:  # Atari's 80x80 frames and small boards: enlarge without blurring.
        scale = int(np.ceil(MIN_HEIGHT / image.height))
        image = image.resize((image.width * scale, image.height * scale), Image.NEAREST)
    canvas = Image.new("RGB", (image.width + BAR_WIDTH, image.height), "white")
    canvas.paste(image, (0, 0))
    draw = ImageDraw.Draw(canvas)
    top, bottom, left, right = 20, image.height - 6, image.width + 12, image.width + BAR_WIDTH - 12
    draw.rectangle((left, top, right, bottom), outline="black")
    if prediction is not None:
        fill = bottom - int(round((bottom - top) * float(np.clip(prediction, 0.0, 1.0))))
        draw.rectangle((left + 1, fill, right - 1, bottom - 1), fill=TP_RGB)
        draw.text((image.width + 4, 4), f"TP {prediction:.2f}", fill="black")
    else:
        draw.text((image.width + 4, 4), "no TP", fill="black")
    return canvas


def write_gif(rollout: EpisodeRollout, path: Path) -> Path:
    """Write the rollout's recorded frames, each with its step's TP prediction, as an animated GIF."""
    if not rollout.frames:
        raise AnalysisError(path, "the episode has no frames to draw (its environment renders no images)")
    step = max(1, int(np.ceil(len(rollout.frames) / MAX_FRAMES)))
    predictions = rollout.tp_predictions
    images = [_with_bar(rollout.frames[i], float(predictions[i]) if i < predictions.size else None)
              for i in range(0, len(rollout.frames), step)]
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=FRAME_MS * step, loop=0)
    return path
