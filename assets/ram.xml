<!--
  One servovalve-controlled hydraulic ram: the rigid-body part of the paper's actuator
  (Karpenko, Sepehri, Anderson, ASME JDSMC 129(5), 2007, Table 1). Every ram rig of
  hydromj attaches this model once per ram, with a name prefix (ram1_, ram2_, ...) and
  a frame that places and orients it: rig.xml does it in MJCF, hydromj/rig.py with
  MjSpec for N rams and other mountings.

  In its own frame the ram's barrel lies along -x and the rod extends towards +x; the
  slide joint "stroke" is the ram's own stroke coordinate y in [0, L], 0 = fully
  retracted (cap end). The motor "cylinder" is where the hydraulics apply the
  cylinder force A1 P1 - A2 P2 [N] each physics step (unit gear, no limits). The
  fluid parameters (valve, chambers, oil) are not here: MuJoCo has no fluid model,
  they live in hydromj/hydraulics/parameters.py and the run's configuration.
-->
<mujoco model="hydraulic_ram">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="ram">
      <!-- Table 1: viscous damping b = 350 N s/m, stroke L = 0.61 m (the builder sets
           the range from each ram's configured stroke). The end stops are stiff: the
           limit constraint's time constant is 2 ms (the smallest MuJoCo allows at a
           1 ms step) with impedance 0.99-0.999, so a ram stalled against a stop under
           full supply pressure sits < 0.05 mm inside it (MuJoCo's default soft limit
           lets it sink 9-16 mm, see docs/hydraulics.md). -->
      <joint type="slide" damping="350" range="0 0.61" limited="true"
             solreflimit="0.002 1" solimplimit="0.99 0.999 0.001"/>
      <geom contype="0" conaffinity="0" group="1"/>
      <default class="barrel">
        <geom type="cylinder" size="0.03 0.35" rgba="0.35 0.38 0.42 1" mass="0"/>
      </default>
      <default class="rod">
        <geom type="capsule" size="0.0125" rgba="0.8 0.8 0.82 1" mass="0"/>
      </default>
      <default class="end_plate">
        <geom type="box" size="0.004 0.04 0.04" rgba="0.9 0.55 0.1 1" mass="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="mount">
      <!-- Visual only (massless); the builder sizes barrel and rod to the stroke. -->
      <geom name="barrel" class="barrel" pos="-0.35 0 0" euler="0 1.5708 0"/>
      <body name="rod" childclass="ram">
        <joint name="stroke" axis="1 0 0"/>
        <!-- Table 1: piston + rod mass m = 10 kg. -->
        <inertial pos="-0.3 0 0" mass="10" diaginertia="0.01 0.3 0.3"/>
        <geom name="rod" class="rod" fromto="-0.62 0 0 0 0 0"/>
        <geom name="plate" class="end_plate"/>
        <site name="end" pos="0 0 0" size="0.006"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="cylinder" joint="stroke" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <!-- The ram's position encoder, in its own stroke coordinate [m]. -->
    <jointpos name="encoder" joint="stroke"/>
    <!-- Chamber pressures P1 (cap) and P2 (rod) [Pa gauge], written by the hydraulics
         after every physics step (MuJoCo has no fluid model: these are user sensors). -->
    <user name="cylinder_cap_pressure" dim="1" needstage="acc" datatype="real"/>
    <user name="cylinder_rod_pressure" dim="1" needstage="acc" datatype="real"/>
  </sensor>
</mujoco>
