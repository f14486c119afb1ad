"""The SB3 adapter (bamax.envs.sb3) and the training recipe of docs/train-your-own.md."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

try:
    import sb3_contrib  # noqa: F401 - the sb3 extra is part of the dev extra
except ImportError:
    if os.environ.get("CI") == "true":
        raise  # CI installs the dev extra: a missing sb3 there is a failure, not a skip
    pytest.skip("needs the sb3 extra: pip install -e '.[sb3]'", allow_module_level=True)
from sb3_contrib import MaskablePPO  # noqa: E402
from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported  # noqa: E402

from bamax.core.errors import BamaxError
from bamax.envs.evaluate import held_out_seeds, run_methods, summary
from bamax.envs.sb3 import MaskedVecEnv, make_vec_env, sb3_policy

ROOT = Path(__file__).resolve().parent.parent


def test_masked_vec_env_gives_maskableppo_the_open_sides():
    venv = make_vec_env(6, 6, num_agents=2, num_envs=3, seed=5)
    obs = venv.reset()
    assert venv.num_envs == 6 and obs.shape == (6, 10, 6, 6) and obs.dtype == np.float32
    assert is_masking_supported(venv)
    rng = np.random.default_rng(0)
    for _ in range(200):
        masks = get_action_masks(venv)
        assert masks.shape == (6, 6) and masks.dtype == bool and masks.any(1).all()
        # The mask is the open sides of the cell the image says the agent stands on.
        pos = obs[:, 7].reshape(6, -1).argmax(1)
        for slot in range(6):
            env = venv.venv.venv.vec_envs[slot // 2].par_env
            assert masks[slot].tolist() == env.maze.open_sides[pos[slot]].tolist()
        obs, rewards, dones, infos = venv.step((rng.random(masks.shape) * masks).argmax(1))
        for done, info in zip(dones, infos):
            if done:
                assert info["terminal_observation"].shape == (10, 6, 6)
        for reward, info in zip(rewards, infos):
            assert (reward < 0) == info["collided"]  # masked moves collide only with agents


def test_a_masked_policy_never_picks_a_wall():
    venv = make_vec_env(6, 6, num_agents=2, num_envs=2, seed=1)
    model = MaskablePPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0)
    act = sb3_policy(model, deterministic=False)
    obs = venv.reset()
    for _ in range(100):
        masks = venv.action_masks()
        actions = act(obs, masks)
        assert masks[np.arange(len(actions)), actions].all()
        obs = venv.step(actions)[0]


def test_bad_vec_env_options():
    with pytest.raises(BamaxError, match="num_envs"):
        make_vec_env(6, 6, num_envs=0)
    import supersuit as ss

    import bamax

    plain = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(bamax.parallel_env(6, 6, 2, obs_type="paper")),
        1,
        num_cpus=0,
        base_class="stable_baselines3",
    )
    with pytest.raises(BamaxError, match="obs_type='image'"):
        MaskedVecEnv(plain)


def test_the_core_never_imports_the_training_libraries():
    code = (
        "import sys, bamax, gymnasium, bamax.envs.evaluate\n"
        "env = bamax.parallel_env(6, 6, 2, obs_type='image'); env.reset(seed=0)\n"
        "g = gymnasium.make('bamax/Explore-v0', size=6); g.reset(seed=0)\n"
        "print([m for m in ('stable_baselines3', 'sb3_contrib', 'supersuit') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_recipe_runs_a_few_thousand_steps(tmp_path):
    """examples/sb3_maskable_ppo.py as docs/train-your-own.md runs it, only shorter."""
    out = tmp_path / "run"
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "sb3_maskable_ppo.py"),
            "--total-timesteps",
            "3000",
            "--num-envs",
            "4",
            "--eval-mazes",
            "4",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert (out / "model.zip").stat().st_size > 0
    results = json.loads((out / "results.json").read_text())
    held_out = results["held_out"]
    assert set(held_out) == {"maskable_ppo", "random", "nearest-frontier", "bamax"}
    for score in held_out.values():
        assert score["episodes"] == 4 and 0 < score["mean_steps"] <= 4 * 36
    # The baselines in the report are those methods' episodes on the same held-out mazes.
    expected = run_methods(["nearest-frontier"], 6, 6, 2, held_out_seeds(4))["nearest-frontier"]
    assert held_out["nearest-frontier"] == summary(expected)
    assert "maskable_ppo" in result.stdout


def test_maskableppo_trains_on_the_gymnasium_env_without_an_adapter():
    import gymnasium

    env = gymnasium.make("bamax/Explore-v0", size=6, teammates="nearest-frontier")
    assert is_masking_supported(env)
    model = MaskablePPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0)
    model.learn(128)
    obs, _ = env.reset(seed=3)
    for _ in range(20):
        mask = get_action_masks(env)
        action, _ = model.predict(obs, action_masks=mask)
        assert mask[int(action)]
        obs, _, terminated, truncated, _ = env.step(int(action))
        if terminated or truncated:
            break


def test_the_docs_recipe_code_runs_as_written(tmp_path):
    """docs/train-your-own.md section 3's code block, only with fewer steps and mazes."""
    text = (ROOT / "docs" / "train-your-own.md").read_text()
    section = text[text.index("## 3.") :]
    code = section[section.index("```python") + len("```python") : section.index("```", section.index("```python") + 3)]
    assert "total_timesteps=200_000" in code and "held_out_seeds(100)" in code
    code = code.replace("total_timesteps=200_000", "total_timesteps=1_000").replace(
        "held_out_seeds(100)", "held_out_seeds(2)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.count("mean_steps") == 4  # the policy, random, nearest-frontier, bamax


def test_grid_cnn_extractor_takes_any_grid():
    import torch

    from bamax.envs.observations import ego_space, image_space
    from bamax.envs.sb3 import grid_cnn_extractor

    for space in (image_space(6, 6), image_space(3, 9), ego_space(6, 6)):
        extractor = grid_cnn_extractor()(space, features_dim=32)
        features = extractor(torch.zeros((5,) + space.shape))
        assert features.shape == (5, 32)
    venv = make_vec_env(6, 6, num_agents=2, num_envs=1, seed=0)
    model = MaskablePPO(
        "MlpPolicy",
        venv,
        n_steps=16,
        batch_size=16,
        n_epochs=1,
        seed=0,
        policy_kwargs={"features_extractor_class": grid_cnn_extractor(), "normalize_images": False},
    )
    model.learn(32)
