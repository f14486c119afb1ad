"""Stable-Baselines3 / sb3-contrib adapter (``pip install 'bamax[sb3]'``).

What MaskablePPO needs from a PettingZoo env, shipped: :class:`MaskedVecEnv` turns the
``{"observation", "action_mask"}`` observations of ``obs_type="image"`` or ``"ego"``
(stacked by SuperSuit, one vector slot per agent: parameter sharing) into a plain ``Box``
observation for the policy and an ``action_masks()`` method for MaskablePPO.
:func:`make_vec_env` is the whole SuperSuit pipeline in one call; :func:`sb3_policy`
turns a trained model into a policy for :mod:`bamax.envs.evaluate`;
:func:`grid_cnn_extractor` is a small CNN for these boxes.

The single-agent Gymnasium env (``bamax/Explore-v0``) needs no adapter: it has
``action_masks()`` itself.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any, cast

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
except ImportError as exc:  # pragma: no cover - only without the extra
    raise ImportError("bamax.envs.sb3 needs the sb3 extra: pip install 'bamax[sb3]'") from exc

from bamax.core.errors import BamaxError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from gymnasium import spaces

MASK_METHOD = "action_masks"  # the name sb3-contrib's MaskablePPO looks up


class MaskedVecEnv(VecEnvWrapper):
    """A vec env of ``{"observation", "action_mask"}`` dicts, seen by SB3 as a Box plus masks."""

    def __init__(self, venv: VecEnv):
        space = venv.observation_space
        if not hasattr(space, "spaces") or set(space.spaces) != {"observation", "action_mask"}:
            raise BamaxError(
                "MaskedVecEnv needs observations {'observation', 'action_mask'} "
                "(bamax.parallel_env(..., obs_type='image' or 'ego'))"
            )
        with warnings.catch_warnings():  # SuperSuit's wrapper reports no render_mode: none is right
            warnings.filterwarnings("ignore", message="The `render_mode` attribute")
            super().__init__(venv, observation_space=cast("spaces.Dict", space)["observation"])
        self._masks = np.ones((self.num_envs, cast("spaces.Discrete", venv.action_space).n), dtype=bool)

    def _split(self, obs: dict) -> np.ndarray:
        self._masks = np.asarray(obs["action_mask"], dtype=bool)
        return np.asarray(obs["observation"])

    def reset(self) -> np.ndarray:
        return self._split(cast(dict, self.venv.reset()))  # the dicts of the check in __init__

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            terminal = info.get("terminal_observation")
            if isinstance(terminal, dict):
                info["terminal_observation"] = terminal["observation"]
        return self._split(obs), rewards, dones, infos

    def seed(self, seed: int | None = None) -> list:
        """Seed copy ``i``'s maze generator with ``seed + i`` (SuperSuit's vec env has no ``seed``)."""
        if seed is None:
            return [None] * self.num_envs
        concat: Any = getattr(self.venv, "venv", self.venv)  # SuperSuit's ConcatVecEnv under its SB3 wrapper
        concat.reset(seed=int(seed))
        return [int(seed) + i for i in range(self.num_envs)]

    def action_masks(self) -> np.ndarray:
        """``(num_envs, 6)`` bool: the open sides of each slot's agent."""
        return self._masks.copy()

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list:
        if method_name == MASK_METHOD:
            # a range or a list of ints (the stub says Iterable[int])
            return list(self._masks[cast("Sequence[int]", self._get_indices(indices))])
        return self.venv.env_method(method_name, *args, indices=indices, **kwargs)

    def has_attr(self, attr_name: str) -> bool:
        return attr_name == MASK_METHOD or self.venv.has_attr(attr_name)


def grid_cnn_extractor():
    """A small CNN features extractor for the ``image``/``ego`` boxes (SB3's NatureCNN needs 36+ px).

    Three 3x3 convolutions (padding 1, so any grid size works) and a linear layer; use as
    ``policy_kwargs={"features_extractor_class": grid_cnn_extractor(), "normalize_images": False}``.
    """
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from torch import nn

    class GridCNN(BaseFeaturesExtractor):
        def __init__(self, observation_space, features_dim: int = 256, channels: int = 64):
            super().__init__(observation_space, features_dim)
            c, h, w = observation_space.shape
            self.convs = nn.Sequential(
                nn.Conv2d(c, channels, 3, padding=1),
                nn.ReLU(),
                nn.Conv2d(channels, channels, 3, padding=1),
                nn.ReLU(),
                nn.Conv2d(channels, channels, 3, padding=1),
                nn.ReLU(),
                nn.Flatten(),
            )
            self.head = nn.Sequential(nn.Linear(channels * h * w, features_dim), nn.ReLU())

        def forward(self, observations: torch.Tensor) -> torch.Tensor:
            return self.head(self.convs(observations))

    return GridCNN


def make_vec_env(
    rows: int,
    cols: int,
    num_agents: int = 2,
    num_envs: int = 8,
    seed: int = 0,
    max_steps: int | None = None,
    obs_type: str = "image",
) -> MaskedVecEnv:
    """``num_envs`` copies of ``bamax.parallel_env(obs_type=...)``, every agent one slot.

    ``obs_type``: ``"image"`` (the map) or ``"ego"`` (the map centred on the agent).

    SuperSuit's ``pettingzoo_env_to_vec_env_v1`` (agents as vector slots, so one policy
    drives them all) and ``concat_vec_envs_v1`` (copies), then :class:`MaskedVecEnv`.
    Copy ``i``'s generator is seeded with ``seed + i``; each reset draws its next maze from it.
    """
    import supersuit as ss

    from bamax.envs.pettingzoo_env import BamaxParallelEnv

    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise BamaxError(f"num_envs must be a positive integer, got {num_envs!r}")
    if obs_type not in ("image", "ego"):
        raise BamaxError(f"make_vec_env takes obs_type 'image' or 'ego', got {obs_type!r}")
    env = BamaxParallelEnv(rows, cols, num_agents=num_agents, max_steps=max_steps, obs_type=obs_type)
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, num_envs, num_cpus=0, base_class="stable_baselines3")
    masked = MaskedVecEnv(venv)
    masked.seed(seed)
    return masked


def sb3_policy(model, deterministic: bool = False):
    """A trained SB3 model as ``act(observations, masks)`` (masks are used when it takes them).

    It samples by default: a greedy policy can walk in circles forever, since the
    observation does not show where it has just been.
    """
    from sb3_contrib import MaskablePPO

    def act(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        if isinstance(model, MaskablePPO):
            actions, _ = model.predict(observations, action_masks=masks, deterministic=deterministic)
        else:
            actions, _ = model.predict(observations, deterministic=deterministic)
        return actions

    return act
