"""Bad input is refused at the edge: every public entry point raises a dynnet error (a
DynnetError subclass) whose message names the field, the value and the rule (issue 6).

Each case below is one row of the audit table in docs/errors.md.
"""

from __future__ import annotations

import io
import json
import math
import os
import re

import numpy as np
import pytest
import trimesh

import dynnet
from dynnet import (
    ConstantStep,
    DynamicNetwork,
    DynnetError,
    FunctionDetector,
    GammaBetaStep,
    InputError,
    Material,
    Scheduler,
    run,
)
from dynnet.cli import main
from dynnet.collision.detectors import NearestVertexDetector, RadialDetector
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.errors import InputTypeError, MeshError, ResourceError
from dynnet.files.results import read_results
from dynnet.limits import available_memory, memory_limit
from dynnet.meshes import (
    Body,
    edges_within_distance,
    fixed_mask,
    interior_grid,
    interior_random,
    subdivided_box,
    uv_sphere,
)
from dynnet.scenarios import load_scenario, parse_scenario
from dynnet.solve.modes import resolve

P = [[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [1.5, 0, 0]]
OBJ, STATUS, EDGES, MAT = [0, 0, 1, 1], [0, 1, 1, 0], [[0, 1], [2, 3]], Material(1.0)
BOX = subdivided_box(1.0, 1)


def arrays(**change):
    args = dict(rest_positions=P, object_index=OBJ, status=STATUS, internal_edges=EDGES,
                materials=MAT)  # fmt: skip
    args.update(change)
    return DynamicNetwork.from_arrays(**args)


def boxes():
    return DynamicNetwork.from_meshes([
        Body("a", BOX, MAT, fixed="all"),
        Body("b", BOX, Material(2.0), translation=(0, 0, 0.9), fixed="z >= 1.3"),
    ])  # fmt: skip


NAN, INF = math.nan, math.inf

#: (id, call, error class, pattern the message must match: the field, the value, the rule)
CASES = [
    ("Material k NaN", lambda: Material(NAN), InputError, r"^k = nan: must be finite and > 0"),
    ("Material k 0", lambda: Material(0), InputError, r"^k = 0: must be finite"),
    ("Material k str", lambda: Material("1"), InputError, r"^k = '1': must be a real number"),
    ("Material h 0.5", lambda: Material(1, 0.5), InputError, r"^h = 0.5: .*\(-1, 0.5\)"),
    ("Material h -1", lambda: Material(1, -1), InputError, r"^h = -1: .*open interval"),
    ("Material h inf", lambda: Material(1, INF), InputError, r"^h = inf: "),
    (
        "positions (n, 2)",
        lambda: arrays(rest_positions=[[0, 0]] * 4),
        InputError,
        r"rest_positions.shape = \(4, 2\): must be \(n, 3\)",
    ),
    (
        "positions NaN",
        lambda: arrays(rest_positions=[[NAN, 0, 0]] + P[1:]),
        InputError,
        r"rest_positions = 'non-finite values': .*no NaN or inf",
    ),
    (
        "positions inf",
        lambda: arrays(rest_positions=[[INF, 0, 0]] + P[1:]),
        InputError,
        r"rest_positions = 'non-finite values'",
    ),
    (
        "positions text",
        lambda: arrays(rest_positions=[["a", "b", "c"]] * 4),
        InputError,
        r"rest_positions: cannot be read as an array of float64",
    ),
    (
        "no nodes",
        lambda: arrays(
            rest_positions=np.zeros((0, 3)), object_index=[], status=[], internal_edges=[]
        ),
        InputError,
        r"object_index = 'negative or empty'",
    ),
    (
        "single object",
        lambda: arrays(object_index=[0, 0, 0, 0]),
        InputError,
        r"object_index = '1 object': a dynamic network needs at least two objects",
    ),
    (
        "object ids gap",
        lambda: arrays(object_index=[0, 0, 2, 2]),
        InputError,
        r"object_index = 'ids \[0, 2\]'",
    ),
    (
        "object id 0.5",
        lambda: arrays(object_index=[0, 0.5, 1, 1]),
        InputError,
        r"object_index = 'an array with non-integer entries': must hold integer ids",
    ),
    ("status 2", lambda: arrays(status=[0, 1, 2, 1]), InputError, r"status = \[0, 1, 2\]"),
    (
        "edge out of range",
        lambda: arrays(internal_edges=[[0, 9]]),
        InputError,
        r"internal_edges = 'ids out of range': node ids must be in 0 .. 3",
    ),
    (
        "edge across objects",
        lambda: arrays(internal_edges=[[0, 2]]),
        InputError,
        r"internal_edges = \[0, 2\]: internal edges join vertices of the same object",
    ),
    (
        "edges None",
        lambda: arrays(internal_edges=None),
        InputError,
        r"internal_edges: cannot be read",
    ),
    (
        "edges (n, 3)",
        lambda: arrays(internal_edges=[[0, 1, 2]]),
        InputError,
        r"internal_edges.shape = \(1, 3\): must be \(n, 2\)",
    ),
    (
        "materials 1.0",
        lambda: arrays(materials=1.0),
        InputTypeError,
        r"materials = 1.0: must be a dynnet.Material",
    ),
    (
        "materials count",
        lambda: arrays(materials=[MAT] * 3),
        InputError,
        r"materials = '3 given': need one Material per object \(2\)",
    ),
    (
        "faces across",
        lambda: arrays(faces=[[0, 1, 2]]),
        InputError,
        r"faces = 'a face spanning two objects'",
    ),
    (
        "external_input NaN",
        lambda: arrays(external_input=[[NAN, 0, 0]] * 4),
        InputError,
        r"external_input = 'non-finite values'",
    ),
    ("names repeated", lambda: arrays(names=["a", "a"]), InputError, r"names = \('a', 'a'\)"),
    (
        "inverted faces",
        lambda: DynamicNetwork.from_arrays(
            np.vstack((BOX.vertices, BOX.vertices + 3)),
            [0] * 8 + [1] * 8,
            [1] * 16,
            [],
            MAT,
            faces=np.vstack((BOX.faces[:, ::-1], BOX.faces + 8)),
        ),
        MeshError,
        r"faces of object 'object0': the closed surface encloses a volume of -1 < 0",
    ),
    (
        "one body",
        lambda: DynamicNetwork.from_meshes([Body("a", BOX, MAT)]),
        InputError,
        r"bodies = '1 bodies': need at least 2 bodies",
    ),
    (
        "edge rule",
        lambda: DynamicNetwork.from_meshes([Body("a", BOX, MAT), Body("b", BOX, MAT)], "cubes"),
        InputError,
        r"edge_rule = 'cubes'",
    ),
    (
        "Body NaN vertex",
        lambda: Body(
            "a",
            trimesh.Trimesh(np.vstack(([[NAN, 0, 0]], BOX.vertices[1:])), BOX.faces, process=False),
            MAT,
        ),
        MeshError,
        r"body 'a': mesh: damaged mesh \(8 vertices, 12 faces\): 1 vertices are not "
        r"finite \(NaN or inf; e.g. vertex 0\)",
    ),
    (
        "Body degenerate face",
        lambda: Body(
            "a",
            trimesh.Trimesh(BOX.vertices, np.vstack((BOX.faces, [[0, 0, 1]])), process=False),
            MAT,
        ),
        MeshError,
        r"body 'a': mesh: .*1 degenerate faces \(zero area or a repeated vertex; e.g. face 12\)",
    ),
    (
        "Body translation NaN",
        lambda: Body("a", BOX, MAT, translation=(NAN, 0, 0)),
        InputError,
        r"body 'a': translation = \(nan, 0, 0\): must be 3 finite numbers",
    ),
    (
        "fixed is code",
        lambda: Body("a", BOX, MAT, fixed="__import__('os')"),
        InputError,
        r"fixed = \"__import__\('os'\)\": not a valid fixed region",
    ),
    (
        "fixed index range",
        lambda: fixed_mask(P, [9]),
        InputError,
        r"fixed = 'indices \[9\]': node indices must lie in \[0, 4\)",
    ),
    ("uv_sphere segments", lambda: uv_sphere(1, 2), InputError, r"segments = 2: .*>= 3"),
    (
        "uv_sphere huge",
        lambda: uv_sphere(1, 10**5, 10**5),
        ResourceError,
        r"uv_sphere\(segments=100000, rings=100000\) would need about .* GB, more than the .* "
        r"available .*; use fewer segments or rings",
    ),
    ("box divisions 0", lambda: subdivided_box(1, 0), InputError, r"divisions = 0: .*>= 1"),
    ("grid spacing 0", lambda: interior_grid(BOX, 0), InputError, r"spacing = 0.0: "),
    (
        "grid open mesh",
        lambda: interior_grid(trimesh.Trimesh(BOX.vertices, BOX.faces[1:], process=False), 0.1),
        InputError,
        r"must be watertight",
    ),
    ("random margin", lambda: interior_random(BOX, 3, margin=10), InputError, r"margin = 10: "),
    ("distance 0", lambda: edges_within_distance(P, 0), InputError, r"threshold = 0.0: "),
    ("run network None", lambda: run(None), InputTypeError, r"network: NoneType is not a "),
    ("run detector 5", lambda: run(boxes(), 5), InputTypeError, r"detector = 5: must be callable"),
    (
        "run callback 3",
        lambda: run(boxes(), callback=3),
        InputError,
        r"callback = 3: must be None or a function",
    ),
    (
        "run mode typo",
        lambda: run(boxes(), mode="papr"),
        InputError,
        r"mode = 'papr': unknown mode.*did you mean 'paper'",
    ),
    (
        "run option typo",
        lambda: run(boxes(), options={"stepp": "auto"}),
        InputError,
        r"options.stepp: unknown option.*did you mean 'step'",
    ),
    (
        "run options list",
        lambda: run(boxes(), options=[1]),
        InputError,
        r"options = \[1\]: must be a mapping",
    ),
    (
        "run band -1",
        lambda: run(boxes(), options={"band": -1}),
        InputError,
        r"options.band = -1: must be a finite number >= 0",
    ),
    (
        "run momentum 1.5",
        lambda: run(boxes(), options={"momentum": 1.5}),
        InputError,
        r"options.momentum = 1.5: heavy-ball momentum must be < 1",
    ),
    ("run alpha 0", lambda: run(boxes(), alpha=0), InputError, r"alpha = 0: the step size"),
    ("run alpha NaN", lambda: run(boxes(), alpha=NAN), InputError, r"alpha = nan: "),
    (
        "run gamma 1",
        lambda: run(boxes(), gamma=1.0),
        InputError,
        r"gamma = 1.0: must satisfy 0 < gamma < 1",
    ),
    (
        "run gamma 1 paper",
        lambda: run(boxes(), mode="paper", gamma=1.0),
        InputError,
        r"gamma = 1.0: ",
    ),
    (
        "run beta -1",
        lambda: run(boxes(), beta=-1.0),
        InputError,
        r"beta = -1.0: must satisfy 0 <= beta <= 1",
    ),
    ("run eps1 0", lambda: run(boxes(), eps1=0), InputError, r"eps1 = 0: a termination"),
    ("run eps2 NaN", lambda: run(boxes(), eps2=NAN), InputError, r"eps2 = nan: "),
    (
        "run max_rounds -1",
        lambda: run(boxes(), max_rounds=-1),
        InputError,
        r"max_rounds = -1: must be an int >= 0",
    ),
    ("run max_rounds 1.5", lambda: run(boxes(), max_rounds=1.5), InputError, r"max_rounds = 1.5: "),
    (
        "direct max_rounds -5",
        lambda: run(boxes(), engine="direct", max_rounds=-5),
        InputError,
        r"max_rounds = -5: must be an int >= 0",
    ),
    ("run engine", lambda: run(boxes(), engine="fast"), InputError, r"engine = 'fast': one of"),
    (
        "detector returns dict",
        lambda: run(boxes(), lambda p, t: {}, max_rounds=1),
        InputError,
        r"the detector returned dict; it must return Correspondences",
    ),
    (
        "detector bad vertex",
        lambda: run(boxes(), lambda p: {99: [0]}, mode="paper", max_rounds=1),
        DynnetError,
        r"vertex id 99 is not a node",
    ),
    (
        "no faces",
        lambda: run(arrays(), max_rounds=1),
        DynnetError,
        r"faces = None: this detector needs each object's surface triangles",
    ),
    ("Scheduler mode", lambda: Scheduler(boxes(), mode="x"), InputError, r"mode = 'x': "),
    ("ConstantStep 0", lambda: ConstantStep(0), InputError, r"alpha = 0: "),
    ("GammaBetaStep beta 2", lambda: GammaBetaStep(0.1, 2), InputError, r"beta = 2: "),
    ("Radial centre NaN", lambda: RadialDetector((NAN, 0, 0)), InputError, r"centre = \[nan, "),
    ("backend typo", lambda: NearestVertexDetector(backend="x"), InputError, r"backend = 'x': "),
    (
        "cull 'yes'",
        lambda: NearestVertexDetector(cull="yes"),
        InputError,
        r"cull = 'yes': must be True or False",
    ),
    ("band NaN", lambda: SurfacePointDetector(band=NAN), InputError, r"band = nan: "),
    ("skin 0", lambda: SurfacePointDetector(skin=0), InputError, r"skin = 0: "),
    (
        "surface positions NaN",
        lambda: SurfacePointDetector()(np.full((16, 3), NAN), boxes().topology),
        InputError,
        r"positions = 'non-finite'",
    ),
    (
        "surface positions (3, 3)",
        lambda: SurfacePointDetector()(np.zeros((3, 3)), boxes().topology),
        InputError,
        r"positions = \(3, 3\): positions must be \(16, 3\)",
    ),
    (
        "nearest positions (3, 3)",
        lambda: NearestVertexDetector()(np.zeros((3, 3)), boxes().topology),
        InputError,
        r"positions = \(3, 3\)",
    ),
    (
        "FunctionDetector 3",
        lambda: FunctionDetector(3),
        InputTypeError,
        r"function = 3: a detector must be callable",
    ),
    (
        "resolve options",
        lambda: resolve("paper", {"contact": "glue"}),
        InputError,
        r"options.contact = 'glue': must be one of 'transmitted', 'force'",
    ),
    ("load_scenario 3", lambda: load_scenario(3), InputTypeError, r"name_or_path = 3: "),
    (
        "builtin typo",
        lambda: load_scenario("papr"),
        InputError,
        r"scenario 'papr': no such built-in scenario; did you mean 'paper'",
    ),
    (
        "missing file",
        lambda: load_scenario("/no/such.toml"),
        InputError,
        r"scenario file '/no/such.toml': not found",
    ),
    (
        "scenario text bytes",
        lambda: parse_scenario(b"x = 1"),
        InputTypeError,
        r"text = bytes: scenario TOML must be a str",
    ),
]


@pytest.mark.parametrize("call, error, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_gives_a_dynnet_error_naming_field_value_and_rule(call, error, pattern):
    with pytest.raises(error, match=pattern) as caught:
        call()
    assert isinstance(caught.value, DynnetError)


def test_type_errors_are_still_type_errors():
    """InputTypeError is both a dynnet error and a TypeError, so existing handlers keep working."""
    with pytest.raises(TypeError):
        run(None)
    with pytest.raises(InputError):
        FunctionDetector(3)


def test_a_directory_given_as_scenario_says_so(tmp_path):
    with pytest.raises(InputError, match="is a directory, not a .toml file"):
        load_scenario(tmp_path)


# ------------------------------------------------------------------------------ scenario files

SMALL = """
[[objects]]
name = "ball"
mesh = { primitive = "uv-sphere", radius = 1.0, segments = 8, rings = 5 }
material = { k = 1.0, h = 0.0 }
translation = [0.0, 0.0, 1.4]
fixed = "z >= 1.6"

[[objects]]
name = "block"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
material = { k = 1.0 }
fixed = "z <= -0.5"

[solver]
max_rounds = 5
"""


@pytest.mark.parametrize("old, new, pattern", [
    ("[solver]", "[solvr]", r"solvr: unknown key 'solvr'; did you mean 'solver'\?"),
    ("max_rounds = 5", "max_round = 5",
     r"solver.max_round: unknown key 'max_round'; did you mean 'max_rounds'\?"),
    ("translation =", "translaton =",
     r"objects\[0\].translaton: unknown key 'translaton'; did you mean 'translation'\?"),
    ('primitive = "box"', 'primitive = "boxx"',
     r"objects\[1\].mesh.primitive = 'boxx': unknown primitive; did you mean 'box'\?"),
    ("k = 1.0, h = 0.0", "k = 1.0, h = 0.5",
     r"objects\[0\].material.h = 0.5: Poisson's ratio must lie in the open interval"),
    ("k = 1.0, h = 0.0", "k = nan", r"objects\[0\].material.k = nan: must be a finite number"),
    ("k = 1.0 }", "k = -2.0 }", r"objects\[1\].material.k = -2.0: must be > 0"),
    ("[0.0, 0.0, 1.4]", "[0.0, inf, 1.4]",
     r"objects\[0\].translation\[1\] = inf: must be a finite number"),
    ("segments = 8", "segments = 2", r"objects\[0\].mesh.segments = 2: must be an integer >= 3"),
    ('fixed = "z >= 1.6"', 'fixed = "__import__(\'os\').system(\'x\')"',
     r"objects\[0\].fixed: fixed = .*not a valid fixed region"),
    ("max_rounds = 5", "max_rounds = -1", r"solver.max_rounds = -1: must be an integer >= 0"),
    ("max_rounds = 5", 'mode = "convergin"',
     r"solver.mode = 'convergin': unknown mode.*did you mean 'converging'"),
    ("max_rounds = 5", "alpha = \"big\"", r"solver.alpha = 'big': must be a number"),
    ("max_rounds = 5", 'options = { stepp = "auto" }',
     r"solver.options.stepp: unknown option.*did you mean 'step'"),
    ("[solver]", "[detector]\nkind = \"radal\"\n[solver]",
     r"detector.kind = 'radal': unknown detector kind; did you mean 'radial'\?"),
    ("[[objects]]\nname = \"block\"", "[[objects]]\nname = \"ball\"",
     r"objects\[1\].name = 'ball': object names must be unique"),
    ('mesh = { primitive = "box", edge = 2.0, divisions = 2 }', 'mesh = { path = "nope.obj" }',
     r"objects\[1\].mesh.path = 'nope.obj': mesh file not found \(looked for .*nope.obj\)"),
    ("max_rounds = 5", "max_rounds = [[", r"<scenario>: TOML syntax error"),
])  # fmt: skip
def test_scenario_typos_name_the_key_and_suggest(old, new, pattern, tmp_path):
    assert old in SMALL
    with pytest.raises(InputError, match=pattern):
        parse_scenario(SMALL.replace(old, new, 1), base_dir=tmp_path).network()


def test_one_object_scenario_is_refused():
    one = SMALL[: SMALL.index('[[objects]]\nname = "block"')]
    with pytest.raises(InputError, match=r"objects = .*must be at least two \[\[objects\]\]"):
        parse_scenario(one)


def test_mesh_paths_are_relative_to_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "meshes").mkdir()
    BOX.export(tmp_path / "meshes" / "box.obj")
    (tmp_path / "s.toml").write_text(SMALL.replace(
        'mesh = { primitive = "box", edge = 2.0, divisions = 2 }',
        'mesh = { path = "meshes/box.obj" }'))  # fmt: skip
    monkeypatch.chdir("/")
    assert load_scenario(tmp_path / "s.toml").bodies()[1].n_nodes == 8
    (tmp_path / "meshes" / "box.obj").unlink()
    with pytest.raises(InputError, match=r"mesh.path = 'meshes/box.obj': mesh file not found"):
        load_scenario(tmp_path / "s.toml")


def test_unreadable_scenario_and_mesh_files_are_refused(tmp_path, monkeypatch):
    """Files that exist but cannot be read (as root, chmod cannot make one: simulated)."""
    BOX.export(tmp_path / "box.obj")
    (tmp_path / "s.toml").write_text(
        SMALL.replace(
            'mesh = { primitive = "box", edge = 2.0, divisions = 2 }', 'mesh = { path = "box.obj" }'
        )
    )
    scenario = load_scenario(tmp_path / "s.toml")

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied", str(args[0]))

    monkeypatch.setattr(trimesh, "load", denied)
    with pytest.raises(
        InputError,
        match=r"objects\[1\].mesh.path = 'box.obj': could not be read "
        r"as a triangle mesh: .*Permission denied",
    ):
        scenario.network()
    monkeypatch.setattr(type(tmp_path), "read_text", denied)
    with pytest.raises(InputError, match=r"scenario file '.*s.toml': cannot be read: .*Permission"):
        load_scenario(tmp_path / "s.toml")


def test_cli_out_of_memory_is_one_line_exit_2(monkeypatch):
    import dynnet.scenarios

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(dynnet.scenarios.Scenario, "network", exhausted)
    code, out, err = cli(["run", "paper", "--out", "unused", "--no-figures"])
    assert (code, out) == (2, "") and err == (
        "dynnet: error: out of memory: use coarser meshes or fewer interior points\n"
    )


def test_nothing_is_unpickled_anywhere():
    """Every np.load in the package refuses pickles (grep of the source)."""
    root = os.path.dirname(dynnet.__file__)
    loads = []
    for folder, _, files in os.walk(root):
        for name in files:
            if name.endswith(".py"):
                text = open(os.path.join(folder, name), encoding="utf-8").read()
                for line in text.splitlines():
                    if "np.load(" in line and "doctest" not in line:
                        loads.append((name, line))
                assert "import pickle" not in text and "pickle.load" not in text, name
    assert loads, "the grep found no np.load at all"
    assert all("allow_pickle=False" in line for _, line in loads), loads


# ------------------------------------------------------------------------------ results files


def _results_dir(tmp_path, report="{}", state=None):
    (tmp_path / "report.json").write_text(report)
    if state is None:
        np.savez(tmp_path / "state.npz", positions=np.zeros((2, 3)))
    else:
        state(tmp_path / "state.npz")
    return tmp_path


@pytest.mark.parametrize("report, state, pattern", [
    ("{bad", None, r"report.json: not valid JSON"),
    ("[1]", None, r"report.json: holds a list, not a report object"),
    ("{}", lambda p: np.savez(p, a=np.array([{"x": 1}], dtype=object)),
     r"state.npz: not a dynnet state.npz \(numpy arrays without pickles\)"),
    ("{}", lambda p: p.write_bytes(b"junk"), r"state.npz: not a dynnet state.npz"),
    ("{}", None, r"state.npz: lacks the arrays rest_positions, status"),
])  # fmt: skip
def test_read_results_refuses_damaged_directories(tmp_path, report, state, pattern):
    with pytest.raises(InputError, match=pattern):
        read_results(_results_dir(tmp_path, report, state))


def test_read_results_refuses_a_non_path_and_a_missing_directory(tmp_path):
    with pytest.raises(InputTypeError, match=r"directory = 3: must be a path"):
        read_results(3)
    with pytest.raises(InputError, match=r"no report.json; not a dynnet results directory"):
        read_results(tmp_path / "nothing")


# ------------------------------------------------------------------------------ memory


def test_memory_limit_override_and_the_real_figure():
    limit, source = available_memory()
    assert source != "unknown" and limit > 2**20  # this machine reports its memory
    with memory_limit("5M"):
        assert available_memory() == (5 * 2**20, "DYNNET_MEMORY_LIMIT")
    assert available_memory()[1] == source
    with pytest.raises(InputError, match=r"DYNNET_MEMORY_LIMIT = 'lots': must be a number"):
        with memory_limit("lots"):
            pass


def test_a_network_that_would_not_fit_is_refused_before_it_is_built():
    with memory_limit("20k"):
        with pytest.raises(
            ResourceError,
            match=r"the network \(16 nodes, 36 internal edges\) "
            r"would need about 77.0 kB, more than the 20.0 kB available",
        ):
            boxes()
    assert boxes().n_nodes == 16


def test_materialising_every_external_edge_is_estimated_and_refused():
    n = 100
    positions = np.random.default_rng(0).random((2 * n, 3))

    def build():
        return DynamicNetwork.from_arrays(
            positions, np.repeat([0, 1], n), np.ones(2 * n, int), [], MAT, all_external_edges=True
        )

    with memory_limit("2M"):
        with pytest.raises(
            ResourceError,
            match=r"20000 external edges\) would need .*leave "
            r"all_external_edges False",
        ):
            build()
    assert build().graph.number_of_edges() == 2 * n * n


def test_a_scenario_too_large_is_refused_before_any_mesh_is_built(monkeypatch):
    import dynnet.meshes

    huge = SMALL.replace("segments = 8, rings = 5", "segments = 4000, rings = 4000")
    built = []
    monkeypatch.setattr(dynnet.meshes, "uv_sphere", lambda *a, **k: built.append(1))
    with memory_limit("1G"):
        with pytest.raises(
            ResourceError,
            match=r"scenario 'scenario' \(about 160\d+ nodes\) "
            r"would need .* GB, more than the 1.0 GB available.*coarser meshes",
        ):
            parse_scenario(huge).network()
    assert built == []


# ------------------------------------------------------------------------------ the CLI


def cli(argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("argv, pattern", [
    ([], r"the following arguments are required: COMMAND"),
    (["run", "papr", "--out", "{out}"], r"scenario 'papr': no such built-in scenario; did you "
                                        r"mean 'paper'\?"),
    (["run", "paper", "--out", "{out}", "--alpha", "nan"], r"--alpha nan: must be finite and > 0"),
    (["run", "paper", "--out", "{out}", "--alpha", "abc"], r"argument --alpha: invalid float"),
    (["run", "paper", "--out", "{out}", "--max-rounds", "-1"], r"--max-rounds -1: must be >= 0"),
    (["run", "paper", "--out", "{out}", "--mode", "papr"], r"--mode 'papr': unknown mode; did "
                                                           r"you mean 'paper'\?"),
    (["run", "paper", "--out", "{out}", "--bogus"], r"unrecognized arguments: --bogus"),
    (["run", "/no/x.toml", "--out", "{out}"], r"scenario file '/no/x.toml': not found"),
    (["run", "{bad}", "--out", "{out}"], r"objects\[0\].translaton: unknown key 'translaton'; "
                                         r"did you mean 'translation'\?"),
    (["run", "{open}", "--out", "{out}", "--no-figures"],
     r"objects\[1\].mesh.path = 'open.obj': damaged mesh .*not closed: 3 boundary edges"),
    (["scenario", "show", "papr"], r"scenario 'papr': no such built-in scenario"),
])  # fmt: skip
def test_cli_bad_input_is_one_line_on_stderr_exit_2_no_traceback(tmp_path, argv, pattern):
    (tmp_path / "bad.toml").write_text(SMALL.replace("translation =", "translaton ="))
    trimesh.Trimesh(BOX.vertices, BOX.faces[1:], process=False).export(tmp_path / "open.obj")
    (tmp_path / "open.toml").write_text(
        SMALL.replace(
            'mesh = { primitive = "box", edge = 2.0, divisions = 2 }',
            'mesh = { path = "open.obj" }',
        )
    )
    places = {"out": str(tmp_path / "out"), "bad": str(tmp_path / "bad.toml"),
              "open": str(tmp_path / "open.toml")}  # fmt: skip
    code, out, err = cli([a.format(**places) for a in argv])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("dynnet: error: ") and "Traceback" not in err
    assert re.search(pattern, err), err
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_cli_debug_shows_the_traceback(tmp_path):
    (tmp_path / "bad.toml").write_text(SMALL.replace("translation =", "translaton ="))
    code, _, err = cli(["run", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o"),
                        "--debug"])  # fmt: skip
    assert (
        code == 2
        and "Traceback" in err
        and err.rstrip().endswith(
            "(allowed: name, mesh, rotation, translation, material, fixed, interior, edge_rule, "
            "force)"
        )
    )


def test_cli_refuses_a_scenario_too_large_for_memory(tmp_path):
    (tmp_path / "s.toml").write_text(SMALL)
    with memory_limit("10k"):
        code, _, err = cli(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")])
    assert code == 2 and err.count("\n") == 1
    assert "would need about" in err and "10.0 kB available (DYNNET_MEMORY_LIMIT)" in err


def test_report_of_a_clean_run_records_no_repairs(tmp_path):
    (tmp_path / "s.toml").write_text(SMALL)
    code, out, _ = cli(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"),
                        "--no-figures", "--repair"])  # fmt: skip
    assert code == 0 and "repaired" not in out
    assert json.loads((tmp_path / "o" / "report.json").read_text())["mesh_repairs"] == {}
