"""Multi-objective optimisation of a design with NSGA-II: the only module of rss_plan that imports pymoo.

pymoo's NSGA-II runs in ask-and-tell form over the unit cube of the free
parameters (decoded by :meth:`rss_plan.design.space.DesignSpace.decode`): each
generation's offspring are evaluated through the study's executor as one
batch of designs with consecutive ids. A design whose status is not ok, or
whose objectives are not finite, is infeasible for the optimiser (one
inequality constraint, violated), so the survivors are ranked among the
designs that work. The run is seeded by the study, so the same rows give the
same offspring: a resumed study asks for the designs its journal holds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.evaluator import Evaluator
from pymoo.core.problem import Problem
from pymoo.problems.static import StaticProblem

from .evaluate import Design
from .pareto import objective_matrix

__all__ = ["optimise"]

#: Objective value given to designs that do not work (they are also marked infeasible).
_PENALTY = 1e30


def optimise(study, evaluate: Callable[[list[Design]], dict[int, dict]]) -> int:
    """Run NSGA-II over the study's space; returns the number of designs asked for.

    Parameters
    ----------
    study : Study
        ``method = "nsga2"``; its ``population``, ``generations``, ``seed``
        and ``objectives`` are used.
    evaluate : callable
        Takes a batch of designs and returns their rows by design id (as
        :func:`rss_plan.design.run.run_study` does, through its executor and
        journal).

    Returns
    -------
    int

    Raises
    ------
    ValueError
        A space without free parameters.
    """
    space = study.space
    if space.dimension == 0:
        raise ValueError("NSGA-II needs at least one free parameter in [design.parameters]")
    problem = Problem(n_var=space.dimension, n_obj=len(study.objectives), n_ieq_constr=1, xl=0.0, xu=1.0)
    algorithm = NSGA2(pop_size=study.population, eliminate_duplicates=True)
    algorithm.setup(problem, termination=("n_gen", study.generations), seed=study.seed, verbose=False)
    next_id = 0
    if study.baseline:
        evaluate([Design(0, tuple(float(v) for v in space.family.baseline_design()), -1)])
        next_id = 1
    generation = 0
    while algorithm.has_next():
        population = algorithm.ask()
        params = space.decode(population.get("X"))
        batch = [Design(next_id + i, tuple(float(v) for v in p), generation) for i, p in enumerate(params)]
        rows = evaluate(batch)
        F, valid = objective_matrix([rows[d.design_id] for d in batch], study.objectives)
        F[~valid] = _PENALTY
        G = np.where(valid, -1.0, 1.0)[:, None]
        Evaluator().eval(StaticProblem(problem, F=F, G=G), population)
        algorithm.tell(infills=population)
        next_id += len(batch)
        generation += 1
    return next_id
