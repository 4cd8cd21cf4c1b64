"""A plant loop around an Online, shared by the tests (tests/python is on pytest's pythonpath)."""

import numpy as np


def drive(online, model, iterations, fault=None, abort=None):
    """Run `iterations` batches of `online` against `model` (conventions §1, from rest).

    fault(k, t, y) -> the measurement the sensor reports; abort: {k: t}, batch k (counted from 0 in
    this call) is stopped after t steps, undone with abort_batch() and run again (a list of t: that
    many aborts in a row). Returns E_p, u and the fault counts of the completed batches.
    """
    T = online.task.T
    errors, us, faults = [], [], []
    for k in range(iterations):
        for stop in np.atleast_1d((abort or {}).get(k, [])):
            batch(online, model, fault, k, int(stop))
            online.abort_batch()
        e, u = batch(online, model, fault, k, T + 1)
        errors.append(e)
        faults.append(online.faults)
        us.append(u)
    return np.array(errors), np.array(us), np.array(faults)


def batch(online, model, fault, k, stop):
    """One batch: `stop` samples (T + 1: the whole batch, ended); returns (E_p or None, u)."""
    T = online.task.T
    online.begin_batch()
    u, y = np.zeros(T), np.zeros(T + 1)
    for t in range(min(stop, T + 1)):
        y[t] = -sum(model.a[i] * y[t - 1 - i] for i in range(model.n) if t - 1 - i >= 0) + sum(
            model.b[j] * u[t - 1 - j] for j in range(model.m) if t - 1 - j >= 0
        )
        meas = fault(k, t, y[t]) if fault else y[t]
        if t < T:
            u[t] = online.step(meas)
        else:
            return online.end_batch(meas), u
    return None, u
