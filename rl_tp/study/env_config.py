"""Each trial's `env.config`, checked by the environment itself before Ray starts.

RLlib makes a trial's environments in its EnvRunners with `gymnasium.make(env.id,
**env.config)`. An environment that refuses its config (a MinAtar `game` it does not
have, a Mini Pommerman `board_size` its simulator cannot lay out, an `opponent` it does
not know) would fail only then, in a worker's traceback, minutes into a study.

The study schema cannot know what an environment accepts (`env.config` is free-form),
and the environment's constructor is the one definition of it. So `check_env_configs`
makes each distinct environment of the study once, as RLlib will (closing it at once),
and turns a refusal into the study's one-line error: the key of `env.config` that the
environment refused (the one without which it is made), what it said, and what it
accepts. Only the environments the study names are made, so only their modules are
imported; a missing extra is the usual one-line `MissingExtra`.
"""

from __future__ import annotations

import inspect
import re
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator

from rl_tp._extras import MissingExtra
from rl_tp.study import components
from rl_tp.study.errors import StudyError
from rl_tp.study.schema import Study, StudyChecker
from rl_tp.validation import did_you_mean

UNKNOWN_KEY = re.compile(r"unexpected keyword argument '(?P<key>[^']+)'")
ALLOWED_IN_TEXT = re.compile(r"^(?P<message>.+?); allowed: (?P<allowed>.+)$")
"""`unknown MinAtar game 'pong'; allowed: breakout, ...`"""
MUST_BE = re.compile(r"^(?P<name>.+?) must be (?P<allowed>.+?)[;,] got (?P<got>.+)$")
"""`board_size must be an int in 5..16; got 20`, `frame_skip must be (min, max) with ..., got (4, 2)`"""


def check_env_configs(study: Study, trials: list[dict[str, Any]]) -> None:
    """Make every distinct (env id, env config) of the trials once; raise StudyError for the first refused."""
    components.register_project_envs()
    checked: list[tuple[str, dict[str, Any]]] = []
    for settings in trials:
        env_id, config = settings["env"]["id"], dict(settings["env"]["config"])
        if (env_id, config) in checked:
            continue
        checked.append((env_id, config))
        refusal = _refusal(env_id, config)
        if refusal is not None:
            raise _error(study, env_id, config, refusal)


def _refusal(env_id: str, config: dict[str, Any]) -> Exception | None:
    """What making the env raised, or None if it was made (and closed)."""
    try:
        env = gym.make(env_id, disable_env_checker=True, **config)
    except MissingExtra:
        raise
    except Exception as error:  # Whatever the constructor raises would fail every trial's EnvRunners.
        return error
    env.close()
    return None


def _error(study: Study, env_id: str, config: dict[str, Any], refusal: Exception) -> StudyError:
    checker = StudyChecker(study.file, study.key_lines, study.overridden)
    text = " ".join(str(refusal).split())
    unknown = UNKNOWN_KEY.search(text) if isinstance(refusal, TypeError) else None
    if unknown:
        names = _keyword_names(env_id)
        hint = did_you_mean(unknown["key"], names)
        return checker.fail(
            f"env.config.{unknown['key']}", f"unknown key '{unknown['key']}' for {env_id}{hint}", ", ".join(names)
        )
    # The key the env refused: the one without which (at its default) the env is made.
    culprit = next((key for key in config if _refusal(env_id, _without(config, key)) is None), None)
    key = f"env.config.{culprit}" if culprit is not None else "env.config"
    allowed = ALLOWED_IN_TEXT.match(text)
    if allowed:
        return checker.fail(key, f"{env_id} refuses it: {allowed['message']}", allowed["allowed"])
    must_be = MUST_BE.match(text)
    if must_be:
        return checker.fail(key, f"{env_id} refuses {must_be['name']} {must_be['got']}", _listed(must_be["allowed"]))
    return checker.fail(
        key, f"{env_id} refuses it: {text}", f"the settings {env_id} accepts: {', '.join(_keyword_names(env_id))}"
    )


def _without(config: dict[str, Any], key: str) -> dict[str, Any]:
    return {k: v for k, v in config.items() if k != key}


def _listed(allowed: str) -> str:
    """`one of ['random', 'static']` -> `random, static`; any other description as it is."""
    listed = re.fullmatch(r"one of \[(?P<items>.*)\]", allowed)
    return ", ".join(re.findall(r"'([^']*)'", listed["items"])) if listed else allowed


def _keyword_names(env_id: str) -> list[str]:
    """The keys `env.config` may hold: the env constructor's keyword arguments and `max_episode_steps`.

    `max_episode_steps` is `gymnasium.make`'s own (its `TimeLimit` wrapper), which RLlib's
    `env_config` reaches as well.
    """
    entry_point = gym.spec(env_id).entry_point
    creator = load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    names = [p.name for p in inspect.signature(creator).parameters.values() if p.kind in keyword and p.name != "self"]
    return names + [name for name in ("max_episode_steps",) if name not in names]
