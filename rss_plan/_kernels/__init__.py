"""The compiled kernels of rss_plan: the only package that imports numba.

Private. Public modules validate their input and call these pure array
functions; see each module's docstring:

- :mod:`.leg`: single-pose, single-leg pieces (rotations, the leg IK formula,
  rod rows, 6x6 elimination), inlined into every caller;
- :mod:`.ik`: batched inverse kinematics and crank-rod angles;
- :mod:`.fk`: the one FK Newton iteration and batched forward kinematics;
- :mod:`.zone`: the operating-zone column kernels;
- :mod:`.chain`: the streaming guard (FK along drive configurations);
- :mod:`.check`: the feasibility check's margins;
- :mod:`.spline`: rotation-spline evaluation.

Packed arrays are read through named column constants (``leg.LEG_*`` for
:attr:`rss_plan.geometry.Platform.legs`, ``zone.LC_*``), never bare numbers.

For whoever edits these files: numba caches each compiled function on disk
keyed by the timestamp of its own source file, and the kernels here inline
:mod:`.leg` and call :mod:`.fk`, reading their constants at compile time. A
cached caller therefore does not see an edit of ``leg.py`` or ``fk.py``
alone: delete the package's caches (``rss_plan/_kernels/__pycache__/*.nb[ci]``)
after such an edit.
"""
