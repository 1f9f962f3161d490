<!--
  KUKA LBR iiwa 14 R820, torque-controlled, for nudgebot.

  Written from KUKA's published data, not converted from meshes:
  - kinematics: J1 0.1575 m above the base, J2 at 0.36 m, J4 at 0.78 m,
    J6 at 1.18 m, flange at 1.306 m when the arm is straight. Link frames
    follow the common iiwa14 URDF (iiwa_stack / drake `iiwa14`): same origins,
    same rotations (URDF rpy converted to wxyz quaternions), so joint angles
    and their signs match a real LBR and its URDF.
    At q = 0 the joint axes in the world are z, +y, z, -y, z, +y, z.
  - joint limits  ±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±175°;
  - torque limits 320, 320, 176, 176, 110, 40, 40 N·m (motor ctrlrange, gear 1);
  - masses, CoMs, principal inertias approximately as in the drake URDF.
  - armature stands in for the reflected rotor inertia; besides being
    physical it keeps the tiny wrist links stable under Cartesian damping at
    1 kHz with the explicit control loop.
  - joint friction: Coulomb (frictionloss) 0.25 N·m on joints 1-4, 0.15 on 5,
    0.1 on 6-7, and viscous damping 0.5 / 0.2 N·m·s/rad: what the links of a
    torque-controlled arm still feel (docs/design.md "Contact means a person":
    the values and their source).

  No meshes, no collisions (every geom has contype = conaffinity = 0): the
  arm and the table plane are visual only, which keeps stepping fast.
  Other code may add visual markers to <worldbody> (MjSpec or XML edits);
  keep names starting with "iiwa_" and the site "ee" untouched.
-->
<mujoco model="iiwa14">
  <compiler angle="radian" autolimits="true"/>
  <!-- no geom here collides (contype 0 throughout; the kitchen adds visual markers only), so
       contact detection is off: it would cost a broadphase every step for nothing -->
  <option timestep="0.001" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="iiwa_grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.82 0.80 0.76" rgb2="0.74 0.72 0.68"/>
    <material name="iiwa_table" texture="iiwa_grid" texrepeat="8 8"/>
    <material name="iiwa_orange" rgba="1.0 0.42 0.04 1"/>
    <material name="iiwa_grey" rgba="0.45 0.45 0.47 1"/>
    <material name="iiwa_silver" rgba="0.75 0.75 0.78 1"/>
  </asset>

  <default>
    <default class="iiwa">
      <geom contype="0" conaffinity="0" group="1" material="iiwa_grey"/>
      <!-- stiffer-than-default limit constraint (5 ms, still 5 × timestep): a
           hard push at speed overshoots a limit by < 0.01 rad, not 0.03 -->
      <joint type="hinge" axis="0 0 1" limited="true" damping="0.5" frictionloss="0.25" solreflimit="0.005 1"/>
      <motor gear="1" ctrllimited="true"/>
      <default class="iiwa_link">
        <geom type="capsule" material="iiwa_orange"/>
      </default>
      <default class="iiwa_housing">
        <geom type="cylinder" material="iiwa_grey"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="iiwa_light" pos="0.5 -1 2.5" dir="-0.2 0.4 -1" directional="true"/>
    <geom name="iiwa_table" type="plane" size="2 2 0.05" material="iiwa_table"
          contype="0" conaffinity="0"/>

    <!-- link 0: the fixed base, bolted to the table at the origin -->
    <body name="iiwa_link0" childclass="iiwa">
      <inertial pos="-0.1 0 0.07" mass="5" diaginertia="0.05 0.06 0.03"/>
      <geom class="iiwa_housing" fromto="0 0 0 0 0 0.1575" size="0.1"/>

      <body name="iiwa_link1" pos="0 0 0.1575">
        <inertial pos="0 -0.03 0.12" mass="5.76" diaginertia="0.033 0.0333 0.0123"/>
        <joint name="iiwa_joint1" range="-2.96705972839 2.96705972839" armature="0.3"/>
        <geom class="iiwa_link" fromto="0 0 0.02 0 0 0.2025" size="0.075"/>

        <!-- URDF rpy (pi/2, 0, pi) -->
        <body name="iiwa_link2" pos="0 0 0.2025" quat="0 0 0.70710678118654757 0.70710678118654757">
          <inertial pos="0.0003 0.059 0.042" mass="6.35" diaginertia="0.0305 0.0304 0.011"/>
          <joint name="iiwa_joint2" range="-2.09439510239 2.09439510239" armature="0.3"/>
          <geom class="iiwa_housing" fromto="0 0 -0.075 0 0 0.075" size="0.075"/>
          <geom class="iiwa_link" fromto="0 0 0 0 0.2045 0" size="0.07"/>

          <!-- URDF rpy (pi/2, 0, pi) -->
          <body name="iiwa_link3" pos="0 0.2045 0" quat="0 0 0.70710678118654757 0.70710678118654757">
            <inertial pos="0 0.03 0.13" mass="3.5" diaginertia="0.025 0.0238 0.0076"/>
            <joint name="iiwa_joint3" range="-2.96705972839 2.96705972839" armature="0.2"/>
            <geom class="iiwa_link" fromto="0 0 0 0 0 0.2155" size="0.068"/>
            <geom class="iiwa_housing" fromto="0 0 0.17 0 0 0.19" size="0.072" material="iiwa_silver"/>

            <!-- URDF rpy (pi/2, 0, 0) -->
            <body name="iiwa_link4" pos="0 0 0.2155" quat="0.70710678118654757 0.70710678118654757 0 0">
              <inertial pos="0 0.067 0.034" mass="3.5" diaginertia="0.017 0.0164 0.006"/>
              <joint name="iiwa_joint4" range="-2.09439510239 2.09439510239" armature="0.2"/>
              <geom class="iiwa_housing" fromto="0 0 -0.07 0 0 0.07" size="0.07"/>
              <geom class="iiwa_link" fromto="0 0 0 0 0.1845 0" size="0.065"/>

              <!-- URDF rpy (-pi/2, pi, 0) -->
              <body name="iiwa_link5" pos="0 0.1845 0" quat="0 0 0.70710678118654757 0.70710678118654757">
                <inertial pos="0.0001 0.021 0.076" mass="3.5" diaginertia="0.01 0.0087 0.00449"/>
                <joint name="iiwa_joint5" range="-2.96705972839 2.96705972839" armature="0.1" damping="0.2" frictionloss="0.15"/>
                <geom class="iiwa_link" fromto="0 0 0 0 0 0.2155" size="0.062"/>
                <geom class="iiwa_housing" fromto="0 0 0.17 0 0 0.19" size="0.066" material="iiwa_silver"/>

                <!-- URDF rpy (pi/2, 0, 0) -->
                <body name="iiwa_link6" pos="0 0 0.2155" quat="0.70710678118654757 0.70710678118654757 0 0">
                  <inertial pos="0 0.0006 0.0004" mass="1.8" diaginertia="0.0049 0.0047 0.0036"/>
                  <joint name="iiwa_joint6" range="-2.09439510239 2.09439510239" armature="0.05" damping="0.2" frictionloss="0.1"/>
                  <geom class="iiwa_housing" fromto="0 0 -0.065 0 0 0.065" size="0.065" material="iiwa_orange"/>
                  <geom class="iiwa_link" fromto="0 0 0 0 0.081 0" size="0.055" material="iiwa_grey"/>

                  <!-- URDF rpy (-pi/2, pi, 0) -->
                  <body name="iiwa_link7" pos="0 0.081 0" quat="0 0 0.70710678118654757 0.70710678118654757">
                    <inertial pos="0 0 0.02" mass="1.2" diaginertia="0.001 0.001 0.001"/>
                    <joint name="iiwa_joint7" range="-3.05432619099 3.05432619099" armature="0.05" damping="0.2" frictionloss="0.1"/>
                    <geom class="iiwa_housing" fromto="0 0 0 0 0 0.045" size="0.045" material="iiwa_silver"/>
                    <!-- flange centre, 1.306 m above the base when straight; z points out of the flange -->
                    <site name="ee" pos="0 0 0.045" size="0.012" rgba="0.1 0.6 1 1" group="1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="iiwa" name="iiwa_motor1" joint="iiwa_joint1" ctrlrange="-320 320"/>
    <motor class="iiwa" name="iiwa_motor2" joint="iiwa_joint2" ctrlrange="-320 320"/>
    <motor class="iiwa" name="iiwa_motor3" joint="iiwa_joint3" ctrlrange="-176 176"/>
    <motor class="iiwa" name="iiwa_motor4" joint="iiwa_joint4" ctrlrange="-176 176"/>
    <motor class="iiwa" name="iiwa_motor5" joint="iiwa_joint5" ctrlrange="-110 110"/>
    <motor class="iiwa" name="iiwa_motor6" joint="iiwa_joint6" ctrlrange="-40 40"/>
    <motor class="iiwa" name="iiwa_motor7" joint="iiwa_joint7" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
