<!--
  rover: a four-wheel skid-steer ground vehicle about the size of a Unitree Go1 (a small field UGV
  of the Clearpath Jackal class), for trg's physics traversal (docs/physics.md).

    wheels          4, rigid, radius 0.100 m, width 0.070 m, 0.75 kg each, no suspension
    track           0.400 m (left to right wheel centres)
    wheelbase       0.300 m (front to rear axle)
    overall         0.50 m long x 0.47 m wide x 0.22 m high
    chassis         0.44 m x 0.28 m x 0.12 m box, 12.0 kg, its underside at axle height:
                    ground clearance 0.100 m
    mass            15.0 kg in all; centre of mass 0.148 m above flat ground
    motors          one per wheel, DC motor model in the controller (src/physics/rover.cpp):
                    stall torque 6 N m, no-load speed 25 rad/s (2.5 m/s), torque falling linearly
                    with speed; rotor inertia seen at the wheel (armature) 0.01 kg m^2
    drive           skid steer: left wheels together, right wheels together

  Static limits that follow from the geometry (the validation measures the real ones):
  tip-over sideways at atan(0.200 / 0.148) = 53.5 deg, backwards/forwards at
  atan(0.150 / 0.148) = 45.4 deg; with all-wheel drive, no slope steeper than atan(mu) can be
  climbed (26.6 deg at mu = 0.5).
-->
<mujoco model="rover">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="Euler" cone="elliptic"/>

  <default>
    <geom condim="3" friction="0.8 0.005 0.0001" solref="0.01 1" rgba="0.2 0.3 0.6 1"/>
    <joint damping="0.02" armature="0.01"/>
    <default class="wheel">
      <geom type="cylinder" size="0.1 0.035" zaxis="0 1 0" mass="0.75" rgba="0.15 0.15 0.15 1"/>
      <joint type="hinge" axis="0 1 0"/>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.16">
      <freejoint name="rover_root"/>
      <geom name="chassis" type="box" size="0.22 0.14 0.06" mass="12"/>
      <body name="wheel_fl" pos="0.15 0.2 -0.06">
        <joint name="wheel_fl" class="wheel"/>
        <geom name="wheel_fl" class="wheel"/>
      </body>
      <body name="wheel_rl" pos="-0.15 0.2 -0.06">
        <joint name="wheel_rl" class="wheel"/>
        <geom name="wheel_rl" class="wheel"/>
      </body>
      <body name="wheel_fr" pos="0.15 -0.2 -0.06">
        <joint name="wheel_fr" class="wheel"/>
        <geom name="wheel_fr" class="wheel"/>
      </body>
      <body name="wheel_rr" pos="-0.15 -0.2 -0.06">
        <joint name="wheel_rr" class="wheel"/>
        <geom name="wheel_rr" class="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="wheel_fl" joint="wheel_fl" gear="1" ctrllimited="true" ctrlrange="-6 6"/>
    <motor name="wheel_rl" joint="wheel_rl" gear="1" ctrllimited="true" ctrlrange="-6 6"/>
    <motor name="wheel_fr" joint="wheel_fr" gear="1" ctrllimited="true" ctrlrange="-6 6"/>
    <motor name="wheel_rr" joint="wheel_rr" gear="1" ctrllimited="true" ctrlrange="-6 6"/>
  </actuator>

  <custom>
    <!-- what trg's traversal evaluator needs (src/physics/robot.hpp) -->
    <text name="trg_controller" data="rover"/>
    <text name="trg_trunk" data="chassis"/>
    <text name="trg_feet" data="wheel_fl wheel_rl wheel_fr wheel_rr"/>
    <!-- no trg_fall: a wheeled chassis may touch the ground without falling over (it is timed as
         body contact, and it ends stuck if it is caught); the rover falls when it tilts beyond 60 deg -->
    <numeric name="trg_spawn_height" data="0.165"/>
    <numeric name="trg_speed" data="0.5"/>
    <numeric name="trg_yaw_rate" data="1.0"/>
    <numeric name="trg_lookahead" data="0.6"/>
    <numeric name="trg_settle_time" data="0.5"/>
    <!-- the rover controller's motor model (src/physics/rover.cpp) -->
    <numeric name="rover_stall_torque" data="6"/>
    <numeric name="rover_noload_speed" data="25"/>
  </custom>
</mujoco>
