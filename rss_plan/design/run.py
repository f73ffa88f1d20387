"""Running a study: its designs through an executor, into a journal, into one table.

Every finished design is appended at once to the study's journal (JSON lines,
one row per line, keyed by design id, after a header line with the study's
fingerprint), so a study that is interrupted keeps what it finished and
``resume=True`` evaluates only the designs the journal lacks. The designs are
decided by the study alone (seeded samplers; NSGA-II asks for the same
offspring given the same rows), so the table, sorted by design id, is the
same whatever the executor, the number of workers, and how often the study
was interrupted; only the ``seconds`` column differs.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RSSPlanError
from .evaluate import Design, DesignStatus, columns
from .executors import Executor, InProcessExecutor
from .pareto import objective_matrix, pareto_front

__all__ = ["StudyResult", "Journal", "study_designs", "run_study"]

log = logging.getLogger(__name__)

_FORMAT = "rss_plan.design journal 1"


@dataclass(frozen=True, eq=False)
class StudyResult:
    """The rows of a study, sorted by design id, and how they were obtained.

    Attributes
    ----------
    study : Study
    rows : tuple of dict
        One per design (see :func:`rss_plan.design.evaluate.columns`).
    evaluated : int
        Designs evaluated by this run.
    reused : int
        Rows taken from the journal (``resume``).
    seconds : float
        Wall time of the run [s].
    executor : str
        Which executor ran it, and its workers.
    """

    study: object
    rows: tuple[dict, ...]
    evaluated: int
    reused: int
    seconds: float
    executor: str

    @property
    def front(self) -> np.ndarray:
        """Design ids on the Pareto front of the study's objectives (status ok only), shape (m,)."""
        F, valid = objective_matrix(self.rows, self.study.objectives)
        ids = np.array([r["design_id"] for r in self.rows], dtype=np.int64)
        mask = np.zeros(len(ids), dtype=bool)
        mask[valid] = pareto_front(F[valid])
        return ids[mask]

    def status_counts(self) -> dict[str, int]:
        """Number of rows per :class:`DesignStatus` value."""
        counts = {s.value: 0 for s in DesignStatus}
        for row in self.rows:
            counts[row["status"]] += 1
        return counts


#: Largest journal read on --resume [bytes].
MAX_JOURNAL_BYTES = 512 * 1024**2
#: JSON types a journal value of each column kind may have (None: a missing value).
_JSON_KINDS = {"int": (int,), "float": (int, float), "bool": (bool,), "str": (str,)}


class Journal:
    """The rows of a study on disk, appended one per finished design.

    Parameters
    ----------
    path : str or Path
        The JSON-lines file.
    study : Study
    resume : bool
        Continue an existing journal of the same study; without it an
        existing journal is an error (it may hold hours of work).

    Raises
    ------
    RSSPlanError
        The journal exists and ``resume`` is False, or it belongs to another
        study (another fingerprint) or is not a journal.
    """

    def __init__(self, path: str | Path, study, resume: bool = False):
        self.path = Path(path)
        self.rows: dict[int, dict] = {}
        self._kinds = {c.name: c.kind for c in columns(study)}
        if self.path.exists() and self.path.stat().st_size > 0:
            if not resume:
                raise RSSPlanError(
                    f"{self.path}: a journal of an earlier run exists; resume it (--resume) or remove it"
                )
            self._read(study)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            header = {"format": _FORMAT, "study": study.name, "fingerprint": study.fingerprint}
            self.path.write_text(json.dumps(header) + "\n", encoding="utf-8")
        self._file = self.path.open("a", encoding="utf-8")

    def _read(self, study) -> None:
        size = self.path.stat().st_size
        if size > MAX_JOURNAL_BYTES:
            raise RSSPlanError(
                f"{self.path}: a journal of {size} bytes, more than the {MAX_JOURNAL_BYTES} one may have"
            )
        data = self.path.read_bytes()
        try:
            lines = data.decode("utf-8").splitlines()
        except UnicodeDecodeError as exc:
            raise RSSPlanError(
                f"{self.path}: not a design study journal (not UTF-8 text at byte {exc.start})"
            ) from None
        try:
            header = json.loads(lines[0])
        except (json.JSONDecodeError, IndexError):
            header = {}
        if not isinstance(header, dict) or header.get("format") != _FORMAT:
            raise RSSPlanError(f"{self.path}: not a design study journal")
        if header.get("fingerprint") != study.fingerprint:
            raise RSSPlanError(
                f"{self.path}: the journal belongs to another study (fingerprint {header.get('fingerprint')},"
                f" this study {study.fingerprint}); remove it or give another --out"
            )
        for number, line in enumerate(lines[1:], start=2):
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                if number == len(lines) and not data.endswith(b"\n"):
                    # the last line, cut by the interruption: drop it from the file too
                    log.warning("%s: dropping a truncated last line", self.path)
                    with self.path.open("r+b") as f:
                        f.truncate(data.rfind(b"\n") + 1)
                    continue
                raise RSSPlanError(f"{self.path}: line {number} is not JSON") from None
            why = self._bad_row(row)
            if why:
                raise RSSPlanError(
                    f"{self.path}: line {number}: not a row of this study ({why}); remove the journal or "
                    "give another --out"
                )
            self.rows.setdefault(int(row["design_id"]), self._restore(row))

    def _bad_row(self, row: object) -> str | None:
        """Why a journal line is not a row of this study's columns (None when it is)."""
        if not isinstance(row, dict):
            return f"a {type(row).__name__}, not an object"
        ident = row.get("design_id")
        if isinstance(ident, bool) or not isinstance(ident, int) or ident < 0:
            return f"design_id must be a whole number >= 0, got {str(ident)[:40]!r}"
        for key, value in row.items():
            kind = self._kinds.get(key)
            if kind is None:
                return f"unknown column {key[:40]!r}"
            allowed = _JSON_KINDS[kind]
            if value is not None and (
                not isinstance(value, allowed) or (kind != "bool" and isinstance(value, bool))
            ):
                return f"column {key!r} must be {kind}, got {str(value)[:40]!r}"
        return None

    def _restore(self, row: dict) -> dict:
        return {k: math.nan if v is None and self._kinds.get(k) == "float" else v for k, v in row.items()}

    def append(self, row: dict) -> None:
        """Write one finished design (flushed at once); a design already in the journal is skipped."""
        key = int(row["design_id"])
        if key in self.rows:
            return
        clean = {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in row.items()}
        self._file.write(json.dumps(clean, allow_nan=False) + "\n")
        self._file.flush()
        self.rows[key] = self._restore(clean)

    def close(self) -> None:
        self._file.close()


def study_designs(study) -> list[Design]:
    """The designs of a sweep study in id order (the family's baseline, when asked, is design 0).

    Parameters
    ----------
    study : Study
        A study whose method is ``grid``, ``lhs`` or ``sobol``.

    Returns
    -------
    list of Design

    Raises
    ------
    ValueError
        An NSGA-II study (its designs depend on the rows).

    Examples
    --------
    >>> from rss_plan.design.study import study_from_dict
    >>> s = study_from_dict({"design": {"method": "grid", "levels": 3, "parameters": {"l1": [60, 76]}}})
    >>> [d.parameters[6] for d in study_designs(s)]
    [68.0, 60.0, 68.0, 76.0]
    """
    if study.method == "nsga2":
        raise ValueError("the designs of an NSGA-II study depend on its rows; run it with run_study")
    params = study.space.sample(study.method, study.samples, study.seed, study.levels)
    if study.baseline:
        params = np.vstack([study.space.family.baseline_design(), params])
    return [Design(i, tuple(float(v) for v in p)) for i, p in enumerate(params)]


def run_study(
    study,
    *,
    executor: Executor | None = None,
    journal: str | Path | None = None,
    resume: bool = False,
    progress: bool = False,
    on_row: Callable[[dict], None] | None = None,
) -> StudyResult:
    """Evaluate every design of a study.

    Parameters
    ----------
    study : Study
    executor : Executor, optional
        Default :class:`InProcessExecutor`. Not closed here.
    journal : str or Path, optional
        JSON-lines file that every finished row is appended to.
    resume : bool
        Continue the journal: designs already in it are not evaluated again.
    progress : bool
        A progress bar on stderr (rate and time left).
    on_row : callable, optional
        Called with each newly evaluated row, after it is in the journal.

    Returns
    -------
    StudyResult

    Raises
    ------
    RSSPlanError
        A journal that exists without ``resume`` or belongs to another study,
        or a resumed NSGA-II journal whose designs differ from this run's.

    Examples
    --------
    >>> from rss_plan.design.study import study_from_dict
    >>> s = study_from_dict({"design": {"method": "lhs", "samples": 2, "parameters": {"l2": [160, 176]},
    ...                      "dexterity_points": 10},
    ...                      "workspace": {"x": [-20, 20], "y": [-20, 20], "z": [230, 270], "step": 10.0}})
    >>> r = run_study(s)
    >>> [row["design_id"] for row in r.rows], r.evaluated, r.status_counts()["ok"]
    ([0, 1, 2], 3, 3)
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    executor = executor or InProcessExecutor()
    book = Journal(journal, study, resume) if journal is not None else None
    done: dict[int, dict] = dict(book.rows) if book is not None else {}
    reused = len(done)
    total = (study.population * study.generations + study.baseline) if study.method == "nsga2" else None
    designs = None if study.method == "nsga2" else study_designs(study)
    known = range(total) if designs is None else {d.design_id for d in designs}
    foreign = sorted(k for k in done if k not in known)
    if foreign:  # a row of the journal (edited, or of another study version) that this run has no design for
        book.close()
        raise RSSPlanError(
            f"{journal}: design {foreign[0]} is not a design of this study ({len(known)} designs); remove the"
            " journal or give another --out"
        )
    evaluated = 0
    bar = tqdm(
        total=total if designs is None else len(designs),
        unit=" designs",
        desc=study.name,
        file=sys.stderr,
        disable=not progress,
        smoothing=0.1,
        dynamic_ncols=True,
    )

    def evaluate(batch: Iterable[Design]) -> dict[int, dict]:
        nonlocal evaluated
        batch = list(batch)
        out = {}
        for d in batch:
            if d.design_id in done:
                _check_same(done[d.design_id], d, book, study.space.names)
                out[d.design_id] = done[d.design_id]
        bar.update(len(out))
        for row in executor.map(study, [d for d in batch if d.design_id not in done]):
            if book is not None:
                book.append(row)
                row = book.rows[int(row["design_id"])]
            done[row["design_id"]] = out[row["design_id"]] = row
            evaluated += 1
            bar.update(1)
            if on_row is not None:
                on_row(row)
        return out

    try:
        if designs is not None:
            evaluate(designs)
        else:
            from .optimise import optimise

            optimise(study, evaluate)
    finally:
        bar.close()
        if book is not None:
            book.close()
    rows = tuple(done[k] for k in sorted(done))
    seconds = time.perf_counter() - t0
    log.info(
        "study %s: %d designs (%d evaluated, %d from the journal) in %.1f s",
        study.name,
        len(rows),
        evaluated,
        len(rows) - evaluated,
        seconds,
    )
    return StudyResult(
        study,
        rows,
        evaluated,
        min(reused, len(rows)),
        seconds,
        f"{executor.name} ({executor.workers} workers)",
    )


def _check_same(row: dict, design: Design, book, names) -> None:
    stored = [row.get(p) for p in names]
    if stored != [float(v) for v in design.parameters] or row["generation"] != design.generation:
        where = book.path if book is not None else "the journal"
        raise RSSPlanError(
            f"{where}: design {design.design_id} has other parameters than this run asks for; "
            "the journal was written by another version of the study"
        )
