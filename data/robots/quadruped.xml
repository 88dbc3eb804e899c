<!--
  trg quadruped: a Go1-sized trotting robot for the physics traversal evaluator (issue 13).
  Our own simplified model (boxes, cylinders, capsules, spheres; no meshes), sized after the
  published Unitree Go1 figures: trunk 5.2 kg, legs 0.21 m + 0.21 m, hips 0.376 m apart along x,
  about 12.7 kg in all, 12 hinge joints (hip abduction, hip flexion, knee per leg).

  Actuators are DC-motor-like torque sources (ctrl in N m, "voltage" scaled to stall torque):
    force = ctrl - k * omega, |ctrl| <= 2 tau_max, |force| <= tau_max (forcerange),
  with k = 2 tau_max / omega_max, so the full torque tau_max is available up to omega_max / 2 and
  the torque in the direction of motion falls linearly to zero at omega_max (the motor's speed
  limit). tau_max = 23.7, 23.7, 35.55 N m and omega_max = 30.1, 30.1, 20.1 rad/s (abduction,
  hip, knee), Go1's published limits. The controller adds k * omega to its torque to cancel the
  back-EMF term where the voltage limit allows it.

  What the evaluator needs is in <custom> (src/physics/robot.hpp): trunk body "trunk" (free
  joint); fall bodies: the trunk, the hips and the thighs (trunk or upper legs touching the
  ground is a fall; the lower legs "*_calf" may touch, e.g. a shin on a step edge); feet: geoms
  (and sites) "FR_foot", "FL_foot", "RR_foot", "RL_foot". Keyframe 0 "home": the standing
  posture, trunk 0.32 m above flat ground, feet 7 mm clear of it. The controller stands for
  0.6 s after reset before its first step (trg_settle_time covers it).
  Robot geoms collide with the terrain only (contype 1, conaffinity 0: no self-collision).
-->
<mujoco model="trg_quadruped">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>
  <option timestep="0.002" integrator="Euler"/>

  <default>
    <default class="robot">
      <geom contype="1" conaffinity="0" condim="3" friction="0.2 0.005 0.0001" rgba="0.25 0.25 0.3 1"/>
      <joint type="hinge" damping="0.3" armature="0.005" limited="true"/>
      <general gaintype="fixed" gainprm="1" biastype="affine" forcelimited="true" ctrllimited="true"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.86 0.86"/>
        <general ctrlrange="-47.4 47.4" forcerange="-23.7 23.7" biasprm="0 0 -1.575"/>
      </default>
      <default class="hip">
        <joint axis="0 1 0" range="-0.69 4.5"/>
        <general ctrlrange="-47.4 47.4" forcerange="-23.7 23.7" biasprm="0 0 -1.575"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-2.82 -0.89" armature="0.01"/>
        <general ctrlrange="-71.1 71.1" forcerange="-35.55 35.55" biasprm="0 0 -3.537"/>
      </default>
      <default class="hipgeom">
        <geom type="cylinder" size="0.045 0.025" zaxis="0 1 0" mass="0.68"/>
      </default>
      <default class="thigh">
        <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.19" mass="1.0"/>
      </default>
      <default class="calf">
        <geom type="capsule" size="0.012" fromto="0 0 0 0 0 -0.18" mass="0.15"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.02" pos="0 0 -0.21" mass="0.05" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.32" childclass="robot">
      <freejoint name="root"/>
      <geom name="trunk" type="box" size="0.19 0.07 0.055" mass="5.2"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <body name="FR_hip" pos="0.19 -0.047 0">
        <joint name="FR_hip_joint" class="abduction"/>
        <geom name="FR_hip" class="hipgeom" pos="0 -0.04 0"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <joint name="FR_thigh_joint" class="hip"/>
          <geom name="FR_thigh" class="thigh"/>
          <body name="FR_calf" pos="0 0 -0.21">
            <joint name="FR_calf_joint" class="knee"/>
            <geom name="FR_calf" class="calf"/>
            <geom name="FR_foot" class="foot"/>
            <site name="FR_foot" pos="0 0 -0.21" size="0.02"/>
          </body>
        </body>
      </body>

      <body name="FL_hip" pos="0.19 0.047 0">
        <joint name="FL_hip_joint" class="abduction"/>
        <geom name="FL_hip" class="hipgeom" pos="0 0.04 0"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <joint name="FL_thigh_joint" class="hip"/>
          <geom name="FL_thigh" class="thigh"/>
          <body name="FL_calf" pos="0 0 -0.21">
            <joint name="FL_calf_joint" class="knee"/>
            <geom name="FL_calf" class="calf"/>
            <geom name="FL_foot" class="foot"/>
            <site name="FL_foot" pos="0 0 -0.21" size="0.02"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.19 -0.047 0">
        <joint name="RR_hip_joint" class="abduction"/>
        <geom name="RR_hip" class="hipgeom" pos="0 -0.04 0"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <joint name="RR_thigh_joint" class="hip"/>
          <geom name="RR_thigh" class="thigh"/>
          <body name="RR_calf" pos="0 0 -0.21">
            <joint name="RR_calf_joint" class="knee"/>
            <geom name="RR_calf" class="calf"/>
            <geom name="RR_foot" class="foot"/>
            <site name="RR_foot" pos="0 0 -0.21" size="0.02"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.19 0.047 0">
        <joint name="RL_hip_joint" class="abduction"/>
        <geom name="RL_hip" class="hipgeom" pos="0 0.04 0"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <joint name="RL_thigh_joint" class="hip"/>
          <geom name="RL_thigh" class="thigh"/>
          <body name="RL_calf" pos="0 0 -0.21">
            <joint name="RL_calf_joint" class="knee"/>
            <geom name="RL_calf" class="calf"/>
            <geom name="RL_foot" class="foot"/>
            <site name="RL_foot" pos="0 0 -0.21" size="0.02"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="FR_hip" joint="FR_hip_joint" class="abduction"/>
    <general name="FR_thigh" joint="FR_thigh_joint" class="hip"/>
    <general name="FR_calf" joint="FR_calf_joint" class="knee"/>
    <general name="FL_hip" joint="FL_hip_joint" class="abduction"/>
    <general name="FL_thigh" joint="FL_thigh_joint" class="hip"/>
    <general name="FL_calf" joint="FL_calf_joint" class="knee"/>
    <general name="RR_hip" joint="RR_hip_joint" class="abduction"/>
    <general name="RR_thigh" joint="RR_thigh_joint" class="hip"/>
    <general name="RR_calf" joint="RR_calf_joint" class="knee"/>
    <general name="RL_hip" joint="RL_hip_joint" class="abduction"/>
    <general name="RL_thigh" joint="RL_thigh_joint" class="hip"/>
    <general name="RL_calf" joint="RL_calf_joint" class="knee"/>
  </actuator>

  <custom>
    <!-- what trg's traversal evaluator needs (src/physics/robot.hpp) -->
    <text name="trg_controller" data="quadruped"/>
    <text name="trg_trunk" data="trunk"/>
    <text name="trg_feet" data="FR_foot FL_foot RR_foot RL_foot"/>
    <text name="trg_fall" data="trunk FR_hip FL_hip RR_hip RL_hip FR_thigh FL_thigh RR_thigh RL_thigh"/>
    <numeric name="trg_spawn_height" data="0.32"/>
    <numeric name="trg_speed" data="0.6"/>
    <numeric name="trg_yaw_rate" data="1.0"/>
    <numeric name="trg_lookahead" data="0.6"/>
    <numeric name="trg_settle_time" data="1.0"/>
  </custom>

  <keyframe>
    <key name="home" qpos="0 0 0.32 1 0 0 0  0 0.8 -1.6  0 0.8 -1.6  0 0.8 -1.6  0 0.8 -1.6"/>
  </keyframe>
</mujoco>
