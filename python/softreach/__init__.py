"""softreach: the reachable workspace of soft robots driven by cables and pressurized cavities,
from Python.

The same library as the ``softreach`` command line (static finite elements on tetrahedra,
tendons and pressurized cavities as actuators, the workspace boundary by one optimization per
ray), with results as numpy arrays. Units are those of the scenario files: m, N, Pa, kg/m^3, s.

>>> import softreach
>>> sc = softreach.Scenario.load("scenarios/trunk-small.toml")
>>> eq = sc.solve([30.0, 0.0, 0.0])          # equilibrium at tensions u (N)
>>> eq.effector                               # tip position (m), shape (3,)
>>> b = sc.boundary(n_z=24, n_x=4)            # the workspace boundary
>>> b.points.shape, b.volume                  # (m, 3) points (m), enclosed volume (m^3)

Errors: a malformed scenario raises :class:`ScenarioError` (a ``ValueError``) whose message
names the file, line, column and field, as the CLI prints it; other bad arguments raise
``ValueError``; missing files ``FileNotFoundError``; failed computations :class:`SolverError`
(a ``RuntimeError``; :class:`EquilibriumError` when no equilibrium was found), as do internal
errors (a bug in softreach: the message starts with ``internal error:`` and asks to report it).

Long calls release the GIL. Ctrl-C stops a boundary run within a fraction of a second: its
finished rows are kept on the ``KeyboardInterrupt`` (``exc.partial``, a :class:`Boundary`) and,
with ``out_dir``, saved there so that ``resume=True`` continues the run.
"""

from __future__ import annotations

import math
import os
from typing import (
    TYPE_CHECKING,
    Any,
    Callable,
    Dict,
    List,
    NamedTuple,
    Optional,
    Sequence,
    Union,
)

from . import _native
from ._native import EquilibriumError, ScenarioError, SolverError

if TYPE_CHECKING:  # numpy is imported on first use, not at import time
    import numpy as np
    import numpy.typing as npt

__all__ = [
    "Actuator",
    "Boundary",
    "Comparison",
    "Convergence",
    "EquilibriumError",
    "ForwardCloud",
    "Mesh",
    "Reach",
    "Scenario",
    "ScenarioError",
    "Solution",
    "SolverError",
    "Surface",
    "Tendon",
    "Verification",
    "compare",
    "read_boundary",
    "structured_kkt_active",
    "verify",
]

__version__: str = _native.versions()[0]
#: Ipopt's version, as recorded when the extension was built.
ipopt_version: str = _native.versions()[1]
#: The revision of the numbers the library computes from unchanged inputs (raised by every
#: change that moves equilibria or boundaries; ``--resume`` refuses to mix two revisions).
model_revision: int = _native.versions()[2]

PathLike = Union[str, "os.PathLike[str]"]


def _np():
    import numpy

    return numpy


def _wrap_partial(e: BaseException, wrap: Any) -> None:
    """Give a ``KeyboardInterrupt`` from the extension its finished work as the package's
    object: ``e.partial`` (the native result) becomes ``wrap(e.partial)``."""
    partial = getattr(e, "partial", None)
    if partial is not None:
        e.partial = wrap(partial)


def _count(name: str, value: Optional[int], minimum: int = 0) -> Optional[int]:
    """``value`` as a non-negative int (None stays None); ValueError otherwise, so that a
    negative or fractional count never reaches the extension as an OverflowError."""
    if value is None:
        return None
    if isinstance(value, bool) or not hasattr(value, "__index__"):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = int(value.__index__())
    if v < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {v}")
    return v


def structured_kkt_active() -> bool:
    """Whether the full-space solver's KKT systems reach softreach's structured solver in this
    process (the extension exports the MUMPS entry point Ipopt calls, as the CLI does). When
    False, MUMPS factorizes them all: the same results, about 4x slower. The default
    ``reduced`` solver does not use Ipopt."""
    return _native.structured_kkt_active()


class Tendon(NamedTuple):
    """A tendon of the scenario: its name and tension bounds (N)."""

    name: str
    min_tension: float
    max_tension: float


class Actuator(NamedTuple):
    """An actuator of the scenario, in the order of ``u``: its kind (``"tendon"`` or
    ``"cavity"``), name, input bounds and their unit (``"N"`` for a tendon's tension, ``"Pa"``
    for a cavity's pressure)."""

    kind: str
    name: str
    min: float
    max: float
    unit: str


class Mesh:
    """Mesh facts of a scenario's model (see :meth:`Scenario.mesh`).

    Attributes:
        nodes: node coordinates (m), float64 array (n_nodes, 3).
        tets: element node indices, int64 array (n_tets, 4) for linear or (n_tets, 10) for
            quadratic tetrahedra (corners first, then the mid-edge nodes in VTK's order).
        order: element order, 1 or 2.
        free_dofs: number of free degrees of freedom (3 per free node).
        fixed: bool array (n_nodes,), True for nodes held by the support.
        radius_ratio: float64 array (n_tets,), the corner tetrahedra's radius ratio (1 is
            regular, 0 degenerate).
        quality: dict with ``min``, ``mean``, ``max`` radius ratio, ``worst_element``,
            ``min_edge``, ``max_edge`` (m).
        volume: the mesh's volume (m^3).
        bounding_box: float64 array (2, 3), lowest and highest corner (m).
        effector: the effector's rest position (m), shape (3,).
        reoriented, dropped_nodes, skipped_cells, stiffness_nnz: import and size facts.
    """

    def __init__(self, d: Dict[str, Any]):
        self.nodes: np.ndarray = d["nodes"]
        self.tets: np.ndarray = d["tets"]
        self.order: int = d["order"]
        self.free_dofs: int = d["free_dofs"]
        self.fixed: np.ndarray = d["fixed"]
        self.radius_ratio: np.ndarray = d["radius_ratio"]
        self.quality: Dict[str, float] = d["quality"]
        self.volume: float = d["volume"]
        self.bounding_box: np.ndarray = d["bounding_box"]
        self.effector: np.ndarray = d["effector"]
        self.reoriented: List[int] = d["reoriented"]
        self.dropped_nodes: int = d["dropped_nodes"]
        self.skipped_cells: int = d["skipped_cells"]
        self.stiffness_nnz: int = d["stiffness_nnz"]

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    @property
    def n_tets(self) -> int:
        """Number of tetrahedra."""
        return int(self.tets.shape[0])

    def __repr__(self) -> str:
        return (
            f"Mesh({self.n_nodes} nodes, {self.n_tets} tets of order {self.order}, "
            f"{self.free_dofs} free DOFs, radius ratio min {self.quality['min']:.3f})"
        )


class Solution:
    """A static equilibrium (see :meth:`Scenario.solve`).

    Attributes:
        u: tensions (N), shape (n_u,).
        effector: tip position (m), shape (3,).
        effector_displacement: tip displacement from rest (m), shape (3,).
        displacement: displacement of every node (m), float64 array (n_nodes, 3).
        positions: deformed node positions (m), (n_nodes, 3).
        q: free-DOF displacements (m), (free_dofs,).
        converged: whether the relative residual met the scenario's ``rtol``.
        iterations: Newton iterations; load_steps, factorizations: the solver's work.
        residual: final relative residual.
        wall_seconds: solve time (s).
        tendon_lengths: deformed tendon lengths (m), (n_u,).
    """

    def __init__(self, d: Dict[str, Any]):
        self.u: np.ndarray = d["u"]
        self.effector: np.ndarray = d["effector"]
        self.effector_displacement: np.ndarray = d["effector_displacement"]
        self.displacement: np.ndarray = d["displacement"]
        self.positions: np.ndarray = d["positions"]
        self.q: np.ndarray = d["q"]
        self.converged: bool = d["converged"]
        self.iterations: int = d["iterations"]
        self.residual: float = d["residual"]
        self.load_steps: int = d["load_steps"]
        self.factorizations: int = d["factorizations"]
        self.wall_seconds: float = d["wall_seconds"]
        self.tendon_lengths: np.ndarray = d["tendon_lengths"]

    def __repr__(self) -> str:
        e = self.effector
        return (
            f"Solution(u={[float(x) for x in self.u]}, effector=({e[0]:.6f}, {e[1]:.6f}, {e[2]:.6f}) m, "
            f"converged={self.converged}, iterations={self.iterations})"
        )


class Surface:
    """The closed surface over a full sweep's boundary points.

    Attributes:
        vertices: (k, 3) float64 (m); rows: (k,) int64, the boundary row of each vertex.
        triangles: (t, 3) int64 indices into ``vertices``, outward by the sweep's orientation.
        folded: (t,) bool, triangles facing inwards (the workspace folds there).
        patch: (t,) bool, triangles closing a hole left by failed rays.
        stats: dict of the numbers in ``summary.json`` under ``surface`` (``volume`` m^3,
            ``area`` m^2, ``hull_volume``, ``convexity``, ``folded_triangles``, ``closed``, ...).
    """

    def __init__(self, d: Dict[str, Any]):
        self.vertices: np.ndarray = d["vertices"]
        self.triangles: np.ndarray = d["triangles"]
        self.rows: np.ndarray = d["rows"]
        self.folded: np.ndarray = d["folded"]
        self.patch: np.ndarray = d["patch"]
        self.stats: Dict[str, Any] = d["stats"]

    @property
    def volume(self) -> float:
        """Enclosed volume of the flat-triangle surface (m^3)."""
        return float(self.stats["volume"])

    @property
    def area(self) -> float:
        """Surface area (m^2)."""
        return float(self.stats["area"])

    def __repr__(self) -> str:
        return (
            f"Surface({len(self.vertices)} vertices, {len(self.triangles)} triangles, "
            f"volume {self.volume * 1e6:.3f} cm^3)"
        )


class Boundary:
    """A workspace boundary: the rows of ``boundary.csv`` as numpy arrays.

    Row i is one solve: a ray of the sweep or a gap point. Arrays have one entry per row:

    Attributes:
        points: closest reachable points p (m), float64 (m, 3).
        targets: the radiating points v each row aimed at (m), (m, 3).
        tensions: tensions u reaching ``points`` (N), (m, n_u).
        labels: ``"boundary"``, ``"interior"``, ``"failed"`` or ``"excluded"`` (self-contact, with
            ``[solver] self_contact = "exclude"``), numpy str array (m,).
        status: the optimizer's status per row, str array (m,).
        kinds: ``"ray"`` or ``"gap"``; index, parent (int64); theta_z, theta_x (rad);
        distance (m), iterations, residual, wall_seconds (s), start (str): the other columns.
        self_contact: True where the deformed body passes through itself, bool (m,).
        summary: ``summary.json``'s content (dict), None for a file read without one.
        surface: the closed :class:`Surface` when the rows are a full sweep, else None.
        interrupted: True when Ctrl-C stopped the run (the rows are its finished part).
        out_dir: the folder holding the run's files, when it had one.
    """

    def __init__(self, native: "_native.NativeBoundary", interrupted: bool = False):
        self._native = native
        self.interrupted: bool = interrupted
        self._columns: Optional[Dict[str, Any]] = None
        self._summary: Any = ...
        self._surface: Any = ...

    def _col(self, name: str) -> Any:
        if self._columns is None:
            np = _np()
            cols = self._native.columns()
            for k in ("kind", "label", "status", "start"):
                cols[k] = np.array(cols[k], dtype=str)
            cols["self_contact"] = np.array(cols["self_contact"], dtype=bool)
            self._columns = cols
        return self._columns[name]

    points = property(lambda self: self._col("points"), doc="Points p (m), (m, 3).")
    targets = property(lambda self: self._col("targets"), doc="Targets v (m), (m, 3).")
    tensions = property(lambda self: self._col("tensions"), doc="Tensions (N), (m, n_u).")
    labels = property(lambda self: self._col("label"), doc="Row labels, str (m,).")
    status = property(lambda self: self._col("status"), doc="Optimizer status, str (m,).")
    kinds = property(lambda self: self._col("kind"), doc='"ray" or "gap", str (m,).')
    index = property(lambda self: self._col("index"), doc="Row index, int64 (m,).")
    parent = property(lambda self: self._col("parent"), doc="Parent ray, int64 (m,).")
    theta_z = property(lambda self: self._col("theta_z"), doc="Ray angle theta_z (rad).")
    theta_x = property(lambda self: self._col("theta_x"), doc="Ray angle theta_x (rad).")
    distance = property(lambda self: self._col("distance"), doc="|p - v| (m), (m,).")
    iterations = property(lambda self: self._col("iterations"), doc="Iterations per row.")
    residual = property(lambda self: self._col("residual"), doc="Equilibrium residual.")
    wall_seconds = property(lambda self: self._col("wall_seconds"), doc="Solve time (s).")
    start = property(lambda self: self._col("start"), doc="Which start won, str (m,).")
    self_contact = property(
        lambda self: self._col("self_contact"),
        doc="True where the body passes through itself (unphysical), bool (m,).",
    )

    @property
    def summary(self) -> Optional[Dict[str, Any]]:
        """``summary.json``'s content: counts, timings, settings, certificate, ``surface``."""
        if self._summary is ...:
            self._summary = self._native.summary()
        return self._summary

    @property
    def surface(self) -> Optional[Surface]:
        """The closed surface over the points, None when they are not a full sweep."""
        if self._surface is ...:
            s = self._native.surface()
            self._surface = None if s is None else Surface(s)
        return self._surface

    @property
    def volume(self) -> Optional[float]:
        """The surface's enclosed volume (m^3), None without a surface."""
        s = self.surface
        return None if s is None else s.volume

    @property
    def out_dir(self) -> Optional[str]:
        """The run's output folder, None for a run in memory."""
        d = self._native.out_dir
        return None if d is None else os.fspath(d)

    @property
    def n_u(self) -> int:
        """Number of tendons (columns of :attr:`tensions`)."""
        return self._native.n_u

    def to_csv(self, path: PathLike) -> None:
        """Write the rows as a ``boundary.csv`` (the CLI's format), atomically."""
        self._native.to_csv(os.fspath(path))

    def __len__(self) -> int:
        return len(self._native)

    def __repr__(self) -> str:
        n = len(self)
        v = self.volume
        vol = "no surface" if v is None else f"volume {v * 1e6:.3f} cm^3"
        extra = ", interrupted" if self.interrupted else ""
        return f"Boundary({n} rows, {vol}{extra})"


class ForwardCloud:
    """The forward method's equilibria (see :meth:`Scenario.forward`).

    Attributes:
        index: grid or sample index, int64 (N,); tensions: (N, n_u) (N);
        points: tip positions (m), (N, 3), NaN where ``converged`` is False;
        converged: bool (N,); iterations: int64 (N,); residual: float64 (N,);
        excluded: bool (N,), True where the equilibrium passes through the body itself and the
        scenario leaves such points out (``[solver] self_contact = "exclude"``);
        summary: dict as in the CLI's ``summary.json``;
        interrupted: whether Ctrl-C stopped the run (then only the points finished before it are here).
    """

    def __init__(self, d: Dict[str, Any]):
        self.index: np.ndarray = d["index"]
        self.tensions: np.ndarray = d["tensions"]
        self.points: np.ndarray = d["points"]
        self.converged: np.ndarray = d["converged"]
        self.iterations: np.ndarray = d["iterations"]
        self.residual: np.ndarray = d["residual"]
        self.excluded: np.ndarray = d["excluded"]
        self.summary: Dict[str, Any] = d["summary"]
        self.interrupted: bool = bool(self.summary.get("interrupted", False))

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def __repr__(self) -> str:
        return f"ForwardCloud({len(self)} points, {int(self.converged.sum())} converged)"


class Reach:
    """The answer to "can the tip reach this target?" (see :meth:`Scenario.reach`).

    Attributes:
        target, closest: the target and the closest reachable point found (m), shape (3,).
        distance: |closest - target| (m); reachable: distance <= tol; tol (m).
        u: tensions reaching ``closest`` (N), (n_u,).
        status, residual, starts, wall_seconds: how the answer was found.
    """

    def __init__(self, d: Dict[str, Any]):
        np = _np()
        self.target: np.ndarray = np.array(d["target"], dtype=float)
        self.closest: np.ndarray = np.array(d["closest"], dtype=float)
        self.u: np.ndarray = np.array(d["u"], dtype=float)
        self.distance: float = d["distance"]
        self.reachable: bool = d["reachable"]
        self.tol: float = d["tol"]
        self.status: str = d["status"]
        self.residual: float = d["residual"]
        self.starts: int = d["starts"]
        self.wall_seconds: float = d["wall_seconds"]

    def __repr__(self) -> str:
        return f"Reach(reachable={self.reachable}, distance={self.distance:.3e} m)"


class Convergence:
    """A mesh convergence study (see :meth:`Scenario.converge`).

    Attributes:
        levels: one dict per mesh solved, coarsest first: ``refine``, ``tetrahedra``,
            ``nodes``, ``free_dofs``, ``build_seconds``;
        u: the input vectors, (N, n_u);
        displacement: the tip displacement (m) of each level and input, (levels, N, 3), NaN
            where a level has no equilibrium;
        estimates: one dict per input: ``kind`` ``"extrapolated"`` (with ``order``,
            ``displacement`` (3,) and ``errors``, one relative error per level),
            ``"lower_bound"`` (``change``, two levels) or ``"none"`` (``reason``);
        verdict: ``kind`` ``"within"`` (``error``), ``"outside"`` (``error``, ``input``,
            numbered from 1) or ``"unknown"`` (``reason``), at ``tolerance``;
        converged: the verdict is ``"within"``; interrupted: Ctrl-C ended the study early.
    """

    def __init__(self, d: Dict[str, Any]):
        np = _np()
        self.tolerance: float = d["tolerance"]
        self.levels: List[Dict[str, Any]] = d["levels"]
        self.interrupted: bool = bool(d["interrupted"])
        inputs = d["inputs"]
        self.u: np.ndarray = np.array([x["u"] for x in inputs], dtype=float).reshape(
            len(inputs), -1
        )
        disp = np.full((len(self.levels), len(inputs), 3), np.nan)
        for i, x in enumerate(inputs):
            for level, sol in enumerate(x["solves"]):
                if sol["displacement"] is not None:
                    disp[level, i] = sol["displacement"]
        self.displacement: np.ndarray = disp
        self.estimates: List[Dict[str, Any]] = []
        for x in inputs:
            e = dict(x["estimate"])
            if "displacement" in e:
                e["displacement"] = np.array(e["displacement"], dtype=float)
            if e.get("order", 0) is None:
                e["order"] = math.inf
            self.estimates.append(e)
        self.verdict: Dict[str, Any] = d["verdict"]
        self.converged: bool = self.verdict["kind"] == "within"

    def __repr__(self) -> str:
        v = self.verdict
        what = v["kind"] if "error" not in v else f"{v['kind']}, error {100 * v['error']:.3f} %"
        return f"Convergence({len(self.levels)} levels, {self.u.shape[0]} inputs: {what})"


class Comparison(NamedTuple):
    """Two boundaries compared on their ``boundary`` rows (lengths in m)."""

    n_a: int
    n_b: int
    a_to_b_max: float
    b_to_a_max: float
    hausdorff: float
    mean_nearest: float
    per_row_max: float
    per_row_worst: Optional[int]
    matched_rows: int
    tol: float
    within: bool


class Scenario:
    """A scenario (TOML file), validated and with its finite-element model built.

    Create one with :meth:`load` or :meth:`from_toml`.
    """

    def __init__(self, native: "_native.NativeScenario"):
        self._native = native

    @classmethod
    def load(cls, path: PathLike) -> "Scenario":
        """Read, validate and build the scenario file at ``path``.

        Raises :class:`ScenarioError` (a ``ValueError``) naming the file, line, column and
        field of a bad value, ``FileNotFoundError`` when the file is missing."""
        return cls(_native.NativeScenario.load(os.fspath(path)))

    @classmethod
    def from_toml(
        cls, text: str, base_dir: Optional[PathLike] = None, name: str = "<string>"
    ) -> "Scenario":
        """Parse scenario TOML ``text``. Mesh files named in it are found relative to
        ``base_dir`` (default: the current directory); error messages call the text
        ``base_dir/name``."""
        base = None if base_dir is None else os.fspath(base_dir)
        return cls(_native.NativeScenario.from_toml(text, base, name))

    @property
    def path(self) -> Optional[str]:
        """The scenario file, None for text parsed by :meth:`from_toml` without one."""
        p = self._native.path
        return None if p is None else os.fspath(p)

    @property
    def source(self) -> str:
        """The TOML source."""
        return self._native.source

    @property
    def tendons(self) -> List[Tendon]:
        """The tendons, in the order of ``u``."""
        return [Tendon(*t) for t in self._native.tendons]

    @property
    def n_tendons(self) -> int:
        """Number of tendons (the first entries of ``u``)."""
        return len(self._native.tendons)

    @property
    def actuators(self) -> List[Actuator]:
        """Every actuator, in the order of ``u``: the tendons, then the cavities."""
        return [Actuator(*a) for a in self._native.actuators]

    @property
    def n_actuators(self) -> int:
        """Number of actuators (the length of ``u``)."""
        return len(self._native.actuators)

    def mesh(self) -> Mesh:
        """Mesh facts: nodes, tets, free DOFs, support, element quality, volume."""
        return Mesh(self._native.mesh())

    def solve(self, u: Optional[Sequence[float]] = None) -> Solution:
        """The static equilibrium at actuator inputs ``u`` (one per actuator in the order of
        :attr:`actuators`: tendon tensions in N, then cavity pressures in Pa, within the bounds;
        default all zero), solved by Newton's method from rest.

        Raises ``ValueError`` for a wrong ``u`` and :class:`EquilibriumError` when no
        equilibrium is found; its message then gives the highest inputs reached in equilibrium
        on the way from zero (as the command line's ``solve``: past a thin wall's pressure
        maximum there is none)."""
        if u is None:
            u = [0.0] * self.n_actuators
        return Solution(self._native.solve([float(x) for x in u]))

    def boundary(
        self,
        n_z: Optional[int] = None,
        n_x: Optional[int] = None,
        solver: str = "reduced",
        threads: Optional[int] = None,
        out_dir: Optional[PathLike] = None,
        resume: bool = False,
        progress: Union[bool, Callable[[int, int, int], Any]] = True,
        kkt: str = "structured",
        mirror: bool = True,
    ) -> Boundary:
        """The exterior boundary of the tip's workspace (the paper's Algorithm 1).

        Args:
            n_z, n_x: rays per great circle and great circles (default: the scenario's
                ``[rays]``, 72 x 12).
            solver: ``"reduced"`` (equilibrium eliminated, projected Newton in the tensions)
                or ``"full"`` (the (u, q) program through Ipopt).
            threads: worker threads of the reduced solver (default: all cores; the result
                does not depend on it). The full-space solver runs in one thread (Ipopt is
                not thread-safe); ``threads > 1`` with it is a ``ValueError``.
            out_dir: folder for ``boundary.csv`` (checkpointed every 5 s), ``resume.json``,
                ``summary.json`` and the surface files, as the CLI writes them. None: the run
                stays in memory.
            resume: continue the interrupted run in ``out_dir`` (refused when the scenario,
                mesh, ``[rays]`` settings or solver changed, or the run is complete).
            progress: True: a progress bar on stderr when it is a terminal (never otherwise);
                False: nothing; a callable ``f(done, planned, failed)``: called with the rows
                done, the rows planned so far (rays plus the gap points found) and the failed
                rows, at most every 0.1 s and once at the end (e.g. to drive a notebook's
                progress bar). An exception it raises stops the run and is re-raised.
            kkt: the full-space solver's KKT systems: ``"structured"`` or ``"mumps"``.
            mirror: on a mirror-symmetric model (the generated trunks), copy the solutions
                of rays and gaps that are mirror images of earlier ones instead of solving
                them (``start == "mirror"``); False solves every ray, as does ``[rays]
                mirror = false`` in the scenario.

        Ctrl-C stops the run at once (the solves in flight are abandoned);
        ``KeyboardInterrupt`` is raised with the finished rows as ``exc.partial`` (saved in
        ``out_dir`` when given)."""
        d = None if out_dir is None else os.fspath(out_dir)
        n_z, n_x = _count("n_z", n_z), _count("n_x", n_x)
        threads = _count("threads", threads)
        callback = progress if callable(progress) else None
        bar = bool(progress) and callback is None
        try:
            native, interrupted = self._native.boundary(
                n_z, n_x, str(solver), str(kkt), threads, d, bool(resume), bar, callback,
                bool(mirror),
            )
        except KeyboardInterrupt as e:
            _wrap_partial(e, lambda p: Boundary(p, interrupted=True))
            raise
        return Boundary(native, interrupted)

    def forward(
        self,
        nd: Optional[int] = None,
        samples: Optional[int] = None,
        seed: int = 1,
        threads: Optional[int] = None,
        progress: bool = False,
        sequence: Optional[str] = None,
        out_dir: Optional[PathLike] = None,
        resume: bool = False,
        far_step: Optional[float] = None,
    ) -> ForwardCloud:
        """The forward method: the equilibria of ``nd`` evenly spaced inputs per actuator
        (both bounds included, ``nd ** n_u`` points) or of ``samples`` input vectors from
        ``seed``: uniform random (``sequence="random"``, the default), or the first points of
        the Owen-scrambled Sobol sequence (``"sobol"``) or a scrambled Halton sequence
        (``"halton"``), solved in ``threads`` threads (default: all cores).

        ``out_dir``: a folder for ``forward.csv`` (rewritten with the finished points every
        5 s, so even a killed run keeps its work), ``resume.json``, ``summary.json`` and
        ``forward.vtp``, as the CLI writes them. None: the run stays in memory. ``resume``:
        continue the unfinished run in ``out_dir``, keeping every point it finished (refused
        when the scenario, its mesh, the inputs or the solver settings changed, or the run is
        complete).

        ``far_step``: on a model with a coarser level, a point more than this fraction of some
        input's range away from the walk's previous point is solved from rest through that
        level (default 0.25, as ``softreach forward --far-step``); 0 solves every point that
        way, which can pay for scattered samples on a large mesh. The equilibria are the same
        to the solver's tolerance.

        Ctrl-C stops the run within one point's solve per thread; ``KeyboardInterrupt`` is
        raised with every equilibrium finished before it as ``exc.partial`` (a
        :class:`ForwardCloud` whose ``interrupted`` is True; saved in ``out_dir`` when
        given)."""
        try:
            d = self._native.forward(
                _count("nd", nd),
                _count("samples", samples),
                _count("seed", seed),
                _count("threads", threads),
                bool(progress),
                None if sequence is None else str(sequence),
                None if out_dir is None else os.fspath(out_dir),
                bool(resume),
                None if far_step is None else float(far_step),
            )
        except KeyboardInterrupt as e:
            _wrap_partial(e, ForwardCloud)
            raise
        return ForwardCloud(d)

    def converge(
        self,
        u: Optional[Sequence[Sequence[float]]] = None,
        levels: int = 3,
        tol: float = 0.01,
    ) -> Convergence:
        """Is this scenario's mesh fine enough? Solve at each input vector of ``u`` (default:
        each actuator at its upper bound alone) on the mesh and on ``levels - 1`` uniform
        refinements of it (``[mesh] refine`` + 1, + 2, ...; each halves the element size), and
        estimate the mesh's error in the tip displacement: Richardson's estimate from three
        levels, a lower bound from two. The verdict: within ``tol`` (relative) at every input,
        shown outside it, or not shown (as ``softreach converge``, docs/cli.md).

        Ctrl-C stops the study; ``KeyboardInterrupt`` is raised with the finished levels as
        ``exc.partial`` (a :class:`Convergence` whose ``interrupted`` is True)."""
        inputs = None if u is None else [[float(v) for v in row] for row in u]
        try:
            d = self._native.converge(inputs, _count("levels", levels), float(tol))
        except KeyboardInterrupt as e:
            _wrap_partial(e, Convergence)
            raise
        return Convergence(d)

    def reach(self, target: Sequence[float], tol: float = 1e-4) -> Reach:
        """Can the tip reach ``target`` (m, x, y, z)? The closest reachable point found
        (from several starts), its distance and tensions; reachable within ``tol`` (m)."""
        return Reach(self._native.reach([float(x) for x in target], float(tol)))

    def __repr__(self) -> str:
        where = self.path or "<string>"
        return f"Scenario({where!r}, {self.n_tendons} tendons)"


class Verification:
    """A boundary checked ray by ray against clouds (see :func:`verify`): no cloud point may be
    closer to a ray's target than the ray's boundary point.

    Attributes:
        passed: no row is beaten; checked: rows checked; against: cloud points (finite);
        beaten: rows beaten, a cloud point closer to their target by more than ``tol`` (m);
        worst: the smallest margin (m), worst_row: its row;
        violating_rows, violating_rays: the beaten rows (at most 50, worst first) and their rays;
        rows: int64 (checked,), each checked row's index in the boundary;
        margins: float64 (checked,), per checked row the nearest cloud point's distance to its
        target minus the boundary point's (m; negative where a cloud point is closer);
        tol (m).
    """

    def __init__(self, d: Dict[str, Any]):
        c = d["check"]
        self.checked: int = c["checked"]
        self.against: int = c["against"]
        self.beaten: int = c["violations"]
        self.worst: float = c["worst"]
        self.worst_row: Optional[int] = c["worst_row"]
        self.violating_rows: List[int] = c["violating_rows"]
        self.violating_rays: List[int] = c["violating_rays"]
        self.tol: float = c["tol"]
        self.passed: bool = self.beaten == 0
        self.rows: np.ndarray = d["rows"]
        self.margins: np.ndarray = d["margins"]

    def __repr__(self) -> str:
        verdict = "every ray holds" if self.passed else f"{self.beaten} rows beaten"
        return (
            f"Verification({self.checked} rows against {self.against} points: {verdict}, "
            f"worst margin {self.worst:.3e} m)"
        )


def verify(
    boundary: Union[Boundary, PathLike],
    *clouds: Union[Boundary, ForwardCloud, "npt.ArrayLike", PathLike],
    tol: float = 1e-6,
) -> Verification:
    """Check a boundary (object or ``boundary.csv`` path) ray by ray against the union of one
    or more clouds, as ``softreach verify`` does: a row is beaten when some cloud point is
    closer to its target than its boundary point by more than ``tol`` (m).

    A cloud is a :class:`ForwardCloud` (its converged points, those left out for self-contact
    excepted), a :class:`Boundary` (its solved rows), an (n, 3) array of tip positions (m), or
    the path of a ``forward.csv``, ``boundary.csv`` or any CSV with ``px,py,pz`` columns.
    """
    if not (tol >= 0.0 and tol != float("inf")):
        raise ValueError("tol must be a finite length >= 0 in m")
    if not clouds:
        raise ValueError("verify needs at least one cloud to check the boundary against")
    np = _np()

    def cloud(x: Any) -> Any:
        if isinstance(x, ForwardCloud):
            keep = np.asarray(x.converged, dtype=bool) & ~np.asarray(x.excluded, dtype=bool)
            return np.ascontiguousarray(x.points[keep], dtype=np.float64).reshape(-1, 3)
        if isinstance(x, Boundary):
            return x._native
        if isinstance(x, (str, os.PathLike)):
            return os.fspath(x)
        a = np.ascontiguousarray(x, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(f"a cloud array must have shape (n, 3), got {a.shape}")
        return a

    b = boundary._native if isinstance(boundary, Boundary) else os.fspath(boundary)
    return Verification(_native.verify(b, [cloud(c) for c in clouds], float(tol)))


def read_boundary(path: PathLike) -> Boundary:
    """Read a ``boundary.csv`` written by the CLI or :meth:`Boundary.to_csv` (and the
    ``summary.json`` beside it, when there is one)."""
    return Boundary(_native.read_boundary(os.fspath(path)))


def compare(
    a: Union[Boundary, PathLike], b: Union[Boundary, PathLike], tol: float = 1e-4
) -> Comparison:
    """Compare two boundaries (objects or ``boundary.csv`` paths) as ``softreach compare``
    does: symmetric Hausdorff distance, mean nearest distance and per-row deviations of their
    boundary rows; ``within`` when the Hausdorff distance is at most ``tol`` (m)."""
    if not (tol >= 0.0):
        raise ValueError("tol must be a length >= 0 in m")

    def side(x: Union[Boundary, PathLike]) -> Any:
        return x._native if isinstance(x, Boundary) else os.fspath(x)

    c = _native.compare(side(a), side(b))
    return Comparison(**c, tol=float(tol), within=c["hausdorff"] <= tol)
