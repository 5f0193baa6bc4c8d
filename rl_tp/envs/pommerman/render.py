"""Text and image rendering of states, and GIFs of whole games (no window needed).

Agent 0 is blue, agent 1 red; bombs are black discs, power-ups small discs (ExtraBomb
green, IncrRange yellow, Kick purple), flames orange, wood brown, rigid walls dark grey.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import constants as C
from .state import PommermanState


class _Look(NamedTuple):
    """How one board code is drawn."""

    char: str  # in render_ansi
    tile: tuple[int, int, int]  # the tile's colour in render_rgb
    disc: tuple[int, int, int] | None = None  # the colour of a disc drawn on the tile, if any


_FLOOR = (200, 200, 180)
_LOOKS = {
    C.PASSAGE: _Look(".", _FLOOR),
    C.RIGID: _Look("#", (70, 70, 80)),
    C.WOOD: _Look("+", (150, 100, 50)),
    C.BOMB: _Look("o", _FLOOR, (20, 20, 20)),
    C.FLAMES: _Look("*", (250, 120, 20)),
    C.FOG: _Look("?", (120, 120, 120)),
    C.EXTRA_BOMB: _Look("b", _FLOOR, (40, 160, 40)),
    C.INCR_RANGE: _Look("r", _FLOOR, (220, 200, 0)),
    C.KICK: _Look("k", _FLOOR, (160, 60, 200)),
    C.AGENT_DUMMY: _Look("d", _FLOOR),
    C.AGENT0: _Look("0", _FLOOR, (40, 90, 230)),
    C.AGENT0 + 1: _Look("1", _FLOOR, (220, 40, 40)),
}
_ANSI = {code: look.char for code, look in _LOOKS.items()}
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
    for code, look in _LOOKS.items():
        tiles[code] = look.tile
        if look.disc is not None:
            tiles[code][small if C.EXTRA_BOMB <= code <= C.KICK else disc] = look.disc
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
