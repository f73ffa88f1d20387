"""Design studies: geometry sweeps and multi-objective optimisation over the Table I parameters or a hobby
layout's.

- :mod:`~rss_plan.design.families`: the geometry families (paper Table I, the
  paired layout of :mod:`rss_plan.rigs.layouts`);
- :mod:`~rss_plan.design.space`: the design space (each parameter fixed, a
  range or a list) and its derived constraints;
- :mod:`~rss_plan.design.study`: study files (TOML);
- :mod:`~rss_plan.design.evaluate`: the metrics of one design (one table row);
- :mod:`~rss_plan.design.run`: running a study through an executor into a
  journal, with resume;
- :mod:`~rss_plan.design.executors`: in-process, local processes, and Dask
  (:class:`DaskExecutor`, the only user of ``distributed``);
- :mod:`~rss_plan.design.optimise`: NSGA-II (the only user of pymoo);
- :mod:`~rss_plan.design.table`: the table as Parquet and CSV (the only user
  of pandas);
- :mod:`~rss_plan.design.problem_files`: the best designs as problem files.

Importing this package imports none of dask, pymoo or pandas; they load when
a study uses them.
"""

from .evaluate import Design, DesignStatus, evaluate_design
from .executors import Executor, InProcessExecutor, ProcessExecutor, make_executor
from .pareto import pareto_front
from .run import StudyResult, run_study, study_designs
from .space import PARAMETERS, Constraints, DesignSpace, Parameter, ParameterKind
from .study import Objective, Study, load_study, study_from_dict

__all__ = [
    "PARAMETERS",
    "Parameter",
    "ParameterKind",
    "Constraints",
    "DesignSpace",
    "Objective",
    "Study",
    "load_study",
    "study_from_dict",
    "Design",
    "DesignStatus",
    "evaluate_design",
    "Executor",
    "InProcessExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "run_study",
    "study_designs",
    "StudyResult",
    "pareto_front",
]


def __getattr__(name):
    if name == "DaskExecutor":  # imports distributed: only when asked for
        from ._dask import DaskExecutor

        return DaskExecutor
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
