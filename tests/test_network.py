"""Building a DynamicNetwork: the graph it makes and the input it refuses."""

import networkx as nx
import numpy as np
import pytest

from dynnet import DynamicNetwork, InputError, Material

P4 = [[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [1.5, 0, 0]]


def four(**kwargs):
    args = dict(
        rest_positions=P4,
        object_index=[0, 0, 1, 1],
        status=[0, 1, 1, 0],
        internal_edges=[[0, 1], [2, 3]],
        materials=Material(1.0),
    )
    args.update(kwargs)
    return DynamicNetwork.from_arrays(**args)


def test_graph_holds_node_and_edge_objects_both_directions():
    net = four()
    assert isinstance(net.graph, nx.DiGraph)
    assert set(net.graph.edges) == {(0, 1), (1, 0), (2, 3), (3, 2)}
    assert net.graph.nodes[1]["node"] is net.node(1)
    assert net.graph.edges[0, 1]["edge"].kind == "internal"
    assert net.external_edges_conceptual == 2 * 2 * 2
    assert net.active_external_edges == 0
    np.testing.assert_array_equal(net.node(1).P, [1, 0, 0])


def test_all_external_edges_materialises_2_n1_n2():
    net = four(all_external_edges=True)
    external = [e for e in net.graph.edges(data="kind") if e[2] == "external"]
    assert len(external) == net.external_edges_conceptual == 8


def test_three_objects_count_pairs():
    net = DynamicNetwork.from_arrays(
        np.zeros((6, 3)) + np.arange(6)[:, None],
        [0, 0, 1, 1, 1, 2],
        np.ones(6, int),
        [[0, 1], [2, 3], [3, 4]],
        Material(1.0),
    )
    assert net.external_edges_conceptual == 2 * (2 * 3 + 2 * 1 + 3 * 1)


def test_node_state_is_read_only():
    node = four().node(1)
    with pytest.raises(AttributeError):
        node.chi1 = np.zeros(3)
    with pytest.raises(ValueError):
        node.chi1[0] = 5.0
    with pytest.raises(ValueError):
        node.P[0] = 5.0
    with pytest.raises(TypeError):
        node.chi4[0] = None


@pytest.mark.parametrize(
    "change, words",
    [
        ({"rest_positions": [[0, 0], [1, 0], [0, 1], [1, 1]]}, "rest_positions.shape"),
        ({"rest_positions": [[0, 0, np.nan]] + P4[1:]}, "finite"),
        ({"object_index": [0, 0, 0, 0]}, "at least two objects"),
        ({"object_index": [0, 0, 2, 2]}, "every object present"),
        ({"object_index": [0, 0, 1]}, "object_index.shape"),
        ({"status": [0, 1, 2, 0]}, "Status must be 0"),
        ({"internal_edges": [[0, 2]]}, "same object"),
        ({"internal_edges": [[0, 9]]}, "out of range"),
        ({"internal_edges": [[1, 1]]}, "self loop"),
        ({"materials": [Material(1.0)] * 3}, "one Material per object"),
        ({"faces": [[0, 1, 2]]}, "one object"),
        ({"external_input": np.zeros((3, 3))}, "external_input.shape"),
        ({"names": ["a", "a"]}, "distinct name"),
    ],
)
def test_bad_input_is_refused_naming_the_field(change, words):
    with pytest.raises(InputError, match=words):
        four(**change)


def test_non_material_is_a_type_error():
    with pytest.raises(TypeError, match="Material"):
        four(materials=[Material(1.0), 3.0])


def test_too_many_materialised_external_edges_is_refused():
    n = 400
    with pytest.raises(InputError, match="all_external_edges"):
        DynamicNetwork.from_arrays(
            np.random.default_rng(0).random((2 * n, 3)),
            np.repeat([0, 1], n),
            np.ones(2 * n, int),
            [],
            Material(1.0),
            all_external_edges=True,
        )


def test_duplicate_and_reversed_edges_are_merged():
    net = four(internal_edges=[[1, 0], [0, 1], [2, 3]])
    np.testing.assert_array_equal(net.internal_edges, [[0, 1], [2, 3]])
    np.testing.assert_array_equal(net.internal_weights(), [1.0, 1.0])


# --- the graph and the node objects are built on first access ---------------------------------


def _scene():
    from dynnet.testing.scenes import sphere_into_box

    return DynamicNetwork.from_meshes(sphere_into_box())


def _node_states(net):
    return [
        (n.chi1.tolist(), n.chi1_previous.tolist(), dict(n.chi2_weights), n.chi3,
         None if n.contact is None else (n.contact.face, n.contact.normal.tolist(),
                                         n.contact.gap, n.contact.force), sorted(n.chi4))
        for n in net.nodes
    ]  # fmt: skip


def _graph_edges(net):
    return [(u, v, kind, type(e).__name__, getattr(e, "weight", None))
            for u, v, kind, e in ((u, v, d["kind"], d["edge"]) for u, v, d in
                                  net.graph.edges(data=True))]  # fmt: skip


def test_a_new_network_builds_no_graph_until_asked():
    net = _scene()
    assert net._graph is None and net.n_nodes == 184
    np.testing.assert_array_equal(net.positions(), net.rest_positions)
    assert net.active_external_edges == 0 and not len(net.correspondences())
    assert net._graph is None
    assert net.graph.number_of_edges() == 2 * len(net.internal_edges)
    assert net.graph.nodes[3]["node"] is net.node(3)


@pytest.mark.parametrize(
    "settings",
    [
        {"engine": "vectorized"},
        {"engine": "vectorized", "mode": "paper", "max_rounds": 5},
        {"engine": "vectorized", "options": {"internal_weights": "newton"}, "max_rounds": 8},
        {"engine": "direct"},
        {"engine": "object", "max_rounds": 3},
    ],
    ids=["vectorized", "paper", "newton", "direct", "object"],
)
def test_a_graph_built_after_a_run_shows_what_one_built_before_it_does(settings):
    """The state every accessor and the results give is the same whether the graph and the
    nodes were built before the run (written as it went) or only afterwards (written from the
    arrays the run left); the vectorised engine and the direct solver do not build them."""
    from dynnet import run
    from dynnet.files.results import network_arrays

    eager, lazy = _scene(), _scene()
    eager.graph  # noqa: B018 - built before the run
    run(eager, **settings)
    result = run(lazy, **settings)
    assert result.rounds > 0 and len(lazy.correspondences()) > 0
    assert (lazy._graph is None) == (settings["engine"] != "object")
    a, b = network_arrays(eager), network_arrays(lazy)
    assert sorted(a) == sorted(b)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert lazy.active_external_edges == eager.active_external_edges > 0
    assert str(lazy) == str(eager)  # the tables count the graph's edges without building it
    assert _node_states(lazy) == _node_states(eager)
    assert _graph_edges(lazy) == _graph_edges(eager)


def test_a_second_engine_on_an_unbuilt_network_drops_the_first_runs_external_edges():
    from dynnet import Scheduler, run

    net = _scene()
    run(net, engine="vectorized")
    kept = net.positions()
    Scheduler(net, engine="vectorized")  # a new engine: its own edges from its first commit
    np.testing.assert_array_equal(net.positions(), kept)
    assert [e for e in net.graph.edges(data="kind") if e[2] == "external"] == []
    np.testing.assert_array_equal(net.positions(), kept)
