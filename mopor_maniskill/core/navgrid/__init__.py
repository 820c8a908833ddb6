"""Navigation maps: the 2D occupancy grid ``M2D`` and geodesic distances on it.

``M2D`` is a top-down boolean grid (row = y, column = x) with its origin at the world
position of the lower-left corner of cell ``(0, 0)`` and square cells of ``resolution_m``.
It holds the raw obstacles and, derived from them, the *inflated* grid: the cells where the
robot's centre may not be, i.e. those whose centre lies within ``agent_radius_m`` of an
occupied cell's square. Build it from an :class:`~mopor_maniskill.core.episode.EpisodeSpec`
(walls, doorways, receptacle footprints) or from world points such as back-projected depth
(an obstacle height band keeps furniture and walls, drops the floor and the ceiling).

:class:`Geodesics` answers shortest-path questions on the inflated grid. A path is a polyline
whose inner vertices sit at *convex corners* of the free space (a free cell with a blocked
diagonal neighbour and both cells beside that diagonal free), just inside the free cell next
to the blocked cell's corner. Every segment is checked against every cell it touches (its
closed supercover: passing exactly through a cell corner counts), so a robot following the
waypoints in straight lines never enters a blocked cell. The corner visibility graph is built
once per map; a query adds the query points, links each to the corners it sees, and runs one
Dijkstra per source. Shortest paths in this graph are taut ("string-pulled"), so they have
few waypoints, and a distance is the Euclidean length of a real collision-free polyline, not
a count of grid moves: on simple maps (open room, box, doorway; 5 cm cells) it is 0.2% longer
than the true continuous shortest path on average and at most 2.6% (6 cm), where 8-connected
Dijkstra is 5-6% longer on average and up to 11% (``benchmarks/geodesic_speed.py``). Between
cell centres it is never longer than the 8-connected grid distance.

Clearance: a free cell's centre is at least ``agent_radius_m`` from every occupied cell, so
any point of a free cell, and hence of a path, is at least ``agent_radius_m - resolution_m /
sqrt(2)`` from one.

Points that fall on a blocked cell (an object on a table, a receptacle's centre) are
*approached*: snapped to the nearest free cell within ``max_snap_m``, preferring the largest
free component (the apartment floor) over small pockets; the snapped point is reported.
Unreachable targets give ``inf`` distances or a :class:`PathResult` with a reason (or
:class:`NoPathError` from :meth:`Geodesics.shortest_path`), never a hang.

Modules: :mod:`.grid` (``M2D``, ``Footprint``), :mod:`.raster` (rasterising shapes onto a grid
frame), :mod:`.raycast` (cells a segment touches, line of sight), :mod:`.geodesics`
(``Geodesics``, ``Approach``, ``PathResult``, ``NoPathError``, ``GeodesicDistance``),
:mod:`.errors` (``NavGridError``) and
:mod:`.random_maps` (random obstacle maps for tests and benchmarks only; import it from there).
"""

from .errors import NavGridError
from .geodesics import (
    DEFAULT_MAX_SNAP_M,
    Approach,
    GeodesicDistance,
    Geodesics,
    NoPathError,
    PathResult,
    distance_matrix,
)
from .grid import DEFAULT_AGENT_RADIUS_M, DEFAULT_BAND_M, DEFAULT_RESOLUTION_M, M2D, Footprint
from .raycast import segment_cells, segments_clear

__all__ = [
    "DEFAULT_AGENT_RADIUS_M",
    "DEFAULT_BAND_M",
    "DEFAULT_MAX_SNAP_M",
    "DEFAULT_RESOLUTION_M",
    "M2D",
    "Approach",
    "Footprint",
    "GeodesicDistance",
    "Geodesics",
    "NavGridError",
    "NoPathError",
    "PathResult",
    "distance_matrix",
    "segment_cells",
    "segments_clear",
]
