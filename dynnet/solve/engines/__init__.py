"""Engines: who computes a round's per-node and per-edge steps (the scheduler runs the rounds)."""

#: the engines of the rounds by name, each ``(module, class)``: imported when a scheduler uses one
ROUND_ENGINES = {
    "object": ("dynnet.solve.engines.object", "ObjectEngine"),
    "vectorized": ("dynnet.solve.engines.vectorized", "VectorizedEngine"),
}
#: the vectorised engine with coarse networks correcting its rounds (``options.levels > 1``)
MULTILEVEL_ENGINE = ("dynnet.solve.engines.multilevel", "MultilevelEngine")
#: what :func:`dynnet.run`'s ``engine`` takes: the round engines, "direct" (no rounds: the
#: equilibrium solved directly, :func:`dynnet.solve.direct.solve_equilibrium`) and "auto" (one of
#: them, chosen by :func:`dynnet.solve.direct.choose_engine`)
ENGINE_NAMES = (*ROUND_ENGINES, "direct", "auto")
