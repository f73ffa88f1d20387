"""Task paths: platform poses along a path parameter s, with exact s-derivatives.

Every planner takes a :class:`TaskPath` (the protocol in :mod:`.base`); the
shipped kinds are the analytic :class:`HelixPath` (the paper's eq. 9),
:class:`LinePath` and :class:`CirclePath` (:mod:`.analytic`), the
:class:`WaypointPath` through waypoints (:mod:`.waypoints`) and the
:class:`ExpressionPath` of expressions in s (:mod:`.expression`, on the safe
parser and symbolic differentiator of :mod:`.symbolic`). The ``[path]`` table
of a problem file is read by :mod:`rss_plan.problem.path`.
"""

from .analytic import CirclePath, HelixPath, LinePath
from .base import PATH_KINDS, BasePath, PathKind, PathSample, Poses, TaskPath
from .expression import Expression, ExpressionError, ExpressionPath
from .relative import HomeFramePath, poses_from_home
from .waypoints import WaypointPath

__all__ = [
    "PathSample",
    "Poses",
    "TaskPath",
    "BasePath",
    "PathKind",
    "PATH_KINDS",
    "HelixPath",
    "LinePath",
    "CirclePath",
    "ExpressionPath",
    "Expression",
    "ExpressionError",
    "WaypointPath",
    "HomeFramePath",
    "poses_from_home",
]
