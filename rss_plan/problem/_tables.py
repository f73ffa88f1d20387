"""Old name of :mod:`rss_plan.problem.tables`, kept while ``problem/path.py`` still imports it from here."""

from .tables import TableReader

__all__ = ["TableReader"]
