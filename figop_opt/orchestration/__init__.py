"""The orchestration floor: what runs the solvers for a user, above the core, the
heuristics and the exact models, and below the command line.

- :mod:`~figop_opt.orchestration.solvers`: the registry of solvers by name, each
  imported when first run;
- :mod:`~figop_opt.orchestration.planning`: :func:`plan`, the planner-facing helper
  that runs a heuristic or the exact portfolio on a node-count rule;
- :mod:`~figop_opt.orchestration.sweep`: resumable sweeps of many runs, on this
  machine's cores or on a Dask cluster;
- :mod:`~figop_opt.orchestration.certify`: the certified gaps of heuristics over an
  instance set, built on the sweeps.

The world model (:mod:`figop_opt.world`) shares this floor: it runs the planners in
missions. Each of these modules is also importable by its shorter, earlier path
(``figop_opt.certify``, ``figop_opt.planning``, ``figop_opt.solvers``,
``figop_opt.sweep``), which re-exports its public names.
"""
