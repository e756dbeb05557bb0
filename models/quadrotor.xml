<!--
  X quadrotor, PX4 X500 class (Holybro X500 frame, 500 mm motor-to-motor wheelbase).
  Constants follow PX4's Gazebo x500 model (model.sdf) and are repeated in bmo3d/sim/quadrotor.py (QuadParams):
    mass            2.0 kg (explicit inertial at the body origin, so xfrc_applied acts at the origin)
    inertia         Ixx = Iyy = 0.0216667, Izz = 0.04 kg m^2
    rotor positions (+-0.174, +-0.174, 0.06) m  -> arm 0.246 m, wheelbase 0.492 m
    kf              8.54858e-06 N / (rad/s)^2      (thrust = kf w^2; 9.37e-08 N/rpm^2)
    km / kf         0.016 m                        (reaction torque = 0.016 m x thrust)
    max rotor speed 1000 rad/s -> 8.55 N per rotor, 34.2 N total, thrust/weight 1.74
    motor lag       first order, 0.0125 s spinning up, 0.025 s spinning down
    rotor drag      linear on body velocity, 0.25 N/(m/s) in x and y, 0.10 in z
  Rotor order (body x forward, y left, z up): 0 front-right CCW, 1 rear-left CCW, 2 front-left CW, 3 rear-right CW.
  Thrust and torques are NOT actuators: bmo3d.sim writes the summed wrench into data.xfrc_applied
  (per-rotor site actuators make each step cost grow with the square of the swarm size).
  One flat collision box (the hull: 0.6 x 0.6 x 0.18 m, props and skids inside it) keeps collision
  detection to one geom per vehicle; hub, arms, rotor disks and skids are visual only.
  The skids' bottom is 0.12 m below the body origin: a quadrotor on the ground has its origin at z = 0.12.
-->
<mujoco model="quadrotor">
  <compiler angle="radian"/>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="collision">
      <geom contype="1" conaffinity="1" group="3" density="0" friction="0.8 0.01 0.001"/>
    </default>
  </default>
  <worldbody>
    <body name="quadrotor" pos="0 0 0.12">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="2.0" diaginertia="0.0216667 0.0216667 0.04"/>
      <geom name="hull" class="collision" type="box" pos="0 0 -0.03" size="0.3 0.3 0.09" rgba="0.5 0.5 0.5 0.1"/>
      <geom name="hub" class="visual" type="box" size="0.075 0.075 0.035" rgba="0.15 0.15 0.18 1"/>
      <geom name="arm_a" class="visual" type="capsule" fromto=" 0.174 -0.174 0.05 -0.174  0.174 0.05" size="0.012" rgba="0.1 0.1 0.1 1"/>
      <geom name="arm_b" class="visual" type="capsule" fromto=" 0.174  0.174 0.05 -0.174 -0.174 0.05" size="0.012" rgba="0.1 0.1 0.1 1"/>
      <geom name="prop_fr" class="visual" type="cylinder" pos=" 0.174 -0.174 0.06" size="0.127 0.004" rgba="0.9 0.3 0.2 0.5"/>
      <geom name="prop_rl" class="visual" type="cylinder" pos="-0.174  0.174 0.06" size="0.127 0.004" rgba="0.3 0.3 0.3 0.5"/>
      <geom name="prop_fl" class="visual" type="cylinder" pos=" 0.174  0.174 0.06" size="0.127 0.004" rgba="0.9 0.3 0.2 0.5"/>
      <geom name="prop_rr" class="visual" type="cylinder" pos="-0.174 -0.174 0.06" size="0.127 0.004" rgba="0.3 0.3 0.3 0.5"/>
      <geom name="skid_l" class="visual" type="capsule" fromto="-0.12  0.11 -0.11  0.12  0.11 -0.11" size="0.01" rgba="0.2 0.2 0.2 1"/>
      <geom name="skid_r" class="visual" type="capsule" fromto="-0.12 -0.11 -0.11  0.12 -0.11 -0.11" size="0.01" rgba="0.2 0.2 0.2 1"/>
      <site name="rotor0" pos=" 0.174 -0.174 0.06" size="0.01"/>
      <site name="rotor1" pos="-0.174  0.174 0.06" size="0.01"/>
      <site name="rotor2" pos=" 0.174  0.174 0.06" size="0.01"/>
      <site name="rotor3" pos="-0.174 -0.174 0.06" size="0.01"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
    </body>
  </worldbody>
</mujoco>
