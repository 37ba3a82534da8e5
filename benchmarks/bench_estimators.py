"""Foot-steps per second of the estimator core given the rigid-body terms (issue 5 target:
>= 1 million on one core), and the speed ratio of the deterministic impact probability
against the paper's seeded 500-sample Monte Carlo.

Times are the best CPU time (time.process_time) of several runs, with BLAS/OpenMP
threads pinned to 1, so that a shared machine's other jobs count as little as possible.

Run: .venv/bin/python benchmarks/bench_estimators.py [--steps 50000] [--repeat 3]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from contactlog.estimators import estimator_params, run_estimator  # noqa: E402
from contactlog.estimators.impact import impact_probability, impact_probability_mc  # noqa: E402
from contactlog.pipeline import prepare_log  # noqa: E402
from contactlog.reconstruct.state import ReconstructionInfo, RobotState  # noqa: E402
from contactlog.robot import RobotModel, RobotSpec, compute_terms, load_robot  # noqa: E402
from contactlog.robot.scales import log_scales  # noqa: E402


def _trajectory(robot: RobotModel, n: int, dt: float) -> RobotState:
    """A trot-like anymal_b motion: legs cycling at 2 Hz, feet passing through z = 0."""
    t = np.arange(n) * dt
    q0 = robot.neutral()
    model = robot.model
    data = model.createData()
    q = np.tile(q0, (n, 1))
    v = np.zeros((n, robot.nv))
    a = np.zeros((n, robot.nv))
    w = 2 * np.pi * 2.0
    for k, name in enumerate(robot.joint_names):
        qi = robot.joint_q_idx[k]
        vi = robot.joint_v_idx[k]
        front = name.startswith(("LF", "RF"))
        phase = 0.0 if name.startswith(("LF", "RH")) else np.pi
        base = {"HAA": 0.0, "HFE": 0.6 if front else -0.6, "KFE": -1.2 if front else 1.2}
        amp = {"HAA": 0.05, "HFE": 0.3, "KFE": 0.4}[name[-3:]]
        q[:, qi] = base[name[-3:]] + amp * np.sin(w * t + phase)
        v[:, vi] = amp * w * np.cos(w * t + phase)
        a[:, vi] = -amp * w * w * np.sin(w * t + phase)
    v[:, 0] = 0.5  # walking forward at 0.5 m/s (base frame)
    pin.framesForwardKinematics(model, data, q[0])
    q[:, 2] = 0.55
    tau = np.empty((n, len(robot.joint_names)))
    for i in range(n):
        tau[i] = pin.rnea(model, data, q[i], v[i], a[i])[robot.joint_v_idx]
    info = ReconstructionInfo("synthetic", "synthetic", "analytic", "analytic", 0.0, True)
    return RobotState(t=t, q=q, v=v, a=a, tau=tau, valid=np.ones(n, bool), info=info)


def _best(fn: Callable[[], object], repeat: int) -> float:
    """Best CPU time of this (single-threaded) process over `repeat` runs, s."""
    best = np.inf
    for _ in range(repeat):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return float(best)


def main() -> None:
    """Build terms once, then time the estimators and the impact probability."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--mc-steps", type=int, default=2_000)
    parser.add_argument("--footholds-steps", type=int, default=4_000)
    args = parser.parse_args()
    robot = load_robot(RobotSpec(preset="anymal_b"))
    dt = 1 / 400
    state = _trajectory(robot, args.steps, dt)
    terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
    F = len(robot.legs)
    foot_steps = args.steps * F
    # The scales once, as the pipeline does (prepare_log): the core is what is timed.
    scales = log_scales(robot, state.q, state.t)
    print(f"anymal_b, {args.steps} steps x {F} feet = {foot_steps} foot-steps, 400 Hz")
    cases = [(name, name, {}) for name in ("prob", "gm", "force-threshold",
                                           "constant-transition", "dynamics-only")]
    # The momentum source of the dynamics term (issue 17): prob and its ablations.
    momentum = {"dynamics_source": "momentum"}
    cases += [(f"{name} (momentum)", name, momentum)
              for name in ("prob", "dynamics-only", "constant-transition")]
    for label, name, given in cases:
        params = estimator_params(name, given)
        wall = _best(
            lambda n=name, p=params: run_estimator(n, robot, terms, state, p, scales=scales),
            args.repeat,
        )
        print(f"  {label:30s} {wall:7.3f} s   {foot_steps / wall / 1e6:6.2f} M foot-steps/s")
    est = run_estimator("prob", robot, terms, state)
    share = float(np.mean(est.contact))
    print(f"  (prob: {100 * share:.0f} % of foot-steps estimated in contact)")
    # The same on a real stance/swing mix: the bundled simulated trot (noisy sensors).
    sample = Path(__file__).resolve().parents[1] / "sample_logs" / "trot_anymal_b.mcap"
    if sample.is_file():
        log = prepare_log(sample)
        n_fs = log.state.steps * len(log.robot.legs)
        for label, given in (("prob", {}), ("prob (momentum)", momentum)):
            sp = estimator_params("prob", given)
            wall = _best(lambda p=sp: run_estimator("prob", log.robot, log.terms, log.state, p,
                                                    scales=log.scales), args.repeat)
            share = float(np.mean(run_estimator("prob", log.robot, log.terms, log.state,
                                                sp).contact))
            print(f"  {label} on {sample.name} ({n_fs} foot-steps, {100 * share:.0f} % in "
                  f"contact): {n_fs / wall / 1e6:.2f} M foot-steps/s")

    # The impact probability alone, on the estimator's own inputs (one per foot-step).
    e = np.array([0.0, 0.0, 1.0])
    mu = (terms.oMf_translation - robot.foot_radius * e) @ e
    vz = terms.v_f @ e
    m = min(args.mc_steps, args.steps)
    sel = (slice(0, m), slice(None))
    inputs = [mu, np.full(mu.shape, 0.03), np.zeros(mu.shape), np.full(mu.shape, 0.2), vz,
              np.full(mu.shape, 0.3), np.full(mu.shape, dt)]
    det_wall = _best(lambda: impact_probability(*inputs), args.repeat)
    det_small = [x[sel] for x in inputs]
    mc_wall = _best(lambda: impact_probability_mc(*det_small, samples=500, seed=0), 1)
    det_us = det_wall / foot_steps * 1e6
    mc_us = mc_wall / (m * F) * 1e6
    diff = np.abs(impact_probability(*det_small)
                  - impact_probability_mc(*det_small, samples=500, seed=0)).max()
    print(f"  impact T(N|F), deterministic: {det_us:7.3f} us per foot-step")
    print(f"  impact T(N|F), Monte Carlo 500 samples (seeded): {mc_us:7.1f} us per foot-step")
    print(f"  speed ratio deterministic / Monte Carlo: {mc_us / det_us:.0f}x faster"
          f"  (max |difference| on these inputs {diff:.4f}, MC noise)")
    mc_params = estimator_params("prob", {"impact": {"method": "montecarlo"}})
    small = RobotState(t=state.t[:m], q=state.q[:m], v=state.v[:m], a=state.a[:m],
                       tau=None if state.tau is None else state.tau[:m],
                       valid=state.valid[:m], info=state.info)
    small_terms = compute_terms(robot, small.q, small.v, small.a, t=small.t)
    prob_mc = _best(lambda: run_estimator("prob", robot, small_terms, small, mc_params,
                                          scales=scales), 1)
    prob_det = _best(lambda: run_estimator("prob", robot, small_terms, small, scales=scales),
                     args.repeat)
    n_fh = min(args.footholds_steps, args.steps)
    fh_state = RobotState(t=state.t[:n_fh], q=state.q[:n_fh], v=state.v[:n_fh],
                          a=state.a[:n_fh], tau=None if state.tau is None else state.tau[:n_fh],
                          valid=state.valid[:n_fh], info=state.info)
    fh_terms = compute_terms(robot, fh_state.q, fh_state.v, fh_state.a, t=fh_state.t)
    for label, given in (("", {}), (" (momentum)", momentum)):
        fh_params = estimator_params("prob", {"terrain": {"model": "footholds"}, **given})
        fh_wall = _best(lambda p=fh_params: run_estimator("prob", robot, fh_terms, fh_state, p,
                                                          scales=scales), 1)
        print(f"  prob{label} with footholds terrain on {n_fh} steps: "
              f"{fh_wall / n_fh * 1e6:.1f} us per step, {n_fh * F / fh_wall / 1e3:.1f} k "
              "foot-steps/s")
    print(f"  prob with MC impact on {m} steps: {m * F / prob_mc / 1e3:8.1f} k foot-steps/s;"
          f" deterministic {m * F / prob_det / 1e6:.2f} M foot-steps/s"
          f" ({prob_mc / prob_det:.0f}x)")


if __name__ == "__main__":
    main()
