"""The compiled kernels of rss_plan: the only package that imports numba.

Private. Public modules validate their input and call these pure array
functions; see each module's docstring:

- :mod:`.leg`: single-pose, single-leg pieces (rotations, the leg IK formula,
  rod rows, 6x6 elimination), inlined into every caller;
- :mod:`.ik`, :mod:`.fk`: batched inverse and forward kinematics;
- :mod:`.zone`: the operating-zone column kernels;
- :mod:`.chain`: the streaming guard (FK along drive configurations);
- :mod:`.check`: the feasibility check's margins;
- :mod:`.spline`: rotation-spline evaluation.
"""
