<!--
  Crazyflie 2.x (Bitcraze), 92 mm motor-to-motor diagonal, brushed 7 x 16 mm motors, 45 mm props.
  Constants are repeated in bmo3d/sim/crazyflie.py (CRAZYFLIE), each with its source there:
    mass            0.027 kg (gym-pybullet-drones cf2x.urdf; explicit inertial at the body origin)
    inertia         Ixx = Iyy = 1.4e-5, Izz = 2.17e-5 kg m^2 (cf2x.urdf)
    rotor positions (+-0.02807, +-0.02807, 0.008) m -> arm 0.0397 m (cf2x.urdf)
    prop radius     0.0231 m (cf2x.urdf prop_radius 2.31348e-2)
  Rotor order as the quadrotor's (body x forward, y left, z up): 0 front-right CCW, 1 rear-left CCW,
  2 front-left CW, 3 rear-right CW. Thrust and torques are written by bmo3d into qfrc_applied.
  One collision box holds the props (0.104 x 0.104 x 0.03 m); the rest is visual only.
  The bottom of the box is 0.015 m below the body origin: a Crazyflie on the floor has its origin at z = 0.015.
-->
<mujoco model="crazyflie">
  <compiler angle="radian"/>
  <option>
    <flag spring="disable" damper="disable" frictionloss="disable" limit="disable"/>
  </option>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="collision">
      <geom contype="1" conaffinity="1" group="3" density="0" friction="0.3 0.005 0.0001"/>
    </default>
  </default>
  <worldbody>
    <body name="crazyflie" pos="0 0 0.015">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="0.027" diaginertia="1.4e-5 1.4e-5 2.17e-5"/>
      <geom name="hull" class="collision" type="box" pos="0 0 0" size="0.052 0.052 0.015" rgba="0.5 0.5 0.5 0.1"/>
      <geom name="board" class="visual" type="box" size="0.016 0.016 0.004" rgba="0.1 0.1 0.12 1"/>
      <geom name="arms" class="visual" type="box" size="0.032 0.003 0.002" euler="0 0 0.7854" rgba="0.9 0.9 0.9 1"/>
      <geom name="arms2" class="visual" type="box" size="0.032 0.003 0.002" euler="0 0 -0.7854" rgba="0.9 0.9 0.9 1"/>
      <geom name="prop0" class="visual" type="cylinder" pos="0.02807 -0.02807 0.008" size="0.0231 0.001" rgba="0.35 0.35 0.4 0.5"/>
      <geom name="prop1" class="visual" type="cylinder" pos="-0.02807 0.02807 0.008" size="0.0231 0.001" rgba="0.35 0.35 0.4 0.5"/>
      <geom name="prop2" class="visual" type="cylinder" pos="0.02807 0.02807 0.008" size="0.0231 0.001" rgba="0.9 0.3 0.2 0.6"/>
      <geom name="prop3" class="visual" type="cylinder" pos="-0.02807 -0.02807 0.008" size="0.0231 0.001" rgba="0.35 0.35 0.4 0.5"/>
    </body>
  </worldbody>
</mujoco>
