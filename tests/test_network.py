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
