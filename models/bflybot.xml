<!--
  Bflybot (the paper's ground robot): a small differential-drive chassis (Arduino Uno, L293D motor shield,
  two geared DC motors) with two driven wheels at the centre and a rear ball caster; a light-dependent
  resistor (LDR) on a turret that a stepper turns through 360 degrees; an MPU6050-class IMU for yaw
  (its orientation and gyro; no accelerometer: nothing reads it, and it makes MuJoCo compute every
  body's constraint forces after each step).
  Constants, repeated in bmo3d/sim/bflybot.py (BflybotParams):
    chassis         0.16 x 0.12 x 0.05 m box, 0.5 kg; wheels radius 0.033 m, 0.04 kg each, track 0.14 m
    wheel actuators velocity servos (kv = 0.05 N m s, |torque| <= 0.3 N m, |speed| <= 12 rad/s)
    turret          hinge about z with a position servo (the stepper); LDR site 0.02 m off its axis
    wheel contact   a sphere of the wheel's radius (one contact point per wheel; the cylinder is visual)
    caster          frictionless sphere, radius 0.013 m, 0.06 m behind the axle
  The body origin is on the wheel axle, 0.033 m above the floor.
-->
<mujoco model="bflybot">
  <compiler angle="radian"/>
  <!-- one constraint solve for the whole swarm, not one per robot: each robot is its own island of
       three floor contacts, and MuJoCo's per-island set-up cost more than it saved (~10% of a step at
       100 robots). The scene keeps the flags set here (bmo3d/sim/scene.py). -->
  <option>
    <flag island="disable"/>
  </option>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <joint damping="0.0005"/>
  </default>
  <worldbody>
    <body name="bflybot" pos="0 0 0.033">
      <freejoint name="root"/>
      <geom name="chassis" type="box" pos="-0.02 0 0.03" size="0.08 0.06 0.025" mass="0.5" rgba="0.85 0.75 0.2 1"/>
      <geom name="caster" type="sphere" pos="-0.06 0 -0.02" size="0.013" mass="0.01" condim="1" priority="1" rgba="0.3 0.3 0.3 1"/>
      <site name="imu" pos="0 0 0.03" size="0.01"/>
      <body name="wheel_l" pos="0 0.07 0">
        <joint name="wheel_l" type="hinge" axis="0 1 0"/>
        <geom name="wheel_l" type="sphere" size="0.033" mass="0.04" friction="1.2 0.01 0.001" group="3" rgba="0.1 0.1 0.1 0"/>
        <geom name="wheel_l_vis" class="visual" type="cylinder" zaxis="0 1 0" size="0.033 0.01" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_r" pos="0 -0.07 0">
        <joint name="wheel_r" type="hinge" axis="0 1 0"/>
        <geom name="wheel_r" type="sphere" size="0.033" mass="0.04" friction="1.2 0.01 0.001" group="3" rgba="0.1 0.1 0.1 0"/>
        <geom name="wheel_r_vis" class="visual" type="cylinder" zaxis="0 1 0" size="0.033 0.01" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="turret" pos="0 0 0.06">
        <joint name="turret" type="hinge" axis="0 0 1" damping="0.002"/>
        <geom name="turret" class="visual" type="cylinder" size="0.02 0.01" mass="0.02" density="1000" rgba="0.2 0.2 0.25 1"/>
        <geom name="ldr" class="visual" type="box" pos="0.02 0 0.012" size="0.004 0.004 0.004" rgba="0.9 0.2 0.2 1"/>
        <site name="ldr" pos="0.02 0 0.012" size="0.004"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="wheel_l" joint="wheel_l" kv="0.05" ctrlrange="-12 12" forcerange="-0.3 0.3"/>
    <velocity name="wheel_r" joint="wheel_r" kv="0.05" ctrlrange="-12 12" forcerange="-0.3 0.3"/>
    <position name="turret" joint="turret" kp="0.05" kv="0.004"/>
  </actuator>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <jointpos name="turret_angle" joint="turret"/>
  </sensor>
</mujoco>
