"""What a controller has learned, and what it belongs to: kept in a file, it restarts the controller
where it was, bit for bit (docs/operations.md)."""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass

import numpy as np

from ._checks import PHYSICAL_MEMORY, same_dt
from .model import Carima, PointToPoint

FORMAT = "ipilc-state"
VERSION = 5  # 2: the actuator limits are part of the identity; 3: the sample time dt; 4: ny, nu; 5: output limits
READS = (2, 3, 4, 5)  # a version-2 file loads with dt unknown; versions 2 and 3 are SISO; before 5, no output limits
# The largest iteration a state may hold: every later batch count stays exact, in int64 and as a float.
MAX_ITERATION = 2**53 - 1


@dataclass(frozen=True, eq=False)
class State:
    """The learned state after batch ``k = iteration``, with the design and task it belongs to.

    The batch memory (eq. 11 works on increments from it) is the whole of what IPILC learns:
    ``y(., k)`` as the controller kept it (measured), ``u(., k)`` and the reference ``r(., k+1)``
    the next batch tracks. :meth:`IPILC.run` and :meth:`IPILC.online` take it as ``state=`` and
    continue with batch ``k + 1``, refusing a state that belongs to another model, tuning, task or
    reference. Get one from ``Result.state`` or ``Online.state()``; keep it with :meth:`save`.

    Its arrays are float64 whatever the precision of the run that made it (float32 values are exact
    in float64), so a float32 run continued from it in float32 is bit for bit too.

    With ny outputs and nu inputs (docs/mimo.md) the memory has a channel axis: y and the reference
    (T+1, ny), u (T, nu).

    Attributes
    ----------
    y : ndarray, shape (T+1,) or (T+1, ny)
        ``y(t, k)`` as the controller kept it.
    u : ndarray, shape (T,) or (T, nu)
        ``u(t, k)``.
    reference : ndarray, shape (T+1,) or (T+1, ny)
        ``r(t, k+1)``, the reference of the next batch (eqs. 7-8).
    iteration : int
        ``k``, the batches run so far (0: none; the memory is iteration 0).
    model : Carima
        The controller's model.
    N, M : int
        The horizons.
    Q, S : ndarray
        The weights, (N ny, N ny) and (M nu, M nu).
    gamma : float
        The learning gain.
    task : PointToPoint
        The task.
    reference_mode : {'updating', 'fixed'}
        The reference of eqs. (7)-(8).
    lambda0 : float or ndarray of shape (ny,)
        The rate of eq. (8) (0 with the fixed reference); one per output, or one for all.
    limits : ndarray, shape (4, T nu)
        The design's actuator limits u_min, u_max, du_max, v_max at t = 0..T-1, time-major with nu
        inputs (absent ones -inf or inf): a state learned under limits belongs to a design with the
        same limits.
    output_limits : ndarray, shape (2, T ny)
        The design's output limits y_min, y_max at t = 1..T, time-major with ny outputs (absent ones
        -inf or inf; files before version 5 have none): part of the identity as the input limits are.
    """

    y: np.ndarray
    u: np.ndarray
    reference: np.ndarray
    iteration: int
    model: Carima
    N: int
    M: int
    Q: np.ndarray
    S: np.ndarray
    gamma: float
    task: PointToPoint
    reference_mode: str
    lambda0: float
    limits: np.ndarray
    output_limits: np.ndarray | None = None  # None: none (as _output_limits(None, ..)); __post_init__ fills it

    def __post_init__(self) -> None:
        if self.output_limits is None:
            object.__setattr__(self, "output_limits", _output_limits(None, self.task.T, self.model.ny))

    @classmethod
    def of(cls, ctl, task: PointToPoint, reference_mode: str, lambda0: float, y, u, reference, iteration: int) -> State:
        """The state of a design after `iteration` batches: the batch memory y, u and the reference
        r(., k+1), kept as float64, with what `ctl` (an IPILC), the task and the reference are.

        Parameters
        ----------
        ctl : IPILC
            The design (model, N, M, Q, S, gamma).
        task : PointToPoint
            The task.
        reference_mode : {'updating', 'fixed'}
            The reference.
        lambda0 : float
            The rate of eq. (8) as applied (0 with the fixed reference).
        y, u, reference : array_like
            ``y(., k)``, ``u(., k)`` and ``r(., k+1)``.
        iteration : int
            ``k``.

        Returns
        -------
        State
        """
        ny, nu = ctl.model.ny, ctl.model.nu
        siso = ctl.model.is_siso
        return cls(  # the memory in the model's shapes (the core hands it flat and time-major)
            y=np.asarray(y, dtype=np.float64).reshape((-1,) if siso else (-1, ny)),
            u=np.asarray(u, dtype=np.float64).reshape((-1,) if siso else (-1, nu)),
            reference=np.asarray(reference, dtype=np.float64).reshape((-1,) if siso else (-1, ny)),
            iteration=int(iteration),
            model=ctl.model,
            N=ctl.N,
            M=ctl.M,
            Q=ctl.Q,
            S=ctl.S,
            gamma=ctl.gamma,
            task=task,
            reference_mode=reference_mode,
            lambda0=lambda0,
            limits=_limits(ctl.constraints, task.T, nu),
            output_limits=_output_limits(ctl.constraints, task.T, ny),
        )

    def __repr__(self) -> str:
        return (
            f"State(iteration={self.iteration}, T={self.task.T}, reference={self.reference_mode!r}, "
            f"model={self.model!r})"
        )

    def differences(self, ctl, task: PointToPoint, reference_mode: str, lambda0: float) -> list[str]:
        """What differs between this state's design and task and the given ones.

        Parameters
        ----------
        ctl : IPILC
            The design (model, N, M, Q, S, gamma).
        task : PointToPoint
            The task.
        reference_mode : {'updating', 'fixed'}
            The reference.
        lambda0 : float
            The rate of eq. (8) as applied (0 with the fixed reference).

        Returns
        -------
        list of str
            The names that differ (a, b, N, M, Q, S, gamma, times, values, T, dt, reference_mode,
            lambda0, limits, output_limits; dt only when both know theirs); empty when the state belongs to them.
        """
        mine = self._identity()
        theirs = _identity(
            ctl.model,
            ctl.N,
            ctl.M,
            ctl.Q,
            ctl.S,
            ctl.gamma,
            task,
            reference_mode,
            lambda0,
            _limits(ctl.constraints, task.T, ctl.model.nu),
            _output_limits(ctl.constraints, task.T, ctl.model.ny),
        )
        return [name for name in mine if not _same(name, mine[name], theirs[name])]

    def check(self, ctl, task: PointToPoint, reference_mode: str, lambda0: float) -> None:
        """ValueError naming each difference, unless this state belongs to this design and task.

        Parameters
        ----------
        ctl, task, reference_mode, lambda0
            As in :meth:`differences`.
        """
        problem = self.problem()
        if problem:
            raise ValueError(problem)
        mine, theirs = (self.model.ny, self.model.nu), (ctl.model.ny, ctl.model.nu)
        if mine != theirs:
            raise ValueError(
                f"this state is of a model with {mine[0]} output(s) and {mine[1]} input(s), the design's has "
                f"{theirs[0]} and {theirs[1]} (the state's: {self!r})"
            )
        diff = self.differences(ctl, task, reference_mode, lambda0)
        if diff:
            raise ValueError(
                f"this state belongs to another design or task: {', '.join(diff)} differ (the state's: {self!r})"
            )

    def _identity(self) -> dict:
        return _identity(
            self.model,
            self.N,
            self.M,
            self.Q,
            self.S,
            self.gamma,
            self.task,
            self.reference_mode,
            self.lambda0,
            self.limits,
            self.output_limits,
        )

    def save(self, path: str | os.PathLike) -> None:
        """Write the state to a ``.npz`` file (NumPy's zip of arrays, CRC-checked, no pickle).

        Parameters
        ----------
        path : str or path-like
            The file; NumPy adds ``.npz`` when the name lacks it.
        """
        np.savez(
            path,
            format=np.array(FORMAT),
            version=np.array(VERSION),
            y=self.y.ravel(),  # flat and time-major, as the core holds it (_MEMBERS)
            u=self.u.ravel(),
            reference=self.reference.ravel(),
            iteration=np.array(self.iteration),
            **self._identity(),
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> State:
        """Read a state written by :meth:`save`.

        Parameters
        ----------
        path : str or path-like
            The ``.npz`` file.

        Returns
        -------
        State

        Raises
        ------
        ValueError
            If the file is not an ipilc state (truncated, corrupted, another format or version), or
            its arrays do not fit together.
        """
        name = repr(os.fspath(path))
        with open(path, "rb") as fh:  # ours to close, whatever the zip holds (FileNotFoundError as is)
            d = _read_members(fh, name)
        ny = int(d["ny"])
        order = d["times"].astype(np.int64) * ny + d["outputs"]  # the points by (time, output), as saved
        if d["outputs"].size and not (0 <= d["outputs"].min() and d["outputs"].max() < ny):
            raise ValueError(f"{name}: the state's points name outputs outside 0..{ny - 1}")
        if np.any(np.diff(order) <= 0):
            raise ValueError(f"{name}: the state's points are not in order of time and output")
        try:
            dt = None if np.isnan(d["dt"]) else float(d["dt"])
            ny, nu, T = int(d["ny"]), int(d["nu"]), int(d["T"])
            if ny == nu == 1:
                model = Carima.from_polynomials(np.r_[1.0, d["a"]], np.r_[0.0, d["b"]], dt=dt)
                task = PointToPoint(d["times"], d["values"], T, dt=dt)
                lambda0 = float(d["lambda0"].reshape(-1)[0])
                memory = {"y": d["y"], "u": d["u"], "reference": d["reference"]}
            else:  # the blocks A_1..A_n, B_1..B_m and each output's points (docs/mimo.md)
                model = Carima(d["a"].reshape(-1, ny, ny), d["b"].reshape(-1, ny, nu), dt=dt)
                outputs = d["outputs"]
                task = PointToPoint(
                    [d["times"][outputs == j] for j in range(ny)],
                    [d["values"][outputs == j] for j in range(ny)],
                    T,
                    dt=dt,
                )
                rates = d["lambda0"]
                lambda0 = float(rates[0]) if np.all(rates == rates[0]) else rates
                memory = {"y": d["y"].reshape(-1, ny), "u": d["u"].reshape(-1, nu), "reference": d["reference"]}
                memory["reference"] = memory["reference"].reshape(-1, ny)
            state = cls(
                **memory,
                iteration=int(d["iteration"]),
                model=model,
                N=int(d["N"]),
                M=int(d["M"]),
                Q=d["Q"],
                S=d["S"],
                gamma=float(d["gamma"]),
                task=task,
                reference_mode=str(d["reference_mode"]),
                lambda0=lambda0,
                limits=d["limits"],
                output_limits=d.get("output_limits"),
            )
        except (TypeError, ValueError, OverflowError) as e:
            raise ValueError(f"{name}: the state's values do not fit together: {e}") from None
        problem = state.problem()
        if problem:
            raise ValueError(f"{name}: {problem}")
        return state

    def problem(self) -> str:
        """What is wrong with this state by itself (shapes, count), or '' when nothing is."""
        T, ny, nu = self.task.T, self.model.ny, self.model.nu
        siso = self.model.is_siso
        shapes = {
            "y": (T + 1,) if siso else (T + 1, ny),
            "u": (T,) if siso else (T, nu),
            "reference": (T + 1,) if siso else (T + 1, ny),
            "Q": (self.N * ny, self.N * ny),
            "S": (self.M * nu, self.M * nu),
            "limits": (4, T * nu),
            "output_limits": (2, T * ny),
        }
        for field, shape in shapes.items():
            have = np.shape(getattr(self, field))
            if have != shape:
                return f"the state's {field} has shape {have}, its task and tuning need {shape}"
        if not 0 <= self.iteration <= MAX_ITERATION:
            return f"the state's iteration must lie in 0..{MAX_ITERATION}, got {self.iteration}"
        return ""


_IDENTITY = (
    "a", "b", "N", "M", "Q", "S", "gamma", "times", "values", "T", "dt", "reference_mode", "lambda0", "limits",
    "ny", "nu", "outputs", "output_limits",
)  # fmt: skip
_CHANNELS = ("ny", "nu", "outputs")  # from version 4 (versions 2 and 3: SISO)

# The members of a state file and what each must be: its kind (f: float64, i: an integer, U: text)
# and its shape, in the sizes that the scalars T, N, M, ny, nu and the lengths s (times), na (a), nb
# (b) give. Every array is flat and time-major as the core holds it (y: (T+1) ny values; a: the
# blocks A_1..A_n, n ny ny values); versions 2 and 3 are SISO (ny = nu = 1, lambda0 a scalar).
_MEMBERS = {
    "format": ("U", ()),
    "version": ("i", ()),
    "T": ("i", ()),
    "N": ("i", ()),
    "M": ("i", ()),
    "iteration": ("i", ()),
    "gamma": ("f", ()),
    "lambda0": ("f", ()),  # from version 4: ("ny",), one rate per output
    "dt": ("f", ()),  # seconds, NaN when unknown (from version 3)
    "ny": ("i", ()),  # from version 4
    "nu": ("i", ()),
    "reference_mode": ("U", ()),
    "y": ("f", ("(T+1)ny",)),
    "u": ("f", ("T nu",)),
    "reference": ("f", ("(T+1)ny",)),
    "Q": ("f", ("N ny", "N ny")),
    "S": ("f", ("M nu", "M nu")),
    "limits": ("f", (4, "T nu")),
    "output_limits": ("f", (2, "T ny")),  # from version 5
    "times": ("i", ("s",)),
    "outputs": ("i", ("s",)),  # from version 4
    "values": ("f", ("s",)),
    "a": ("f", ("na",)),
    "b": ("f", ("nb",)),
}
_MAX_CHANNELS = 1000  # of ny and nu: bounded before any array is read
_KINDS = {"f": "float64", "i": "an integer", "U": "text"}
_HEADER_BYTES = 64 * 2**10  # an .npy member's header and a scalar fit in this (NumPy writes a few hundred)
_TEXT_CHARS = 64  # the longest text member (the format tag, the reference mode)
_MAX_ORDER = 10_000  # of a and b: far beyond any model, and bounded before they are read


class _NotAState(Exception):
    """The file holds no ipilc state (a member missing, or of another kind)."""


def _read_members(fh, name: str) -> dict:
    """The members of a state file that _MEMBERS names, each checked against its kind and shape from
    the array's header before its data is read: no other member is decompressed, no member whose
    size in the zip's directory exceeds what its sizes need (the header within _HEADER_BYTES) is
    opened, and what is read is the memory that the state's own sizes need (3T + 2 values of memory,
    4T of limits, 2T of output limits)."""
    from . import _core

    try:
        with zipfile.ZipFile(fh) as z:
            files = {info.filename.removesuffix(".npy"): info for info in z.infolist()}
            d = {}
            for key, kind in (("format", "U"), ("version", "i")):  # first: they say which members follow
                if key not in files:
                    raise _NotAState(f"missing {key!r}")
                if files[key].file_size > _HEADER_BYTES:
                    raise _NotAState(f"its {key} takes {files[key].file_size} bytes, more than a scalar needs")
                dtype, have = _header(z, files[key])
                if dtype.kind not in ("U" if kind == "U" else "iu") or have != () or dtype.itemsize > 4 * _TEXT_CHARS:
                    raise _NotAState(f"its {key} is {dtype} of shape {have}, not {_KINDS[kind]}")
                d[key] = _read(z, files[key])
            if str(d["format"]) != FORMAT:
                raise _NotAState("its format tag")
            version = int(d["version"])
            if version not in READS:
                raise ValueError(
                    f"{name} is an ipilc state of version {d['version'].tolist()!r}; this ipilc reads versions "
                    + ", ".join(map(str, READS))
                )
            members = dict(_MEMBERS)
            if version < 3:  # the sample time, from version 3
                del members["dt"]
            if version < 4:  # the channels, from version 4 (versions 2 and 3: SISO)
                for key in _CHANNELS:
                    del members[key]
            else:
                members["lambda0"] = ("f", ("ny",))
            if version < 5:  # the output limits, from version 5 (before: none)
                del members["output_limits"]
            missing = [key for key in members if key not in files]
            if missing:
                raise ValueError(
                    f"{name} is an ipilc state of version {version} without its {', '.join(missing)}; this ipilc "
                    f"reads versions {', '.join(map(str, READS))}"
                )
            for key, (_, shape) in members.items():  # before any header is read: a scalar's member is small
                if shape == () and files[key].file_size > _HEADER_BYTES:
                    raise _NotAState(f"its {key} takes {files[key].file_size} bytes, more than a scalar needs")
            prefix = {key: _header_size(z, files[key]) for key in members}  # the .npy header's length
            for key, length in prefix.items():  # an array's header alone must fit, too
                if length > _HEADER_BYTES:
                    raise _NotAState(f"its {key} has a header of more than {_HEADER_BYTES} bytes")
            headers = {key: _header(z, files[key]) for key in members}
            for key, (kind, shape) in members.items():
                dtype, have = headers[key]
                ok = dtype == np.float64 if kind == "f" else dtype.kind in ("iu" if kind == "i" else "U")
                ok = ok and (kind != "U" or dtype.itemsize <= 4 * _TEXT_CHARS)
                if not ok or len(have) != len(shape):
                    raise _NotAState(f"its {key} is {dtype} of shape {have}, not {_KINDS[kind]} with {len(shape)} axes")
            d.update({key: _read(z, files[key]) for key, (_, shape) in members.items() if shape == () and key not in d})
            if "dt" not in members:
                d["dt"] = np.array(np.nan)
            if "ny" not in members:  # versions 2 and 3: SISO
                d["ny"], d["nu"] = np.array(1), np.array(1)
            T, N, M, ny, nu = (int(d[k]) for k in ("T", "N", "M", "ny", "nu"))
            if not (1 <= T <= _core.max_T and 1 <= M <= N <= _core.max_N):
                raise ValueError(f"{name}: the state's sizes are out of range: T = {T}, N = {N}, M = {M}")
            if not (1 <= ny <= _MAX_CHANNELS and 1 <= nu <= _MAX_CHANNELS):
                raise ValueError(f"{name}: the state's channels are out of range: ny = {ny}, nu = {nu}")
            sizes = {"T": T, "T+1": T + 1, "N": N, "M": M, "ny": ny}
            sizes.update({"(T+1)ny": (T + 1) * ny, "T nu": T * nu, "T ny": T * ny, "N ny": N * ny, "M nu": M * nu})
            sizes.update(s=headers["times"][1][0], na=headers["a"][1][0], nb=headers["b"][1][0])
            blocks_a, blocks_b = ny * ny, ny * nu  # values of one block A_i, B_j
            if sizes["na"] % blocks_a or sizes["nb"] % blocks_b or not (sizes["na"] and sizes["nb"]):
                raise ValueError(
                    f"{name}: the state's model is not whole blocks: {sizes['na']} values of A in blocks of "
                    f"{blocks_a}, {sizes['nb']} of B in blocks of {blocks_b}"
                )
            orders = sizes["na"] // blocks_a, sizes["nb"] // blocks_b
            if sizes["s"] > T * ny or max(orders) > _MAX_ORDER:
                raise ValueError(
                    f"{name}: the state's task or model is out of range: {sizes['s']} critical times for T = {T}, "
                    f"orders {orders[0]} and {orders[1]}"
                )
            need_bytes = 0
            for key, (_, shape) in members.items():
                need = tuple(sizes[x] if isinstance(x, str) else x for x in shape)
                if headers[key][1] != need:
                    raise ValueError(f"{name}: the state's {key} has shape {headers[key][1]}, its sizes need {need}")
                data = headers[key][0].itemsize * int(np.prod(need))
                if files[key].file_size != prefix[key] + data:  # the data is all there, and nothing else
                    raise _NotAState(
                        f"its {key} takes {files[key].file_size} bytes, its shape needs {prefix[key] + data}"
                    )
                need_bytes += data
            if PHYSICAL_MEMORY is not None and need_bytes > PHYSICAL_MEMORY // 2:
                raise ValueError(
                    f"{name}: the state's arrays need {need_bytes / 2**30:.3g} GiB, more than half this "
                    "machine's memory"
                )
            d.update({key: _read(z, files[key]) for key in members if key not in d})
            if "outputs" not in d:  # versions 2 and 3: every point is the one output's
                d["outputs"] = np.zeros(sizes["s"], dtype=np.int64)
    except _NotAState as e:
        raise ValueError(f"{name} is not an ipilc state file ({e})") from None
    except ValueError as e:
        if str(e).startswith(name):
            raise
        raise ValueError(f"{name} is not a readable ipilc state file: ValueError: {e}") from None
    except Exception as e:  # a damaged zip can raise nearly anything (zipfile: NotImplementedError, ..)
        raise ValueError(f"{name} is not a readable ipilc state file: {type(e).__name__}: {e}") from None
    return d


def _header_size(z: zipfile.ZipFile, info: zipfile.ZipInfo) -> int:
    """The bytes before an .npy member's data: its magic, version and length field (10 or 12 bytes)
    and the header length they declare, read from its first 12 bytes before NumPy reads it."""
    with z.open(info) as f:
        start = f.read(12)
    if len(start) < 10 or start[:6] != b"\x93NUMPY":
        raise _NotAState("a member is not an .npy array")
    if start[6] == 1:
        return 10 + int.from_bytes(start[8:10], "little")
    if len(start) < 12:
        raise _NotAState("a member is not an .npy array")
    return 12 + int.from_bytes(start[8:12], "little")


def _header(z: zipfile.ZipFile, info: zipfile.ZipInfo) -> tuple[np.dtype, tuple]:
    """The dtype and shape that an .npy member declares, from its header alone."""
    with z.open(info) as f:
        version = np.lib.format.read_magic(f)
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(f)
    return dtype, shape


def _read(z: zipfile.ZipFile, info: zipfile.ZipInfo) -> np.ndarray:
    with z.open(info) as f:
        return np.lib.format.read_array(f, allow_pickle=False)


def _limits(constraints, T: int, nu: int = 1) -> np.ndarray:
    """A design's actuator limits (an ipilc.Constraints or None) over t = 0..T-1, time-major with nu
    inputs (4, T nu), absent ones -inf or inf."""
    if constraints is None:  # a read-only view of one column: a run's memory stays 32 bytes a sample
        return np.broadcast_to(np.array([[-np.inf], [np.inf], [np.inf], [np.inf]]), (4, T * nu))
    return np.array([np.ravel(np.transpose(a)) for a in constraints.arrays(T, nu).values()], dtype=np.float64)


def _output_limits(constraints, T: int, ny: int = 1) -> np.ndarray:
    """A design's output limits (an ipilc.Constraints or None) over t = 1..T, time-major with ny
    outputs (2, T ny), absent ones -inf or inf."""
    if constraints is None or not constraints.outputs():
        return np.broadcast_to(np.array([[-np.inf], [np.inf]]), (2, T * ny))
    return np.array([np.ravel(np.transpose(a)) for a in constraints.output_arrays(T, ny).values()], dtype=np.float64)


def _identity(
    model: Carima, N, M, Q, S, gamma, task: PointToPoint, reference_mode: str, lambda0, limits, output_limits
) -> dict:
    """The design and task a state belongs to, as the arrays a file keeps (one order: _IDENTITY):
    flat and time-major, the model's blocks and the points sorted by (time, output) as the core
    takes them, one rate per output."""
    times, outputs, targets = task.flat()  # (kept as int64, as files before version 4 have times)
    members = (
        model.a_blocks.ravel(),
        model.b_blocks.ravel(),
        np.array(N),
        np.array(M),
        Q,
        S,
        np.array(float(gamma)),
        times.astype(np.int64),
        targets,
        np.array(task.T),
        np.array(_dt(model, task)),
        np.array(reference_mode),
        np.broadcast_to(np.asarray(lambda0, dtype=np.float64), (model.ny,)).copy(),
        np.asarray(limits, dtype=np.float64),
        np.array(model.ny),
        np.array(model.nu),
        outputs.astype(np.int64),
        np.asarray(output_limits, dtype=np.float64),
    )
    return dict(zip(_IDENTITY, members))


def _dt(model: Carima, task: PointToPoint) -> float:
    """The sample time a state keeps: the task's, else the model's; NaN when neither knows it."""
    dt = task.dt if task.dt is not None else model.dt
    return np.nan if dt is None else float(dt)


def _same(name: str, mine: np.ndarray, theirs: np.ndarray) -> bool:
    """One member of two identities agrees; dt only where both know it (same_dt)."""
    if name == "dt":
        a, b = (None if np.isnan(x) else float(x) for x in (mine, theirs))
        return same_dt(a, b)
    return np.array_equal(mine, theirs)
