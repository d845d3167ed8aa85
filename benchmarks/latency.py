"""A drive that applies each command late: the tracker with ``input_delay`` (compensated) and
without it (raw), against the same robot with no delay, on MuJoCo's differential-drive robot
(``examples/robots/diffbot.xml``, 500 Hz physics, wheel speeds) and on linmpc's own exact
unicycle. Tracking and contouring RMSE over the undelayed run's, side by side in one process.

    python benchmarks/latency.py [--out docs/benchmarks/latency.md]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine_note, markdown_table, write_page

import linmpc
from linmpc.control.delay import Commands
from linmpc.sim.loop import closed_loop

HERE = Path(__file__).resolve().parents[1]
ROBOT = HERE / "examples" / "robots" / "diffbot.xml"
TRACK, WHEEL, PHYSICS_STEPS = 0.4, 0.1, 50  # the MJCF's track and wheel radius; 500 Hz
DELAYS = (0.05, 0.1, 0.2)

# A path with turns both ways: the delay shows where the heading changes.
PATH = np.array(
    [[1.0, 2.0], [6.0, 2.0], [8.0, 5.0], [6.0, 8.0], [12.0, 8.0], [14.0, 4.0], [19.0, 4.0]]
)


def planned() -> Any:
    """The open arena's plan, its reference replaced by one along :data:`PATH`."""
    plan = linmpc.plan_path(
        (*PATH[0], 0.0),
        tuple(PATH[-1]),
        arena=(0.0, 0.0, 20.0, 10.0),
        robot_radius=0.3,
        v_max=0.8,
        w_max=1.5,
        goal_tolerance=0.25,
    )
    ref = linmpc.Reference.from_path(PATH, dt=0.1, speed=0.6, start_heading=0.0)
    return dataclasses.replace(plan, path=PATH, reference=ref)


def mujoco_run(plan: Any, drive_delay: float, compensate: bool) -> dict[str, Any]:
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(ROBOT))
    data = mujoco.MjData(model)
    data.qpos[:2] = PATH[0]
    mujoco.mj_forward(model, data)
    tracker = linmpc.make_tracker(plan, input_delay=drive_delay if compensate else 0.0)
    drive = Commands(tracker.model, drive_delay)
    dt = plan.reference.dt
    times, states, controls = [0.0], [_pose(data)], []
    for k in range(int(60.0 / dt)):
        t = k * dt
        u, _ = tracker.step(states[-1], t, None)
        drive.send(t, np.array(linmpc.wheel_speeds(*u, TRACK, WHEEL)))
        for j in range(PHYSICS_STEPS):
            data.ctrl[:] = drive.in_effect(t + j * model.opt.timestep)
            mujoco.mj_step(model, data)
        times.append(t + dt)
        states.append(_pose(data))
        controls.append(u)
        if tracker.reached(states[-1]) and tracker.at_rest(states[-1], u):
            break
    return linmpc.from_log(plan, times, states, controls).result()


def kinematic_run(plan: Any, drive_delay: float, compensate: bool) -> dict[str, Any]:
    tracker = linmpc.make_tracker(plan, input_delay=drive_delay if compensate else 0.0)
    return closed_loop(plan, tracker, input_delay=drive_delay).result()


def _pose(data: Any) -> np.ndarray:
    w, x, y, z = data.qpos[3:7]
    return np.array([*data.qpos[:2], np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/benchmarks/latency.md")
    args = parser.parse_args()
    plan = planned()
    rows = []
    for plant, run in (("MuJoCo diffbot", mujoco_run), ("exact unicycle", kinematic_run)):
        base = run(plan, 0.0, False)
        for delay in (0.0, *DELAYS):
            for compensate in (False, True) if delay else (False,):
                r = base if not delay else run(plan, delay, compensate)
                rows.append(
                    [
                        plant,
                        f"{delay * 1e3:.0f} ms",
                        "none" if not delay else ("compensated" if compensate else "raw"),
                        f"{r['tracking_rmse_m']:.4f}",
                        f"{r['tracking_rmse_m'] / base['tracking_rmse_m']:.2f}",
                        f"{r['contour_rmse_m']:.4f}",
                        f"{r['contour_rmse_m'] / base['contour_rmse_m']:.2f}",
                        "yes" if r["reached_goal"] else "no",
                        str(r["w_sign_changes_max"]),
                    ]
                )
                print(rows[-1], flush=True)
    text = "\n".join(
        [
            "# A drive that applies its commands late",
            "",
            "`python benchmarks/latency.py`: the LTV tracker (osqp, N = 20, dt = 0.1 s) along a "
            "19 m path with four turns at 0.6 m/s, the drive applying each command 50, 100 or "
            "200 ms after the state it was computed from: on MuJoCo's differential-drive robot "
            "(wheel speeds, 500 Hz physics, `examples/robots/diffbot.xml`) and on linmpc's exact "
            "unicycle. 'raw': the tracker does not know of the delay; 'compensated': "
            "`input_delay` set to it, the tracker predicting the state at the moment its command "
            "takes effect. RMSEs over the same plant's run with no delay. Target (issue 'On a "
            "real robot'): 100 ms, compensated, within 1.2x.",
            "",
            machine_note(("numpy", "osqp", "mujoco")),
            "",
            markdown_table(
                [
                    "plant",
                    "delay",
                    "tracker",
                    "tracking RMSE m",
                    "x none",
                    "contour RMSE m",
                    "x none",
                    "reached",
                    "w sign changes a second, most",
                ],
                rows,
            ),
        ]
    )
    write_page(HERE / args.out, text, keep_from="## Notes")


if __name__ == "__main__":
    main()
