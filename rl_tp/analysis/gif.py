"""A GIF of one rolled-out episode with the TP head's prediction as a bar beside each frame.

The bar fills from the bottom with the prediction in [0, 1] (red, the TP
colour), so one sees the head's sense of "how close is the end" rise as the
episode goes on. A caption under each frame gives the step and, on Mini
Pommerman, which of the two agents is the learner (it starts in a random
corner as agent 0 or 1); the final frame shows the end of the episode (and
the game's outcome) and is held for `END_MS`. Long episodes are thinned to at
most `MAX_FRAMES` frames.
"""

from __future__ import annotations

from pathlib import Path

from rl_tp._extras import require

require("analysis")

import numpy as np  # noqa: E402
from PIL import Image, ImageDraw

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.rollout import EpisodeRollout
from rl_tp.recording.outcomes import episode_outcome

MAX_FRAMES = 400
MIN_HEIGHT = 240
BAR_WIDTH = 48
BAR_TOP = 20
BAR_MARGIN = 6
CAPTION_HEIGHT = 16
FRAME_MS = 60
END_MS = 1000
TP_RGB = (214, 39, 40)


def bar_rows(prediction: float, image_height: int) -> int:
    """How many pixel rows of the bar a prediction fills, beside a frame `image_height` pixels high
    (after enlarging)."""
    return int(round((image_height - BAR_MARGIN - BAR_TOP) * float(np.clip(prediction, 0.0, 1.0))))


def _with_bar(frame: np.ndarray, prediction: float | None, caption: str) -> Image.Image:
    image = Image.fromarray(np.asarray(frame, dtype=np.uint8)).convert("RGB")
    if image.height < MIN_HEIGHT:  # Atari's 80x80 frames and small boards: enlarge without blurring.
        scale = int(np.ceil(MIN_HEIGHT / image.height))
        image = image.resize((image.width * scale, image.height * scale), Image.NEAREST)
    canvas = Image.new("RGB", (image.width + BAR_WIDTH, image.height + CAPTION_HEIGHT), "white")
    canvas.paste(image, (0, 0))
    draw = ImageDraw.Draw(canvas)
    top, bottom, left, right = BAR_TOP, image.height - BAR_MARGIN, image.width + 12, image.width + BAR_WIDTH - 12
    draw.rectangle((left, top, right, bottom), outline="black")
    if prediction is not None:
        rows = bar_rows(prediction, image.height)
        if rows:  # Zero rows is no rectangle (Pillow refuses an inverted one).
            draw.rectangle((left + 1, bottom - rows, right - 1, bottom - 1), fill=TP_RGB)
        draw.text((image.width + 4, 4), f"TP {prediction:.2f}", fill="black")
    else:
        draw.text((image.width + 4, 4), "no TP", fill="black")
    draw.text((4, image.height + 2), caption, fill="black")
    return canvas


def _learner(rollout: EpisodeRollout) -> str:
    """', learner: blue' on Mini Pommerman (its infos name the learner's agent id), else ''."""
    if "learner_id" not in rollout.final_info:
        return ""
    from rl_tp.envs.pommerman.render import AGENT_COLOUR_NAMES

    return f", learner: {AGENT_COLOUR_NAMES[int(rollout.final_info['learner_id'])]}"


def write_gif(rollout: EpisodeRollout, path: Path) -> Path:
    """Write the rollout's recorded frames, each with its step's TP prediction, as an animated GIF.

    The final frame (the state after the last step, which has no prediction
    of its own) keeps the last step's bar.
    """
    if not rollout.frames:
        raise AnalysisError(path, "the episode has no frames to draw (its environment renders no images)")
    last = len(rollout.frames) - 1
    step = max(1, int(np.ceil(len(rollout.frames) / MAX_FRAMES)))
    indices = list(range(0, last, step)) + [last]
    predictions = rollout.tp_predictions
    learner = _learner(rollout)
    outcome = episode_outcome(rollout.final_info)
    end = f"end{', ' + outcome if outcome else ''}"
    images = [
        _with_bar(
            rollout.frames[i],
            float(predictions[min(i, predictions.size - 1)]) if predictions.size else None,
            f"step {i}{learner}" + (f", {end}" if i == last else ""),
        )
        for i in indices
    ]
    durations = [FRAME_MS * (later - i) for i, later in zip(indices, indices[1:], strict=False)] + [END_MS]
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0)
    return path
