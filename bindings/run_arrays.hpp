// What _core.run and _core.run_mimo share: the checks of a run's arguments and the arrays it fills
// (the Record of ipilc::run, the batch memory inside them, the dict returned).
#pragma once

#include <algorithm>
#include <optional>
#include <vector>

#include "common.hpp"

namespace ipilc_py {

// The feed of a run (ipilc::RunOptions): iterations, keep, w and noise of (iterations, (T+1) ny)
// values, each checked against the task's s, in the run's precision.
template <class Scalar>
struct IPILC_PY_HIDDEN RunFeed {
  std::optional<Array<Scalar>> disturbance, noise;
  RunFeed(Index iterations, Index keep, Index T, Index ny, Index s, const py::object& w, const py::object& nz) {
    if (iterations < 1) throw py::value_error("iterations must be >= 1");
    if (keep < 0 || keep > iterations) throw py::value_error("keep must lie in 0..iterations");
    disturbance = in_precision<Scalar>(w, {iterations, (T + 1) * ny}, "disturbance");
    if (disturbance)
      raise_if(ipilc::check_range(ipilc::Status::disturbance, disturbance->data(), disturbance->size(), s));
    noise = in_precision<Scalar>(nz, {iterations, (T + 1) * ny}, "noise");
    if (noise) raise_if(ipilc::check_range(ipilc::Status::noise, noise->data(), noise->size(), s));
  }
  ipilc::RunOptions<Scalar> options(bool stop) const {
    ipilc::RunOptions<Scalar> o;
    o.disturbance = disturbance ? disturbance->data() : nullptr;
    o.noise = noise ? noise->data() : nullptr;
    o.stop = stop;
    return o;
  }
};

// The arrays of a run of `iterations` batches keeping the last `keep`: y (keep, T+1), u (keep, T),
// the reference (keep, T+1) for SISO; (keep, T+1, ny) and (keep, T, nu) otherwise, time-major.
// The batch memory lives in the last kept row of y and u (where ipilc::run leaves the last batch
// anyway), so a long batch touches no extra buffer; with keep = 0 in a vector of its own. u0, y0:
// iteration 0 as the plant ran it (null: rest); r0: r(., 1), updated in place.
template <class Scalar>
struct IPILC_PY_HIDDEN RunArrays {
  Index iterations, keep, T, ny, nu;
  Array<Scalar> errors, y, u, r;
  std::optional<Array<Scalar>> y_plant, u_plant;  // with noise; with an actuator (SISO)
  py::array_t<Index> faults, relaxed, predicted, measured;
  Index diverged_at = 0;
  std::vector<ipilc::Status> verdicts;
  ipilc::Vector<Scalar> ys, us, rs;  // the memory when keep = 0; the reference

  RunArrays(Index iterations_, Index keep_, Index T_, ipilc::Channels c, bool siso, bool noise, bool actuator,
            const Scalar* u0, const Scalar* y0, const Scalar* r0)
      : iterations(iterations_),
        keep(keep_),
        T(T_),
        ny(c.ny),
        nu(c.nu),
        errors(iterations),
        y(shape(siso, T + 1, ny)),
        u(shape(siso, T, nu)),
        r(shape(siso, T + 1, ny)),
        faults(iterations),
        relaxed(iterations),
        predicted(iterations),
        measured(iterations),
        verdicts(static_cast<size_t>(iterations), ipilc::Status::ok),
        rs(Eigen::Map<const ipilc::Vector<Scalar>>(r0, (T + 1) * ny)) {
    if (noise) y_plant.emplace(shape(siso, T + 1, ny));
    if (actuator) u_plant.emplace(shape(siso, T, nu));
    if (keep == 0) {
      ys.resize((T + 1) * ny);
      us.resize(T * nu);
    }
    if (u0) {  // Controller::setup checks it (Start::memory)
      std::copy(y0, y0 + (T + 1) * ny, memory_y());
      std::copy(u0, u0 + T * nu, memory_u());
    }
  }

  Scalar* memory_y() { return keep ? y.mutable_data() + (keep - 1) * (T + 1) * ny : ys.data(); }
  Scalar* memory_u() { return keep ? u.mutable_data() + (keep - 1) * T * nu : us.data(); }
  ipilc::Batch<Scalar> batch() { return {memory_y(), memory_u(), rs.data(), T, ipilc::Channels{ny, nu}}; }
  ipilc::Record<Scalar> record() {
    return {errors.mutable_data(),
            faults.mutable_data(),
            y.mutable_data(),
            u.mutable_data(),
            r.mutable_data(),
            keep,
            y_plant ? y_plant->mutable_data() : nullptr,
            &diverged_at,
            u_plant ? u_plant->mutable_data() : nullptr,
            relaxed.mutable_data(),
            verdicts.data(),
            predicted.mutable_data(),
            measured.mutable_data()};
  }

  // The batches run: with stop, up to the diverging one (the rows after it were not run).
  Index ran(bool stop) const { return stop && diverged_at != 0 ? diverged_at : iterations; }
  py::object batches(const py::array& x, bool stop) const { return x[py::slice(0, ran(stop), 1)]; }

  // The dict of a run: its arrays, the verdicts (ints of _core.Status), the level, the memory
  // with keep = 0 ("memory_y", "memory_u"; else the last kept row of y and u), r(., K+1)
  // ("next_reference", moved into NumPy's ownership).
  py::dict results(bool stop, Scalar level) {
    const Index k_ran = ran(stop);
    const auto rows = [&](const py::array& x) -> py::object {
      return keep == iterations ? batches(x, stop) : py::object(x);
    };
    py::dict out;
    out["errors"] = batches(errors, stop);
    out["faults"] = batches(faults, stop);
    out["relaxed"] = batches(relaxed, stop);
    out["predicted"] = batches(predicted, stop);
    out["measured"] = batches(measured, stop);
    if (u_plant) out["u_plant"] = rows(*u_plant);  // the input the actuator applied (u: the batch memory)
    out["diverged_at"] = diverged_at;
    py::array_t<int> verdict(k_ran);
    for (Index k = 0; k < k_ran; ++k) verdict.mutable_at(k) = static_cast<int>(verdicts[static_cast<size_t>(k)]);
    out["verdicts"] = verdict;
    out["level"] = level;
    out["y"] = rows(y);
    out["u"] = rows(u);
    out["reference"] = rows(r);
    if (y_plant) out["y_plant"] = rows(*y_plant);
    if (keep == 0) {
      out["memory_y"] = std::move(ys);
      out["memory_u"] = std::move(us);
    }
    out["next_reference"] = std::move(rs);
    return out;
  }

 private:
  std::vector<py::ssize_t> shape(bool siso, Index length, Index channels) const {
    if (siso) return {keep, length};
    return {keep, length, channels};
  }
};

}  // namespace ipilc_py
