"""Command line: `ipilc demo`, `ipilc reproduce [--out DIR]`, `ipilc bench` (or `python -m ipilc ...`)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path


def demo(args: argparse.Namespace) -> int:
    """The paper's stable case (section 4.2): E_p per iteration, updating vs fixed reference."""
    import ipilc

    case = ipilc.paper_case("stable")
    ctl = ipilc.IPILC(case.model, **case.tuning)
    start = time.perf_counter()
    ur = ctl.run(
        case.task, args.iterations, reference="updating", lambda0=case.lambda0, initial_reference=args.initial_reference
    )
    fr = ctl.run(case.task, args.iterations, reference="fixed", initial_reference=args.initial_reference)
    elapsed = time.perf_counter() - start
    print(
        f"IPILC on the paper's stable case: A = 1 {case.model.a[0]:+g} q^-1 {case.model.a[1]:+g} q^-2, "
        f"B = {case.model.b[0]:g} q^-1 {case.model.b[1]:+g} q^-2, points {case.task.times.tolist()}, "
        f"initial reference '{args.initial_reference}'"
    )
    print(f"{'k':>3} {'E_p updating':>14} {'E_p fixed':>14}")
    for k in range(args.iterations):
        print(f"{k + 1:>3} {ur.errors[k]:>14.4e} {fr.errors[k]:>14.4e}")
    print(f"2 x {args.iterations} iterations in {elapsed * 1e3:.2f} ms")
    return 0


def reproduce(args: argparse.Namespace) -> int:
    """Section 4 of the paper (issue 3): python/ipilc/reproduce.py."""
    from . import reproduce as rep  # imports matplotlib only when asked

    return rep.main(args.out)


def bench(args: argparse.Namespace) -> int:
    """Benchmarks (issue 5): python/ipilc/bench.py, BENCHMARKS.md."""
    from . import bench as b

    try:
        b.require_binary()
    except FileNotFoundError as e:  # the binary is built from the source tree, not installed with the wheel
        print(f"ipilc bench: {e}", file=sys.stderr)
        return 2
    b.bench(quick=args.quick, json_path=args.json, plot_path=args.plot)
    return 0


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (a bad one is argparse's one-line error, exit 2)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def writable_dir(text: str) -> str:
    """argparse type: a directory that exists or can be made, and can be written to."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise argparse.ArgumentTypeError(f"cannot make directory {text!r}: {e.strerror}") from None
    if not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"cannot write to directory {text!r}")
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ipilc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="convergence of the paper's stable case, updating vs fixed reference")
    p.add_argument("--iterations", type=positive_int, default=30)
    p.add_argument("--initial-reference", default="linear", choices=["smooth", "linear", "zero"])
    p.set_defaults(func=demo)
    p = sub.add_parser(
        "reproduce",
        help="the paper's section 4: Figs. 1-6 (PNG + CSV) and the table of E_p; beyond it Figs. 7-9, and Fig. 10, "
        "the Wood-Berry column",
    )
    p.add_argument("--out", type=writable_dir, default="out", help="directory for fig1..fig10 .png/.csv (default: out)")
    p.set_defaults(func=reproduce)
    p = sub.add_parser("bench", help="step time (C++), run time vs the oracle, cost against T vs lifted methods")
    p.add_argument("--json", metavar="FILE", help="write the results as JSON")
    p.add_argument("--quick", action="store_true", help="fewer repetitions, T up to 1e5 (under a minute)")
    p.add_argument("--plot", metavar="FILE", help="write the scaling figure (docs/scaling.png)")
    p.set_defaults(func=bench)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
