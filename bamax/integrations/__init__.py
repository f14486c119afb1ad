"""Bridges to training libraries; each submodule needs its own extra, the core needs none.

- :mod:`bamax.integrations.sb3`: Stable-Baselines3 / sb3-contrib (``pip install 'bamax[sb3]'``).
- :mod:`bamax.integrations.evaluate`: score any policy on held-out mazes next to bamax's
  methods (no extra needed).
"""
