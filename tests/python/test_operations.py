"""Running on a real process (docs/operations.md): a start from a recorded batch, the learned state
saved and restored, interrupted batches, measurement noise and the learning gain."""

import io
import pickle

import numpy as np
import pytest
from agree import assert_agree
from loop import batch, drive

import ipilc
from ipilc import oracle

CASE = ipilc.paper_case("stable")
CTL = ipilc.IPILC(CASE.model, **CASE.tuning)
TASK = CASE.task
T = TASK.T

# A heated vessel in degrees: the sensor reads 20 at rest (an offset that repeats every batch).
VESSEL = ipilc.Carima(a=[-0.9], b=[0.05, 0.03])
VESSEL_CTL = ipilc.IPILC(VESSEL, N=6, M=3, Q=5.0, S=0.1)
DEVIATION = ipilc.PointToPoint([30, 60, 90], [0.6, 1.0, 0.8], 100)
DEGREES = ipilc.PointToPoint([30, 60, 90], [20.6, 21.0, 20.8], 100)


def assert_same(a, b):
    """Bit for bit: errors, inputs, outputs and references of two runs."""
    for name in ("errors", "u", "y", "reference"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# --- start from a recorded batch ---------------------------------------------------------------


@pytest.mark.parametrize("reference", ["updating", "fixed"])
def test_warm_start_from_a_batch_equals_running_on(reference):
    whole = CTL.run(TASK, 30, reference=reference)
    first = CTL.run(TASK, 10, reference=reference)
    rest = CTL.run(
        TASK, 20, reference=reference, initial_batch=(first.u[-1], first.y[-1]), initial_reference=first.state.reference
    )
    np.testing.assert_array_equal(rest.errors, whole.errors[10:])
    np.testing.assert_array_equal(rest.u, whole.u[10:])
    np.testing.assert_array_equal(rest.y, whole.y[10:])
    np.testing.assert_array_equal(rest.reference, whole.reference[10:])


def test_a_state_continues_the_run_and_numbers_on():
    whole = CTL.run(TASK, 30)
    first = CTL.run(TASK, 10, keep="last")
    rest = CTL.run(TASK, 20, state=first.state)
    np.testing.assert_array_equal(rest.errors, whole.errors[10:])
    np.testing.assert_array_equal(rest.u, whole.u[10:])
    assert rest.k.tolist() == list(range(11, 31)) and rest.state.iteration == 30


def test_an_offset_that_repeats_is_harmless_from_a_recorded_batch():
    """In degrees (the sensor adds 20), iteration 0 taken as y = 0 gives a huge first input; the
    plant's own first batch (u = 0, y = 20) gives the deviation-variable run back."""
    K = 30
    offset = np.full((K, 101), 20.0)
    deviation = VESSEL_CTL.run(DEVIATION, K)
    naive = VESSEL_CTL.run(DEGREES, K, noise=offset)
    recorded = VESSEL_CTL.run(DEGREES, K, noise=offset, initial_batch=(np.zeros(100), np.full(101, 20.0)))
    peak = np.abs(deviation.u).max()
    assert np.abs(naive.u).max() > 50 * peak  # the spike of the issue
    assert (f"{np.abs(naive.u).max():.0f}", f"{peak:.2f}") == ("99", "1.35")  # as docs/operations.md quotes
    assert abs(np.abs(recorded.u).max() - peak) <= 0.1 * peak
    assert_agree(recorded.u, deviation.u, 1e-9, "u")
    assert_agree(recorded.errors, deviation.errors, 1e-9, "E_p")
    np.testing.assert_allclose(recorded.state.reference, deviation.state.reference + 20.0, rtol=0, atol=1e-9)


def test_the_initial_reference_starts_from_the_recorded_output():
    r = CTL.initial_reference(TASK, "smooth", start=20.0)
    assert r[0] == 20.0 and r[TASK.times[0]] == TASK.values[0]
    for shape in ("smooth", "linear", "zero"):
        np.testing.assert_allclose(
            CTL.initial_reference(TASK, shape, start=3.0), oracle.reference_init(TASK, shape, 3.0), rtol=0, atol=1e-12
        )


def test_online_from_a_recorded_batch_equals_run():
    first = CTL.run(TASK, 4)
    batch = (first.u[-1], first.y[-1])
    res = CTL.run(TASK, 5, initial_batch=batch, initial_reference=first.state.reference)
    online = CTL.online(TASK, initial_batch=batch, initial_reference=first.state.reference)
    errors, us, _ = drive(online, CASE.model, 5)
    assert_agree(errors, res.errors, 1e-12, "E_p")
    assert_agree(us, res.u, 1e-12, "u")


# --- save and restore --------------------------------------------------------------------------


def test_save_and_restore_through_a_file_is_bit_for_bit(tmp_path):
    on = CTL.online(TASK)
    drive(on, CASE.model, 10)
    on.save(tmp_path / "learned.npz")
    errors_on, us_on, _ = drive(on, CASE.model, 5)
    state = ipilc.State.load(tmp_path / "learned.npz")
    assert state.iteration == 10
    restored = CTL.online(TASK, state=state)
    assert restored.iteration == 10
    errors, us, _ = drive(restored, CASE.model, 5)
    np.testing.assert_array_equal(errors, errors_on)
    np.testing.assert_array_equal(us, us_on)
    np.testing.assert_array_equal(restored.reference, on.reference)


def test_a_run_state_saved_restores_a_run(tmp_path):
    first = CTL.run(TASK, 10)
    first.state.save(tmp_path / "s")  # NumPy adds .npz
    rest = CTL.run(TASK, 5, state=ipilc.State.load(tmp_path / "s.npz"))
    assert_same(rest, CTL.run(TASK, 5, state=first.state))
    np.testing.assert_array_equal(rest.errors, CTL.run(TASK, 15).errors[10:])


def test_pickle_keeps_ipilc_online_and_results():
    on = CTL.online(TASK, reference="fixed")
    drive(on, CASE.model, 6)
    copy = pickle.loads(pickle.dumps(on))
    assert copy.iteration == 6 and repr(copy) == repr(on)
    np.testing.assert_array_equal(drive(copy, CASE.model, 3)[1], drive(on, CASE.model, 3)[1])
    ctl = pickle.loads(pickle.dumps(CTL))
    assert repr(ctl) == repr(CTL)
    assert_same(ctl.run(TASK, 3), CTL.run(TASK, 3))
    res = CTL.run(TASK, 3, noise=np.full((3, T + 1), 0.01))
    back = pickle.loads(pickle.dumps(res))
    assert_same(back, res)
    np.testing.assert_array_equal(back.y_measured, res.y_measured)
    np.testing.assert_array_equal(back.state.u, res.state.u)


def test_an_open_batch_is_not_kept():
    on = CTL.online(TASK)
    on.begin_batch()
    on.step(0.0)
    with pytest.raises(RuntimeError, match="during a batch"):
        on.state()
    with pytest.raises(RuntimeError, match="during a batch"):
        pickle.dumps(on)
    on.abort_batch()
    assert on.state().iteration == 0


@pytest.mark.parametrize(
    "other, names",
    [
        (dict(task=ipilc.PointToPoint([32, 40, 65, 92], [6, 8, -5, 10], 100)), ["values"]),
        (dict(task=ipilc.PointToPoint([32, 40, 65, 90], [6, 8, -5, 9], 100)), ["times"]),
        (dict(ctl=ipilc.IPILC(CASE.model, N=4, M=3, Q=5.0, S=2.0)), ["S"]),
        (dict(ctl=ipilc.IPILC(CASE.model, N=4, M=3, Q=5.0, S=1.0, gamma=0.5)), ["gamma"]),
        (dict(ctl=ipilc.IPILC(ipilc.Carima([-1.5, 0.7], [1.0, 0.4]), N=4, M=3, Q=5.0, S=1.0)), ["b"]),
        (dict(reference="fixed"), ["reference_mode", "lambda0"]),
        (dict(lambda0=-0.5), ["lambda0"]),
    ],
)
def test_a_state_of_another_design_or_task_is_refused(other, names):
    state = CTL.run(TASK, 3).state
    ctl, task = other.get("ctl", CTL), other.get("task", TASK)
    kw = {k: v for k, v in other.items() if k in ("reference", "lambda0")}
    with pytest.raises(ValueError, match="belongs to another design or task: " + ", ".join(names) + " differ"):
        ctl.run(task, 2, state=state, **kw)
    with pytest.raises(ValueError, match="belongs to another"):
        ctl.online(task, state=state, **kw)


def test_a_state_learned_under_limits_belongs_to_those_limits(tmp_path):
    """A state from a constrained run restores into the same limits only: into the design without
    them its inputs would leave the bound the state was learned under (0.5 here)."""
    limits = ipilc.Constraints(u_min=-0.5, u_max=0.5)
    bounded = ipilc.IPILC(CASE.model, **CASE.tuning, constraints=limits)
    state = bounded.run(TASK, 5).state
    with pytest.raises(ValueError, match="belongs to another design or task: limits differ"):
        CTL.run(TASK, 2, state=state)
    with pytest.raises(ValueError, match="limits differ"):
        ipilc.IPILC(CASE.model, **CASE.tuning, constraints=ipilc.Constraints(u_min=-0.5, u_max=0.6)).online(
            TASK, state=state
        )
    state.save(tmp_path / "bounded")
    loaded = ipilc.State.load(tmp_path / "bounded.npz")
    np.testing.assert_array_equal(loaded.limits, state.limits)
    with pytest.raises(ValueError, match="limits differ"):
        CTL.run(TASK, 2, state=loaded)
    more = bounded.run(TASK, 3, state=loaded)
    assert_same(more, bounded.run(TASK, 3, state=state))
    assert np.abs(more.u).max() <= 0.5


def test_a_state_learned_under_output_limits_belongs_to_those_limits(tmp_path):
    """Output limits are part of a state's identity as the input bounds are: a state learned under
    y_max restores into that limit only, saved and loaded with it (file version 5); a version-4 file,
    which has none, loads as a state without output limits."""
    limited = ipilc.IPILC(CASE.model, **CASE.tuning, constraints=ipilc.Constraints(y_max=[9.03, 9.5]))
    with pytest.raises(ValueError, match="y_max must be a scalar or have 100 values"):
        limited.run(TASK, 1)
    y_max = np.full(TASK.T, 9.03)
    limited = ipilc.IPILC(CASE.model, **CASE.tuning, constraints=ipilc.Constraints(y_max=y_max))
    state = limited.run(TASK, 4).state
    assert state.output_limits.shape == (2, TASK.T)
    np.testing.assert_array_equal(state.output_limits, [np.full(TASK.T, -np.inf), y_max])
    with pytest.raises(ValueError, match="belongs to another design or task: output_limits differ"):
        CTL.run(TASK, 2, state=state)
    other = ipilc.IPILC(CASE.model, **CASE.tuning, constraints=ipilc.Constraints(y_max=9.04))
    with pytest.raises(ValueError, match="output_limits differ"):
        other.online(TASK, state=state)
    state.save(tmp_path / "limited")
    loaded = ipilc.State.load(tmp_path / "limited.npz")
    np.testing.assert_array_equal(loaded.output_limits, state.output_limits)
    assert_same(limited.run(TASK, 3, state=loaded), limited.run(TASK, 3, state=state))
    scalar = ipilc.IPILC(CASE.model, **CASE.tuning, constraints=ipilc.Constraints(y_max=9.03))
    assert scalar.run(TASK, 1, state=loaded).errors.size == 1  # the same limit, given as one value
    plain = CTL.run(TASK, 3).state
    plain.save(tmp_path / "plain")
    with np.load(tmp_path / "plain.npz") as f:  # as version 4 wrote it: no output limits
        members = {k: f[k] for k in f.files if k != "output_limits"}
    np.savez(tmp_path / "v4.npz", **{**members, "version": np.array(4)})
    old = ipilc.State.load(tmp_path / "v4.npz")
    assert np.all(old.output_limits == [[-np.inf], [np.inf]])
    assert_same(CTL.run(TASK, 2, state=old), CTL.run(TASK, 2, state=plain))
    np.savez(tmp_path / "v5.npz", **{**members, "version": np.array(5)})
    with pytest.raises(ValueError, match="version 5 without its output_limits"):
        ipilc.State.load(tmp_path / "v5.npz")


def test_a_state_with_a_start_of_its_own_is_refused():
    state = CTL.run(TASK, 3).state
    with pytest.raises(ValueError, match="give neither initial_batch nor initial_reference"):
        CTL.run(TASK, 2, state=state, initial_reference="linear")
    with pytest.raises(TypeError, match="ipilc.State"):
        CTL.run(TASK, 2, state={"y": state.y})


def test_a_damaged_file_is_refused(tmp_path):
    path = tmp_path / "s.npz"
    CTL.run(TASK, 3).state.save(path)
    data = path.read_bytes()
    cases = {
        "truncated": data[: len(data) // 2],
        "empty": b"",
        "corrupted": data[:200] + bytes([data[200] ^ 0xFF]) + data[201:],
        "text": b"y,u\n1,2\n",
    }
    for name, content in cases.items():
        bad = tmp_path / f"{name}.npz"
        bad.write_bytes(content)
        with pytest.raises(ValueError, match="not a readable ipilc state file|not an ipilc state"):
            ipilc.State.load(bad)
    np.savez(tmp_path / "other.npz", y=np.zeros(3))
    with pytest.raises(ValueError, match="not an ipilc state file"):
        ipilc.State.load(tmp_path / "other.npz")
    with np.load(path) as f:
        d = dict(f)
    np.savez(tmp_path / "future.npz", **{**d, "version": np.array(99)})
    with pytest.raises(ValueError, match="version 99"):
        ipilc.State.load(tmp_path / "future.npz")
    np.savez(tmp_path / "short.npz", **{**d, "u": d["u"][:-1]})
    with pytest.raises(ValueError, match="u has shape"):
        ipilc.State.load(tmp_path / "short.npz")
    with pytest.raises(FileNotFoundError):
        ipilc.State.load(tmp_path / "missing.npz")


def test_a_state_file_is_read_by_its_named_members_only(tmp_path):
    """State.load reads the members the format names, each checked by its header (kind, shape) before
    its data: a member of any other name is never decompressed (here one whose data would fail to
    read), and a member whose header declares 2^40 values is refused before anything is read."""
    import zipfile

    path = tmp_path / "s.npz"
    good = CTL.run(TASK, 3).state
    good.save(path)
    extra = tmp_path / "extra.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(extra, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        dst.writestr("bomb.npy", b"\x93NUMPY" + bytes(range(256)) * 64)  # not an array: reading it fails
    loaded = ipilc.State.load(extra)
    np.testing.assert_array_equal(loaded.u, good.u)
    huge = tmp_path / "huge.npz"
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (2**40,)})
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(huge, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "y.npy":
                data = header.getvalue()  # the magic and a header, no data
            dst.writestr(info, data)
    with pytest.raises(ValueError, match="y has shape \\(1099511627776,\\)"):
        ipilc.State.load(huge)


def test_a_crafted_header_or_text_member_is_refused_before_it_is_read(tmp_path):
    """The zip directory's sizes and the .npy header length are checked before NumPy reads a member:
    a format tag stored as 100 000 characters, or a y whose header claims 4 GiB, is refused
    without the memory it asks for."""
    import zipfile

    path = tmp_path / "s.npz"
    CTL.run(TASK, 3).state.save(path)
    with np.load(path) as f:
        d = dict(f)
    np.savez_compressed(tmp_path / "text.npz", **{**d, "format": np.array("ipilc-state", dtype="<U100000")})
    with pytest.raises(ValueError, match="format takes|format is"):
        ipilc.State.load(tmp_path / "text.npz")
    huge = tmp_path / "header.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(huge, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "y.npy":
                data = b"\x93NUMPY\x02\x00" + (2**32 - 1).to_bytes(4, "little") + b" " * 1000
            dst.writestr(info, data)
    with pytest.raises(ValueError, match="header of more than"):
        ipilc.State.load(huge)


@pytest.mark.parametrize(
    "member, value",
    [
        ("y", "text"),
        ("y", "complex"),
        ("u", "bool"),
        ("reference", "float16"),
        ("u", "datetime64"),
        ("iteration", "text"),
        ("iteration", 3.7),
        ("iteration", 2**63 - 1),
        ("N", 4.0),
    ],
)
def test_a_state_member_of_another_kind_is_refused(tmp_path, member, value):
    """Each member has one kind (float64, an integer, text): y, u or the reference as text, complex,
    bool, float16 or datetime64, an iteration as text or a float, are refused, not coerced; an
    iteration beyond 2^53 - 1 (where Result.k would lose exactness or wrap) too."""
    path = tmp_path / "s.npz"
    CTL.run(TASK, 3).state.save(path)
    with np.load(path) as f:
        d = dict(f)
    x = d[member]
    kinds = {
        "text": x.astype(str),
        "complex": x.astype(complex),
        "bool": x.astype(bool),
        "float16": x.astype(np.float16),
        "datetime64": x.astype("datetime64[s]"),
    }
    d[member] = kinds[value] if isinstance(value, str) else np.array(value)
    np.savez(tmp_path / "bad.npz", **d)
    with pytest.raises(ValueError, match=f"its {member} is|iteration must lie in"):
        ipilc.State.load(tmp_path / "bad.npz")


@pytest.mark.slow
def test_every_flipped_byte_is_refused_or_harmless(tmp_path):
    """A state file with any one byte flipped (by 0x01 or 0xFF, alternately) loads as the same state or
    is a ValueError: never another exception, never a different state."""
    path = tmp_path / "s.npz"
    good = CTL.run(TASK, 3).state
    good.save(path)
    data = bytearray(path.read_bytes())
    bad = tmp_path / "flipped.npz"
    refused = 0
    for i in range(len(data)):
        flipped = bytearray(data)
        flipped[i] ^= 0x01 if i % 2 else 0xFF
        bad.write_bytes(flipped)
        try:
            st = ipilc.State.load(bad)
        except ValueError:
            refused += 1
            continue
        for name in ("y", "u", "reference", "Q", "S"):
            np.testing.assert_array_equal(getattr(st, name), getattr(good, name))
        assert st.iteration == good.iteration and not st.differences(CTL, TASK, "updating", -0.8)
    assert refused > len(data) // 2  # most flips are caught (by the zip's CRC-32 on the arrays)


# --- interrupted batches -----------------------------------------------------------------------


@pytest.mark.parametrize("stops", [0, 1, 37, T - 1, T, [40, 0], [T, 12, 99]])
def test_an_aborted_batch_leaves_no_trace(stops):
    clean = drive(CTL.online(TASK), CASE.model, 6)
    aborted = drive(CTL.online(TASK), CASE.model, 6, abort={3: stops})
    for a, b in zip(aborted, clean):
        np.testing.assert_array_equal(a, b)


def test_without_abort_a_half_batch_is_refused():
    """The control for the test above: a begin_batch without abort_batch would mix two batches in
    the memory (the core's begin_batch undoes nothing: tests/cpp/test_instantiations.cpp,
    call_order), so the core's order refuses it."""
    on = CTL.online(TASK)
    drive(on, CASE.model, 3)
    batch(on, CASE.model, None, 3, 50)
    with pytest.raises(RuntimeError, match="begin_batch\\(\\): called during a batch"):
        on.begin_batch()


def test_abort_between_batches_changes_nothing():
    on = CTL.online(TASK)
    drive(on, CASE.model, 2)
    before = on.state()
    on.abort_batch()
    on.abort_batch()
    after = on.state()
    for name in ("y", "u", "reference"):
        np.testing.assert_array_equal(getattr(after, name), getattr(before, name))
    assert after.iteration == 2


def test_one_batch_at_a_time_from_one_thread(tmp_path):
    on = CTL.online(TASK)
    on.begin_batch()
    with pytest.raises(RuntimeError, match="begin_batch\\(\\): called during a batch"):
        on.begin_batch()
    on._lock.acquire()  # another thread inside a call
    try:
        for call in (
            on.begin_batch,
            on.abort_batch,
            on.state,
            lambda: on.step(0.0),
            lambda: on.end_batch(0.0),
            lambda: on.save(tmp_path / "s.npz"),
        ):
            with pytest.raises(RuntimeError, match="in use by another thread"):
                call()
    finally:
        on._lock.release()


# --- measurement noise and the learning gain ---------------------------------------------------


@pytest.mark.parametrize("name", ["stable", "unstable"])
@pytest.mark.parametrize("gamma", [1.0, 0.5, 0.2])
def test_noise_and_gamma_agree_with_the_oracle(name, gamma):
    case = ipilc.paper_case(name)
    rng = np.random.default_rng(7)
    K = 8
    noise = rng.normal(0, 0.05, (K, case.task.T + 1))
    w = rng.normal(0, 0.01, (K, case.task.T + 1))
    kw = dict(lambda0=case.lambda0, noise=noise, disturbance=w)
    res = ipilc.IPILC(case.model, **case.tuning, gamma=gamma).run(case.task, K, **kw)
    ref = oracle.IPILC(case.model, **case.tuning, gamma=gamma).run(case.task, K, **kw)
    scale = max(1.0, float(np.abs(ref.y).max()))
    for what in ("u", "y", "y_measured", "reference"):
        assert_agree(getattr(res, what) / scale, getattr(ref, what) / scale, 1e-9, what)
    assert_agree(res.errors / scale**2, ref.errors / scale**2, 1e-9, "E_p")
    np.testing.assert_array_equal(res.y_measured, res.y + noise)  # the sensor adds, nothing else
    assert_agree(res.state.y / scale, ref.state.y / scale, 1e-9, "state")


def test_oracle_agrees_from_a_recorded_batch_and_a_state():
    first = CTL.run(TASK, 5)
    batch = (first.u[-1] + 0.1, first.y[-1] - 0.2)
    for kw in (dict(initial_batch=batch), dict(state=first.state), dict(initial_batch=batch, initial_reference="zero")):
        res = CTL.run(TASK, 4, **kw)
        ref = oracle.IPILC(CASE.model, **CASE.tuning).run(TASK, 4, **kw)
        for what in ("u", "y", "reference", "errors"):
            assert_agree(getattr(res, what), getattr(ref, what), 1e-9, what)
        assert res.k.tolist() == ref.k.tolist()


def test_a_lower_gain_trades_speed_for_noise():
    """Measurement noise 0.05, 20 seeds, the true E_p: gamma = 0.2 is slower at first (batch 11) and
    lower once it has converged (batches 41-50) than gamma = 1."""
    K = 50
    rng = np.random.default_rng(3)
    mean = {}
    for gamma in (1.0, 0.2):
        ctl = ipilc.IPILC(CASE.model, **CASE.tuning, gamma=gamma)
        runs = [ctl.run(TASK, K, noise=rng.normal(0, 0.05, (K, T + 1))) for _ in range(20)]
        mean[gamma] = np.mean([TASK.error(r.y) for r in runs], axis=0)
    assert mean[0.2][10] > 10 * mean[1.0][10]
    assert mean[0.2][40:].mean() < 0.5 * mean[1.0][40:].mean()


def test_without_noise_y_measured_is_y():
    res = CTL.run(TASK, 2)
    assert res.y_measured is res.y


def test_float32_takes_noise_and_a_recorded_batch():
    first = CTL.run(TASK, 3)
    noise = np.full((3, T + 1), 0.01)
    kw = dict(noise=noise, initial_batch=(first.u[-1], first.y[-1]))
    f = CTL.run(TASK, 3, dtype=np.float32, **kw)
    d = CTL.run(TASK, 3, **kw)
    assert f.u.dtype == np.float32
    assert_agree(f.u / np.abs(d.u).max(), d.u / np.abs(d.u).max(), 1e-4, "u")


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(noise=np.zeros((2, T))), r"noise must have shape \(2, 101\)"),
        (
            dict(noise=np.full((2, T + 1), np.nan)),
            r"the measurement noise must be finite.*; first at noise\[0, 0\] = nan \(at most",
        ),
        (dict(initial_batch=(np.zeros(T - 1), np.zeros(T + 1))), r"initial_batch u0 must have shape \(100,\)"),
        (dict(initial_batch=(np.zeros(T), np.zeros(T))), r"initial_batch y0 must have shape \(101,\)"),
        (
            dict(initial_batch=(np.zeros(T), np.full(T + 1, np.nan))),
            r"the batch memory .* must be finite.*; first at initial_batch y0\[0\] = nan",
        ),
        (
            dict(initial_batch=(np.full(T, np.inf), np.zeros(T + 1))),
            r"the batch memory .* must be finite.*; first at initial_batch u0\[0\] = inf",
        ),
    ],
)
def test_bad_operations_input_is_named(kw, match):
    for ctl in (CTL, oracle.IPILC(CASE.model, **CASE.tuning)):
        with pytest.raises(ValueError, match=match):
            ctl.run(TASK, 2, **kw)
    if "initial_batch" in kw:
        with pytest.raises(ValueError, match=match):
            CTL.online(TASK, **kw)


@pytest.mark.parametrize("gamma", [0.0, -0.5, 1.5, np.nan, np.inf])
def test_gamma_outside_zero_one_is_refused(gamma):
    for cls in (ipilc.IPILC, oracle.IPILC):
        with pytest.raises(ValueError, match=r"the learning gain gamma must lie in \(0, 1\]"):
            cls(CASE.model, gamma=gamma)


def test_initial_batch_must_be_a_pair():
    for bad in (np.zeros(T), (np.zeros(T),), 3.0):
        with pytest.raises(TypeError, match="initial_batch must be a pair"):
            CTL.run(TASK, 2, initial_batch=bad)
    with pytest.raises(TypeError):
        ipilc.IPILC(CASE.model, gamma="0.5")


# --- the paper's numbers did not move ----------------------------------------------------------


def golden_hashes():
    """SHA-256 of E_p, u, y (float64 bytes) of run() on the paper's cases, 30 iterations, UR and FR."""
    import hashlib

    out = {}
    for name in ("unstable", "stable"):
        case = ipilc.paper_case(name)
        ctl = ipilc.IPILC(case.model, **case.tuning)
        for reference in ("updating", "fixed"):
            res = ctl.run(case.task, 30, reference=reference, lambda0=case.lambda0)
            out[f"{name}-{reference}"] = {
                k: hashlib.sha256(np.ascontiguousarray(getattr(res, k), dtype=np.float64).tobytes()).hexdigest()
                for k in ("errors", "u", "y")
            }
    return out


@pytest.mark.skipif(__import__("platform").machine() != "x86_64", reason="the hashes are of an x86-64 build")
def test_gamma_one_and_the_undo_log_leave_the_paper_bit_for_bit():
    """data/paper_golden.json was written by this same function with ipilc 0.2.0 at commit eac2fd4,
    before the learning gain, the undo log and the measurement noise existed (built by pip with
    g++ 12 -O3, x86-64 baseline): the default path must still give those bits."""
    import json
    import pathlib

    golden = json.loads((pathlib.Path(__file__).parent / "data" / "paper_golden.json").read_text())
    assert golden_hashes() == golden
