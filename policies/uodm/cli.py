"""``mopor uodm``: train, score and evaluate the Unseen Object Discovery Method.

mopor uodm train --data CSV --out DIR      train on object_split=train, select on val
mopor uodm score --pairs IN.csv --out OUT.csv
mopor uodm eval  --data CSV --split val
mopor uodm prior --data CSV --out FILE    the object-blind receptacle prior of the train objects
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mopor_maniskill.core.output_paths import OutputPathError, check_output_dir, check_output_file
from mopor_maniskill.core.subcommands import run_subcommand

from .data import SCORE_TARGETS, UODMDataError, read_amt, read_pairs, split_rows
from .encoder import EncoderError, TextEncoder
from .evaluate import evaluate_all, format_table, ranking_metrics, train_prior_scores
from .model import UODM, UODMCheckpointError, UODMConfig
from .prior import PriorLabelError, build_prior
from .train import TrainConfig, cross_validate, train_uodm
from .vocabulary import describe_unknown

USAGE = """usage: mopor uodm <subcommand> [options]

subcommands:
  train  train the Filter and Ranking Networks on the AMT CSV (object_split train, early stop on val)
  score  score (object, room, receptacle) rows of a CSV; writes the rows with a 'score' column
  eval   NDCG@5 and top-1-probable rate of a model on one object split, beside baselines
  prior  write the object-blind receptacle prior (each room-receptacle's mean over the train objects)

Run 'mopor uodm <subcommand> --help' for its options."""


@dataclass(frozen=True)
class TrainArgs:
    """Train UODM and write DIR/uodm.pt.

    Architecture options are ``--model.*`` (:class:`UODMConfig`), optimisation options
    ``--train.*`` (:class:`TrainConfig`); each is documented once, in its config.
    """

    data: Path
    """The Housekeep AMT CSV (columns object, room, receptacle, ..., mean_inverse_rank_score, label, object_split)."""
    out: Path
    """Output directory; the checkpoint is written to OUT/uodm.pt."""
    model: UODMConfig = field(default_factory=UODMConfig)
    """Architecture of the Filter and Ranking Networks."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Optimisation, augmentation and early stopping."""
    cv_folds: int = 0
    """If ≥ 2, also report K-fold held-out NDCG@5 over the training objects (figures untouched by selection)."""


@dataclass(frozen=True)
class ScoreArgs:
    """Score the rows of a pairs CSV and write them back with a 'score' column."""

    pairs: Path
    """Input CSV with columns object, room, receptacle (snake_case or words; other columns are kept)."""
    out: Path
    """Output CSV: the input columns plus p_probable, rank_score and score (higher = more probable)."""
    weights: Path | None = None
    """UODM checkpoint; default: the shipped policies/weights/uodm.pt."""
    encoder: str | None = None
    """Override the checkpoint's encoder (name or local model directory of the same width)."""
    no_disk_cache: bool = False
    """Do not read or write the on-disk embedding cache."""


@dataclass(frozen=True)
class EvalArgs:
    """Evaluate a UODM checkpoint on one object split of the AMT CSV."""

    data: Path
    """The Housekeep AMT CSV."""
    split: str = "val"
    """object_split to evaluate (train or val)."""
    weights: Path | None = None
    """UODM checkpoint; default: the shipped policies/weights/uodm.pt."""
    k: int = 5
    """Cut-off of NDCG@k."""
    no_disk_cache: bool = False
    """Do not read or write the on-disk embedding cache."""


@dataclass(frozen=True)
class PriorArgs:
    """Write the object-blind receptacle prior: each (room, receptacle) pair's mean relevance over
    the objects of one split (the ``ours-prior`` scorer; shipped as policies/weights/uodm_prior.json)."""

    data: Path
    """The Housekeep AMT CSV."""
    out: Path
    """Output JSON file."""
    split: str = "train"
    """object_split whose objects the means are over."""
    target: str = "inverse_rank"
    """The relevance averaged: inverse_rank, misplaced or misplaced_first."""


def _prior(args: PriorArgs) -> int:
    check_output_file(args.out, "--out")
    if args.target not in SCORE_TARGETS:
        print(f"mopor uodm prior: unknown --target {args.target!r}; known: {', '.join(SCORE_TARGETS)}",
              file=sys.stderr)
        return 2
    prior = build_prior(read_amt(args.data), args.split, args.target)
    path = prior.save(args.out)
    print(f"wrote {path}: {len(prior.pairs)} room-receptacle pairs, mean {args.target} over "
          f"{prior.n_objects} {args.split} objects")
    return 0


def _train(args: TrainArgs) -> int:
    check_output_dir(args.out, "--out")  # before minutes of training, not after
    check_output_file(Path(args.out) / "uodm.pt", "--out")
    model_cfg, cfg = args.model, args.train
    encoder = TextEncoder(model_cfg.encoder, cache_dir=None)
    rows = read_amt(args.data)
    result = train_uodm(rows, model_cfg, cfg, encoder=encoder)
    path = result.model.save(Path(args.out) / "uodm.pt")
    print(
        f"val NDCG@5 {result.val.ndcg:.4f}  top1-probable {result.val.top1_probable:.4f}  "
        f"({result.val.n_objects} val objects, best epoch {result.best_epoch})"
    )
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
    if args.cv_folds:
        folds = cross_validate(rows, args.cv_folds, model_cfg, cfg, encoder=encoder)
        print(f"{args.cv_folds}-fold held-out train objects (the same folds for every row):")
        for name in folds[0]:
            nd = np.array([f[name].ndcg for f in folds])
            t1 = np.array([f[name].top1_probable for f in folds])
            print(f"  {name:<18} NDCG@5 {nd.mean():.4f} ± {nd.std():.4f}  top1-probable {t1.mean():.4f}")
    return 0


def _load(weights: Path | None, encoder: str | None, no_disk_cache: bool):
    return UODM.load(weights, encoder=encoder, cache_dir=None if no_disk_cache else "default")


def _score(args: ScoreArgs) -> int:
    check_output_file(args.out, "--out")
    header, pairs, raw = read_pairs(args.pairs)
    model = _load(args.weights, args.encoder, args.no_disk_cache)
    res = model.predict_pairs(
        [p.object for p in pairs], [p.room for p in pairs], [p.receptacle for p in pairs]
    )
    unknown = model.unknown_labels(
        [p.object for p in pairs], [p.room for p in pairs], [p.receptacle for p in pairs]
    )
    if unknown:
        n = sum(len(v) for v in unknown.values())
        scope = "" if model.records_vocabulary else " (this checkpoint records no training vocabulary)"
        print(
            f"mopor uodm score: warning: {n} label(s) outside the training vocabulary and the "
            f"project catalogs{scope}, their scores are extrapolations: {describe_unknown(unknown)}",
            file=sys.stderr,
        )
    added = [c for c in ("p_probable", "rank_score", "score") if c not in header]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=header + added, extrasaction="ignore")
        w.writeheader()
        for row, p, s, sc in zip(raw, res.p_probable, res.rank_score, res.score):
            w.writerow(
                {**row, "p_probable": f"{p:.6f}", "rank_score": f"{s:.6f}", "score": f"{sc:.6f}"}
            )
    print(f"wrote {len(pairs)} scored pairs to {out}")
    return 0


def _eval(args: EvalArgs) -> int:
    if args.k < 1:
        print(f"mopor uodm eval: --k {args.k} is not allowed: it must be >= 1", file=sys.stderr)
        return 2
    rows = read_amt(args.data)
    chosen = split_rows(rows, args.split, args.data)
    model = _load(args.weights, None, args.no_disk_cache)
    scores = model.score_pairs(
        [r.object for r in chosen], [r.room for r in chosen], [r.receptacle for r in chosen]
    )
    results = evaluate_all(chosen, scores, model.encoder, args.k)
    if args.split != "train":
        train_rows = split_rows(rows, "train", args.data)
        results["train_prior"] = ranking_metrics(
            chosen, train_prior_scores(train_rows, chosen), args.k
        )
    print(format_table(results, f"UODM on object_split={args.split} of {args.data}"))
    print(
        "note: train_prior = each room-receptacle's mean score over the train objects (ignores the object)"
    )
    return 0


SUBCOMMANDS = {
    "train": (TrainArgs, _train),
    "score": (ScoreArgs, _score),
    "eval": (EvalArgs, _eval),
    "prior": (PriorArgs, _prior),
}


def main(argv: list[str] | None = None) -> int:
    return run_subcommand("mopor uodm", USAGE, SUBCOMMANDS, sys.argv[1:] if argv is None else argv, errors={
        (OutputPathError,): 2,  # a bad argument, refused before any work
        (UODMDataError, UODMCheckpointError, EncoderError, PriorLabelError): 1})


if __name__ == "__main__":
    raise SystemExit(main())
