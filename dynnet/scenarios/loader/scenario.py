"""A whole experiment parsed: :class:`Scenario` (its network of sections 2.3-2.6,
its detector, its run) and :func:`parse_scenario`."""

from __future__ import annotations

import copy
import inspect
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynnet.errors import InputError, InputTypeError
from dynnet.scenarios.loader.objects import (
    ObjectSpec,
    OverlapMove,
    _check_object,
    _check_overlap,
    _edge_rule,
    _load_mesh,
    _primitive_size,
    _shifted_fixed,
    _tidy,
)
from dynnet.scenarios.loader.solver import (
    DETECTOR_KINDS,
    _build_detector,
    _check_detector,
    _check_solver,
    _run_default,
    default_engine,
)
from dynnet.scenarios.loader.toml_writer import to_toml
from dynnet.scenarios.loader.values import _check_keys, _fail, _integer, _is_number, _string

if TYPE_CHECKING:
    import numpy as np

__all__ = ["Scenario", "parse_scenario"]


_TOP_KEYS = ("name", "description", "seed", "edge_rule", "detector", "solver", "overlap",
             "objects")  # fmt: skip


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario file.

    Two scenarios are equal when their parsed TOML (:attr:`data`) is equal.

    Attributes
    ----------
    name : str
        The ``name`` key, else the file's stem.
    data : dict
        The parsed TOML, as given (a copy is returned by :meth:`as_dict`).
    source : str
        The TOML text as given.
    path : Path or None
        The file it was read from (a built-in's file in the package; None for text).
    objects : tuple of ObjectSpec
    edge_rule : "faces", "tetrahedra", ("distance", d) or None
    detector_kind : str or None
        None when the file has no ``[detector]``: :func:`dynnet.run` then uses its mode's.
    detector_params : dict
    detector_modes : tuple of str or None
        The ``[detector] modes``: the detector is used only in these modes (others use
        :func:`dynnet.run`'s default detector); None: in every mode.
    repair : bool
        Repair damaged mesh files (:func:`dynnet.mesh_checks.repair_mesh`) instead of refusing
        them; :meth:`mesh_repairs` says what changed.
    solver : dict
        The ``[solver]`` table, keys valid for :func:`dynnet.run`.
    seed : int
    overlap : tuple of OverlapMove
        The ``[overlap]`` entries (empty without the table): what :meth:`at_overlap` moves.
    base_dir : Path or None
        The directory relative mesh paths were resolved against (None: the current one).
    """

    name: str
    data: dict
    source: str
    path: Path | None
    objects: tuple[ObjectSpec, ...]
    edge_rule: Any
    detector_kind: str | None
    detector_params: dict
    solver: dict
    seed: int
    description: str = ""
    detector_modes: tuple[str, ...] | None = None
    repair: bool = False
    overlap: tuple[OverlapMove, ...] = ()
    base_dir: Path | None = None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.data == other.data

    def __hash__(self) -> int:
        return hash(self.source)

    def __repr__(self) -> str:
        names = ", ".join(o.name for o in self.objects)
        return f"Scenario({self.name!r}: {names}; detector {self.detector_kind!r})"

    def as_dict(self) -> dict:
        """A deep copy of the parsed TOML."""
        return copy.deepcopy(self.data)

    def as_toml(self) -> str:
        """The scenario as TOML text (from :attr:`data`; comments are not kept, see
        :attr:`source` for the text as given). Parses back to an equal scenario."""
        return to_toml(self.data)

    def at_overlap(self, factor: float) -> Scenario:
        """This scenario at ``factor`` times its overlap (``load_scenario("NAME@2x")``).

        Each ``[overlap]`` object is translated by ``(factor - 1) * depth * direction``, and its
        half-space fixed regions with it (so the same nodes stay fixed); nothing else changes.
        The result is parsed from the new file text (its :attr:`source`, which
        ``dynnet scenario show NAME@2x`` prints): its ``name`` gets the suffix ``@<factor>x``
        and its ``[overlap]`` depths are multiplied by ``factor`` (they are its own overlap).

        Parameters
        ----------
        factor : float
            Finite and > 0; 1 returns this scenario.

        Raises
        ------
        InputError
            ``factor`` is not a number > 0, or the scenario has no ``[overlap]`` table.
        """
        if not _is_number(factor) or not math.isfinite(factor) or not factor > 0:
            raise _fail(f"{self.name}: overlap factor", factor, "must be a finite number > 0")
        factor = float(factor)
        if factor == 1.0:
            return self
        if not self.overlap:
            raise _fail(f"{self.name}: overlap factor", factor, "the scenario has no [overlap] "
                        "table saying which object to move (docs/scenario-format.md)")  # fmt: skip
        data = self.as_dict()
        index = {spec.name: i for i, spec in enumerate(self.objects)}
        moved = []
        for move in self.overlap:
            i = index[move.object]
            shift = [(factor - 1.0) * move.depth * d for d in move.direction]
            table = data["objects"][i]
            placed = zip(self.objects[i].translation, shift, strict=True)
            table["translation"] = [_tidy(t + v) for t, v in placed]
            if "fixed" in table:
                table["fixed"] = _shifted_fixed(table["fixed"], shift)
            moved.append(f"# moved: {move.object!r} by {[_tidy(v) for v in shift]}\n")
        entries = data["overlap"] if isinstance(data["overlap"], list) else [data["overlap"]]
        for entry in entries:
            entry["depth"] = _tidy(factor * float(entry["depth"]))
        name = f"{self.name}@{factor:g}x"
        data["name"] = name
        header = (
            f"# {self.name} at {factor:g}x its overlap ({name}), written from its data: the "
            f"comments of\n# the original are not kept (dynnet scenario show {self.name}). Each "
            "[overlap] object is\n# translated by (factor - 1) * depth * direction, its fixed "
            "half-spaces with it; the\n# [overlap] depths are this file's own overlap.\n"
            f"{''.join(moved)}\n"
        )
        return parse_scenario(header + to_toml(data), base_dir=self.base_dir, name=name,
                              path=self.path, repair=self.repair)  # fmt: skip

    def object_edge_rule(self, i: int):
        """The internal-edge rule of object ``i``: its own ``edge_rule``, else the top-level one,
        else ``"faces"``."""
        own = self.objects[i].edge_rule
        if own is not None:
            return own
        return self.edge_rule if self.edge_rule is not None else "faces"

    def bodies(self) -> list:
        """The objects as :class:`dynnet.meshes.Body` (meshes built or read, interior points
        sampled; deterministic)."""
        from dynnet.meshes import Body, interior_grid, interior_random

        self.require_memory()
        bodies = []
        repairs = {}
        for i, spec in enumerate(self.objects):
            path = f"objects[{i}]"
            mesh, changes = _load_mesh(spec, f"{path}.mesh", self.repair)
            if changes is not None:
                repairs[spec.name] = changes
            interior = None
            if spec.interior is not None:
                placed = mesh.copy()
                placed.apply_translation(spec.translation)
                table = spec.interior
                try:
                    if "grid" in table:
                        interior = interior_grid(
                            placed, float(table["grid"]),
                            tuple(table.get("offset", (0.0, 0.0, 0.0))), table.get("margin"),
                        )  # fmt: skip
                    else:
                        interior = interior_random(
                            placed, table["random"], table.get("seed", self.seed),
                            float(table.get("margin", 0.0)),
                        )  # fmt: skip
                except InputError as error:
                    raise type(error)(f"{path}.interior: {error}") from None
            try:
                bodies.append(Body(spec.name, mesh, spec.material, fixed=spec.fixed,
                                   interior=interior, translation=spec.translation,
                                   edge_rule=self.object_edge_rule(i)))  # fmt: skip
            except InputError as error:
                raise type(error)(f"{path}: {error}") from None
        self.__dict__["_mesh_repairs"] = repairs
        self.__dict__["_setup_warnings"] = _empty_fixed_regions(self.objects, bodies)
        return bodies

    def require_memory(self) -> None:
        """Refuse (:class:`~dynnet.errors.ResourceError`) a scenario whose primitive meshes,
        interior points and network would not fit in the available memory, before building
        anything (:mod:`dynnet.limits`; mesh files are counted once loaded)."""
        from dynnet.limits import mesh_bytes, network_bytes, require_memory

        needed, nodes = 0, 0
        for i, spec in enumerate(self.objects):
            if spec.mesh_file is not None:
                continue
            vertices, faces, extent, share = _primitive_size(spec.mesh)
            interior = 0
            if spec.interior is not None and "grid" in spec.interior:
                interior = int(share * (extent / float(spec.interior["grid"])) ** 3)
            elif spec.interior is not None:
                interior = int(spec.interior["random"])
            per_node = 3 if self.object_edge_rule(i) == "faces" else 7  # Delaunay: ~7 per node
            needed += mesh_bytes(vertices, faces)
            needed += network_bytes(vertices + interior, per_node * (vertices + interior))
            nodes += vertices + interior
        require_memory(needed, f"scenario {self.name!r} (about {nodes} nodes)",
                       "use coarser meshes (fewer segments, rings or divisions) or a larger "
                       "interior grid spacing")  # fmt: skip

    def mesh_repairs(self) -> dict[str, dict[str, int]]:
        """``{object name: {repair: count}}`` of the mesh files repaired (``repair=True``), as
        :meth:`bodies` found them; empty without ``repair`` or when only primitives are used."""
        if not self.repair:
            return {}
        if "_mesh_repairs" not in self.__dict__:
            self.bodies()
        return dict(self.__dict__["_mesh_repairs"])

    def external_input(self, bodies: list | None = None) -> np.ndarray | None:
        """``s(v,in)`` (section 2.8) of every node from the objects' ``force``, or None."""
        if all(spec.force is None for spec in self.objects):
            return None
        import numpy as np

        bodies = self.bodies() if bodies is None else bodies
        rows = [
            np.tile(np.asarray(spec.force or (0.0, 0.0, 0.0)), (body.n_nodes, 1))
            for spec, body in zip(self.objects, bodies, strict=True)
        ]
        return np.vstack(rows)

    def network(self):
        """A new :class:`dynnet.DynamicNetwork` of the scenario (sections 2.3-2.5, 2.8)."""
        from dynnet.network import DynamicNetwork

        bodies = self.bodies()
        try:
            # each body carries its rule (its own, else the top-level one, else "faces")
            network = DynamicNetwork.from_meshes(bodies, None, self.external_input(bodies))
        except InputError as error:
            raise type(error)(f"objects: {error}") from None
        network.setup_warnings = list(self.__dict__.get("_setup_warnings", []))
        return network

    def mode(self, settings: Mapping | None = None) -> str:
        """The mode a run with ``settings`` (default: :attr:`solver`) uses: its ``mode``, else
        :func:`dynnet.run`'s default, else "paper" (a run() without modes)."""
        settings = self.solver if settings is None else settings
        default = _run_default("mode")
        return settings.get("mode", "paper" if default is inspect.Parameter.empty else default)

    def detector(self, mode: str | None = None):
        """A new detector built from the ``[detector]`` table, or None (run()'s default) when
        there is none or ``mode`` (default: :meth:`mode`) is not in its ``modes``."""
        if self.detector_kind is None:
            return None
        mode = self.mode() if mode is None else mode
        if self.detector_modes is not None and mode not in self.detector_modes:
            return None
        return _build_detector(self.detector_kind, self.detector_params)

    def run_settings(self, **overrides) -> dict:
        """The keyword arguments for :func:`dynnet.run`: ``[solver]``, then ``overrides`` (None
        values ignored); ``engine`` defaults to :func:`default_engine`."""
        settings = dict(self.solver)
        settings.update({k: v for k, v in overrides.items() if v is not None})
        settings.setdefault("engine", default_engine())
        _check_solver({k: v for k, v in settings.items()}, "solver")
        return settings

    def run(self, callback: Callable | None = None, network=None, trace=None, **overrides):
        """Build the network and the detector and :func:`dynnet.run` them (with ``trace``, a
        :class:`dynnet.files.trace.Trace`, if given)."""
        from dynnet.solve.runner import run

        network = self.network() if network is None else network
        settings = self.run_settings(**overrides)
        detector = self.detector(self.mode(settings))
        if trace is not None:
            settings["trace"] = trace
        return run(network, detector, callback=callback, **settings)


def _empty_fixed_regions(specs, bodies) -> list[str]:
    """A warning (:mod:`dynnet.solve.diagnostics`) for every fixed region that matches no node."""
    import numpy as np

    from dynnet.meshes import fixed_mask
    from dynnet.solve import diagnostics

    found: list[str] = []
    for i, (spec, body) in enumerate(zip(specs, bodies, strict=True)):
        if isinstance(spec.fixed, str) and spec.fixed.strip().lower() in ("none", "all"):
            continue
        points = body.world_vertices
        if body.interior is not None:
            points = np.vstack([points, body.interior])
        if not fixed_mask(points, spec.fixed).any():
            lo, hi = points.min(axis=0), points.max(axis=0)
            span = ", ".join(
                f"{axis} {a:.4g} .. {b:.4g}" for axis, a, b in zip("xyz", lo, hi, strict=True)
            )
            diagnostics.warn(
                f"objects[{i}].fixed = {spec.fixed!r} matches no node of {spec.name!r} (its "
                f"nodes span {span}): nothing of it is fixed",
                found,
            )
    return found


def parse_scenario(
    text: str, *, base_dir: str | Path | None = None, name: str | None = None,
    path: Path | None = None, repair: bool = False,
) -> Scenario:  # fmt: skip
    """Parse and validate scenario TOML ``text``; mesh paths are relative to ``base_dir``
    (default: the current directory). With ``repair``, damaged mesh files are repaired
    (:func:`dynnet.mesh_checks.repair_mesh`) instead of refused."""
    if not isinstance(text, str):
        raise InputTypeError(f"text = {type(text).__name__}: scenario TOML must be a str")
    where = str(path) if path is not None else (name or "<scenario>")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{where}: TOML syntax error: {error}") from None
    base = Path(base_dir) if base_dir is not None else None
    _check_keys(data, _TOP_KEYS, "")
    scenario_name = data.get("name", name or (path.stem if path is not None else "scenario"))
    scenario_name = _string(scenario_name, "name")
    description = _string(data.get("description", ""), "description")
    seed = _integer(data.get("seed", 0), "seed", 0)
    rule = _edge_rule(data["edge_rule"], "edge_rule") if "edge_rule" in data else None
    if "objects" not in data:
        raise _fail("objects", None, "is required: at least two [[objects]] tables")
    objects = data["objects"]
    if not isinstance(objects, list) or len(objects) < 2:
        raise _fail("objects", objects, "must be at least two [[objects]] tables")
    specs = tuple(_check_object(o, i, base) for i, o in enumerate(objects))
    names = [s.name for s in specs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise _fail(f"objects[{i}].name", n, "object names must be unique")
    modes = None
    if "detector" in data:
        kind, params, modes = _check_detector(data["detector"])
    elif _run_default("detector") is None:
        kind, params = None, {}  # run() picks its mode's detector
    else:
        raise _fail("detector", None, f"is required: a [detector] table with a kind (one of "
                    f"{', '.join(DETECTOR_KINDS)})")  # fmt: skip
    solver = _check_solver(data.get("solver", {}))
    overlap = _check_overlap(data["overlap"], names) if "overlap" in data else ()
    scenario = Scenario(scenario_name, data, text, path, specs, rule, kind, params, solver, seed,
                        description, modes, bool(repair), overlap, base)  # fmt: skip
    if kind is not None:  # validates the parameters (cheap: detectors are built lazily)
        _build_detector(kind, params)
    return scenario
