"""Fuzzing the edges (issue 6): random scenario files (junk text, random TOML structure, a valid
file with one value replaced by junk) and randomly damaged mesh files each end in a result or a
clear dynnet error (a DynnetError subclass): never a raw exception from inside numpy, scipy or
trimesh, and never a hang (tiny examples, a memory limit that keeps networks to a few hundred
nodes, and a deadline per example)."""

from __future__ import annotations

import copy
import math
import string
from datetime import timedelta

import numpy as np
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynnet.errors import DynnetError, MeshError
from dynnet.limits import memory_limit
from dynnet.mesh_checks import mesh_problems
from dynnet.meshes import uv_sphere
from dynnet.scenarios import parse_scenario, to_toml

#: no example may take this long (a hang fails the test instead of stalling it)
DEADLINE = timedelta(seconds=20)
#: keeps every network the fuzzers build to a few hundred nodes (dynnet.limits)
SMALL_MEMORY = "5M"
#: examples per property: the profile's (30 under "ci", 200 under "dev"; tests/conftest.py)
FUZZ = settings(
    deadline=DEADLINE,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def outcome(scenario_text: str, base_dir=None, repair: bool = False, rounds: int = 2) -> str:
    """Parse, build and run a scenario for a few rounds: "ran" or the dynnet error's class
    name. Any other exception propagates and fails the property."""
    with memory_limit(SMALL_MEMORY):
        try:
            scenario = parse_scenario(scenario_text, base_dir=base_dir, repair=repair)
            result = scenario.run(max_rounds=rounds)
        except DynnetError as error:
            assert str(error), "a dynnet error without a message"
            return type(error).__name__
    assert result.rounds <= rounds and result.status
    return "ran"


# ------------------------------------------------------------------------------ junk values

JUNK = st.one_of(
    st.integers(-5, 40),
    st.sampled_from([0, -1, 10**9, 2**63 - 1]),
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.booleans(),
    st.text(max_size=6),
    st.sampled_from(["box", "uv-sphere", "faces", "tetrahedra", "all", "z >= 0", "surface",
                     "radial", "paper", "converging", "__import__('os')", "../../etc/passwd"]),
    st.lists(st.integers(-2, 3) | st.floats(-2, 2), max_size=4),
    st.dictionaries(st.sampled_from(["k", "h", "grid", "kind", "path", "x"]),
                    st.integers(-1, 3) | st.text(max_size=3), max_size=2),
)  # fmt: skip


def good_or_junk(good, junk=JUNK):
    """Mostly ``good``, one time in eight ``junk`` (so that most examples get past parsing)."""
    pick = st.tuples(st.booleans(), st.booleans(), st.booleans(), good, junk)
    return pick.map(lambda t: t[4] if all(t[:3]) else t[3])


def _vector(lo, hi):
    return st.lists(st.floats(lo, hi), min_size=3, max_size=3)


_MESHES = st.one_of(
    st.fixed_dictionaries(
        {
            "primitive": st.just("uv-sphere"),
            "radius": st.floats(0.3, 1.5),
            "segments": st.integers(3, 8),
            "rings": st.integers(1, 5),
        }
    ),
    st.fixed_dictionaries(
        {"primitive": st.just("box"), "edge": st.floats(0.3, 2.0), "divisions": st.integers(1, 3)}
    ),
)
_BAD_MESHES = st.one_of(
    st.fixed_dictionaries({"primitive": st.sampled_from(["paper-sphere", "sphere", "boxx"])}),
    st.fixed_dictionaries({"path": st.sampled_from(["missing.obj", "", "."])}),
    st.fixed_dictionaries({"primitive": st.just("box"), "divisions": st.integers(-1, 3)}),
)  # fmt: skip

OBJECT = st.fixed_dictionaries(
    {"name": st.sampled_from(["a", "b", "c"]), "mesh": good_or_junk(_MESHES, _BAD_MESHES),
     "material": good_or_junk(st.fixed_dictionaries(
         {"k": st.floats(0.2, 5.0)}, optional={"h": st.floats(-0.9, 0.49)}))},
    optional={
        "translation": good_or_junk(_vector(-1.5, 1.5)),
        "fixed": good_or_junk(st.sampled_from(["all", "none", "z >= 0.3", "x <= -0.2"])),
        "interior": good_or_junk(st.one_of(
            st.fixed_dictionaries({"grid": st.floats(0.15, 1.0)}),
            st.fixed_dictionaries({"random": st.integers(0, 8)}))),
        "edge_rule": good_or_junk(st.sampled_from(["faces", "tetrahedra"])
                                  | st.fixed_dictionaries({"distance": st.floats(0.1, 1.0)})),
        "force": good_or_junk(_vector(-0.1, 0.1)),
    },
)  # fmt: skip

SCENARIO = st.fixed_dictionaries(
    {"objects": good_or_junk(st.lists(OBJECT, min_size=2, max_size=3,
                                      unique_by=lambda o: o["name"]))},
    optional={
        "name": good_or_junk(st.just("fuzz")),
        "seed": good_or_junk(st.integers(0, 3)),
        "edge_rule": good_or_junk(st.sampled_from(["faces", "tetrahedra"])),
        "detector": good_or_junk(st.fixed_dictionaries(
            {"kind": st.sampled_from(["radial", "nearest", "surface", "radal"])},
            optional={"centre": _vector(-1, 1), "band": st.floats(0, 0.5),
                      "backend": st.sampled_from(["auto", "numpy", "x"])})),
        "solver": good_or_junk(st.fixed_dictionaries({}, optional={
            "mode": st.sampled_from(["paper", "converging", "papr"]),
            "alpha": good_or_junk(st.floats(0.01, 0.5)),
            "gamma": good_or_junk(st.floats(0.01, 0.99)),
            "eps1": good_or_junk(st.floats(1e-3, 1.0)),
            "options": good_or_junk(st.fixed_dictionaries({}, optional={
                "band": st.floats(0, 0.2), "momentum": st.floats(0, 0.95),
                "contact": st.sampled_from(["force", "transmitted", "glue"])})),
        })),
    },
)  # fmt: skip


@FUZZ
@given(SCENARIO)
def test_random_scenario_structures_end_in_a_result_or_a_dynnet_error(data):
    """Random TOML structure with keys, typos and junk values in every place."""
    assert outcome(to_toml(data)) in (
        "ran",
        "InputError",
        "InputTypeError",
        "MeshError",
        "ResourceError",
        "DetectorError",
    )


VALID = {
    "objects": [
        {"name": "ball", "mesh": {"primitive": "uv-sphere", "radius": 1.0, "segments": 6,
                                  "rings": 4},
         "material": {"k": 1.0, "h": 0.1}, "translation": [0.0, 0.0, 1.6], "fixed": "z >= 1.9"},
        {"name": "block", "mesh": {"primitive": "box", "edge": 2.0, "divisions": 2},
         "material": {"k": 2.0}, "fixed": "z <= -0.5",
         "interior": {"grid": 0.6, "margin": 0.1}, "edge_rule": "tetrahedra"},
    ],
    "solver": {"max_rounds": 3},
}  # fmt: skip


def _paths(value, prefix=()):
    """Every (path, value) in a nested dict/list."""
    yield prefix, value
    items = value.items() if isinstance(value, dict) else enumerate(value) \
        if isinstance(value, list) else ()  # fmt: skip
    for key, child in items:
        yield from _paths(child, (*prefix, key))


_PLACES = [p for p, _ in _paths(VALID) if p]


@FUZZ
@given(st.sampled_from(_PLACES), JUNK, st.sampled_from(["replace", "delete", "typo"]))
def test_a_valid_scenario_with_one_value_spoiled_still_ends_cleanly(place, junk, how):
    """One key of a valid scenario replaced by junk, deleted, or renamed with a typo."""
    data = copy.deepcopy(VALID)
    parent = data
    for key in place[:-1]:
        parent = parent[key]
    last = place[-1]
    if how == "replace":
        parent[last] = junk
    elif how == "delete":
        del parent[last]
    elif isinstance(last, str):
        parent[last[:-1] + last[-1] * 2] = parent.pop(last)
    assert outcome(to_toml(data)) in (
        "ran",
        "InputError",
        "InputTypeError",
        "MeshError",
        "ResourceError",
        "DetectorError",
    )


def test_the_valid_scenario_runs():
    assert outcome(to_toml(VALID)) == "ran"


@FUZZ
@given(st.text(max_size=80) | st.text(alphabet=string.printable + "[]={}\"'#", max_size=120))
def test_random_text_is_refused_as_toml_or_scenario(text):
    """Junk text: a TOML syntax error or a scenario error, never anything else."""
    assert outcome(text) in ("InputError", "InputTypeError")


# ------------------------------------------------------------------------------ damaged meshes

SPHERE = uv_sphere(1.0, 6, 4)


@st.composite
def damaged_meshes(draw):
    """A small closed sphere with random damage: deleted faces, flipped faces, NaN or inf
    vertices, duplicated vertices (faces re-pointed at copies), degenerate faces."""
    v = np.asarray(SPHERE.vertices, dtype=float).copy()
    f = np.asarray(SPHERE.faces, dtype=np.int64).copy()
    for step in draw(
        st.lists(
            st.sampled_from(["delete", "flip", "nan", "duplicate", "degenerate", "collinear"]),
            max_size=4,
        )
    ):
        rows = draw(st.lists(st.integers(0, len(f) - 1), min_size=1, max_size=4, unique=True))
        if step == "delete" and len(f) > len(rows):
            f = np.delete(f, rows, axis=0)
        elif step == "flip":
            f[rows] = f[rows][:, ::-1]
        elif step == "nan":
            v[draw(st.integers(0, len(v) - 1))] = draw(st.sampled_from([math.nan, math.inf]))
        elif step == "duplicate":
            corner = draw(st.integers(0, 2))
            copies = v[f[rows, corner]]
            f[rows, corner] = len(v) + np.arange(len(rows))
            v = np.vstack((v, copies))
        elif step == "degenerate":
            a = draw(st.integers(0, len(v) - 1))
            f = np.vstack((f, [[a, a, (a + 1) % len(v)]]))
        elif step == "collinear":
            a, b = f[rows[0], 0], f[rows[0], 1]
            v = np.vstack((v, (v[a] + v[b]) / 2))
            f = np.vstack((f, [[a, b, len(v) - 1]]))
    return v, f


@FUZZ
@given(damaged_meshes(), st.booleans(), st.sampled_from(["converging", "paper"]))
def test_damaged_mesh_files_are_refused_or_repaired_never_crash(
    ball_file_scenario, mesh, repair, mode
):
    """A sound file runs; a damaged one is refused with a MeshError unless repair=True, and a
    repaired mesh that is accepted has no problems left."""
    vertices, faces = mesh
    path = ball_file_scenario(vertices, faces, mode)
    sound = mesh_problems(vertices, faces) == []
    got = outcome(path.read_text(), base_dir=path.parent, repair=repair)
    if sound:
        assert got == "ran"
    elif not repair:
        assert got == "MeshError"
    else:
        assert got in ("ran", "MeshError", "InputError")
        if got == "ran":
            repaired = parse_scenario(path.read_text(), base_dir=path.parent,
                                      repair=True).bodies()[0].mesh  # fmt: skip
            assert mesh_problems(repaired.vertices, repaired.faces) == []


@FUZZ
@given(damaged_meshes())
def test_damaged_meshes_in_the_library_give_a_result_or_a_dynnet_error(mesh):
    """The same damage through Body / from_meshes / run: refused (MeshError) exactly when
    mesh_problems(closed=False) finds something (non-finite, degenerate, duplicate vertices) or
    the surface is closed and inverted; open surfaces are allowed there (the winding-number
    inside tests handle them)."""
    from dynnet import DynamicNetwork, Material, run
    from dynnet.meshes import Body, subdivided_box

    vertices, faces = mesh
    problems = {p.kind for p in mesh_problems(vertices, faces)}
    refused = {p.kind for p in mesh_problems(vertices, faces, closed=False)} or (
        problems & {"inverted"}
    )
    try:
        with memory_limit(SMALL_MEMORY):
            network = DynamicNetwork.from_meshes([
                Body("ball", trimesh.Trimesh(vertices, faces, process=False), Material(1.0),
                     fixed="z >= 2.2", translation=(0, 0, 1.7)),
                Body("block", subdivided_box(2.0, 2), Material(1.0), fixed="z <= -0.5"),
            ])  # fmt: skip
            result = run(network, max_rounds=2)
    except MeshError as error:
        assert refused, f"a mesh the checks find no fault with was refused: {error}"
        return
    except DynnetError as error:  # e.g. a detector refusing a run on a broken surface
        assert problems, f"a sound mesh was refused: {error}"
        return
    assert not refused, f"accepted a mesh with {refused}"
    assert result.rounds <= 2
