"""Property (issue 10): no run anywhere reports "converged" with a failing certificate.

Random closed meshes (boxes, spheres, cylinders, rotated at random) pressed together at faces,
edges, corners and rims by up to 3 mean edge lengths (dynnet.testing.sharp_scenes), run on each
engine: whatever the status, ``converged`` holds exactly when the solver's own test held and the
certificate passed, the certificate recomputed from the saved state agrees with the run's, and a
converged state has no vertex inside and no edge crossing by the independent checks of
dynnet.testing.checks as well.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, Phase, given, settings

import dynnet
from dynnet.errors import InputError
from dynnet.solve.scheduler import STATUSES
from dynnet.testing import certificate_of, checks, sharp_scenes, state_from_run

SCENES = sharp_scenes(depth=(0.1, 3.0), cells=(4, 7), max_nodes=700)


def _judged(scene, engine: str):
    net = scene.network()
    try:
        result = dynnet.run(net, engine=engine, max_rounds=600)
    except InputError as error:  # refused at once: say why, and that it is a refusal
        assert "wholly inside" in str(error) or "both are fixed" in str(error), str(error)
        return None
    assert result.status in STATUSES
    certificate = result.certificate
    assert result.converged == (result.status == "converged")
    if result.converged:
        assert certificate.passed, f"{scene}\n{certificate}"
    if result.status == "uncertified":
        assert not certificate.passed and certificate.failed()
    again = certificate_of(state_from_run(result), result.eps1, result.eps2)
    assert again.passed == certificate.passed, f"{scene}\n{certificate}\n{again}"
    return result


@pytest.mark.parametrize("engine", ["vectorized", "direct"])
@settings(max_examples=4, phases=(Phase.explicit, Phase.reuse, Phase.generate),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])  # fmt: skip
@given(scene=SCENES)
def test_converged_implies_certified(engine, scene):
    result = _judged(scene, engine)
    if result is not None and result.converged:
        state = state_from_run(result)
        inside = checks.no_vertex_inside(state, tolerance=result.eps1)
        crossings = checks.surface_crossings(state)
        assert inside.ok, f"{scene}\n{inside}"
        assert crossings.value == 0, f"{scene}\n{crossings}"


@settings(max_examples=2, phases=(Phase.explicit, Phase.reuse, Phase.generate),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])  # fmt: skip
@given(scene=sharp_scenes(depth=(0.1, 1.0), cells=(3, 4), max_nodes=200))
def test_converged_implies_certified_on_the_object_engine(scene):
    _judged(scene, "object")
