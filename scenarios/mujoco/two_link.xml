<!-- The paper's planar 2-link arm (SPEC 6) as MJCF: m1 = 0.8 kg, m2 = 0.5 kg, L1 = 0.4 m,
     L2 = 0.2 m, centres of mass at L_i / 2, I1 = 0.6 kg m^2, I2 = 0.4 kg m^2 about them
     (about the joint axis z; the other two principal moments do not act in the plane),
     gravity 9.81 m/s^2 along -y so that q1 = 0 is horizontal as in G1 = (1/2) m1 g L1 cos q1 + ...
     No geoms: no contacts. RK4 at the scenario's dt = 1e-4 s. -->
<mujoco model="two_link">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0001" integrator="RK4" gravity="0 -9.81 0"/>
  <worldbody>
    <body name="link1">
      <joint name="q1" type="hinge" axis="0 0 1"/>
      <inertial pos="0.2 0 0" mass="0.8" diaginertia="0.6 0.6 0.6"/>
      <body name="link2" pos="0.4 0 0">
        <joint name="q2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.4 0.4 0.4"/>
      </body>
    </body>
  </worldbody>
</mujoco>
