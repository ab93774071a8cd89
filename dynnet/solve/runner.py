"""``dynnet.run``: one entry for every way of solving a network (sections 2.9-2.12).

It picks the solver: the synchronous rounds of :class:`~dynnet.solve.scheduler.Scheduler` (engines
"object" and "vectorized"), the converging mode's equilibrium solved directly
(:func:`dynnet.solve.direct.solve_equilibrium`, engine "direct"), or one of them by size and setup
(engine "auto", :func:`dynnet.solve.direct.choose_engine`). It sits above both: the scheduler and
the direct solver share their result types (:mod:`dynnet.solve.records`) and measures
(:mod:`dynnet.solve.measures`) and never import each other.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from dynnet.collision.base import Detector
from dynnet.errors import require
from dynnet.network import DynamicNetwork
from dynnet.solve import direct
from dynnet.solve.measures import check_callback
from dynnet.solve.records import STALL_ROUNDS, RoundRecord, RunResult
from dynnet.solve.scheduler import Scheduler


def run(
    network: DynamicNetwork,
    detector: Detector | Callable | None = None,
    *,
    mode: str = "converging",
    options: Mapping | None = None,
    alpha: float | None = None,
    gamma: float = 0.1,
    beta: float = 0.0,
    eps1: float | None = None,
    eps2: float | None = None,
    max_rounds: int = 1000,
    engine: str = "object",
    callback: Callable[[RoundRecord], None] | None = None,
    trace=None,
    stall_rounds: int | None = STALL_ROUNDS,
) -> RunResult:
    """Run the dynamic network until it terminates (sections 2.9-2.12), then certify the result.

    Parameters
    ----------
    network : DynamicNetwork
    detector : Detector or callable, optional
        ``detector(positions, topology) -> Correspondences``, or a plain ``Cv(positions) ->
        {vertex: corresponding vertices}`` function (wrapped in :class:`FunctionDetector`).
        Default: the mode's (closest surface points with a contact band for "converging",
        nearest penetrating vertices for "paper").
    mode : {"converging", "paper"}
        The literal formalism, or the formulation that converges (:mod:`dynnet.solve.modes`).
    options : mapping, optional
        Individual options overriding the mode's (see :data:`dynnet.solve.modes.OPTIONS`).
    alpha : float, optional
        A constant step size. Without it: the paper's ``gamma ** (beta * chi3 + 1)`` in mode
        "paper", a step from the network's spectrum in mode "converging".
    gamma, beta : float
        The schedule of section 2.9; the defaults give the paper's constant 0.1.
    eps1, eps2 : float, optional
        Termination thresholds on the penetration and the force (section 2.12); by default 1 %
        of the mean internal edge length and ``1e-3 * min(k) * mean edge length``.
    max_rounds : int
        The limit on ``chi3`` the paper mentions (section 2.12).
    engine : {"object", "vectorized", "direct", "auto"}
        Node-by-node over the graph (inspectable), or whole arrays (fast); same results. Or the
        equilibrium solved directly (a sparse factorisation with an active set of contacts). Or
        "auto": the direct solver where it applies and was measured faster, else the vectorised
        rounds (:func:`dynnet.solve.direct.choose_engine`); ``result.engine`` is the one that ran
        and ``result.settings["engine_choice"]`` says why.
    callback : callable, optional
        Called with each :class:`RoundRecord` (progress reporting).
    trace : dynnet.files.trace.Trace, optional
        Records the state of chosen nodes every round (``result.trace``); not with "direct".
    stall_rounds : int or None
        End as ``"stalled"`` when the residual (the larger of penetration / eps1 and force /
        eps2) has not fallen by 1 % below its best for this many rounds (None: never).

    Returns
    -------
    RunResult
        ``status`` ``"converged"`` only when the termination test held and the certificate
        (:func:`dynnet.certificate.certify`, ``result.certificate``) passed; ``"uncertified"``
        when the first held and the second did not.

    Raises
    ------
    InputError
        For a scene no round can resolve (:func:`refuse_unresolvable`): fixed nodes overlapping
        fixed nodes, or a body wholly inside another.

    Notes
    -----
    The final state is in ``network`` (``network.node(i)``) and ``result.network``.
    ``engine="direct"`` solves the converging mode's equilibrium directly instead of running
    rounds (:func:`dynnet.solve.direct.solve_equilibrium`; ``alpha``, ``gamma``, ``beta`` do not
    apply).
    """
    check_callback(callback)
    if engine == "auto":
        needs = "a trace" if trace is not None else None
        if alpha is not None:
            needs = "a step size (alpha)"
        choice = direct.choose_engine(
            network, detector, mode=mode, options=options, rounds_for=needs
        )
        arguments = dict(mode=mode, options=options, alpha=alpha, gamma=gamma, beta=beta,
                         eps1=eps1, eps2=eps2, max_rounds=max_rounds, callback=callback,
                         trace=trace, stall_rounds=stall_rounds)  # fmt: skip
        result = run(network, detector, engine=choice.engine, **arguments)
        if choice.engine == "direct" and not result.converged:
            choice = choice.fallen_back(result)
            result = run(network, detector, engine=choice.engine, **arguments)
        result.settings["engine_choice"] = choice.as_dict()
        return result
    if engine == "direct":
        require(isinstance(max_rounds, int) and not isinstance(max_rounds, bool)
                and max_rounds >= 0, "max_rounds", max_rounds, "must be an int >= 0")  # fmt: skip

        require(mode == "converging", "mode", mode,
                "engine='direct' solves the converging mode's equilibrium")  # fmt: skip
        require(trace is None, "trace", trace, "engine='direct' runs no rounds to trace")
        return direct.solve_equilibrium(network, detector, options=options, eps1=eps1, eps2=eps2,
                                 max_iterations=max(1, max_rounds), callback=callback)  # fmt: skip
    scheduler = Scheduler(
        network, detector, mode=mode, options=options, alpha=alpha, gamma=gamma, beta=beta,
        eps1=eps1, eps2=eps2, max_rounds=max_rounds, engine=engine, trace=trace,
        stall_rounds=stall_rounds,
    )  # fmt: skip
    return scheduler.run(callback)
