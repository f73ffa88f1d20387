"""Source for a child interpreter that counts the rss_plan kernels numba compiles (a cache load is none)."""

#: Put after ``import rss_plan`` in a child's program: ``compiled`` then lists every rss_plan kernel compiled.
COUNT_COMPILES = """
from numba.core import event

compiled = []


class Count(event.Listener):
    def on_start(self, e):
        if e.data["dispatcher"].py_func.__module__.startswith("rss_plan."):
            compiled.append(e.data["dispatcher"].py_func.__qualname__)

    def on_end(self, e):
        pass


event.register("numba:compile", Count())
"""
