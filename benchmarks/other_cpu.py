"""Does ``bamax train`` give the same tensors when its code is another processor's?

Runs ``bamax train --out DIR [--set FIELD=VALUE ...]`` as a whole process with the code a
baseline x86-64 processor would run:

- numba compiles every kernel for ``generic`` x86-64 (SSE2: no AVX, no FMA) into a fresh,
  empty cache (``NUMBA_CPU_NAME``, ``NUMBA_CACHE_DIR``);
- numpy's dispatched kernels are held to its baseline (``NPY_DISABLE_CPU_FEATURES``);
- torch's CPU kernels to their default level (``ATEN_CPU_CAPABILITY=default``);
- one thread for the rollouts (``BAMAX_THREADS=1``).

Then it compares every tensor of ``best.safetensors`` and ``model.safetensors``, bit for bit,
with a run as this machine runs it (also made here, unless ``--against DIR`` names one
already made with the same ``--set``), and prints the first differing tensor if any. With
no ``--set`` the recipe is the shipped model's, so ``--against-shipped`` compares ``best``
with ``bamax/models/bamax_g12.safetensors`` instead of training twice.

It is a stand-in for a second machine, not one: it changes the instructions the
arithmetic runs on (vector width, fused multiply-add), which is where processors differ
for this recipe's fit, but not the processor itself.

    python benchmarks/other_cpu.py [--set rounds=1 --set mazes_per_round=24] [--against DIR | --against-shipped]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from safetensors.numpy import load_file

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "bamax" / "models" / "bamax_g12.safetensors"
#: What a baseline x86-64 processor would run (numpy's names: its x86-64-v3 group is AVX2 + FMA).
OTHER_CPU = {"NUMBA_CPU_NAME": "generic", "NPY_DISABLE_CPU_FEATURES": "X86_V3", "ATEN_CPU_CAPABILITY": "default"}


def train(out: Path, sets: list[str], env: dict[str, str]) -> float:
    """Wall seconds of ``bamax train --out OUT --set ...`` (fails loudly if it fails)."""
    argv = [sys.executable, "-m", "bamax.cli", "train", "--out", str(out)]
    for item in sets:
        argv += ["--set", item]
    start = time.perf_counter()
    done = subprocess.run(argv, env={**os.environ, **env}, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"bamax train failed:\n{done.stderr[-2000:]}")
    print("   ", done.stdout.strip().splitlines()[-1])
    return time.perf_counter() - start


def differences(a: Path, b: Path) -> list[str]:
    """The tensors of two safetensors files that are not bit for bit the same."""
    ta, tb = load_file(str(a)), load_file(str(b))
    if ta.keys() != tb.keys():
        return [f"names differ: {sorted(ta)} vs {sorted(tb)}"]
    out = []
    for name in sorted(ta):
        x, y = ta[name], tb[name]
        if x.shape != y.shape:
            out.append(f"{name}: shape {x.shape} vs {y.shape}")
        elif x.tobytes() != y.tobytes():
            out.append(f"{name}: max |difference| {np.abs(x.astype(np.float64) - y.astype(np.float64)).max():.3g}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="FIELD=VALUE")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--against", type=Path, help="a finished `bamax train --out` folder of the same recipe")
    group.add_argument("--against-shipped", action="store_true", help="compare best with the shipped bamax_g12")
    args = parser.parse_args()
    if args.against_shipped and args.sets:
        parser.error("--against-shipped is the default recipe: no --set")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        other = tmp / "other-cpu"
        env = {**OTHER_CPU, "NUMBA_CACHE_DIR": str(tmp / "numba-cache"), "BAMAX_THREADS": "1"}
        print(f"other CPU's code ({', '.join(f'{k}={v}' for k, v in OTHER_CPU.items())}):")
        print(f"    {train(other, args.sets, env):.0f} s wall, compilation included")
        if args.against_shipped:
            pairs = [(other / "best.safetensors", SHIPPED)]
        else:
            here = args.against
            if here is None:
                here = tmp / "this-cpu"
                print("this machine's code:")
                print(f"    {train(here, args.sets, {}):.0f} s wall")
            pairs = [(other / f, here / f) for f in ("best.safetensors", "model.safetensors")]
        failed = False
        for a, b in pairs:
            diff = differences(a, b)
            failed |= bool(diff)
            print(f"{a.name} vs {b}: " + ("identical, every tensor bit for bit" if not diff else "; ".join(diff)))
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
