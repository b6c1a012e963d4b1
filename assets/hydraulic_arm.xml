<!--
  A small hydraulic arm of the kind used on forestry cranes and compact excavators: a
  base column, a boom, a stick and a gripper, each revolute joint driven by one
  cylinder pinned between two points on neighbouring links, motion in the x-z plane
  (hinge axes along -y, so a positive angle lifts), gravity on. hydromj's rig
  two_arms.xml attaches two of these facing each other; the gripper holds one half of
  the carried bar (the body "held_half").

  Geometry and masses (chosen, see docs/arms.md): shoulder 0.5 m above the floor,
  boom 0.9 m / 30 kg, stick 0.7 m / 15 kg, gripper 0.15 m to its grasp point / 4 kg,
  half bar 0.2 m / 2.5 kg: a reach of 0.9-1.4 m at grasp height. Each cylinder is a
  spatial tendon between its barrel pin (on the link before the joint) and its rod
  pin (on the link after it), with a plain force actuator on that tendon that
  hydromj's hydraulics drive (bores, strokes and valves are in rigs/two_arms.yaml).
  The builder (hydromj/arms.py) sets each joint's range where its cylinder bottoms
  out at either end of its stroke: those are the arm's end stops.
-->
<mujoco model="hydraulic_arm">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="arm">
      <!-- Stiff end stops where each cylinder bottoms out (2 ms limit time constant,
           impedance 0.99-0.999; MuJoCo's default limit is much softer). -->
      <joint type="hinge" axis="0 -1 0" armature="0.01" limited="true"
             solreflimit="0.002 1" solimplimit="0.99 0.999 0.001"/>
      <geom contype="0" conaffinity="0" group="1" rgba="0.95 0.65 0.1 1"/>
      <site size="0.012" rgba="0.15 0.15 0.15 1" group="1"/>
      <default class="cylinder_line">
        <!-- The drawn cylinder: a thick band between its pins. -->
        <tendon width="0.018" rgba="0.35 0.38 0.42 1"/>
        <general gaintype="fixed" gainprm="1" biastype="none" ctrllimited="false"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="arm">
      <geom name="column" type="box" size="0.06 0.06 0.25" pos="0 0 0.25" rgba="0.3 0.3 0.32 1" mass="0"/>
      <geom name="foot" type="box" size="0.2 0.15 0.02" pos="0.05 0 0.02" rgba="0.3 0.3 0.32 1" mass="0"/>
      <site name="boom_barrel_pin" pos="0.25 0 0.15"/>
      <geom name="base_lug" type="capsule" fromto="0.05 0 0.25 0.25 0 0.15" size="0.02" rgba="0.3 0.3 0.32 1" mass="0"/>
      <!-- home: the pose holding the bar 0.3 m above the floor at 1.1 m reach (see the keyframe). -->
      <body name="boom" pos="0 0 0.5">
        <!-- Ranges: where each cylinder bottoms out (y = 0 and y = L) for the strokes of rigs/two_arms.yaml;
             the builder recomputes them from the configured strokes. -->
        <joint name="shoulder" damping="40" range="0.2466 0.906"/>
        <inertial pos="0.45 0 0" mass="30" diaginertia="0.05 2.03 2.03"/>
        <geom name="boom" type="capsule" fromto="0 0 0 0.9 0 0" size="0.035" mass="0"/>
        <geom name="boom_lug" type="capsule" fromto="0.3 0 0 0.35 0 -0.07" size="0.015" mass="0"/>
        <geom name="stick_lug" type="capsule" fromto="0.4 0 0 0.45 0 0.10" size="0.015" mass="0"/>
        <site name="boom_rod_pin" pos="0.35 0 -0.07"/>
        <site name="stick_barrel_pin" pos="0.45 0 0.10"/>
        <body name="stick" pos="0.9 0 0">
          <joint name="elbow" damping="20" range="-2.4991 -1.3467"/>
          <inertial pos="0.35 0 0" mass="15" diaginertia="0.02 0.61 0.61"/>
          <geom name="stick" type="capsule" fromto="-0.2 0 -0.014 0.7 0 0" size="0.028" mass="0"/>
          <geom name="wrist_lug" type="capsule" fromto="0.38 0 0 0.42 0 0.08" size="0.012" mass="0"/>
          <site name="stick_rod_pin" pos="-0.2 0 -0.014"/>
          <site name="wrist_barrel_pin" pos="0.42 0 0.08"/>
          <body name="gripper" pos="0.7 0 0">
            <joint name="wrist" damping="5" range="0.6224 2.1847"/>
            <inertial pos="0.07 0 0" mass="4" diaginertia="0.005 0.01 0.01"/>
            <geom name="gripper" type="capsule" fromto="-0.09 0 0 0.15 0 0" size="0.022" mass="0"/>
            <geom name="jaw_upper" type="box" size="0.03 0.03 0.006" pos="0.15 0 0.03" mass="0"/>
            <geom name="jaw_lower" type="box" size="0.03 0.03 0.006" pos="0.15 0 -0.03" mass="0"/>
            <site name="wrist_rod_pin" pos="-0.09 0 0"/>
            <site name="grasp" pos="0.15 0 0" rgba="0.9 0.1 0.1 1"/>
            <!-- The half of the carried bar this gripper holds (rigid in its jaws). -->
            <body name="held_half" pos="0.15 0 0">
              <inertial pos="0.1 0 0" mass="2.5" diaginertia="0.001 0.0085 0.0085"/>
              <geom name="bar_half" type="box" size="0.1 0.02 0.02" pos="0.1 0 0" rgba="0.2 0.6 0.9 1" mass="0"/>
              <site name="bar_end" pos="0.2 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="boom_cylinder_line" class="cylinder_line">
      <site site="boom_barrel_pin"/>
      <site site="boom_rod_pin"/>
    </spatial>
    <spatial name="stick_cylinder_line" class="cylinder_line">
      <site site="stick_barrel_pin"/>
      <site site="stick_rod_pin"/>
    </spatial>
    <spatial name="wrist_cylinder_line" class="cylinder_line">
      <site site="wrist_barrel_pin"/>
      <site site="wrist_rod_pin"/>
    </spatial>
  </tendon>

  <actuator>
    <!-- Cylinder forces A1 P1 - A2 P2 [N] along each cylinder's line, positive pushing the pins apart. -->
    <general name="boom_cylinder" class="cylinder_line" tendon="boom_cylinder_line"/>
    <general name="stick_cylinder" class="cylinder_line" tendon="stick_cylinder_line"/>
    <general name="wrist_cylinder" class="cylinder_line" tendon="wrist_cylinder_line"/>
  </actuator>

  <keyframe>
    <!-- Grasp point 1.1 m out, 0.3 m above the floor, gripper level: the rest pose of rig two_arms. -->
    <key name="home" qpos="0.55593 -1.85848 1.30255"/>
  </keyframe>

  <sensor>
    <!-- Each cylinder's pin-to-pin length [m] and each joint's angle [rad]. -->
    <tendonpos name="boom_cylinder_length" tendon="boom_cylinder_line"/>
    <tendonpos name="stick_cylinder_length" tendon="stick_cylinder_line"/>
    <tendonpos name="wrist_cylinder_length" tendon="wrist_cylinder_line"/>
    <jointpos name="shoulder_angle" joint="shoulder"/>
    <jointpos name="elbow_angle" joint="elbow"/>
    <jointpos name="wrist_angle" joint="wrist"/>
    <!-- Each cylinder's chamber pressures P1 (cap), P2 (rod) [Pa gauge], written by the
         hydraulics after every physics step (user sensors: MuJoCo has no fluid model). -->
    <user name="boom_cylinder_cap_pressure" dim="1" needstage="acc" datatype="real"/>
    <user name="boom_cylinder_rod_pressure" dim="1" needstage="acc" datatype="real"/>
    <user name="stick_cylinder_cap_pressure" dim="1" needstage="acc" datatype="real"/>
    <user name="stick_cylinder_rod_pressure" dim="1" needstage="acc" datatype="real"/>
    <user name="wrist_cylinder_cap_pressure" dim="1" needstage="acc" datatype="real"/>
    <user name="wrist_cylinder_rod_pressure" dim="1" needstage="acc" datatype="real"/>
  </sensor>
</mujoco>
