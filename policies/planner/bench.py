"""``mopor planner bench``: planners against the oracle on seeded random MDP instances.

One row per (method, N): ``method, n_objects, episodes, ttl_m_mean, ratio_to_oracle_mean,
success_rate, ms_per_decision``. ``ratio_to_oracle_mean`` averages ``ttl / oracle_ttl`` over
successful episodes; ``ms_per_decision`` is the planner's thinking time divided by its
decisions (for ``oracle``: solve time per chain). With ``--compare-checkpoint`` every
``dsg-cql*`` method also runs with that checkpoint, as ``METHOD[compare]`` rows on the same
instances (old and new weights side by side). An extra ``assignment-lb`` row gives the
assignment lower bound (its ratio is ``lb / oracle``). Instance ``e`` of size ``N`` is drawn
with ``numpy.random.default_rng([seed, N, e])``, so every method sees the same instances.
"""

from __future__ import annotations

import csv
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import tyro

from mopor_maniskill.core.output_paths import OutputPathError, check_output_file

from .checkpoint import CheckpointError
from .generator import FULL, PARTIAL, random_mdp
from .mdp import run_episode
from .oracle import oracle_solution
from .registry import make_planner, planner_names

COLUMNS = ("method", "n_objects", "episodes", "ttl_m_mean", "ratio_to_oracle_mean", "success_rate", "ms_per_decision")


@dataclass(frozen=True)
class BenchArgs:
    """Benchmark planners on random rearrangement instances."""

    objects: tuple[int, ...] = (10, 20, 30, 40, 100)
    """numbers of objects to test."""
    episodes: int = 50
    """instances per number of objects."""
    seed: int = 0
    """instance seed."""
    observability: Literal["full", "partial"] = "full"
    """'full' (every object known, no swaps) or 'partial' (unseen objects, swap pairs, blocked goals)."""
    methods: tuple[str, ...] = ("dsg-cql", "dsg-cql-beam", "hp", "nearest", "random", "oracle")
    """planners from the registry ('oracle' is always computed as the reference)."""
    checkpoint: Path | None = None
    """DSG-CQL checkpoint (default: the shipped one)."""
    compare_checkpoint: Path | None = None
    """a second DSG-CQL checkpoint: each dsg-cql* method also runs with it ('METHOD[compare]' rows)."""
    oracle_time_limit_s: float = 2.0
    """OR-Tools time limit beyond the Held-Karp size."""
    out: Path | None = None
    """CSV path (default: print only)."""


class BenchArgsError(ValueError):
    """An option of ``mopor planner bench`` out of range; ``option`` names it (key on that)."""

    def __init__(self, option: str, value, allowed: str):
        self.option = option
        self.value = value
        super().__init__(f"{option} {value!r} is not allowed: {allowed}")


def check_bench_args(args: BenchArgs) -> None:
    """Refuse bad options before any instance is solved: :class:`BenchArgsError`,
    :class:`~.checkpoint.CheckpointError` (the DSG-CQL checkpoint of a chosen ``dsg-cql*``
    method is loaded once here) or :class:`~mopor_maniskill.core.output_paths.OutputPathError`."""
    unknown = [m for m in args.methods if m not in planner_names()]
    if unknown:
        raise BenchArgsError("--methods", unknown, f"known planners: {planner_names()}")
    if not args.methods:
        raise BenchArgsError("--methods", args.methods, "at least one planner")
    if not args.objects or min(args.objects) < 1:
        raise BenchArgsError("--objects", args.objects, "one or more numbers of objects, each >= 1")
    if args.episodes < 1:
        raise BenchArgsError("--episodes", args.episodes, "it must be >= 1")
    if not args.oracle_time_limit_s > 0:
        raise BenchArgsError("--oracle-time-limit-s", args.oracle_time_limit_s, "it must be > 0")
    if args.out is not None:
        check_output_file(args.out, "--out")
    _planners(args)  # builds each planner once: a bad checkpoint fails here, not mid-run


def _planners(args: BenchArgs) -> dict:
    """Row name -> fresh planner, for every method but the oracle (and its [compare] twin)."""
    out = {}
    for m in args.methods:
        if m == "oracle":
            continue
        out[m] = make_planner(m, checkpoint=args.checkpoint)
        if args.compare_checkpoint is not None and m.startswith("dsg-cql"):
            out[f"{m}[compare]"] = make_planner(m, checkpoint=args.compare_checkpoint)
    return out


def bench(args: BenchArgs, log=print) -> list[dict]:
    check_bench_args(args)
    cfg = FULL if args.observability == "full" else PARTIAL
    rows = []
    for n in args.objects:
        planners = _planners(args)
        stats = {m: {"ttl": [], "ratio": [], "ok": [], "think": 0.0, "dec": 0} for m in planners}
        orc = {"ttl": [], "think": 0.0, "dec": 0, "lb": []}
        for e in range(args.episodes):
            mdp = random_mdp(cfg, np.random.default_rng([args.seed, n, e]), n)
            t0 = time.perf_counter()
            sol = oracle_solution(mdp, args.oracle_time_limit_s)
            orc["think"] += time.perf_counter() - t0
            orc["dec"] += len(sol.chains)
            orc["ttl"].append(sol.ttl_m)
            orc["lb"].append(sol.lower_bound_m)
            for m, p in planners.items():
                r = run_episode(mdp, p, seed=args.seed * 100003 + e)
                s = stats[m]
                s["ok"].append(r["success"])
                s["think"] += r["planning_s"]
                s["dec"] += r["decisions"]
                if r["success"]:
                    s["ttl"].append(r["ttl_m"])
                    s["ratio"].append(r["ttl_m"] / sol.ttl_m)
        for m, s in stats.items():
            rows.append({"method": m, "n_objects": n, "episodes": args.episodes,
                         "ttl_m_mean": float(np.mean(s["ttl"])) if s["ttl"] else float("nan"),
                         "ratio_to_oracle_mean": float(np.mean(s["ratio"])) if s["ratio"] else float("nan"),
                         "success_rate": float(np.mean(s["ok"])),
                         "ms_per_decision": 1000 * s["think"] / max(s["dec"], 1)})
        if "oracle" in args.methods:
            rows.append({"method": "oracle", "n_objects": n, "episodes": args.episodes,
                         "ttl_m_mean": float(np.mean(orc["ttl"])), "ratio_to_oracle_mean": 1.0, "success_rate": 1.0,
                         "ms_per_decision": 1000 * orc["think"] / max(orc["dec"], 1)})
            rows.append({"method": "assignment-lb", "n_objects": n, "episodes": args.episodes,
                         "ttl_m_mean": float(np.mean(orc["lb"])),
                         "ratio_to_oracle_mean": float(np.mean(np.array(orc["lb"]) / np.array(orc["ttl"]))),
                         "success_rate": float("nan"), "ms_per_decision": float("nan")})
        for r in rows:
            if r["n_objects"] == n:
                log(format_row(r))
    return rows


def format_row(r: dict) -> str:
    return (f"{r['method']:<22} N={r['n_objects']:<4} eps={r['episodes']:<3} ttl={r['ttl_m_mean']:8.2f} m  "
            f"ratio={r['ratio_to_oracle_mean']:.4f}  success={r['success_rate']:.3f}  "
            f"ms/decision={r['ms_per_decision']:.2f}")


def write_csv(rows: list[dict], path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def main(argv: list[str]) -> int:
    torch.set_num_threads(1)
    args = tyro.cli(BenchArgs, args=argv, prog="mopor planner bench")
    try:
        check_bench_args(args)
    except (BenchArgsError, CheckpointError, OutputPathError) as exc:
        print(f"mopor planner bench: {exc}", file=sys.stderr)
        return 2
    rows = bench(args, log=lambda s: print(s, flush=True))
    if args.out is not None:
        print(f"wrote {write_csv(rows, args.out)}", file=sys.stderr)
    return 0
