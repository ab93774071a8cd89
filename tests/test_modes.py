"""Modes and options: validation, and what single options change."""

import numpy as np
import pytest

import dynnet
from dynnet.errors import InputError
from dynnet.meshes import paper_scene
from dynnet.solve.modes import MODES, OPTIONS, resolve
from dynnet.testing import check_all, sphere_into_box, surface_crossings, two_boxes


def test_every_mode_sets_every_option():
    for mode, values in MODES.items():
        assert set(values) == set(OPTIONS), mode
        assert resolve(mode) == values


@pytest.mark.parametrize(
    "mode, options, words",
    [
        ("converge", None, "did you mean 'converging'"),
        ("paper", {"splitt": "conserving"}, "did you mean 'split'"),
        ("paper", {"split": "evenly"}, "options.split = 'evenly'"),
        ("converging", {"band": -1.0}, "options.band = -1.0"),
        ("converging", {"momentum": "fast"}, "options.momentum"),
        ("paper", {"contact": "force"}, "needs options.correspondence = 'surface'"),
        ("paper", {"margin": 0.1}, "options.margin > 0 needs"),
    ],
)
def test_bad_modes_and_options_are_refused_with_the_rule(mode, options, words):
    with pytest.raises(InputError, match=words):
        resolve(mode, options)


def test_momentum_of_one_is_refused():
    net = dynnet.DynamicNetwork.from_meshes(two_boxes())
    with pytest.raises(InputError, match="momentum must be < 1"):
        dynnet.Scheduler(net, options={"momentum": 1.0})


def test_force_contact_refuses_vertex_correspondences():
    net = dynnet.DynamicNetwork.from_meshes(two_boxes())
    with pytest.raises(InputError, match="surface normals"):
        dynnet.run(net, lambda x: {}, max_rounds=2)


def test_constant_alpha_above_the_stability_limit_warns():
    net = dynnet.DynamicNetwork.from_meshes(two_boxes())
    with pytest.warns(dynnet.solve.scheduler.StabilityWarning, match="stability limit"):
        dynnet.Scheduler(net, alpha=10.0)


@pytest.mark.parametrize("scene, margin", [(sphere_into_box, 0.05), (two_boxes, 0.1),
                                           (two_boxes, None)])  # fmt: skip
def test_margin_holds_contacts_outside_and_removes_crossings(scene, margin):
    """With a margin (None: the converging mode's default, 0.1) the contact vertices settle that
    far outside the other surface: no edge crosses a face, while without it (margin 0) the
    solver's own test holds but the contact leaves crossings, which the certificate refuses
    ("uncertified"). The checker holds the contacts to that gap."""
    plain = dynnet.run(dynnet.DynamicNetwork.from_meshes(scene()), engine="vectorized",
                       options={"margin": 0.0})  # fmt: skip
    net = dynnet.DynamicNetwork.from_meshes(scene())
    options = None if margin is None else {"margin": margin}
    held = dynnet.run(net, engine="vectorized", options=options)
    assert plain.status == "uncertified" and held.converged
    assert plain.certificate.failed()[0].name == "edge_crossings"
    assert surface_crossings(plain).value > 0
    assert surface_crossings(held).value == 0
    margin = (0.1 if margin is None else margin) * net.mean_edge_length()
    gaps = [n.contact.gap for n in net.nodes if n.contact is not None and n.contact.force > 0]
    assert gaps and np.allclose(gaps, margin, atol=0.1 * margin)
    report = check_all(held)
    assert report.ok and report["contacts_closed"].applicable, str(report)


def test_the_converging_margin_is_the_force_contacts():
    """The converging mode holds contacts 0.1 L apart; switched to the transmitted contact it has
    none (a margin is a target gap for contact forces), unless one is asked for: refused."""
    assert resolve("converging")["margin"] == 0.1
    assert resolve("converging", {"contact": "transmitted"})["margin"] == 0.0
    with pytest.raises(InputError, match="options.margin > 0 needs"):
        resolve("converging", {"contact": "transmitted", "margin": 0.1})


def test_paper_mode_reports_divergence_honestly_on_the_paper_scene():
    """alpha = 0.1 is past the stability limit of the paper's own scene (paper-findings 4):
    the run stops as 'diverged', never with NaN in the state."""
    net = dynnet.DynamicNetwork.from_meshes(paper_scene())
    with pytest.warns(dynnet.solve.scheduler.StabilityWarning):
        result = dynnet.run(
            net,
            mode="paper",
            options={"step": "auto"},
            alpha=0.1,
            engine="vectorized",
            max_rounds=400,
        )
    assert result.status == "diverged" and not result.converged
    assert np.isfinite(net.positions()).all()
    assert result.rounds < 400


@pytest.mark.parametrize("engine", ["object", "vectorized"])
@pytest.mark.parametrize("mode", ["paper", "converging"])
def test_a_second_run_on_the_same_network_starts_from_rest_and_repeats_the_first(engine, mode):
    """Every run starts at section 2.10's initial state, whatever an earlier run on the same
    network left in its nodes (momentum included): the two runs are bit-identical."""
    net = dynnet.DynamicNetwork.from_meshes(two_boxes(divisions=2))
    first = dynnet.run(net, engine=engine, mode=mode, max_rounds=25)
    after_first = net.positions()
    second = dynnet.run(net, engine=engine, mode=mode, max_rounds=25)
    assert second.rounds == first.rounds > 0
    assert [r.max_force_all for r in second.history] == [r.max_force_all for r in first.history]
    np.testing.assert_array_equal(net.positions(), after_first)
