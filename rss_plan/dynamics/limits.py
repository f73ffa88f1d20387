"""Torque limits as one object: the dynamics model of the torques, their limits, the speed-torque line.

A planner that holds or reports drive torques takes one :class:`TorqueLimits` (``torque=``), validated
here, once, where it is made: the pairing rule (a torque limit needs a dynamics model, a no-load speed
needs a torque limit) is checked nowhere else. :data:`TORQUE_KEYWORDS` turns the keywords of earlier
releases (``dynamics=``, ``torque_limit=``, ``no_load_speed=``) into one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._lazy import KeywordAlias
from .model import DynamicsModel, no_load_speeds, torque_limits

__all__ = ["TorqueLimits", "TORQUE_KEYWORDS"]


@dataclass(frozen=True, eq=False)
class TorqueLimits:
    """Drive torques computed with a dynamics model, and optionally held within limits.

    Parameters
    ----------
    model : DynamicsModel
        Masses and inertias (:mod:`rss_plan.dynamics`) the torques come from.
    limit : array_like, shape (6,) or scalar, optional
        Torque limits [N·m] (:func:`~rss_plan.dynamics.torque_limits` converts kg·cm), positive and finite;
        with ``no_load_speed`` the stall torques. None: the torques are reported, not limited.
    no_load_speed : array_like, shape (6,) or scalar, optional
        No-load speeds [rad/s], positive and finite: each drive is held within its speed-torque line
        ``|tau| <= limit (1 - |omega| / no_load_speed)``. Needs ``limit``.

    Attributes
    ----------
    model : DynamicsModel
    limit : ndarray, shape (6,), or None
        Read-only [N·m].
    no_load_speed : ndarray, shape (6,), or None
        Read-only [rad/s].

    Raises
    ------
    ValueError
        A limit without a dynamics model, a no-load speed without a limit, or values that are not
        positive, finite numbers of shape () or (6,).
    TypeError
        A model that is not a :class:`~rss_plan.dynamics.DynamicsModel`.

    Examples
    --------
    >>> from rss_plan.dynamics import CrankBody, PayloadBody, RodBody
    >>> model = DynamicsModel(PayloadBody(1.0), CrankBody(0.02), RodBody(0.01))
    >>> t = TorqueLimits(model, 0.4, no_load_speed=6.0)
    >>> t.limit.tolist()[0], t.no_load_speed.shape, t.limited
    (0.4, (6,), True)
    >>> TorqueLimits(model, no_load_speed=6.0)
    Traceback (most recent call last):
    ...
    ValueError: a no-load speed is the speed-torque line of a torque limit: give the limit (stall torque)
    """

    model: DynamicsModel
    limit: np.ndarray | None = None
    no_load_speed: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.no_load_speed is not None and self.limit is None:
            raise ValueError(
                "a no-load speed is the speed-torque line of a torque limit: give the limit (stall torque)"
            )
        if self.model is None:
            what = "a torque limit needs" if self.limit is not None else "torques need"
            raise ValueError(f"{what} a dynamics model (DynamicsModel(...)): the masses of the torques")
        if not isinstance(self.model, DynamicsModel):
            raise TypeError(f"expected the model as a DynamicsModel, got {type(self.model).__name__}")
        if self.limit is not None:
            object.__setattr__(self, "limit", torque_limits(self.limit))
        if self.no_load_speed is not None:
            object.__setattr__(self, "no_load_speed", no_load_speeds(self.no_load_speed))

    @classmethod
    def given(cls, model=None, limit=None, no_load_speed=None) -> TorqueLimits | None:
        """The torque limits of the parts given (as above), None when none is.

        Examples
        --------
        >>> TorqueLimits.given() is None
        True
        """
        if model is None and limit is None and no_load_speed is None:
            return None
        return cls(model, limit, no_load_speed)

    @property
    def limited(self) -> bool:
        """The torques are held within a limit (not only reported)."""
        return self.limit is not None


def _from_keywords(dynamics=None, torque_limit=None, no_load_speed=None) -> TorqueLimits | None:
    return TorqueLimits.given(dynamics, torque_limit, no_load_speed)


#: ``dynamics=``, ``torque_limit=``, ``no_load_speed=`` of earlier releases
#: (for :func:`rss_plan._lazy.deprecated_keywords`).
TORQUE_KEYWORDS = KeywordAlias(
    ("dynamics", "torque_limit", "no_load_speed"),
    "torque",
    _from_keywords,
    "torque=TorqueLimits(model, limit, no_load_speed)",
)
