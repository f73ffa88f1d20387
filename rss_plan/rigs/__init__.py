"""Platforms built from hardware descriptions: servo shafts and horns (:mod:`.horns`), the layouts and
presets of published rigs (:mod:`.layouts`), and the rig as drawn (:mod:`.scene`).

Each builds a :class:`rss_plan.platform.Platform` (and its drive map); none plans a motion.
"""

from __future__ import annotations

from .._lazy import lazy_names

__all__ = ["platform_from_horns", "paired_layout", "PRESETS"]

__getattr__, __dir__ = lazy_names(
    __name__, {"platform_from_horns": ".horns", "paired_layout": ".layouts", "PRESETS": ".layouts"}
)
