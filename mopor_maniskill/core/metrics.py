"""The one definition of the episode metrics, used by the runner, tests and summaries.

See docs/design.md, "Metrics" for how the summaries aggregate them.

Mirakhor et al. (AAAI 2024), "Evaluation Metrics":

- **SRN** (Success Ratio): "combining the binary success rate (S) and the Number of steps (N_S)
  taken by the agent to rearrange a set number of objects (N)", ``SRN = S x N / N_S``.
- **EOD** (Efficiency in unseen Object Discovery): "the ratio of the number of unseen objects
  initially (N_V̄) with respect to the number of attempts to search (N_SV̄)",
  ``EOD = N_V̄ / N_SV̄``; "non-computable (NC) due to division by zero" when no search was made.
- **TTL** (Total Traversal Length): "the total distance traversed by the agent during the
  successful completion of a rearrangement episode".

A *step* is one high-level action: a pick-place (buffer moves included) or a search attempt.
Pure functions of plain numbers: nothing here imports the rest of the package.
"""

from __future__ import annotations

import math

__all__ = ["eod", "srn", "ttl"]


def _count(name: str, v) -> int:
    if isinstance(v, bool) or int(v) != v or v < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
    return int(v)


def srn(success: bool, n_objects: int, n_steps: int) -> float:
    """Success Ratio ``S x N / N_S`` (paper: SRN = S × N/N_S; higher is better).

    ``success`` is S (0 or 1), ``n_objects`` is N, ``n_steps`` is N_S (pick-places, buffer moves
    included, and search attempts). A failed episode scores 0 whatever its step count.
    N_S = 0 can only be a success when nothing had to move: it scores 1.0, the value of an
    episode with no wasted step (N_S = N when every object starts misplaced), never a division
    by zero or an infinity that would swamp a mean.
    """
    n = _count("n_objects", n_objects)
    ns = _count("n_steps", n_steps)
    if not success:
        return 0.0
    if ns == 0:
        return 1.0
    return n / ns


def eod(n_unseen: int, n_search_attempts: int) -> float:
    """Efficiency in unseen Object Discovery ``N_unseen / N_search_attempts`` (higher is better).

    ``n_unseen`` is the paper's N_V̄, the objects unseen in the initial state; ``n_search_attempts``
    its N_SV̄, every travel to a predicted receptacle (or exploration goal) to look or open it.
    NaN when no search was attempted: the paper's "NC" (non-computable, division by zero).
    """
    nu = _count("n_unseen", n_unseen)
    na = _count("n_search_attempts", n_search_attempts)
    if na == 0:
        return math.nan
    return nu / na


def ttl(success: bool, traversal_m: float) -> float:
    """Total Traversal Length: the base's metres in a *successful* episode, NaN otherwise.

    ``traversal_m`` is the distance travelled whatever the outcome; only successes have a TTL
    (the paper reports NC for a method that never succeeds). A failed episode may pass NaN.
    """
    d = float(traversal_m)
    if d < 0 or math.isinf(d) or (success and math.isnan(d)):
        raise ValueError(f"traversal_m must be a finite non-negative distance, got {traversal_m!r}")
    return d if success else math.nan
