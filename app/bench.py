"""Benchmarks: ``nso-sim bench kinematics`` and ``nso-sim bench control``.

Each call is timed on its own with ``time.perf_counter_ns`` over seeded random inputs (after a
warm-up that compiles the numba kernels), and the median and p99 are reported in microseconds,
next to MuJoCo's own functions on the same model in the same run.
"""

from __future__ import annotations

import json as json_lib
import math
import platform
import time

import mujoco
import numpy as np

from app import kinematics as kin


def _stats(samples_ns: list[int]) -> dict[str, float]:
    a = np.asarray(samples_ns, dtype=float) / 1e3
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)),
            "n": int(a.size)}


def _time_calls(fn, args_list, repeat: int = 1) -> dict[str, float]:
    out = []
    clock = time.perf_counter_ns
    for _ in range(repeat):
        for args in args_list:
            t0 = clock()
            fn(*args)
            out.append(clock() - t0)
    return _stats(out)


def _print_table(title: str, rows: dict[str, dict[str, float]], ref: str) -> None:
    print(title)
    print(f"  {'function':<28} {'median [us]':>12} {'p99 [us]':>10} {'x ' + ref:>18}")
    ref_med = rows[ref]["median_us"]
    for name, r in rows.items():
        print(f"  {name:<28} {r['median_us']:12.2f} {r['p99_us']:10.2f} "
              f"{r['median_us'] / ref_med:18.2f}")


def bench_kinematics(json: bool = False, n: int = 5000, seed: int = 0) -> None:
    """Median and p99 [us] of forward_kinematics, inverse_kinematics, feasible_ns and
    continuity_interval, against MuJoCo's mj_kinematics on the same model.

    Args:
        json: print one JSON object instead of a table.
        n: number of random configurations (each function is timed once per configuration).
        seed: seed of the random configurations.
    """
    from app.model import build_model

    if n < 100:
        raise ValueError(f"n must be >= 100 configurations, got {n}")
    rng = np.random.default_rng(seed)
    qs = rng.uniform(-kin.JOINT_LIMITS, kin.JOINT_LIMITS, size=(n, 7))
    qs = qs[np.abs(qs[:, 3]) > 0.05]
    poses = [kin.forward_kinematics(q) for q in qs]
    gcs = [kin.global_configuration(q) for q in qs]
    nss = [kin.null_space_parameter(q) for q in qs]
    m = build_model()
    d = mujoco.MjData(m)

    def mj_kin(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)

    cases = {
        "mj_kinematics": (mj_kin, [(q,) for q in qs]),
        "forward_kinematics": (kin.forward_kinematics, [(q,) for q in qs]),
        "null_space_parameter": (kin.null_space_parameter, [(q,) for q in qs]),
        "inverse_kinematics": (kin.inverse_kinematics, list(zip(poses, nss, gcs, strict=True))),
        "feasible_ns": (kin.feasible_ns, list(zip(poses, gcs, strict=True))),
        "continuity_interval": (kin.continuity_interval,
                                list(zip(poses, gcs, nss, strict=True))),
    }
    for fn, args in cases.values():  # warm-up: numba compilation / caches
        for a in args[:50]:
            fn(*a)
    rows = {name: _time_calls(fn, args) for name, (fn, args) in cases.items()}
    ref = rows["mj_kinematics"]["median_us"]
    result = {"benchmark": "kinematics", "machine": platform.machine(),
              "python": platform.python_version(), "mujoco": mujoco.__version__,
              "results": {k: {**v, "ratio_to_mj_kinematics": v["median_us"] / ref}
                          for k, v in rows.items()},
              "targets": {"inverse_kinematics_median_us": 15.0, "feasible_ns_median_us": 60.0}}
    if json:
        print(json_lib.dumps(result, indent=2))
        return
    _print_table(f"kinematics ({len(qs)} random configurations, seed {seed})", rows,
                 "mj_kinematics")
    print(f"  targets: inverse_kinematics <= 15 us median "
          f"({'met' if rows['inverse_kinematics']['median_us'] <= 15 else 'MISSED'}), "
          f"feasible_ns <= 60 us median "
          f"({'met' if rows['feasible_ns']['median_us'] <= 60 else 'MISSED'})")


def bench_control(json: bool = False, seconds: float = 3.0, scenario: str = "B",
                  strategy: str = "NSO", seed: int = 0) -> None:
    """Median and p99 [us] of one full 1 ms control step (controller + IK + feasible set + ROM'
    + mj_step1/mj_step2) while a hand guides the tool, against a bare mj_step of the same model
    in the same run; the ratio and the real-time factor; the controller kernel alone.

    Args:
        json: print one JSON object instead of a table.
        seconds: simulated time per measurement [s].
        scenario: "A" or "B".
        strategy: "DP", "FOP" or "NSO".
        seed: seed of the hand's motion.
    """
    from app import controller as ctl
    from app.sim import SimConfig, Simulation

    if not seconds >= 0.1:
        raise ValueError(f"seconds must be >= 0.1 s, got {seconds}")
    sim = Simulation(SimConfig(strategy=strategy, scenario=scenario))
    n = int(round(seconds / sim.model.opt.timestep))
    rng = np.random.default_rng(seed)
    T0 = sim.state.T_base_handle
    phase = rng.uniform(0, 2 * math.pi, 3)

    def hand_at(k: int) -> np.ndarray:
        t = k * 1e-3
        T = T0.copy()
        T[:3, 3] += 0.05 * np.sin(2 * math.pi * 0.3 * t + phase)
        return T

    sim.set_hand_target(hand_at(0))
    sim.step(200)  # warm-up (compilation, transients)
    clock = time.perf_counter_ns
    full = []
    for k in range(n):
        if k % 20 == 0:
            sim.set_hand_target(hand_at(k))
        t0 = clock()
        sim.step(1)
        full.append(clock() - t0)
    # the controller kernel alone, on the current state (same inputs as inside step)
    kernel = []
    log = np.zeros((1, ctl.N_LOG))
    for _ in range(n):
        mujoco.mj_step1(sim.model, sim.data)
        mujoco.mj_fullM(sim.model, sim.data, sim._M)
        mujoco.mj_jacSite(sim.model, sim.data, sim._Jp, sim._Jr, sim._tool_site)
        t0 = clock()
        ctl.control_step(sim.data.time, sim._q, sim._qd, sim._M, sim._Jp, sim._Jr, sim._bias,
                         sim._p_tool, sim._R_tool, sim._Je, sim._p_elbow, sim._instrument,
                         sim._params, sim._prev_params, sim._cstate.copy(), sim._hand,
                         sim._tool, sim._elbow, sim._ctrl_out, sim._qfrc_out, log, 0)
        kernel.append(clock() - t0)
        mujoco.mj_step2(sim.model, sim.data)
    # bare mj_step of the same model, gravity compensated so that it stays put
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = sim.scenario.q0
    mujoco.mj_forward(m, d)
    bare = []
    for _ in range(n):
        d.ctrl[:] = d.qfrc_bias
        t0 = clock()
        mujoco.mj_step(m, d)
        bare.append(clock() - t0)
    rows = {"mj_step (bare)": _stats(bare), "control step (full)": _stats(full),
            "controller kernel alone": _stats(kernel)}
    ratio = rows["control step (full)"]["median_us"] / rows["mj_step (bare)"]["median_us"]
    rtf = 1e3 / (float(np.mean(full)) / 1e3)  # 1 ms simulated per mean step time
    result = {"benchmark": "control", "scenario": scenario, "strategy": strategy,
              "steps": n, "results": rows, "ratio_full_to_bare": ratio,
              "real_time_factor": rtf,
              "targets": {"ratio": 12.0, "ratio_aim": 5.0, "controller_p99_us": 200.0}}
    if json:
        print(json_lib.dumps(result, indent=2))
        return
    _print_table(f"control step, scenario {scenario}, {strategy}, {n} steps", rows,
                 "mj_step (bare)")
    print(f"  full step / bare mj_step = {ratio:.2f} (target <= 12, aim <= 5); "
          f"real-time factor {rtf:.1f}x; controller p99 "
          f"{rows['controller kernel alone']['p99_us']:.1f} us (target < 200)")
