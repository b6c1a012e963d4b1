"""Hydraulic cylinders on a model this project did not write: a plain two-link arm.

The arm (defined below in MJCF, nothing of hydromj in it) swings in a vertical
plane under gravity: a boom hinged to a fixed base and a stick hinged to the
boom's tip. Each joint is driven the way real machines are, by a cylinder
pinned between two links: a spatial tendon between a barrel pin and a rod pin,
with an actuator on that tendon. hydromj turns those actuators into hydraulic
cylinders (valve, chambers, P loop on the cylinder's own stroke), balances
them statically against gravity, and steps the arm while the cylinders follow
stroke references. The script plots the chamber pressures and the cylinder
forces (``attach_cylinders.png``) and prints how still the arm held before it
moved::

    python examples/attach_cylinders.py [--out attach_cylinders.png]

The same three calls work on any model: ``make_force_actuators`` on its
MjSpec, ``HydraulicCylinders(model, [...])``, then ``reset`` and ``step``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import mujoco
import numpy as np

import hydromj

ARM_XML = """
<mujoco model="two_link_arm">
  <compiler angle="degree"/>
  <option timestep="0.0005" integrator="Euler" gravity="0 0 -9.81"><flag contact="disable"/></option>
  <default>
    <joint type="hinge" axis="0 1 0" damping="50" armature="0.05"/>
    <geom type="capsule" size="0.04" rgba="0.9 0.6 0.1 1"/>
    <site size="0.015" rgba="0.2 0.2 0.9 1"/>
    <tendon width="0.012" rgba="0.3 0.3 0.35 1"/>
  </default>
  <worldbody>
    <camera name="side" pos="0.6 -2.6 0.8" xyaxes="1 0 0 0 0.3 1"/>
    <light name="sun" pos="0 -1 3" dir="0 0.3 -1" directional="true"/>
    <body name="base" pos="0 0 0.5">
      <geom name="post" type="box" size="0.08 0.08 0.25" pos="0 0 -0.25" mass="0"/>
      <site name="boom_barrel_pin" pos="0.25 0 -0.35"/>
      <body name="boom">
        <joint name="shoulder" range="-30 80"/>
        <geom name="boom" fromto="0 0 0 1.0 0 0" mass="60"/>
        <site name="boom_rod_pin" pos="0.40 0 0"/>
        <site name="stick_barrel_pin" pos="0.55 0 0.12"/>
        <body name="stick" pos="1.0 0 0">
          <joint name="elbow" range="-150 -10"/>
          <geom name="stick" fromto="0 0 0 0.8 0 0" mass="30"/>
          <site name="stick_rod_pin" pos="0.15 0 0.10"/>
          <site name="tip" pos="0.8 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="boom_cylinder_line"><site site="boom_barrel_pin"/><site site="boom_rod_pin"/></spatial>
    <spatial name="stick_cylinder_line"><site site="stick_barrel_pin"/><site site="stick_rod_pin"/></spatial>
  </tendon>
  <actuator>
    <!-- Whatever the author had in mind (position servos here): hydromj makes them force inputs. -->
    <position name="boom_cylinder" tendon="boom_cylinder_line" kp="1000"/>
    <position name="stick_cylinder" tendon="stick_cylinder_line" kp="1000"/>
  </actuator>
  <keyframe><key name="home" qpos="0.35 -1.4"/></keyframe>  <!-- radians: 20 and -80 degrees -->
</mujoco>
"""


def small_cylinder(bore_m: float, rod_m: float) -> hydromj.CylinderParameters:
    """A 300 mm-stroke cylinder of ``bore_m`` / ``rod_m`` diameters [m] on a 10 MPa supply."""
    return hydromj.CylinderParameters(
        supply_pressure=10e6,
        piston_area=np.pi / 4 * bore_m**2,
        annulus_area=np.pi / 4 * (bore_m**2 - rod_m**2),
        stroke=0.30,
        line_volume=2e-5,
        proportional_gain=100.0,
        spool_gain=6e-5,
    )


def build() -> tuple[mujoco.MjModel, hydromj.HydraulicCylinders]:
    """The arm with hydraulic cylinders on both tendon actuators."""
    spec = mujoco.MjSpec.from_string(ARM_XML)
    hydromj.make_force_actuators(spec, ["boom_cylinder", "stick_cylinder"])
    model = spec.compile()
    # A small machine's cylinders: 63 mm bore / 36 mm rod, 10 MPa (boom); 50 / 28 mm (stick).
    boom, stick = small_cylinder(0.063, 0.036), small_cylinder(0.050, 0.028)
    # Fully retracted pin distances (the tendon lengths at y = 0), chosen so the home pose sits mid-stroke.
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    lengths = data.actuator_length.copy()
    cylinders = hydromj.HydraulicCylinders(
        model,
        [
            hydromj.Cylinder("boom_cylinder", boom, stroke_offset=float(lengths[0]) - 0.15),
            hydromj.Cylinder("stick_cylinder", stick, stroke_offset=float(lengths[1]) - 0.15),
        ],
    )
    return model, cylinders


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("attach_cylinders.png"))
    parser.add_argument("--seconds", type=float, default=6.0)
    args = parser.parse_args(argv)

    model, cylinders = build()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    static = cylinders.reset(data)
    dt = model.opt.timestep
    print(
        f"effective masses at the cylinders: {np.round(cylinders.effective_mass(data)[0], 1)} kg; "
        f"stable step <= {1e3 * cylinders.max_stable_timestep(data):.2f} ms (model: {1e3 * dt:.2f} ms)"
    )
    print(f"static cylinder forces holding the arm against gravity: {np.round(static[0])} N")
    y0 = cylinders.strokes(data)[0].copy()
    tip0 = data.site("tip").xpos.copy()

    n = int(round(args.seconds / dt))
    t = np.arange(n) * dt
    # Hold for 2 s, then the boom extends 8 cm and the stick retracts 6 cm along smooth ramps.
    ramp = np.clip((t - 2.0) / 2.0, 0.0, 1.0)
    ramp = ramp * ramp * (3 - 2 * ramp)
    references = y0[None, :] + np.outer(ramp, [0.08, -0.06])
    pressures, forces, strokes, tip_drift = [], [], [], 0.0
    for k in range(n):
        stroke, _ = cylinders.step(data, references[k])
        pressures.append(cylinders.pressures()[0])
        forces.append(cylinders.forces()[0])
        strokes.append(stroke[0, 0])
        if t[k] < 2.0:
            tip_drift = max(tip_drift, float(np.linalg.norm(data.site("tip").xpos - tip0)))
    pressures, forces, strokes = np.array(pressures), np.array(forces), np.array(strokes)
    print(
        f"held still for 2 s: tip moved {1e3 * tip_drift:.4f} mm; final stroke error "
        f"{np.round(1e3 * (references[-1] - strokes[-1]), 2)} mm"
    )

    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 7), constrained_layout=True)
    axes = fig.subplots(3, 1, sharex=True)
    names = ("boom", "stick")
    for i, name in enumerate(names):
        axes[0].plot(t, 1e3 * strokes[:, i], label=f"{name} stroke")
        axes[0].plot(t, 1e3 * references[:, i], ls="--", color="0.5", lw=0.8)
        axes[1].plot(t, pressures[:, i, 0] / 1e6, label=f"{name} cap side P1")
        axes[1].plot(t, pressures[:, i, 1] / 1e6, label=f"{name} rod side P2", ls=":")
        axes[2].plot(t, forces[:, i] / 1e3, label=f"{name} A1 P1 - A2 P2")
    axes[0].set_ylabel("stroke [mm]\n(dashed: reference)")
    axes[1].set_ylabel("chamber pressure [MPa]")
    axes[2].set_ylabel("cylinder force [kN]")
    axes[2].set_xlabel("time [s]")
    for a in axes:
        a.legend(fontsize=7, ncol=2)
        a.grid(alpha=0.3)
    fig.suptitle("hydromj cylinders on a plain two-link arm (gravity on)", fontsize=10)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
