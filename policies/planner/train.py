"""``mopor planner train``: off-policy data from ε-greedy behaviour over random configurations
and generated benchmark episodes, then masked per-graph CQL (Double DQN + Polyak target) on the
DSG Q-network, with rounds of ε-greedy rollouts of the learned Q added to the data between
phases of updates.

Reads top to bottom: the episode pool, data collection, the update loop (phases and Q
rollouts), evaluation, checkpoint (with the training range of every feature). The options are
:class:`.train_args.TrainArgs`; the behaviour data come from :mod:`.data`, generated in this
process or, with ``--backend ray``, on Ray workers (:mod:`.distributed`): the same data set for
the same seed either way. The learner always runs here.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import tyro

from mopor_maniskill.core.output_paths import OutputPathError
from mopor_maniskill.ray_support import RayMissingError, import_ray

from .baselines import NearestPlanner
from .checkpoint import save_checkpoint
from .cql import cql_loss, polyak_update
from .data import (
    Transitions,
    collect_local,
    collect_q_rollouts,
    episode_chunks,
    feature_range,
    merge_transitions,
)
from .distributed import RAY_FEATURE, ray_collect
from .dsg import collate
from .episode_pool import episode_pool
from .generator import FULL, random_mdp
from .gnn import DSGQNet, QNetConfig
from .mdp import run_episode
from .oracle import oracle_solution
from .policy import DSGCQLPlanner
from .train_args import TrainArgs, TrainArgsError, check_train_args


def collect(args: TrainArgs, log: Callable[[str], None] = print, pool=()) -> Transitions:
    """All ``args.episodes`` behaviour episodes, generated where ``args.backend`` says."""
    chunks = episode_chunks(args.episodes, args.chunk_episodes)
    if args.backend == "ray":
        parts = ray_collect(args, chunks, log, pool=pool)
    elif args.backend == "local":
        parts = collect_local(args, chunks, log, pool)
    else:
        raise ValueError(f"unknown backend {args.backend!r}: 'local' or 'ray'")
    return merge_transitions(parts)


def train(args: TrainArgs) -> dict:
    t_start = time.time()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    log_lines: list[str] = []

    def log(msg: str) -> None:
        line = f"[{time.time() - t_start:7.1f}s] {msg}"
        print(line, flush=True)
        log_lines.append(line)

    # ---------------------------------------------------------------- data
    pool = []
    if args.pool_frac > 0:
        pool = episode_pool(args.pool_splits, args.pool_seed, args.pool_episodes, args.pool_cache, log)
    data = collect(args, log, pool)

    def arrays():
        return (np.array(data.state), np.array(data.action), torch.tensor(data.reward, dtype=torch.float32),
                torch.tensor(data.done, dtype=torch.float32), np.array(data.next_state))

    s_idx, a_idx, r_all, d_all, n_idx = arrays()
    log(f"data transitions={len(a_idx)} states={len(data.states)} mean_reward={float(r_all.mean()):.3f}")

    # ---------------------------------------------------------------- updates
    net = DSGQNet(QNetConfig(args.hidden, args.layers, args.heads))
    target = copy.deepcopy(net)
    for p in target.parameters():
        p.requires_grad_(False)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    history = []
    u = 0
    phase_end = {round(args.updates * (k + 1) / (args.q_rounds + 1)): k for k in range(args.q_rounds)}
    q_rewards = []
    for u in range(1, args.updates + 1):
        pick = rng.integers(len(a_idx), size=args.batch_size)
        gs = collate([data.states[i] for i in s_idx[pick]])
        live = n_idx[pick] >= 0
        next_of = torch.full((args.batch_size,), -1, dtype=torch.long)
        next_of[torch.from_numpy(live)] = torch.arange(int(live.sum()))
        q_s = net(gs)
        action_nodes = gs.ptr[:-1] + 1 + torch.from_numpy(a_idx[pick])
        if live.any():
            gn = collate([data.states[i] for i in n_idx[pick][live]])
            with torch.no_grad():
                qn_online = net(gn)
                qn_target = target(gn)
            vb, bb = gn.valid, gn.batch
        else:
            qn_online = qn_target = vb = bb = None
        loss = cql_loss(q_s, gs.valid, gs.batch, action_nodes, r_all[pick], d_all[pick],
                        qn_online, qn_target, vb, bb, next_of, args.gamma, args.alpha)
        opt.zero_grad()
        loss.total.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        polyak_update(target, net, args.tau)
        history.append((loss.td_loss.item(), loss.conservative_loss.item()))
        if u % args.log_every == 0:
            td, cons = np.mean(history[-args.log_every:], 0)
            log(f"update {u} td_loss={td:.4f} conservative_loss={cons:.4f} total={td + args.alpha * cons:.4f}")
        if time.time() - t_start > args.max_minutes * 60:
            log(f"time budget reached after {u} updates")
            break
        if u in phase_end and args.q_episodes > 0:  # ε-greedy rollouts of the learned Q join the data
            k = phase_end[u]
            net.eval()
            q_data = collect_q_rollouts(args, DSGCQLPlanner(net), range(args.q_episodes), k, pool)
            net.train()
            data = merge_transitions([data, q_data])
            s_idx, a_idx, r_all, d_all, n_idx = arrays()
            q_rewards.append(float(np.mean(q_data.reward)))
            log(f"q-rollouts round {k + 1}/{args.q_rounds} after {u} updates: episodes={args.q_episodes} "
                f"transitions={len(q_data.action)} (data now {len(a_idx)}) mean_reward={q_rewards[-1]:.3f}")

    # ---------------------------------------------------------------- evaluation
    planner = DSGCQLPlanner(net)
    eval_rng = np.random.default_rng(args.seed + 12345)
    ratios, ratios_nn = [], []
    for e in range(args.eval_episodes):
        mdp = random_mdp(FULL, eval_rng, 20)
        opt_ttl = oracle_solution(mdp, time_limit_s=1.0).ttl_m
        ratios.append(run_episode(mdp, planner)["ttl_m"] / opt_ttl)
        ratios_nn.append(run_episode(mdp, NearestPlanner())["ttl_m"] / opt_ttl)
    log(f"eval full N=20 greedy-Q ratio_to_oracle={np.mean(ratios):.4f} nearest={np.mean(ratios_nn):.4f}")
    sources = {src: data.source.count(src) for src in ("expert", "q")}
    meta = {"train_args": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()},
            "updates_done": u, "transitions": len(a_idx), "transitions_by_source": sources,
            "pool_mdps": len(pool), "feature_range": feature_range(data.states),
            "eval_full_n20_ratio": float(np.mean(ratios)), "wall_s": time.time() - t_start}
    save_checkpoint(net, args.out, meta)
    log(f"saved {args.out}")
    return meta


def main(argv: list[str]) -> int:
    args = tyro.cli(TrainArgs, args=argv, prog="mopor planner train")
    try:
        check_train_args(args)
    except (TrainArgsError, OutputPathError) as exc:
        print(f"mopor planner train: {exc}", file=sys.stderr)
        return 2
    if args.backend == "ray":
        try:
            import_ray(RAY_FEATURE)  # only to say how to install it before any work starts
        except RayMissingError as exc:
            print(f"mopor planner train: {exc}", file=sys.stderr)
            return 2
    meta = train(args)
    print(json.dumps({k: v for k, v in meta.items() if k != "train_args"}))
    return 0
