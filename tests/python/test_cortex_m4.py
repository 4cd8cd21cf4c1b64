"""The Cortex-M4F firmware_sim (firmware_sim/cortex-m4) on QEMU's mps2-an386: case 2 with UR in float
(plain, adaptive, constrained) and the Wood-Berry column (plain, with an input box, with an output limit).

Its E_p must match the host float builds, it must not touch the heap during the batches, and its
stack, instruction count and size must stay within a microcontroller's budget.

Tolerance on E_p. sqrt(E_p(k)) = ||y_r - y(t_i,k)||_2, and by the triangle inequality the difference
of two runs' sqrt(E_p) is at most the norm of the difference of their outputs at the critical times.
Two float builds round differently (the M4 build fuses multiply-adds into VFMA, the host's Eigen
sums dot products in SIMD order), each rounding of an output of size max|y_r| being up to
eps * max|y_r| / 2; the learning loop contracts, so these differences do not grow with k. Measured:
at most 2.0 eps max|y_r| between the M4 and the host float32 core, 1.1 against double. The test
allows 8 eps max|y_r| (8.6e-6 in output units, against sqrt(E_p(1)) = 0.11).

The Wood-Berry image (the multivariable column, 2 x 2, ipilc::WoodBerryLoop<float>) rounds more:
its rows have two slow poles each (0.94 to 0.95 a sample), which carry a rounding forward for tens
of samples, and gains up to 19.4. The same triangle inequality, through the double run: two float
runs differ by at most the sum of their distances from double. Measured, on sqrt(E_p) over 30
batches with max|y_r| = 1: the M4 11.2 eps from double, the host firmware_sim --float 10.5, the
Python float32 core 13.4; between float builds 13.7 (M4 against firmware_sim), 19.1 (M4 against
Python) and 15.9 (the two host builds against each other), so the M4 rounds no worse than the host
builds do among themselves. The test allows 16 eps max|y_r| from double and 32 eps max|y_r| (two
runs' 16, 3.8e-6 against sqrt(E_p(1)) = 0.28) between float builds.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from wood_berry_box import wood_berry_bounds

import ipilc

pytestmark = pytest.mark.slow  # one build of the image and QEMU runs: minutes

ROOT = Path(__file__).resolve().parents[2]
RUN = ROOT / "firmware_sim" / "cortex-m4" / "run.sh"
TOOLS = ("arm-none-eabi-g++", "arm-none-eabi-size", "qemu-system-arm", "make", "timeout")
K = 30
CASE = ipilc.paper_case("stable")
TOL = 8 * np.finfo(np.float32).eps * np.abs(CASE.task.values).max()  # on sqrt(E_p), see above


WB = ipilc.wood_berry()
WB_REF = max(np.abs(v).max() for v in WB.task.values)  # max|y_r| over both outputs: 1
WB_TOL = 32 * np.finfo(np.float32).eps * WB_REF  # between float builds, on sqrt(E_p), see above
WB_TOL_DOUBLE = 16 * np.finfo(np.float32).eps * WB_REF  # a float build against double


def run_image(build, image="ipilc-m4"):
    env = dict(
        os.environ, IPILC_M4_BUILD=str(build), IPILC_M4_TIMEOUT="120", IPILC_PYTHON=sys.executable, IPILC_M4_IMAGE=image
    )
    proc = subprocess.run(["bash", str(RUN)], capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, f"run.sh exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    """Builds and runs the image once; returns (parsed output, build directory)."""
    missing = [t for t in TOOLS if shutil.which(t) is None]
    if missing:
        reason = "Cortex-M4 toolchain or QEMU not installed (missing " + ", ".join(missing) + ")"
        if os.environ.get("IPILC_REQUIRE_DEBIAN") == "1":  # tests/run.sh installed them: must run
            pytest.fail(reason)
        pytest.skip(reason)
    build = tmp_path_factory.mktemp("cortex-m4")
    return parse(run_image(build)), build


def image_run(image, what):
    """A module fixture named after `image` (dashes as underscores) that runs that image, built with
    the others by run.sh (the firmware fixture: skipped with it), once: (parsed output, its text)."""

    def run(firmware):
        _, build = firmware
        text = run_image(build, image)
        return parse(text), text

    run.__doc__ = f"{what} (built with the others by run.sh), run once: (parsed output, its text)."
    return pytest.fixture(scope="module", name=image.replace("-", "_"))(run)


adaptive = image_run("adaptive", "The adaptive image")


def errors_of(text):
    """The `k E_p` lines of firmware_sim's output (host or M4) as (k, E_p)."""
    rows = [line.split() for line in text.splitlines() if re.fullmatch(r"\d+ \S+", line)]
    return np.array([int(k) for k, _ in rows]), np.array([float(e) for _, e in rows])


def parse(text):
    lines = text.splitlines()
    meta = "\n".join(line for line in lines if line.startswith("# "))

    def ints(pattern):
        m = re.search(pattern, meta)
        assert m, f"no '{pattern}' in\n{meta}"
        return [int(g) for g in m.groups()]

    k, errors = errors_of(text)
    return {
        "k": k,
        "errors": errors,
        "last": lines[-1] if lines else "",
        "faults": ints(r"# faults (\d+)")[0],
        "heap": ints(r"# heap calls: probe (\d+), setup (\d+), batches (\d+)"),
        "stack": ints(r"# stack bytes: setup (\d+), batches (\d+)"),
        "loop": ints(r"# systick: overhead (\d+), known loop (\d+) passes (\d+) ticks"),
        "step": ints(r"# step ticks: total (\d+), steps (\d+), min (\d+), max (\d+)"),
    }


def assert_errors_close(actual, expected, what, tol=TOL):
    diff = np.abs(np.sqrt(actual) - np.sqrt(np.asarray(expected, dtype=float)))
    assert diff.max() <= tol, f"{what}: max |sqrt(E_p) diff| {diff.max():.3g} at k={diff.argmax() + 1} > {tol:.3g}"


def test_runs_thirty_iterations_and_learns(firmware):
    out, _ = firmware
    assert out["last"] == "# ok"
    np.testing.assert_array_equal(out["k"], np.arange(1, K + 1))
    assert out["faults"] == 0
    e = out["errors"]
    assert 0.01 < e[0] < 0.02  # 0.01295 in double
    assert np.sqrt(e[-1]) <= TOL  # down to float rounding (double: 1.2e-23)


def test_matches_host_float_firmware_sim(firmware, fwsim):
    out, _ = firmware
    proc = subprocess.run(
        [fwsim, "--case", "stable", "--float", "--iterations", str(K)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    host_k, host_errors = errors_of(proc.stdout)
    np.testing.assert_array_equal(host_k, out["k"])
    assert_errors_close(out["errors"], host_errors, "M4 vs host firmware_sim --float")


def test_matches_python_core_in_float_and_double(firmware):
    out, _ = firmware
    ctl = ipilc.IPILC(CASE.model, **CASE.tuning)
    for dtype in (np.float32, np.float64):
        res = ctl.run(CASE.task, K, reference="updating", lambda0=CASE.lambda0, initial_reference="smooth", dtype=dtype)
        assert_errors_close(out["errors"], res.errors, f"M4 vs ipilc.IPILC {dtype.__name__}")


def test_no_heap_during_the_batches(firmware):
    out, _ = firmware
    probe, setup, batches = out["heap"]
    assert probe >= 1  # the --wrap counter sees a malloc, so the zeros below mean something
    assert setup == 0  # fixed sizes: not even the gains need the heap
    assert batches == 0


def test_stack_and_instructions_per_step(firmware):
    out, _ = firmware
    stack_setup, stack_batches = out["stack"]
    assert 0 < stack_batches <= 256  # measured 24 bytes: the step's frames
    assert 0 < stack_setup <= 4096  # Gains::compute with its LLT: measured 1 188 bytes
    _, passes, loop_ticks = out["loop"]
    # -icount shift=10: 1024 ns per instruction, SysTick at 25 MHz: 25.6 ticks per instruction.
    assert abs(loop_ticks - 25.6 * 2 * passes) <= 26
    total, steps, _, peak = out["step"]
    assert steps == K * CASE.task.T
    mean = total / steps / 25.6
    # Measured 144.3 instructions; a double-precision or heap regression would cost thousands.
    assert 20 < mean < 400 and peak / 25.6 < 400


def section_sizes(elf):
    text = subprocess.run(["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sizes = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)", text, re.M)}
    flash = sizes[".text"] + sizes.get(".rodata", 0)
    ram = sizes.get(".data", 0) + sizes.get(".bss", 0)
    return flash, ram


def test_flash_and_ram_of_the_controller(firmware):
    _, build = firmware
    flash, ram = section_sizes(build / "ipilc-m4.elf")
    flash0, ram0 = section_sizes(build / "baseline.elf")  # same image without the controller
    T = CASE.task.T
    batch_memory = 4 * (3 * T + 2)  # y(0..T), u(0..T-1), r(0..T) in float
    assert batch_memory <= ram - ram0 <= batch_memory + 1024  # measured: 1 708 bytes
    assert 0 < flash - flash0 <= 64 * 1024  # measured: 25 752 bytes, mostly Gains::compute's LLT
    assert flash <= 1024 * 1024 and ram <= 192 * 1024  # fits an STM32F407 (168 MHz M4F)


def test_adaptive_image_learns_the_plant_without_heap(adaptive, fwsim):
    """ipilc::Adaptive on the M4 (fixed reference, plant b = 0.4, 0.9 against the model's 1, 0.5, where
    the fixed model diverges): no heap in the set-up nor in the batches, where each end_batch updates
    the estimate and recomputes the gains; the same E_p as the host firmware_sim in float."""
    out, text = adaptive
    assert out["last"] == "# ok" and out["faults"] == 0
    probe, setup, batches = out["heap"]
    assert probe >= 1 and setup == 0 and batches == 0
    assert out["errors"][-1] < 1e-6
    est = [float(x) for x in re.search(r"# adapted model: a (\S+) (\S+), b (\S+) (\S+);", text).groups()]
    np.testing.assert_allclose(est, [-1.5, 0.7, 0.4, 0.9], atol=2e-3)
    host = subprocess.run(
        [
            fwsim,
            "--a",
            "-1.5,0.7",
            "--b",
            "1,0.5",
            "--plant-b",
            "0.4,0.9",
            "--points",
            "32:6,40:8,65:-5,92:9",
            "--T",
            "100",
            "--reference",
            "fixed",
            "--adapt",
            "rls",
            "--float",
            "--iterations",
            str(K),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert_errors_close(out["errors"], errors_of(host.stdout)[1], "adaptive M4 vs host firmware_sim --float")
    _, _, _, peak = out["step"]
    assert out["step"][0] / out["step"][1] / 25.6 < 1000  # measured 466.2 instructions a step (RLS included)


def test_flash_and_ram_added_by_adaptation(firmware):
    _, build = firmware
    flash, ram = section_sizes(build / "ipilc-m4.elf")
    flash_a, ram_a = section_sizes(build / "adaptive.elf")
    assert 0 < flash_a - flash <= 16 * 1024  # measured: see README
    assert 0 < ram_a - ram <= 1024  # the estimator: theta, P and their staged copies, the tuning


constrained = image_run("constrained", "The constrained image")


def bounds_of(text):
    """The constrained image's limits as it holds them (floats, printed %.9g: exact once rounded back)."""
    m = re.search(r"# bounds: u_min (\S+), u_max (\S+), du_max (\S+)", text)
    assert m, text
    return dict(zip(("u_min", "u_max", "du_max"), (float(np.float32(x)) for x in m.groups())))


def test_constrained_image_keeps_the_bounds_without_heap(constrained):
    """Case 2 with u_max = -u_min = 60% of the unconstrained peak |u| and a rate bound at 60% of the
    peak rate of the amplitude-limited run (main.cpp says how they were obtained): both bind, the
    inputs applied keep them, no heap, no fault, nothing relaxed."""
    out, text = constrained
    assert out["last"] == "# ok" and out["faults"] == 0
    probe, setup, batches = out["heap"]
    assert probe >= 1 and setup == 0 and batches == 0
    b = bounds_of(text)
    f32 = np.float32
    assert b["u_max"] == -b["u_min"] == float(f32(0.6) * f32(1.270805))
    assert b["du_max"] == float(f32(0.6) * f32(0.2443223))
    m = re.search(r"# inputs: min (\S+), max (\S+), max rate (\S+); relaxed (\d+)", text)
    u_min, u_max, rate = (float(np.float32(x)) for x in m.groups()[:3])
    assert int(m.group(4)) == 0
    assert b["u_min"] <= u_min and u_max <= b["u_max"]  # the amplitude: exactly (it is clamped into)
    assert rate <= b["du_max"] * (1 + 64 * np.finfo(np.float32).eps)  # the rate: up to the QP's rounding
    assert u_max == b["u_max"]  # binds: reached
    assert rate >= b["du_max"] * (1 - 4 * np.finfo(np.float32).eps)  # binds: reached
    ctl = ipilc.IPILC(CASE.model, **CASE.tuning)
    free = ctl.run(CASE.task, K, lambda0=CASE.lambda0, dtype=np.float32).u
    assert np.abs(free).max() > b["u_max"]  # the unconstrained run breaks them


def test_constrained_image_matches_python_and_host_in_float(constrained, fwsim):
    """E_p against ipilc.IPILC(..., constraints=...).run(dtype=float32) (and float64), and against
    the host firmware_sim --float with the same limits; measured at most 1.5 eps max|y_r| on
    sqrt(E_p) (2.0 against the host), within the module's TOL."""
    out, text = constrained
    b = bounds_of(text)
    ctl = ipilc.IPILC(CASE.model, **CASE.tuning, constraints=ipilc.Constraints(**b))
    for dtype in (np.float32, np.float64):
        # These limits keep case 2's targets out of reach: the supervisor finds the run stalled (a
        # StallWarning, test_supervisor's subject; here recorded only).
        res = ctl.run(
            CASE.task,
            K,
            reference="updating",
            lambda0=CASE.lambda0,
            initial_reference="smooth",
            dtype=dtype,
            on_divergence="ignore",
        )
        assert not res.relaxed.any()
        assert_errors_close(out["errors"], res.errors, f"constrained M4 vs ipilc.IPILC {dtype.__name__}")
        assert np.all(res.u >= b["u_min"]) and np.all(res.u <= b["u_max"])
    # The limits cost accuracy at the points (E_p stays near 17.6: the targets need larger inputs).
    assert out["errors"][-1] > 1.0
    host = subprocess.run(
        [
            fwsim,
            "--case",
            "stable",
            "--float",
            "--iterations",
            str(K),
            *[a for k, v in b.items() for a in (f"--{k.replace('_', '-')}", f"{v:.9g}")],
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert_errors_close(out["errors"], errors_of(host.stdout)[1], "constrained M4 vs host firmware_sim --float")


def test_constrained_image_instructions_and_stack(constrained, firmware):
    """What the sample QP costs a step: measured mean 951.8 instructions, worst 3 755 (plain: 144.3
    and 147), worst batch mean 2 446.8 (batch 1, where the bounds are active almost everywhere);
    stack 648 bytes in the batches (plain: 32)."""
    out, text = constrained
    plain, _ = firmware
    total, steps, _, peak = out["step"]
    assert steps == K * CASE.task.T
    mean, worst = total / steps / 25.6, peak / 25.6
    assert 2 * plain["step"][0] / plain["step"][1] / 25.6 < mean < 5000
    assert worst < 20000  # the QP's iteration bound keeps the worst step bounded
    m = re.search(r"# instructions per step by batch: worst batch mean (\S+) \(batch (\d+)\), worst step (\S+)", text)
    assert m and mean <= float(m.group(1)) <= worst and float(m.group(3)) == pytest.approx(worst, abs=0.1)
    assert 0 < out["stack"][1] <= 2048


def test_flash_and_ram_added_by_the_qp(firmware, constrained):
    """Controller<..., QpLimiter> against the plain image: the QP (detail/qp.hpp), the full gains and
    the bounded step; measured +18 560 bytes of flash (.text + .rodata), +1 180 bytes of RAM (.data + .bss)."""
    _, build = firmware
    flash, ram = section_sizes(build / "ipilc-m4.elf")
    flash_c, ram_c = section_sizes(build / "constrained.elf")
    assert 0 < flash_c - flash <= 24 * 1024
    assert 0 < ram_c - ram <= 2048
    assert flash_c <= 1024 * 1024 and ram_c <= 192 * 1024


wood_berry = image_run("wood-berry", "The Wood-Berry image")


def test_wood_berry_image_learns_without_heap(wood_berry):
    """The multivariable column on the M4: 30 batches of 60 steps (2 outputs, 2 inputs each), no
    heap in the set-up nor in the batches, no fault, and E_p down to float rounding."""
    out, _ = wood_berry
    assert out["last"] == "# ok" and out["faults"] == 0
    np.testing.assert_array_equal(out["k"], np.arange(1, K + 1))
    probe, setup, batches = out["heap"]
    assert probe >= 1 and setup == 0 and batches == 0
    e = out["errors"]
    assert 0.07 < e[0] < 0.085  # 0.0774821 in double
    assert np.sqrt(e[-1]) <= WB_TOL  # down to float rounding (double: sqrt(E_p(30)) = 1.2e-6)


def test_wood_berry_image_matches_host_float_and_double(wood_berry, fwsim):
    """E_p against firmware_sim --case wood-berry --float (the same ipilc::WoodBerryLoop on the host)
    and ipilc.IPILC.run(..., dtype=float32) within WB_TOL, against both in double within
    WB_TOL_DOUBLE (the module's docstring)."""
    out, _ = wood_berry
    host = {}
    for flag in ("--float", None):
        proc = subprocess.run(
            [fwsim, "--case", "wood-berry", *([flag] if flag else []), "--iterations", str(K)],
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        )
        host[flag] = errors_of(proc.stdout)
        np.testing.assert_array_equal(host[flag][0], out["k"])
    assert_errors_close(out["errors"], host["--float"][1], "Wood-Berry M4 vs host firmware_sim --float", WB_TOL)
    assert_errors_close(out["errors"], host[None][1], "Wood-Berry M4 vs host firmware_sim", WB_TOL_DOUBLE)
    ctl = ipilc.IPILC(WB.model, **WB.tuning)
    for dtype, tol in ((np.float32, WB_TOL), (np.float64, WB_TOL_DOUBLE)):
        res = ctl.run(WB.task, K, plant=WB.plant, lambda0=WB.lambda0, initial_reference="smooth", dtype=dtype)
        assert_errors_close(out["errors"], res.errors, f"Wood-Berry M4 vs ipilc.IPILC {dtype.__name__}", tol)


def test_wood_berry_image_stack_and_instructions(wood_berry):
    """The 2 x 2 step (92 multiply-adds, with the bookkeeping of both outputs): measured mean 1 076.0
    instructions, 684 to 1 150; stack 204 bytes in the batches, 12 948 in the set-up (the 30 x 30 Q
    and its check, Gains::compute)."""
    out, _ = wood_berry
    stack_setup, stack_batches = out["stack"]
    assert 0 < stack_batches <= 512
    assert 0 < stack_setup <= 16 * 1024  # within the image's 64 KB stack
    total, steps, _, peak = out["step"]
    assert steps == K * WB.task.T
    mean = total / steps / 25.6
    assert 200 < mean < 2500 and peak / 25.6 < 3000


def test_flash_and_ram_of_the_wood_berry_image(firmware, wood_berry):
    """Against the baseline image: measured +38 400 bytes of flash (.text + .rodata) and +8 136
    bytes of RAM (.data + .bss: ipilc::WoodBerryLoop<float>, its batch memory 1 456 of it)."""
    _, build = firmware
    flash, ram = section_sizes(build / "wood-berry.elf")
    flash0, ram0 = section_sizes(build / "baseline.elf")
    T = WB.task.T
    batch_memory = 4 * 2 * (3 * T + 2)  # y(0..T), u(0..T-1), r(0..T), 2 values each, in float
    assert batch_memory <= ram - ram0 <= 12 * 1024
    assert 0 < flash - flash0 <= 48 * 1024
    assert flash <= 1024 * 1024 and ram <= 192 * 1024  # fits an STM32F407


wood_berry_box = image_run("wood-berry-box", "The Wood-Berry image with the research code's input box")


def test_wood_berry_box_image_keeps_the_box_without_heap(wood_berry_box):
    """The column with each input within 5 % of its steady value (ipilc::wood_berry_box), the
    sample QP over 6 moves: every input inside its own box (the image checks it and prints both),
    nothing relaxed, no fault, no heap; E_p falls to the floor the box leaves (0.0299)."""
    out, text = wood_berry_box
    assert out["last"] == "# ok" and out["faults"] == 0
    probe, setup, batches = out["heap"]
    assert probe >= 1 and setup == 0 and batches == 0
    assert re.search(r"; relaxed 0$", text, re.M)
    ranges = re.findall(r"# input (\d): min (\S+), max (\S+), box \[(\S+), (\S+)\]", text)
    assert len(ranges) == 2
    for _, lo_seen, hi_seen, lo, hi in ranges:
        assert float(lo) <= float(lo_seen) and float(hi_seen) <= float(hi)
    assert 0.1 < out["errors"][0] < 0.11 and 0.0295 < out["errors"][-1] < 0.0305


def test_wood_berry_box_image_matches_python(wood_berry_box):
    """E_p against ipilc.IPILC with the same box in float32 (dynamic sizes: WB_TOL between float
    builds) and double (measured: 18.9 and 12.8 float eps of sqrt(E_p), within WB_TOL and 32 eps)."""
    out, _ = wood_berry_box
    lo, hi = wood_berry_bounds()
    box = ipilc.Constraints(u_min=lo, u_max=hi)
    ctl = ipilc.IPILC(WB.model, **WB.tuning, constraints=box)
    for dtype in (np.float32, np.float64):
        res = ctl.run(WB.task, K, plant=WB.plant, lambda0=WB.lambda0, initial_reference="smooth", dtype=dtype)
        assert_errors_close(out["errors"], res.errors, f"boxed Wood-Berry M4 vs ipilc.IPILC {dtype.__name__}", WB_TOL)


def test_wood_berry_box_image_instructions_stack_and_memory(firmware, wood_berry_box):
    """The boxed step: measured mean 7 708 instructions, 1 016 to 16 952 (the QP runs at most
    samples, the inputs on their box); stack 912 bytes in the batches, 22 796 at setup; against
    the baseline image +58 624 bytes of flash and +28 176 of RAM (the full gains, 90 x 52 floats)."""
    out, _ = wood_berry_box
    _, build = firmware
    stack_setup, stack_batches = out["stack"]
    assert 0 < stack_batches <= 2048 and 0 < stack_setup <= 32 * 1024
    total, steps, _, peak = out["step"]
    assert steps == K * WB.task.T
    assert 1000 < total / steps / 25.6 < 20000 and peak / 25.6 < 40000
    flash, ram = section_sizes(build / "wood-berry-box.elf")
    flash0, ram0 = section_sizes(build / "baseline.elf")
    assert 4 * 90 * 52 <= ram - ram0 <= 48 * 1024 and 0 < flash - flash0 <= 80 * 1024
    assert flash <= 1024 * 1024 and ram <= 192 * 1024  # fits an STM32F407


wood_berry_limited = image_run("wood-berry-limited", "The Wood-Berry image with y2 >= -1.02")
WB_Y_MIN = [-np.inf, -1.02]  # y2's target is -1: the unconstrained learning overshoots to -1.107
# The output rows' active set is decided on rounded numbers, so float builds spread further than the
# plain column's (module docstring). Measured on sqrt(E_p) over 30 batches: from double, the M4 32.7
# eps, firmware_sim --float 24.9, the Python float32 core 20.2; between float builds 36.0 (M4 against
# Python), 19.7 (M4 against firmware_sim), 26.5 (the two host builds). Allowed: 64 eps max|y_r|.
WB_LIMITED_TOL = 64 * np.finfo(np.float32).eps * WB_REF


def outputs_of(text):
    """The limited image's '# outputs' line: y1's and y2's least measured values, y2's limit, the counts."""
    m = re.search(r"# outputs: y1 min (\S+), y2 min (\S+), y2 limit (\S+); predicted (\d+), measured (\d+)", text)
    assert m, text
    return [float(np.float32(x)) for x in m.groups()[:3]] + [int(x) for x in m.groups()[3:]]  # %.9g: exact


def test_wood_berry_limited_image_holds_the_overshoot_without_heap(wood_berry_limited):
    """The column with y2 >= -1.02 (ipilc::QpOutputLimiter, 30 output rows at fixed sizes): no heap, no
    fault; the limit is kept on the predictions, so on the column (the model's mismatch) y2 goes past
    it by at most 1.4e-3, against the 0.087 of the unconstrained law, and its samples are counted;
    no sample's limit needed the soft problem, and E_p still falls, by eight orders in 30 batches."""
    out, text = wood_berry_limited
    assert out["last"] == "# ok" and out["faults"] == 0
    probe, setup, batches = out["heap"]
    assert probe >= 1 and setup == 0 and batches == 0
    y1_min, y2_min, limit, predicted, measured = outputs_of(text)
    assert limit == float(np.float32(-1.02)) and y1_min == 0.0
    free = ipilc.IPILC(WB.model, **WB.tuning).run(WB.task, K, plant=WB.plant, lambda0=WB.lambda0).y[:, 1:, 1].min()
    assert free < -1.1 and -1.02 - 1.4e-3 < y2_min < -1.02
    assert predicted == 0 and 0 < measured <= 60
    assert out["errors"][-1] < 1e-7 * out["errors"][0]  # 0.103 to 1.8e-9 (double: 2.0e-9)


def test_wood_berry_limited_image_matches_python_and_host(wood_berry_limited, fwsim):
    """E_p against ipilc.IPILC(..., constraints=Constraints(y_min=WB_Y_MIN)) in float32 and double and
    against firmware_sim --case wood-berry --y-min -inf,-1.02 --float, within WB_LIMITED_TOL; y2's
    least value as Python's double run has it, to float rounding."""
    out, text = wood_berry_limited
    ctl = ipilc.IPILC(WB.model, **WB.tuning, constraints=ipilc.Constraints(y_min=WB_Y_MIN))
    for dtype in (np.float32, np.float64):
        res = ctl.run(WB.task, K, plant=WB.plant, lambda0=WB.lambda0, dtype=dtype)
        what = f"limited Wood-Berry M4 vs ipilc.IPILC {dtype.__name__}"
        assert_errors_close(out["errors"], res.errors, what, WB_LIMITED_TOL)
        assert not res.output_violations.predicted.any()
    assert abs(outputs_of(text)[1] - res.y[:, 1:, 1].min()) <= 32 * np.finfo(np.float32).eps
    host = subprocess.run(
        [fwsim, "--case", "wood-berry", "--y-min", "-inf,-1.02", "--float", "--iterations", str(K)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    what = "limited Wood-Berry M4 vs host --float"
    assert_errors_close(out["errors"], errors_of(host.stdout)[1], what, WB_LIMITED_TOL)


def test_wood_berry_limited_image_instructions_stack_and_memory(firmware, wood_berry_limited):
    """What the output rows cost: measured mean 11 487 instructions a step, 1 499 to 27 061 (the box:
    7 708; the plain column 1 076), worst batch mean 13 195; stack 1 052 bytes in the batches, 22 820
    at setup; against the baseline image +66 328 bytes of flash and +42 796 of RAM (the box's full
    gains and QP, and room for 30 output rows: their G, F and the hard-first factor)."""
    out, _ = wood_berry_limited
    _, build = firmware
    stack_setup, stack_batches = out["stack"]
    assert 0 < stack_batches <= 2048 and 0 < stack_setup <= 32 * 1024
    total, steps, _, peak = out["step"]
    assert steps == K * WB.task.T
    assert 1000 < total / steps / 25.6 < 30000 and peak / 25.6 < 60000
    flash, ram = section_sizes(build / "wood-berry-limited.elf")
    flash0, ram0 = section_sizes(build / "baseline.elf")
    assert 4 * 90 * 52 <= ram - ram0 <= 64 * 1024 and 0 < flash - flash0 <= 96 * 1024
    assert flash <= 1024 * 1024 and ram <= 192 * 1024  # fits an STM32F407
