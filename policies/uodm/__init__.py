"""UODM: Unseen Object Discovery Method (Mirakhor et al., AAAI 2024).

Ranks the room-receptacles of an apartment by how probable it is that an object the agent
cannot see is there, from text-encoder embeddings of the labels and two small MLPs trained on
the Housekeep AMT annotations (a Filter Network and a Ranking Network).

Typical use by a planner::

    from mopor_maniskill.policies.uodm import UODM, ReceptacleCandidate
    uodm = UODM.load()                      # shipped weights
    ranked = uodm.rank_receptacles("frying_pan", [ReceptacleCandidate("kitchen", "stove", "r3"), ...])
"""

from .data import UODMDataError, read_amt, read_pairs
from .encoder import (
    DEFAULT_ENCODER,
    EmbeddingCacheWarning,
    EncoderError,
    TextEncoder,
    default_cache_dir,
    default_model_dir,
)
from .metrics import ndcg_at_k
from .model import (
    SHIPPED_WEIGHTS,
    UODM,
    PairScores,
    ReceptacleCandidate,
    UODMCheckpointError,
    UODMConfig,
)
from .prior import SHIPPED_PRIOR, PriorLabelError, ReceptaclePrior

__all__ = [
    "DEFAULT_ENCODER",
    "SHIPPED_PRIOR",
    "SHIPPED_WEIGHTS",
    "UODM",
    "EmbeddingCacheWarning",
    "EncoderError",
    "PairScores",
    "PriorLabelError",
    "ReceptacleCandidate",
    "ReceptaclePrior",
    "TextEncoder",
    "UODMCheckpointError",
    "UODMConfig",
    "UODMDataError",
    "default_cache_dir",
    "default_model_dir",
    "ndcg_at_k",
    "read_amt",
    "read_pairs",
]
