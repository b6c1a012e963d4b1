<!--
  hydromj two-arm rig: two hydraulic arms (assets/hydraulic_arm.xml) facing each other
  carry one bar. Arm 1's base is at x = 0 and it reaches towards +x; arm 2's base is at
  x = 2.7 m, turned half a turn about z, reaching towards -x. Each gripper holds one
  rigid half of the bar; the halves are joined by a spring, the object's compliant
  element, so the closed chain arm - bar - arm is not over-constrained (rigid grasps at
  both ends would be). The spring's force is the object's internal force, tension
  positive, read by a force sensor on the spring (each bank's actuatorfrc).

  hydromj/arms.py builds the run's rig from this file with MjSpec edits (base
  distance, spring stiffness and free length, joint ranges from the cylinder strokes)
  and sets the cylinders' hydraulics from rigs/two_arms.yaml.
-->
<mujoco model="two_arm_rig">
  <compiler angle="radian" autolimits="true"/>

  <!-- 1 ms steps, Euler (joint damping implicit); the hydraulics are integrated by RK4 outside. -->
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <visual>
    <quality shadowsize="1024" offsamples="4"/>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <model name="arm" file="hydraulic_arm.xml"/>
  </asset>

  <default>
    <default class="spring_bank">
      <!-- A bank of springs on the spring's length tendon: force = biasprm[0] + biasprm[1] * length,
           positive pushing the bar's halves apart (the builder sets k and the free length). -->
      <general gear="1" gaintype="fixed" gainprm="0" biastype="affine"
               biasprm="300 -3000 0" ctrllimited="false" forcelimited="true"/>
    </default>
  </default>

  <worldbody>
    <light name="key_light" pos="1.35 -2.0 3.0" dir="0 0.5 -1" directional="true" castshadow="false"/>
    <!-- front: both arms side on, the whole machine in view. -->
    <camera name="front" pos="1.35 -3.4 0.9" xyaxes="1 0 0 0 0.15 1" fovy="45"/>
    <camera name="top" pos="1.35 0 4.0" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="floor" type="plane" size="2.5 1.2 0.05" pos="1.35 0 0" rgba="0.85 0.87 0.9 1"
          contype="0" conaffinity="0"/>
    <frame name="arm1_frame" pos="0 0 0">
      <attach model="arm" body="base" prefix="arm1_"/>
    </frame>
    <frame name="arm2_frame" pos="2.7 0 0" quat="0 0 0 1">
      <attach model="arm" body="base" prefix="arm2_"/>
    </frame>
  </worldbody>

  <tendon>
    <!-- The spring between the bar's inner ends (free length 0.1 m, k = 3 kN/m by default). -->
    <spatial name="spring1" width="0.012" rgba="0.2 0.6 0.9 1">
      <site site="arm1_bar_end"/>
      <site site="arm2_bar_end"/>
    </spatial>
  </tendon>

  <actuator>
    <!-- One bank per sign of the force: pushing the halves apart (compressed) or pulling them together. -->
    <general name="spring1_compression_bank" class="spring_bank" tendon="spring1" forcerange="0 1e6"/>
    <general name="spring1_tension_bank" class="spring_bank" tendon="spring1" forcerange="-1e6 0"/>
  </actuator>

  <sensor>
    <!-- The spring's force: minus the sum of the banks' forces is the tension [N]. -->
    <actuatorfrc name="spring1_compression_force" actuator="spring1_compression_bank"/>
    <actuatorfrc name="spring1_tension_force" actuator="spring1_tension_bank"/>
  </sensor>

  <keyframe>
    <!-- Both arms at their rest pose: the bar's centre at x = 1.35 m, 0.3 m up, level; spring at free length. -->
    <key name="home" qpos="0.55593 -1.85848 1.30255 0.55593 -1.85848 1.30255"/>
  </keyframe>
</mujoco>
