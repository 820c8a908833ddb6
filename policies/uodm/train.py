"""Training UODM's Filter and Ranking Networks on the Housekeep AMT annotations.

Train on the ``train`` object split; after every epoch rank all room-receptacles of every
``val`` object and keep the epoch with the best val NDCG@5 (early stopping). Everything is
seeded, and training runs on one thread so that the same seed and data give the same weights.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .data import (
    RECEPTACLE_SYNONYMS,
    ROOM_SYNONYMS,
    SCORE_TARGETS,
    AMTRow,
    pair_phrase,
    ranking_target,
    read_amt,
    receptacle_phrase,
    split_rows,
    words,
)
from .encoder import DEFAULT_ENCODER, TextEncoder
from .evaluate import RankingMetrics, ranking_metrics
from .model import (
    UODM,
    FilterNetwork,
    RankingNetwork,
    UODMConfig,
    combine_scores,
    compose_features,
    uses_triple,
)
from .vocabulary import Vocabulary


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters of a UODM training run."""

    seed: int = 0
    """Seed for weight initialisation, shuffling, augmentation and dropout."""
    epochs: int = 80
    """Maximum number of passes over the training pairs."""
    patience: int = 15
    """Stop after this many epochs without a better val NDCG@5."""
    batch_size: int = 256
    """Pairs per optimisation step."""
    lr: float = 1e-3
    """AdamW learning rate (both networks)."""
    weight_decay: float = 1e-3
    """AdamW weight decay (both networks)."""
    synonym_prob: float = 0.3
    """Per pair and epoch, the probability of replacing its room (and, independently, its receptacle) by a synonym."""
    embedding_noise: float = 0.0
    """Std of Gaussian noise added to the object embedding during training (embeddings have unit norm)."""
    max_train_objects: int = 0
    """Use only the first N training objects (sorted by name); 0 = all. For quick checks."""
    num_threads: int = 1
    """torch threads during training (1 keeps runs bit-reproducible)."""
    train_split: str = "train"
    """object_split value of the training rows."""
    val_split: str = "val"
    """object_split value of the rows used for early stopping."""
    score_target: str = "inverse_rank"
    """What the Ranking Network regresses on, and the relevance of the val NDCG@5 that selects the
    epoch: ``inverse_rank`` (the shipped weights), ``misplaced`` or ``misplaced_first`` (see
    :func:`~.data.ranking_target`)."""

    def __post_init__(self):
        if self.score_target not in SCORE_TARGETS:
            raise ValueError(f"unknown score_target {self.score_target!r}; known: {', '.join(SCORE_TARGETS)}")


class _EmbeddingTable:
    """All texts a training run can produce, embedded once; rows gathered by index."""

    def __init__(self, encoder: TextEncoder, texts: set[str]):
        self.texts = sorted(texts)
        self.index = {t: i for i, t in enumerate(self.texts)}
        self.matrix = torch.from_numpy(encoder.embed(self.texts).copy())

    def idx(self, texts: Sequence[str]) -> np.ndarray:
        return np.array([self.index[t] for t in texts], dtype=np.int64)


def _variants(label: str, table: dict[str, tuple[str, ...]]) -> list[str]:
    return [label, *table.get(label, ())]


class _PairSet:
    """Index arrays for a set of AMT rows, with the synonym variants of each room and receptacle."""

    def __init__(self, rows: Sequence[AMTRow], table: _EmbeddingTable, target: str = "inverse_rank",
                 triple: bool = False):
        self.rows = list(rows)
        self.obj = table.idx([words(r.object) for r in rows])
        self.target_probable = torch.tensor(
            [0 if r.probable else 1 for r in rows]
        )  # class 0 = probable
        self.target_score = torch.tensor(
            [ranking_target(r, target) for r in rows], dtype=torch.float32
        )
        # Variant v of a row: (room text idx, receptacle text idx, phrase idx, triple idx or -1).
        # Variant 0 = original.
        self.variants: list[np.ndarray] = []
        for r in rows:
            # the triple always reads the row's own (Housekeep) labels: scoring maps every synonym
            # onto them before it embeds anything, so a synonym's triple is never asked for
            triple_idx = table.index[pair_phrase(r.object, r.room, r.receptacle)] if triple else -1
            opts = [
                (
                    table.index[words(rv)],
                    table.index[words(cv)],
                    table.index[receptacle_phrase(rv, cv)],
                    triple_idx,
                )
                for rv in _variants(r.room, ROOM_SYNONYMS)
                for cv in _variants(r.receptacle, RECEPTACLE_SYNONYMS)
            ]
            self.variants.append(np.array(opts, dtype=np.int64))
        self.n_room_variants = [len(_variants(r.room, ROOM_SYNONYMS)) for r in rows]
        self.n_rec_variants = [len(_variants(r.receptacle, RECEPTACLE_SYNONYMS)) for r in rows]

    def original(self) -> np.ndarray:
        return np.stack([v[0] for v in self.variants])

    def sample(self, rng: np.random.Generator, prob: float) -> np.ndarray:
        """Per row, the original labels or (with ``prob`` each) a synonym room / receptacle."""
        out = np.empty((len(self.rows), 4), dtype=np.int64)
        for i, (v, nr, nc) in enumerate(
            zip(self.variants, self.n_room_variants, self.n_rec_variants)
        ):
            ri = rng.integers(1, nr) if nr > 1 and rng.random() < prob else 0
            ci = rng.integers(1, nc) if nc > 1 and rng.random() < prob else 0
            out[i] = v[ri * nc + ci]
        return out


def texts_for(rows: Sequence[AMTRow], triple: bool = False) -> set[str]:
    """Every text the training and evaluation of ``rows`` embeds (synonyms included; with
    ``triple``, each row's whole-triple phrase, in its own labels only)."""
    texts: set[str] = set()
    for r in rows:
        texts.add(words(r.object))
        if triple:
            texts.add(pair_phrase(r.object, r.room, r.receptacle))
        for rv in _variants(r.room, ROOM_SYNONYMS):
            texts.add(words(rv))
            for cv in _variants(r.receptacle, RECEPTACLE_SYNONYMS):
                texts.add(words(cv))
                texts.add(receptacle_phrase(rv, cv))
    return texts


def _features(
    cfg: UODMConfig,
    table: _EmbeddingTable,
    obj: np.ndarray,
    rcp: np.ndarray,
    noise: torch.Tensor | None = None,
):
    m = table.matrix
    o = m[obj]
    if noise is not None:
        o = o + noise
    t = m[rcp[:, 3]] if uses_triple(cfg.features) else None
    return compose_features(cfg.features, o, m[rcp[:, 0]], m[rcp[:, 1]], m[rcp[:, 2]], t)


def _scores(cfg: UODMConfig, fnet: nn.Module, rnet: nn.Module, x: torch.Tensor) -> np.ndarray:
    fnet.eval(), rnet.eval()
    with torch.inference_mode():
        p = torch.softmax(fnet(x), dim=-1)[:, 0].numpy().astype(np.float64)
        s = rnet(x).numpy().astype(np.float64)
    return combine_scores(p, s, cfg.threshold)


@dataclass(frozen=True)
class TrainResult:
    """A trained model with its selection history."""

    model: UODM
    best_epoch: int
    val: RankingMetrics
    history: list[dict]


def train_uodm(
    rows: Sequence[AMTRow],
    model_cfg: UODMConfig | None = None,
    cfg: TrainConfig | None = None,
    encoder: TextEncoder | None = None,
    log: Callable[[str], None] | None = print,
) -> TrainResult:
    """Train both networks on ``cfg.train_split`` rows, early-stopping on ``cfg.val_split``."""
    log = log or (lambda s: None)
    model_cfg, cfg = model_cfg or UODMConfig(), cfg or TrainConfig()
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.num_threads)
    try:
        return _train(rows, model_cfg, cfg, encoder, log)
    finally:
        torch.set_num_threads(prev_threads)


def _train(rows, model_cfg, cfg, encoder, log) -> TrainResult:
    t0 = time.perf_counter()
    train_rows = split_rows(list(rows), cfg.train_split)
    val_rows = split_rows(list(rows), cfg.val_split)
    if cfg.max_train_objects:
        keep = set(sorted({r.object for r in train_rows})[: cfg.max_train_objects])
        train_rows = [r for r in train_rows if r.object in keep]
    encoder = encoder or TextEncoder(model_cfg.encoder, cache_dir=None)
    if encoder.dim != model_cfg.encoder_dim:
        model_cfg = replace(model_cfg, encoder_dim=encoder.dim)
    model_cfg = replace(model_cfg, encoder=encoder.name)

    triple = uses_triple(model_cfg.features)
    table = _EmbeddingTable(encoder, texts_for(train_rows, triple) | texts_for(val_rows, triple))
    train_set = _PairSet(train_rows, table, cfg.score_target, triple)
    val_set = _PairSet(val_rows, table, cfg.score_target, triple)
    x_val = _features(model_cfg, table, val_set.obj, val_set.original())
    log(
        f"[uodm] {len({r.object for r in train_rows})} train objects ({len(train_rows)} pairs), "
        f"{len({r.object for r in val_rows})} val objects; {len(table.texts)} texts embedded "
        f"in {time.perf_counter() - t0:.1f} s"
    )

    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    fnet, rnet = FilterNetwork(model_cfg), RankingNetwork(model_cfg)
    fopt = torch.optim.AdamW(fnet.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    ropt = torch.optim.AdamW(rnet.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    ce, mse = nn.CrossEntropyLoss(), nn.MSELoss()
    n = len(train_rows)
    n_probable = max(1, sum(r.probable for r in train_rows))
    best = (-1.0, -1, None, None, None)
    history = []
    for epoch in range(1, cfg.epochs + 1):
        fnet.train(), rnet.train()
        rcp = train_set.sample(rng, cfg.synonym_prob)
        perm = rng.permutation(n)
        f_sum = r_sum = 0.0
        for start in range(0, n, cfg.batch_size):
            b = perm[start : start + cfg.batch_size]
            noise = None
            if cfg.embedding_noise > 0:
                noise = torch.from_numpy(
                    rng.normal(0.0, cfg.embedding_noise, (len(b), model_cfg.encoder_dim)).astype(
                        np.float32
                    )
                )
            x = _features(model_cfg, table, train_set.obj[b], rcp[b], noise)
            f_loss = ce(fnet(x), train_set.target_probable[b])
            fopt.zero_grad()
            f_loss.backward()
            fopt.step()
            f_sum += f_loss.item() * len(b)
            probable = train_set.target_probable[b] == 0
            if probable.any():
                r_loss = mse(rnet(x[probable]), train_set.target_score[b][probable])
                ropt.zero_grad()
                r_loss.backward()
                ropt.step()
                r_sum += r_loss.item() * int(probable.sum())
        val = ranking_metrics(val_rows, _scores(model_cfg, fnet, rnet, x_val), target=cfg.score_target)
        history.append(
            {
                "epoch": epoch,
                "filter_ce": f_sum / n,
                "ranking_mse": r_sum / n_probable,
                "val_ndcg5": val.ndcg,
                "val_top1_probable": val.top1_probable,
            }
        )
        improved = val.ndcg > best[0]
        if improved:
            best = (
                val.ndcg,
                epoch,
                copy.deepcopy(fnet.state_dict()),
                copy.deepcopy(rnet.state_dict()),
                val,
            )
        log(
            f"[uodm] epoch {epoch:3d}  filter CE {f_sum / n:.4f}  ranking MSE {r_sum / n_probable:.4f}  "
            f"val NDCG@5 {val.ndcg:.4f}  top1-probable {val.top1_probable:.3f}{'  *' if improved else ''}"
        )
        if epoch - best[1] >= cfg.patience:
            break
    _, best_epoch, fstate, rstate, best_val = best
    fnet.load_state_dict(fstate)
    rnet.load_state_dict(rstate)
    info = {
        "seed": cfg.seed,
        "best_epoch": best_epoch,
        "val_ndcg5": best_val.ndcg,
        "val_top1_probable": best_val.top1_probable,
        "train_objects": len({r.object for r in train_rows}),
        "vocabulary": Vocabulary.of_rows(train_rows).to_dict(),
        "train_config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
        "train_s": round(time.perf_counter() - t0, 1),
    }
    model = UODM(model_cfg, fnet, rnet, encoder, info)
    log(
        f"[uodm] best epoch {best_epoch}: val NDCG@5 {best_val.ndcg:.4f}, "
        f"top1-probable {best_val.top1_probable:.3f} ({info['train_s']} s)"
    )
    return TrainResult(model, best_epoch, best_val, history)


def cross_validate(
    rows: Sequence[AMTRow],
    folds: int,
    model_cfg: UODMConfig | None = None,
    cfg: TrainConfig | None = None,
    encoder: TextEncoder | None = None,
    log: Callable[[str], None] | None = print,
) -> list[dict[str, RankingMetrics]]:
    """Held-out figures not touched by model selection: K folds over the training objects.

    Fold i trains on the other training objects, early-stops on the val split as usual, and is
    scored on its own held-out training objects, beside two baselines in the same fold: the
    object-blind prior of the fold's training objects (``prior``, :mod:`.prior`) and the
    encoder's zero-shot cosine (``zero_shot_cosine``), and a random ranking (``random``). Returns
    one dict of :class:`RankingMetrics` per fold, keyed ``uodm``, ``prior``, ``zero_shot_cosine``,
    ``random``.
    """
    from .evaluate import random_metrics, zero_shot_scores
    from .prior import ReceptaclePrior

    if folds < 2:
        raise ValueError(f"folds must be ≥ 2, got {folds}")
    log = log or (lambda s: None)
    model_cfg, cfg = model_cfg or UODMConfig(), cfg or TrainConfig()
    rows = list(rows)
    objects = sorted({r.object for r in split_rows(rows, cfg.train_split)})
    order = np.random.default_rng(cfg.seed).permutation(len(objects))
    encoder = encoder or TextEncoder(model_cfg.encoder, cache_dir=None)
    out = []
    for i in range(folds):
        held = {objects[j] for j in order[i::folds]}
        fold_rows = [replace(r, object_split="heldout") if r.object in held else r for r in rows]
        res = train_uodm(
            fold_rows, model_cfg, replace(cfg, max_train_objects=0), encoder=encoder, log=None
        )
        test = [r for r in fold_rows if r.object_split == "heldout"]
        labels = ([r.object for r in test], [r.room for r in test], [r.receptacle for r in test])
        prior = ReceptaclePrior.from_rows([r for r in fold_rows if r.object_split == cfg.train_split],
                                          cfg.score_target)
        m = {
            "uodm": ranking_metrics(test, res.model.score_pairs(*labels), target=cfg.score_target),
            "prior": ranking_metrics(test, prior.score_pairs(*labels), target=cfg.score_target),
            "zero_shot_cosine": ranking_metrics(test, zero_shot_scores(test, encoder), target=cfg.score_target),
            "random": random_metrics(test, target=cfg.score_target),
        }
        log(
            f"[uodm] fold {i + 1}/{folds}: {m['uodm'].n_objects} held-out train objects  NDCG@5 uodm "
            f"{m['uodm'].ndcg:.4f}  prior {m['prior'].ndcg:.4f}  zero-shot {m['zero_shot_cosine'].ndcg:.4f}  "
            f"top1-probable {m['uodm'].top1_probable:.3f}  (val {res.val.ndcg:.4f}, epoch {res.best_epoch})"
        )
        out.append(m)
    return out


def train_from_csv(
    data: Path | str, model_cfg: UODMConfig | None = None, cfg: TrainConfig | None = None, **kw
) -> TrainResult:
    """Read the AMT CSV at ``data`` and train on it."""
    return train_uodm(read_amt(data), model_cfg, cfg, **kw)


__all__ = [
    "DEFAULT_ENCODER",
    "TrainConfig",
    "TrainResult",
    "cross_validate",
    "texts_for",
    "train_from_csv",
    "train_uodm",
]
