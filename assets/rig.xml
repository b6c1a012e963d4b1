<!--
  hydromj dual-ram rig: two servovalve-controlled hydraulic rams facing each other,
  holding a spring-like object between their rod ends.

  Numbers come from Karpenko, Sepehri, Anderson, "Decentralized Coordinated Motion
  Control of Two Hydraulic Actuators Handling a Common Object", ASME JDSMC 129(5),
  2007 (below: "the paper"). Only rigid-body quantities live here; the fluid
  (valve and chamber) parameters live in hydromj/hydraulics/parameters.py, since
  MuJoCo has no fluid model. The builder (hydromj/rig.py) overrides the object
  stiffness and free length from the run's configuration.

  Coordinates: positions absolute along world x, positive right (paper Sec. 2).
  Ram 1's base is at x = 0 and it extends right; ram 2's base is at x = 0.60 m
  and it extends left, so each slide joint reads the ram's own stroke coordinate
  y in [0, L] and ram 2's absolute rod-end position is x2 = 0.60 - y2.
-->
<mujoco model="dual_ram_rig">
  <compiler angle="radian" autolimits="true"/>

  <!-- Paper Sec. 4.1: RK4 at 1 ms. The rigid bodies only need Euler (implicit in
       the joint damping); the hydraulic states are integrated by RK4 outside. -->
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81">
    <!-- Rams move horizontally on their own guides: nothing touches. -->
    <flag contact="disable"/>
  </option>

  <!-- Off-screen rendering (hydromj/render.py) is often Mesa's software GL: the
       key light casts no shadows (they halve the frame rate there), 4x
       multisampling; the 640x480 buffer is only the default size (the renderer
       enlarges its own copy for bigger frames). -->
  <visual>
    <quality shadowsize="1024" offsamples="4"/>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <default class="ram">
      <!-- Paper Table 1: viscous damping b = 350 N s/m, stroke L = 0.61 m. -->
      <joint type="slide" damping="350" range="0 0.61" limited="true"/>
      <geom contype="0" conaffinity="0" group="1"/>
      <default class="barrel">
        <geom type="cylinder" size="0.03 0.35" rgba="0.35 0.38 0.42 1" mass="0"/>
      </default>
      <default class="rod">
        <geom type="capsule" size="0.0125" rgba="0.8 0.8 0.82 1"/>
      </default>
      <default class="end_plate">
        <geom type="box" size="0.004 0.04 0.04" rgba="0.9 0.55 0.1 1" mass="0"/>
      </default>
    </default>
    <default class="object_bank">
      <general gear="1" gaintype="fixed" gainprm="0" biastype="affine"
               biasprm="1440 -3000 0" ctrllimited="false" forcelimited="true"/>
    </default>
  </default>

  <worldbody>
    <light name="key_light" pos="0.3 -1.0 1.5" dir="0 0.6 -1" directional="true" castshadow="false"/>
    <!-- front: the rod ends, the object and the barrel mouths (x in about [-0.3, 0.9] m around the
         camera), looking down 37 degrees so the floor fills the background. -->
    <camera name="front" pos="0.3 -0.75 0.55" xyaxes="1 0 0 0 0.6 0.8" fovy="45"/>
    <camera name="top" pos="0.3 0 1.8" xyaxes="1 0 0 0 1 0" fovy="50"/>
    <geom name="floor" type="plane" size="1.2 0.6 0.05" pos="0.3 0 -0.08" rgba="0.85 0.87 0.9 1"
          contype="0" conaffinity="0"/>

    <!-- Ram 1: base at x = 0, extends right (supply into the cap side, area A1). -->
    <body name="ram1_mount" pos="0 0 0">
      <geom name="ram1_barrel" class="barrel" pos="-0.35 0 0" euler="0 1.5708 0"/>
      <body name="ram1_rod" childclass="ram">
        <joint name="ram1_stroke" axis="1 0 0"/>
        <!-- Paper Table 1: piston + rod mass m = 10 kg. -->
        <inertial pos="-0.3 0 0" mass="10" diaginertia="0.01 0.3 0.3"/>
        <geom name="ram1_rod" class="rod" fromto="-0.62 0 0 0 0 0" mass="0"/>
        <geom name="ram1_plate" class="end_plate"/>
        <site name="ram1_end" pos="0 0 0" size="0.006"/>
      </body>
    </body>

    <!-- Ram 2: base at x = 0.60 m, extends left (mirrored mounting: moving right
         it retracts, supply into the rod side, area A2). MODELLING.md: the mirror
         is what creates the baseline force. -->
    <body name="ram2_mount" pos="0.6 0 0">
      <geom name="ram2_barrel" class="barrel" pos="0.35 0 0" euler="0 1.5708 0"/>
      <body name="ram2_rod" childclass="ram">
        <joint name="ram2_stroke" axis="-1 0 0"/>
        <inertial pos="0.3 0 0" mass="10" diaginertia="0.01 0.3 0.3"/>
        <geom name="ram2_rod" class="rod" fromto="0 0 0 0.62 0 0" mass="0"/>
        <geom name="ram2_plate" class="end_plate"/>
        <site name="ram2_end" pos="0 0 0" size="0.006"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- The object's deformation coordinate: a fixed tendon of length
         D - (x2 - x1), D = base2 - base1 = 0.60 m; linear in the joints, so of
         the right sign even if the rod ends were ever to cross. The builder
         recomputes the coefficients and D from the mounting (hydromj/rig.py). -->
    <fixed name="object_length">
      <joint joint="ram1_stroke" coef="1"/>
      <joint joint="ram2_stroke" coef="1"/>
    </fixed>
    <!-- What the object looks like: a band between the rod ends (no physics). -->
    <spatial name="object" width="0.02" rgba="0.2 0.6 0.9 1">
      <site site="ram1_end"/>
      <site site="ram2_end"/>
    </spatial>
  </tendon>

  <actuator>
    <!-- Cylinder forces A1 P1 - A2 P2 [N], written every physics step by the
         hydraulic model, along each ram's own extension direction. -->
    <motor name="ram1_cylinder" joint="ram1_stroke" gear="1" ctrllimited="false"/>
    <motor name="ram2_cylinder" joint="ram2_stroke" gear="1" ctrllimited="false"/>
    <!-- The object, F = k (x2 - x1 - l), tension positive (paper Eq. 10,
         k = 3 kN/m, l = 120 mm). MuJoCo has no sensor of a tendon's passive
         force, so the spring is made of bias-only actuators on the tendon:
         force = biasprm[0] + biasprm[1] * length = k (D - l) - k (D - (x2 - x1)) = F,
         and a positive force pulls the rod ends together (tension). Two banks,
         one per sign of F (paper Sec. 5.1: the experimental fixture has one bank
         of springs for each direction); here both have k. -->
    <general name="object_compression_bank" class="object_bank" tendon="object_length" forcerange="-1e6 0"/>
    <general name="object_tension_bank" class="object_bank" tendon="object_length" forcerange="0 1e6"/>
  </actuator>

  <sensor>
    <!-- Load cell: the object force F [N], tension positive; what the learners see. -->
    <tendonactuatorfrc name="load_cell" tendon="object_length"/>
    <!-- Ram position encoders, each in its own stroke coordinate [m]. -->
    <jointpos name="ram1_encoder" joint="ram1_stroke"/>
    <jointpos name="ram2_encoder" joint="ram2_stroke"/>
  </sensor>

  <keyframe>
    <!-- At rest at the sine references at t = 0 (paper Eqs. 11-12):
         x1 = 240 mm, x2 = 360 mm, so y1 = 0.24 m and y2 = 0.60 - 0.36 = 0.24 m;
         the object is at its free length, F = 0. -->
    <key name="home" qpos="0.24 0.24" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
