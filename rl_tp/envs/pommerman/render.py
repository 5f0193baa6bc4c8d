"""Text and image rendering of states, and GIFs of whole games (no window needed).

Agent 0 is blue, agent 1 red; bombs are black discs, power-ups small discs (ExtraBomb
green, IncrRange yellow, Kick purple), flames orange, wood brown, rigid walls dark grey.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import constants as C
from .state import PommermanState

_ANSI = {
    C.PASSAGE: ".",
    C.RIGID: "#",
    C.WOOD: "+",
    C.BOMB: "o",
    C.FLAMES: "*",
    C.FOG: "?",
    C.EXTRA_BOMB: "b",
    C.INCR_RANGE: "r",
    C.KICK: "k",
    C.AGENT_DUMMY: "d",
    C.AGENT0: "0",
    C.AGENT0 + 1: "1",
}

_COLOURS = {
    C.PASSAGE: (200, 200, 180),
    C.RIGID: (70, 70, 80),
    C.WOOD: (150, 100, 50),
    C.BOMB: (200, 200, 180),
    C.FLAMES: (250, 120, 20),
    C.FOG: (120, 120, 120),
    C.EXTRA_BOMB: (200, 200, 180),
    C.INCR_RANGE: (200, 200, 180),
    C.KICK: (200, 200, 180),
    C.AGENT_DUMMY: (200, 200, 180),
    C.AGENT0: (200, 200, 180),
    C.AGENT0 + 1: (200, 200, 180),
}
# Codes drawn as a disc on the floor colour: bombs, power-ups, agents.
_DISCS = {
    C.BOMB: (20, 20, 20),
    C.EXTRA_BOMB: (40, 160, 40),
    C.INCR_RANGE: (220, 200, 0),
    C.KICK: (160, 60, 200),
    C.AGENT0: (40, 90, 230),
    C.AGENT0 + 1: (220, 40, 40),
}
AGENT_COLOUR_NAMES = ("blue", "red")
"""Agent 0's and agent 1's disc colours in words, for captions that say which one is the learner."""


def render_ansi(state: PommermanState) -> str:
    """The board as text: ``.`` passage, ``#`` rigid, ``+`` wood, ``o`` bomb, ``*`` flames,
    ``b``/``r``/``k`` power-ups, ``0``/``1`` agents, then one status line per agent."""
    rows = ["".join(_ANSI.get(int(code), "?") for code in row) for row in state.board]
    rows.append(f"step {state.step_count}")
    for i, a in enumerate(state.agents):
        rows.append(f"agent {i}: {'alive' if a[2] else 'dead'} ammo={a[3]} blast={a[4]} kick={bool(a[5])}")
    return "\n".join(rows) + "\n"


def _tiles(tile: int) -> np.ndarray:
    """(14, tile, tile, 3) uint8 images, one per board code."""
    yy, xx = np.mgrid[:tile, :tile]
    centre = (tile - 1) / 2
    disc = (yy - centre) ** 2 + (xx - centre) ** 2 <= (0.38 * tile) ** 2
    small = (yy - centre) ** 2 + (xx - centre) ** 2 <= (0.25 * tile) ** 2
    tiles = np.zeros((C.AGENT0 + 4, tile, tile, 3), np.uint8)
    for code, colour in _COLOURS.items():
        tiles[code] = colour
    for code, colour in _DISCS.items():
        tiles[code][small if C.EXTRA_BOMB <= code <= C.KICK else disc] = colour
    tiles[:, 0, :] = tiles[:, :, 0] = (110, 110, 100)  # grid lines
    return tiles


def render_rgb(state: PommermanState, tile: int = 24) -> np.ndarray:
    """The board as an (n*tile, n*tile, 3) uint8 image of coloured tiles."""
    n = state.board_size
    img = _tiles(tile)[state.board]  # (n, n, tile, tile, 3)
    return img.transpose(0, 2, 1, 3, 4).reshape(n * tile, n * tile, 3)


def save_gif(states: Sequence[PommermanState], path: str | Path, tile: int = 24, fps: int = 8) -> None:
    """Write the states as an animated GIF (the last frame is held for one second)."""
    from PIL import Image

    frames = [Image.fromarray(render_rgb(s, tile)) for s in states]
    durations = [int(1000 / fps)] * (len(frames) - 1) + [1000]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=durations, loop=0, optimize=True)
