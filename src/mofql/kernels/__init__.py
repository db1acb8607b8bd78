"""The compiled learning step (numba): what one environment step of MOFQL or FQL computes.

The Python side (:mod:`mofql.agents`) owns the agents, configs, spaces, the episode loop and
persistence; it hands this layer named bundles of arrays and calls one kernel per step (or one
per episode where the environment offers compiled dynamics). Where each part lives:

- :mod:`~mofql.kernels.bundles`: the data model, the bundles the step reads and writes
  (rule grid, Q-table, firing, draws, hyper-parameters, scratch) and the one ``StepState``
  that holds them;
- :mod:`~mofql.kernels.variants`: the variant codes (selector, targets, pairing, pruning,
  TD error) fixed when the step is compiled, and ``by_variants``, a kernel chosen by them;
- :mod:`~mofql.kernels.step`: ``mofql_step`` and ``fql_step``, one step of Algorithm 1 and of
  FQL (fire, targets, update, select, output);
- :mod:`~mofql.kernels.selectors`: action selection, one kernel per selector and its table;
- :mod:`~mofql.kernels.qtable`: reading the Q-table, a rule's union, G*_l (20), the global
  Q-functions (22) and the whole-front TD targets;
- :mod:`~mofql.kernels.update`: the TD update (25)-(26) of one Q-set, ND and pruning, the
  general path and the fast two-objective path;
- :mod:`~mofql.kernels.episode`: a whole training episode in compiled code, over the compiled
  dynamics an environment offers (:mod:`mofql.agents.environment`).

The Pareto-set math the kernels use is in :mod:`mofql.pareto`, the fuzzy firing in
:mod:`mofql.fuzzy.kernels`.
"""
