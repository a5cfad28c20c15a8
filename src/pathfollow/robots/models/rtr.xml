<!-- The paper's RTR manipulator (Mazur, Płaskonka, Kaczmarek 2015, section 5, Fig. 4) with the
     physical dynamics (RTR(variant="physical")): rotation theta1 about the vertical z, translation
     theta2 along it, rotation theta3 of the last link in the vertical plane (theta3 > 0 raises the
     end effector). Links are homogeneous thin sticks, l2 = 0.9 m, l3 = 1 m, m2 = m3 = 20 kg: inertia
     m l^2 / 12 about the axes across the stick. About the stick's own axis a thin stick has none, but
     MuJoCo refuses a principal inertia that is not above mjMINVAL = 1e-15 ("mass and inertia of
     moving bodies must be larger than mjMINVAL"), so it is 1e-14 kg m^2 here; it adds at most
     1e-14 sin^2(theta3) kg m^2 to M11 (about 40 kg m^2) and nothing else.
     Read with pathfollow.robots.from_mjcf(path, "ee"). -->
<mujoco model="rtr">
  <option gravity="0 0 -9.81" timestep="0.001">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link2" pos="0 0 0">
      <joint name="theta1" type="hinge" axis="0 0 1" pos="0 0 0" limited="false"/>
      <joint name="theta2" type="slide" axis="0 0 1" pos="0 0 0" limited="false"/>
      <inertial pos="0.45 0 0" mass="20" diaginertia="1e-14 1.35 1.35"/>
      <body name="link3" pos="0.9 0 0">
        <joint name="theta3" type="hinge" axis="0 -1 0" pos="0 0 0" limited="false"/>
        <inertial pos="0.5 0 0" mass="20" diaginertia="1e-14 1.6666666666666667 1.6666666666666667"/>
        <site name="ee" pos="1 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
