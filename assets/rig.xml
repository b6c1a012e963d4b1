<!--
  hydromj dual-ram rig: two servovalve-controlled hydraulic rams facing each other,
  holding a spring-like object between their rod ends.

  Numbers come from Karpenko, Sepehri, Anderson, "Decentralized Coordinated Motion
  Control of Two Hydraulic Actuators Handling a Common Object", ASME JDSMC 129(5),
  2007 (below: "the paper"). Each ram is assets/ram.xml attached with a prefix; only
  rigid-body quantities live in MJCF, the fluid (valve and chamber) parameters in
  hydromj/hydraulics/parameters.py, since MuJoCo has no fluid model.

  This file is the paper's simulation rig as it is, and the base model of every ram
  rig: hydromj/rig.py builds the others from it with MjSpec edits (N rams on a chain
  of springs, other mountings and strokes for the experimental twin), and sets the
  object's stiffness and free length from the run's configuration.

  Coordinates: positions absolute along world x, positive right (paper Sec. 2).
  Ram 1's base is at x = 0 and it extends right; ram 2's base is at x = 0.60 m and
  it extends left (its frame is turned half a turn about z), so each slide joint
  reads the ram's own stroke coordinate y in [0, L] and x2 = 0.60 - y2. The mirror
  is what makes the baseline force: moving right, ram 1 extends (supply into its cap
  side, area A1) while ram 2 retracts (supply into its rod side, area A2), and the
  two directions have different velocity gains (docs/modelling.md).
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

  <asset>
    <model name="ram" file="ram.xml"/>
  </asset>

  <default>
    <default class="spring_bank">
      <!-- A bank of springs on a spring's length tendon: bias-only, so its force is
           biasprm[0] + biasprm[1] * length (the builder sets both from k and l). -->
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

    <!-- Ram 1: base at x = 0, extends right. -->
    <frame name="ram1_frame" pos="0 0 0">
      <attach model="ram" body="mount" prefix="ram1_"/>
    </frame>
    <!-- Ram 2: base at x = 0.60 m, extends left (mirrored mounting). -->
    <frame name="ram2_frame" pos="0.6 0 0" quat="0 0 0 1">
      <attach model="ram" body="mount" prefix="ram2_"/>
    </frame>
  </worldbody>

  <tendon>
    <!-- The object's deformation coordinate: a fixed tendon of length
         D - (x2 - x1) = y1 + y2, D = base2 - base1 = 0.60 m; linear in the joints, so
         of the right sign even if the rod ends were ever to cross. The builder
         recomputes the coefficients from the mounting (hydromj/rig.py). -->
    <fixed name="spring1_length">
      <joint joint="ram1_stroke" coef="1"/>
      <joint joint="ram2_stroke" coef="1"/>
    </fixed>
    <!-- What the object looks like: a band between the rod ends (no physics). -->
    <spatial name="spring1" width="0.02" rgba="0.2 0.6 0.9 1">
      <site site="ram1_end"/>
      <site site="ram2_end"/>
    </spatial>
  </tendon>

  <actuator>
    <!-- The object, F = k (x2 - x1 - l), tension positive (paper Eq. 10,
         k = 3 kN/m, l = 120 mm): force = k (D - l) - k (D - (x2 - x1)) = F, and a
         positive force pulls the rod ends together (tension). Two banks, one per
         sign of F (paper Sec. 5.1: the experimental fixture has one bank of springs
         for each direction); here both have k. -->
    <general name="spring1_compression_bank" class="spring_bank" tendon="spring1_length" forcerange="-1e6 0"/>
    <general name="spring1_tension_bank" class="spring_bank" tendon="spring1_length" forcerange="0 1e6"/>
  </actuator>

  <sensor>
    <!-- Load cell: the object force F [N], tension positive, is the sum of the two
         bank forces (each bank's force sensor costs O(1); MuJoCo's
         tendonactuatorfrc would sum over every actuator of a batched model). -->
    <actuatorfrc name="spring1_compression_force" actuator="spring1_compression_bank"/>
    <actuatorfrc name="spring1_tension_force" actuator="spring1_tension_bank"/>
  </sensor>

  <keyframe>
    <!-- At rest at the sine references at t = 0 (paper Eqs. 11-12):
         x1 = 240 mm, x2 = 360 mm, so y1 = 0.24 m and y2 = 0.60 - 0.36 = 0.24 m;
         the object is at its free length, F = 0. -->
    <key name="home" qpos="0.24 0.24" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
