<!--
  Bflybot (the paper's ground robot): a small differential-drive chassis (Arduino Uno, L293D motor shield,
  two geared DC motors) with two driven wheels at the centre and a rear ball caster; a light-dependent
  resistor (LDR) on a turret that a stepper turns through 360 degrees; an MPU6050-class IMU for yaw
  (its orientation and gyro; no accelerometer: nothing reads it, and it makes MuJoCo compute every
  body's constraint forces after each step).
  Constants, repeated in bmo3d/sim/bflybot.py (BflybotParams):
    chassis         0.16 x 0.12 x 0.05 m box, 0.5 kg; wheels radius 0.033 m, 0.04 kg each, track 0.14 m
    wheel motors    velocity servos (kv = 0.05 N m s, |torque| <= 0.3 N m, |speed| <= 12 rad/s)
    wheel traction  friction 1.2 (the rubber wheel on the floor), each wheel carrying its static share of
                    m g (the caster takes the rest: 29% with the centre of mass 17 mm behind the axle)
    turret          hinge about z with a position servo (the stepper: kp = 0.05 N m/rad, its kv = 0.004
                    N m s as joint damping with the bearing's 0.002); LDR site 0.02 m off its axis
    caster          frictionless ball, radius 0.013 m, 0.06 m behind the axle
  The body origin is on the wheel axle, 0.033 m above the floor.

  The ground is not a MuJoCo contact. The chassis moves on the floor's plane (slides along world x and y,
  a hinge about z, all with ref = the start pose, so qpos is the world x, y and yaw), so gravity needs no
  support and nothing tips. Each wheel's traction is computed for the whole swarm in one compiled kernel
  per step (bmo3d.sim.bflybot.control_kernel, with the controllers) and applied as generalised forces
  on the root (qfrc_applied), implicitly, so it is stable at any step: the wheels are massless
  (a wheel's spin time constant under its servo, 0.35 ms, is far below the 4 ms step, so its speed
  follows the servo at once), the servo torque drives the contact point's ground speed towards the
  commanded rim speed, sideways slip is resisted, both within the friction cone. The three floor
  contacts per robot this replaces were ~70% of a physics step (collision, constraint rows, solver).
  Robots still touch each other through MuJoCo's contacts between their geoms (chassis, wheel
  cylinders, caster: contype 2), never the floor (contype 1). With nothing stiff left in MuJoCo, Euler
  integrates the step (the turret's damping implicitly), cheaper than implicitfast.
-->
<mujoco model="bflybot">
  <compiler angle="radian"/>
  <default>
    <geom contype="2" conaffinity="2"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <body name="bflybot" pos="0 0 0.033">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_y" type="slide" axis="0 1 0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1"/>
      <geom name="chassis" type="box" pos="-0.02 0 0.03" size="0.08 0.06 0.025" mass="0.5" rgba="0.85 0.75 0.2 1"/>
      <geom name="caster" type="sphere" pos="-0.06 0 -0.02" size="0.013" mass="0.01" rgba="0.3 0.3 0.3 1"/>
      <site name="imu" pos="0 0 0.03" size="0.01"/>
      <geom name="wheel_l" type="cylinder" pos="0 0.07 0" zaxis="0 1 0" size="0.033 0.01" mass="0.04" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_r" type="cylinder" pos="0 -0.07 0" zaxis="0 1 0" size="0.033 0.01" mass="0.04" rgba="0.1 0.1 0.1 1"/>
      <body name="turret" pos="0 0 0.06">
        <!-- the servo's damping (kv) is joint damping, which MuJoCo's Euler integrates implicitly -->
        <joint name="turret" type="hinge" axis="0 0 1" damping="0.006"/>
        <geom name="turret" class="visual" type="cylinder" size="0.02 0.01" mass="0.02" density="1000" rgba="0.2 0.2 0.25 1"/>
        <geom name="ldr" class="visual" type="box" pos="0.02 0 0.012" size="0.004 0.004 0.004" rgba="0.9 0.2 0.2 1"/>
        <site name="ldr" pos="0.02 0 0.012" size="0.004"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="turret" joint="turret" kp="0.05"/>
  </actuator>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <jointpos name="turret_angle" joint="turret"/>
  </sensor>
</mujoco>
