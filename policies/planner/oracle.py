"""The optimal full-knowledge reference: an asymmetric TSP over pick -> place chains.

With capacity one, each object is one *chain* (go to its source, carry it to its target). The
cost of doing chain ``j`` right after chain ``i`` is ``d(target_i, src_j) + d(src_j, target_j)``;
the first chain costs ``d(agent, src_j) + d(src_j, target_j)``. The order is an open-path ATSP
from the agent, with precedences for collisions (a blocker before the object it blocks; for a
swap pair one member goes to a buffer first, the other goes home, then the first goes home).

Exact Held-Karp up to :data:`HELD_KARP_MAX` chains, OR-Tools routing (guided local search, time
limit) beyond. The assignment relaxation (each chain gets one predecessor, agent included)
is a cheap lower bound.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, replace

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2
from scipy.optimize import linear_sum_assignment

from mopor_maniskill.core.planning import PickPlace, PlanningState, PlanningStateError

HELD_KARP_MAX = 12


@dataclass(frozen=True)
class Chain:
    """One pick-place leg of the oracle's plan: move ``object_index`` from ``src`` to ``dst``."""

    object_index: int
    src: tuple[float, float]
    dst: tuple[float, float]
    to_buffer: bool = False


@dataclass(frozen=True)
class ChainProblem:
    """ATSP data: ``start[j]`` first-chain costs, ``cost[i, j]`` successor costs, and ``preds[j]``
    a bitmask of chains that must come before ``j``."""

    start: np.ndarray
    cost: np.ndarray
    preds: tuple[int, ...]

    @property
    def n(self) -> int:
        return len(self.start)


def chain_problem(agent, chains: list[Chain], metric, preds: list[set[int]] | None = None) -> ChainProblem:
    src = np.array([c.src for c in chains], dtype=np.float64).reshape(-1, 2)
    dst = np.array([c.dst for c in chains], dtype=np.float64).reshape(-1, 2)
    carry = np.diag(metric.pairwise(src, dst)) if len(chains) else np.zeros(0)
    start = metric.pairwise(np.asarray(agent, dtype=np.float64)[None], src)[0] + carry
    cost = metric.pairwise(dst, src) + carry[None, :]
    np.fill_diagonal(cost, np.inf)
    masks = tuple(sum(1 << k for k in (preds[j] if preds else ())) for j in range(len(chains)))
    return ChainProblem(start, cost, masks)


def path_cost(problem: ChainProblem, order) -> float:
    order = list(order)
    if sorted(order) != list(range(problem.n)):
        raise PlanningStateError(f"order {order} is not a permutation of {problem.n} chains")
    done = 0
    for j in order:
        if problem.preds[j] & ~done:
            return float("inf")
        done |= 1 << j
    if not order:
        return 0.0
    return float(problem.start[order[0]] + sum(problem.cost[a, b] for a, b in itertools.pairwise(order)))


def _no_order_reason(problem: ChainProblem) -> str:
    """Why no order of finite cost exists: a precedence cycle, or legs no path can drive."""
    done, left = 0, set(range(problem.n))
    while left:
        ready = [j for j in left if not problem.preds[j] & ~done]
        if not ready:
            return f"the precedences admit no order (a cycle among chains {sorted(left)})"
        for j in ready:
            done |= 1 << j
        left -= set(ready)
    cut = [j for j in range(problem.n)
           if not np.isfinite(problem.start[j]) and not np.isfinite(np.delete(problem.cost[:, j], j)).any()]
    return ("the precedences admit orders, but every one has a leg of infinite cost (an unreachable "
            f"source or target; chains no leg reaches: {cut})")


def brute_force(problem: ChainProblem) -> tuple[float, list[int]]:
    """Exhaustive search (for tests on tiny problems)."""
    best = (float("inf"), [])
    for perm in itertools.permutations(range(problem.n)):
        c = path_cost(problem, perm)
        if c < best[0]:
            best = (c, list(perm))
    return best


def held_karp(problem: ChainProblem) -> tuple[float, list[int]]:
    """Exact dynamic programme over subsets, O(2^n n^2); respects precedences."""
    n = problem.n
    if n == 0:
        return 0.0, []
    if n > 20:
        raise PlanningStateError(f"held_karp: {n} chains is too many (2^n states); use ortools_atsp")
    full = (1 << n) - 1
    dp = np.full((1 << n, n), np.inf)
    parent = np.full((1 << n, n), -1, dtype=np.int64)
    preds = np.array(problem.preds, dtype=np.int64)
    bits = 1 << np.arange(n)
    for j in range(n):
        if preds[j] == 0:
            dp[bits[j], j] = problem.start[j]
    cost = problem.cost
    for mask in range(1, full + 1):
        row = dp[mask]
        if not np.isfinite(row).any():
            continue
        cand = row[:, None] + cost  # [last, next]
        best_prev = cand.argmin(0)
        best = cand[best_prev, np.arange(n)]
        ks = np.flatnonzero(((mask & bits) == 0) & ((preds & ~mask) == 0))
        if len(ks) == 0:
            continue
        nm = mask | bits[ks]
        better = best[ks] < dp[nm, ks]
        dp[nm[better], ks[better]] = best[ks][better]
        parent[nm[better], ks[better]] = best_prev[ks][better]
    last = int(dp[full].argmin())
    total = float(dp[full, last])
    if not np.isfinite(total):
        raise PlanningStateError(f"held_karp: {_no_order_reason(problem)}")
    order = [last]
    mask = full
    while True:
        p = int(parent[mask, last])
        mask &= ~(1 << last)
        if p < 0:
            break
        order.append(p)
        last = p
    return total, order[::-1]


ORTOOLS_SOLUTION_LIMIT = 500
"""Solutions the guided local search of :func:`ortools_atsp` visits before it stops: a bound that
does not depend on how loaded the machine is, so a seeded episode's oracle is the same on any
machine (a 2 s limit gave one problem different orders from run to run). On random problems of
16-40 chains it finds what a 2 s limit finds on an idle machine, in 0.8-3.5 s; at 100 chains a
1-3% shorter order, in ~15 s."""


def ortools_atsp(problem: ChainProblem, time_limit_s: float | None = None, scale: float = 1000.0,
                 solution_limit: int = ORTOOLS_SOLUTION_LIMIT) -> tuple[float, list[int]]:
    """OR-Tools routing on the open-path ATSP (guided local search), with precedences; it stops
    after ``solution_limit`` solutions, or ``time_limit_s`` of wall clock where given (then the
    answer depends on the machine's speed and load)."""
    n = problem.n
    if n == 0:
        return 0.0, []
    big = 10 ** 9
    m = np.zeros((n + 1, n + 1), dtype=np.int64)  # node 0 = agent start (and free return)
    m[0, 1:] = np.round(problem.start * scale)
    c = np.where(np.isfinite(problem.cost), problem.cost * scale, big)
    m[1:, 1:] = np.round(c)
    manager = pywrapcp.RoutingIndexManager(n + 1, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    mm = m.tolist()
    cb = routing.RegisterTransitCallback(lambda a, b: mm[manager.IndexToNode(a)][manager.IndexToNode(b)])
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    if any(problem.preds):
        routing.AddConstantDimension(1, n + 1, True, "rank")
        rank = routing.GetDimensionOrDie("rank")
        for j, mask in enumerate(problem.preds):
            for i in range(n):
                if mask >> i & 1:
                    routing.solver().Add(rank.CumulVar(manager.NodeToIndex(i + 1)) < rank.CumulVar(manager.NodeToIndex(j + 1)))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.solution_limit = int(solution_limit)
    if time_limit_s is not None:
        params.time_limit.FromMilliseconds(int(time_limit_s * 1000))
    routing.CloseModelWithParameters(params)
    initial = routing.ReadAssignmentFromRoutes([[j + 1 for j in greedy_order(problem)]], True)
    sol = routing.SolveFromAssignmentWithParameters(initial, params) if initial is not None else None
    if sol is None:
        sol = routing.SolveWithParameters(params)
    if sol is None:
        limit = "" if time_limit_s is None else f" within {time_limit_s} s"
        raise PlanningStateError(f"ortools_atsp: no solution for {n} chains{limit}")
    order = []
    idx = routing.Start(0)
    while not routing.IsEnd(idx):
        node = manager.IndexToNode(idx)
        if node:
            order.append(node - 1)
        idx = sol.Value(routing.NextVar(idx))
    return path_cost(problem, order), order


def greedy_order(problem: ChainProblem) -> list[int]:
    """Cheapest next chain first, respecting precedences (a warm start for OR-Tools)."""
    order: list[int] = []
    done = 0
    last = -1
    for _ in range(problem.n):
        row = problem.start if last < 0 else problem.cost[last]
        ok = [j for j in range(problem.n) if not done >> j & 1 and not problem.preds[j] & ~done]
        if not ok:
            raise PlanningStateError("greedy_order: the precedences admit no order (a cycle?)")
        last = min(ok, key=lambda j: row[j])
        order.append(last)
        done |= 1 << last
    return order


def assignment_lower_bound(problem: ChainProblem) -> float:
    """Assignment relaxation of the open path: every chain gets one predecessor (a chain or the
    agent), every chain and the agent at most one successor; precedences ignored."""
    n = problem.n
    if n == 0:
        return 0.0
    big = 1e9
    # rows: predecessors (agent, chains); cols: successors (chains, "end")
    m = np.full((n + 1, n + 1), big)
    m[0, :n] = problem.start
    m[1:, :n] = np.where(np.isfinite(problem.cost), problem.cost, big)
    m[1:, n] = 0.0  # any chain may be last
    r, c = linear_sum_assignment(m)
    return float(m[r, c].sum())


def solve(problem: ChainProblem, time_limit_s: float | None = None) -> tuple[float, list[int]]:
    """Held-Karp when small enough, OR-Tools otherwise (see :func:`ortools_atsp` for the limit)."""
    if problem.n <= HELD_KARP_MAX:
        return held_karp(problem)
    return ortools_atsp(problem, time_limit_s)


REFINE_MAX_EVALUATIONS = 20000
"""Order costs :func:`refine_order` evaluates at most (a multi-10 or multi-20 episode's refinement
ends by itself after 400-1000)."""


def refine_order(order, cost, preds=(), time_limit_s: float | None = None, max_segment: int = 3,
                 max_evaluations: int = REFINE_MAX_EVALUATIONS) -> tuple[float, list[int]]:
    """Or-opt local search of a chain order under any order ``cost`` (a callable on a list of
    chain indices): move a run of up to ``max_segment`` chains, forwards or reversed, elsewhere
    while that lowers the cost and every chain still follows its ``preds`` (bitmasks), until no
    move helps, ``max_evaluations`` costs have been evaluated, or ``time_limit_s`` of wall clock
    runs out where given (then the answer depends on the machine's load). Returns (cost, order);
    never worse than ``order``."""
    order = list(order)
    preds = tuple(preds) or (0,) * len(order)

    def feasible(o) -> bool:
        done = 0
        for j in o:
            if preds[j] & ~done:
                return False
            done |= 1 << j
        return True

    best = float(cost(order))
    evaluations = 1
    t_end = math.inf if time_limit_s is None else time.perf_counter() + time_limit_s

    def spent() -> bool:
        return evaluations >= max_evaluations or time.perf_counter() >= t_end

    improved = True
    while improved and not spent():
        improved = False
        n = len(order)
        for i, length in itertools.product(range(n), range(1, max_segment + 1)):
            if i + length > n or spent():
                continue
            seg, rest = order[i:i + length], order[:i] + order[i + length:]
            for k in range(len(rest) + 1):
                if k == i:
                    continue
                for sg in ((seg, seg[::-1]) if length > 1 else (seg,)):
                    cand = rest[:k] + sg + rest[k:]
                    if feasible(cand) and not spent():
                        evaluations += 1
                        c = float(cost(cand))
                        if c < best - 1e-6:
                            best, order, improved = c, cand, True
                            break
                if improved:
                    break
            if improved:
                break
    return best, order


# ------------------------------------------------------------------------- oracle on an MDP
@dataclass(frozen=True)
class OracleSolution:
    """The full-knowledge plan of an MDP from its reset state."""

    ttl_m: float
    lower_bound_m: float
    chains: list[Chain]
    order: list[int]
    exact: bool
    solve_s: float
    preds: tuple[int, ...] = ()
    """Per chain (index into ``chains``), a bitmask of the chains that must come before it."""


SWAP_CHOICES_MAX = 16
"""Up to this many (which member of each swap pair is buffered) combinations are all solved
exactly when the problem is small enough for Held-Karp; beyond, the cheaper-detour member."""


def oracle_solution(mdp, time_limit_s: float | None = None) -> OracleSolution:
    """Optimal order for ``mdp`` from its start, knowing every object's true position.

    Swap pairs: one member goes to its buffer first. Which one is part of the optimum when the
    chains fit Held-Karp (every combination up to :data:`SWAP_CHOICES_MAX` is solved); else the
    member with the cheaper buffer detour. Blockers are moved before the objects they block.
    """
    t0 = time.perf_counter()
    pos, goals = mdp.start_positions, mdp.goals
    n = mdp.n
    done = mdp.start_done
    d = np.sqrt(((pos[None, :, :] - goals[:, None, :]) ** 2).sum(-1))
    occ = (d < mdp.block_radius[:, None]) & ~np.eye(n, dtype=bool) & ~done[None, :] & ~done[:, None]
    active = [i for i in range(n) if not done[i]]
    index_of = {i: k for k, i in enumerate(active)}
    pairs: list[tuple[int, int]] = []
    before: list[tuple[int, int]] = []  # (k, i): k leaves i's goal first
    for i in range(n):
        for k in np.flatnonzero(occ[i]):
            k = int(k)
            if occ[k, i]:
                if (k, i) not in pairs:
                    pairs.append((i, k))
            else:
                before.append((k, i))
    buffers: dict[int, tuple[float, float]] = {}
    detour: dict[int, float] = {}
    for a in {x for p in pairs for x in p}:
        buf = mdp.buffer_pos.get(a)
        if buf is None:
            buf = np.array(mdp.buffer_provider(a, goals[a], np.concatenate([np.delete(pos, a, 0), goals])))
        buffers[a] = tuple(buf)
        detour[a] = (mdp.metric(tuple(pos[a]), tuple(buf)) + mdp.metric(tuple(buf), tuple(goals[a]))
                     - mdp.metric(tuple(pos[a]), tuple(goals[a])))

    def build(first_of_pair):
        chains = [Chain(i, tuple(pos[i]), tuple(goals[i])) for i in active]
        preds: list[set[int]] = [set() for _ in chains]
        for (i, k), a in zip(pairs, first_of_pair):
            b = k if a == i else i
            first = index_of[a]
            chains[first] = Chain(a, tuple(pos[a]), buffers[a], to_buffer=True)
            chains.append(Chain(a, buffers[a], tuple(goals[a])))
            preds.append({first, index_of[b]})
            preds[index_of[b]].add(first)
        for k, i in before:
            preds[index_of[i]].add(index_of[k])
        return chains, chain_problem(mdp.agent_start, chains, mdp.metric, preds)

    default = [min(p, key=lambda a: detour[a]) for p in pairs]
    chains, problem = build(default)
    choices = [default]
    if problem.n <= HELD_KARP_MAX and 2 ** len(pairs) <= SWAP_CHOICES_MAX:
        choices = [list(c) for c in itertools.product(*pairs)]
    best = None
    for choice in choices:
        chains, problem = build(choice)
        try:
            ttl, order = solve(problem, time_limit_s)
        except PlanningStateError as exc:  # this choice's precedences form a cycle
            error = exc
            continue
        if best is None or ttl < best[0] - 1e-9:
            best = (ttl, order, chains, problem)
    if best is None:  # e.g. three objects each on the next one's goal: no swap pair to buffer
        raise error
    ttl, order, chains, problem = best
    return OracleSolution(ttl, assignment_lower_bound(problem), chains, order,
                          exact=problem.n <= HELD_KARP_MAX, solve_s=time.perf_counter() - t0, preds=problem.preds)


class OraclePlanner:
    """Executes the oracle's order. Privileged: built from the MDP itself; fully observed only."""

    name = "oracle"

    def __init__(self, mdp, time_limit_s: float | None = None, route_cost=None, refine_time_s: float | None = None):
        """``route_cost(legs)``, where given: the metres an executor really drives for pick-place
        legs ``[(src, dst), ...]`` in that order (e.g. with the stand points its skills pick at
        run time); the optimal order under ``mdp.metric`` is then refined under it
        (:func:`refine_order`), since a metric between points cannot say where the agent stands
        after each leg."""
        self.mdp = mdp
        self.time_limit_s = time_limit_s
        self.route_cost = route_cost
        self.refine_time_s = refine_time_s
        self.route_m: tuple[float, float] | None = None
        """(route cost of the metric-optimal order, of the refined order), when refined."""
        self._queue: list[PickPlace] = []

    def reset(self, seed: int | None = None) -> None:
        sol = oracle_solution(self.mdp, self.time_limit_s)
        if self.route_cost is not None and sol.chains:
            def cost(order):
                return self.route_cost([(sol.chains[j].src, sol.chains[j].dst) for j in order])

            before = float(cost(sol.order))
            after, order = refine_order(sol.order, cost, sol.preds, self.refine_time_s)
            self.route_m = (before, after)
            m, pos, ttl = self.mdp.metric, tuple(self.mdp.agent_start), 0.0
            for j in order:  # the refined order's cost under the metric, as ttl_m means
                c = sol.chains[j]
                ttl += m(pos, c.src) + m(c.src, c.dst)
                pos = c.dst
            sol = replace(sol, order=order, ttl_m=float(ttl))
        self.solution = sol
        self.plan: tuple[PickPlace, ...] = tuple(
            PickPlace(self.mdp.object_ids[sol.chains[j].object_index], "buffer" if sol.chains[j].to_buffer else "goal")
            for j in sol.order)
        """The optimal order of pick-places (buffer moves included), fixed at reset."""
        self._queue = list(self.plan)

    def act(self, state: PlanningState) -> PickPlace:
        if any(o.unseen for o in state.objects):
            raise PlanningStateError("OraclePlanner needs every object known; use oracle_solution() for its TTL")
        if not self._queue:
            raise PlanningStateError("OraclePlanner: plan exhausted before the episode ended")
        return self._queue.pop(0)
