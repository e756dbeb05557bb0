<!--
  Waterbot (the paper's floating robot): two equal plastic pipes crossed at right angles under a light
  plastic box that holds the electronics; a propeller at each of the four pipe ends pushes horizontally,
  tangentially (perpendicular to its pipe), so the four give surge, sway and yaw.
  Constants, repeated in bmo3d/sim/waterbot.py (WaterbotParams):
    pipes           2 x closed PVC pipe, radius 0.03 m, length 0.6 m, axes in the body's z = 0 plane
    mass            1.5 kg total (explicit inertial at (0, 0, 0.02): the box sits above the pipes)
    inertia         Ixx = Iyy = 0.012, Izz = 0.023 kg m^2
    propellers      sites prop0..3 at (+0.3, 0), (0, +0.3), (-0.3, 0), (0, -0.3) m, thrust directions
                    +y, -x, -y, +x in the body frame (all four turn the robot counter-clockwise), |thrust| <= 1.5 N
  MuJoCo has no hydrostatics: bmo3d.sim.waterbot computes buoyancy from the submerged circle segment of
  the pipes at points along them, plus linear and quadratic damping, and writes them into xfrc_applied.
-->
<mujoco model="waterbot">
  <compiler angle="radian"/>
  <!-- a lone free joint has no springs or dampers: MuJoCo's passive-force pass over every dof is
       skipped, the motion is bit for bit the same (~15-20% of a bare step for 1 000 free bodies; the
       scene keeps these flags, bmo3d/sim/scene.py) -->
  <option>
    <flag spring="disable" damper="disable"/>
  </option>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="collision">
      <geom contype="1" conaffinity="1" group="3" density="0"/>
    </default>
  </default>
  <worldbody>
    <body name="waterbot">
      <freejoint name="root"/>
      <inertial pos="0 0 0.02" mass="1.5" diaginertia="0.012 0.012 0.023"/>
      <geom name="pipe_x" class="collision" type="cylinder" fromto="-0.3 0 0  0.3 0 0" size="0.03" group="1" rgba="0.95 0.95 0.9 1"/>
      <geom name="pipe_y" class="collision" type="cylinder" fromto="0 -0.3 0  0 0.3 0" size="0.03" group="1" rgba="0.95 0.95 0.9 1"/>
      <geom name="box" class="collision" type="box" pos="0 0 0.07" size="0.1 0.075 0.04" group="1" rgba="0.2 0.5 0.9 1"/>
      <geom name="prop0_vis" class="visual" type="cylinder" pos=" 0.3 0 0" zaxis="0 1 0" size="0.025 0.005" rgba="0.9 0.3 0.2 1"/>
      <geom name="prop1_vis" class="visual" type="cylinder" pos="0  0.3 0" zaxis="1 0 0" size="0.025 0.005" rgba="0.9 0.3 0.2 1"/>
      <geom name="prop2_vis" class="visual" type="cylinder" pos="-0.3 0 0" zaxis="0 1 0" size="0.025 0.005" rgba="0.9 0.3 0.2 1"/>
      <geom name="prop3_vis" class="visual" type="cylinder" pos="0 -0.3 0" zaxis="1 0 0" size="0.025 0.005" rgba="0.9 0.3 0.2 1"/>
      <site name="prop0" pos=" 0.3 0 0" zaxis=" 0  1 0" size="0.01"/>
      <site name="prop1" pos="0  0.3 0" zaxis="-1  0 0" size="0.01"/>
      <site name="prop2" pos="-0.3 0 0" zaxis=" 0 -1 0" size="0.01"/>
      <site name="prop3" pos="0 -0.3 0" zaxis=" 1  0 0" size="0.01"/>
      <site name="imu" pos="0 0 0.07" size="0.01"/>
    </body>
  </worldbody>
  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>
</mujoco>
