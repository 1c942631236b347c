<!-- A 7-DOF arm of the KUKA LWR / iiwa 14 class holding a cup (Apprentice, issue 07).
     Built for this project (no iiwa ships in the installed packages): the iiwa 14's link
     lengths (base to shoulder 0.36 m, shoulder to elbow 0.42 m, elbow to wrist 0.40 m, wrist
     to flange 0.126 m), joint axes z, y, z, -y, z, y, z, its joint limits and approximate link
     masses. Actuators: torque-limited joint servos (the iiwa 14's torque limits); sensors: the
     cup's accelerometer, position and axis, the joint torques. The cup (radius 0.04 m, height
     0.10 m) hangs 0.10 m in front of the flange with its axis along the flange's -x; site "cup"
     is its bottom centre, "rim" its top centre. -->
<mujoco model="cup_arm">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint damping="0.5" armature="0.1"/>
    <geom contype="0" conaffinity="0" rgba="0.85 0.45 0.1 1"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.8 0.8 0.8 1"/>
    <geom name="tray" type="box" pos="0.72 -0.30 0.15" size="0.10 0.10 0.01" rgba="0.4 0.3 0.2 1"/>
    <geom name="table" type="box" pos="0.66 0.35 0.10" size="0.15 0.15 0.01" rgba="0.6 0.5 0.4 1"/>
    <body name="link0" pos="0 0 0">
      <inertial pos="-0.1 0 0.07" mass="5" diaginertia="0.05 0.06 0.03"/>
      <geom type="cylinder" size="0.1 0.08" pos="0 0 0.08" rgba="0.6 0.6 0.6 1"/>
      <body name="link1" pos="0 0 0.1575">
        <joint name="a1" type="hinge" axis="0 0 1" range="-2.967 2.967"/>
        <inertial pos="0 -0.03 0.12" mass="4" diaginertia="0.1 0.09 0.02"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.2025" size="0.07"/>
        <body name="link2" pos="0 0 0.2025">
          <joint name="a2" type="hinge" axis="0 1 0" range="-2.094 2.094"/>
          <inertial pos="0.0003 0.059 0.042" mass="4" diaginertia="0.05 0.018 0.044"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.2045" size="0.07"/>
          <body name="link3" pos="0 0 0.2045">
            <joint name="a3" type="hinge" axis="0 0 1" range="-2.967 2.967"/>
            <inertial pos="0 0.03 0.13" mass="3" diaginertia="0.08 0.075 0.01"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.06"/>
            <body name="link4" pos="0 0 0.2155">
              <joint name="a4" type="hinge" axis="0 -1 0" range="-2.094 2.094"/>
              <inertial pos="0 0.067 0.034" mass="2.7" diaginertia="0.03 0.01 0.029"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.1845" size="0.06"/>
              <body name="link5" pos="0 0 0.1845">
                <joint name="a5" type="hinge" axis="0 0 1" range="-2.967 2.967"/>
                <inertial pos="0.0001 0.021 0.076" mass="1.7" diaginertia="0.02 0.018 0.005"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.2155" size="0.05"/>
                <body name="link6" pos="0 0 0.2155">
                  <joint name="a6" type="hinge" axis="0 1 0" range="-2.094 2.094"/>
                  <inertial pos="0 0.0006 0.0004" mass="1.8" diaginertia="0.005 0.0036 0.0047"/>
                  <geom type="sphere" size="0.06"/>
                  <body name="link7" pos="0 0 0.081">
                    <joint name="a7" type="hinge" axis="0 0 1" range="-3.054 3.054"/>
                    <inertial pos="0 0 0.02" mass="0.3" diaginertia="0.001 0.001 0.001"/>
                    <geom type="cylinder" size="0.04 0.0225" pos="0 0 0.0225" rgba="0.3 0.3 0.3 1"/>
                    <site name="flange" pos="0 0 0.045" size="0.01"/>
                    <body name="cup_body" pos="0 0 0.145" euler="0 -1.5707963267948966 0">
                      <inertial pos="0 0 0.05" mass="0.5" diaginertia="0.001 0.001 0.0005"/>
                      <geom type="cylinder" size="0.04 0.05" pos="0 0 0.05" rgba="0.8 0.9 1 0.4"/>
                      <geom type="capsule" fromto="0.05 0 0.05 0.1 0 0.05" size="0.012"
                            rgba="0.3 0.3 0.3 1"/>
                      <body name="liquid" pos="0 0 0.047">
                        <!-- water, R = 0.04 m, 0.094 m deep: rho pi R^2 h = 0.47 kg, held rigidly
                             (the sloshing part, about 20 %, is the slosh model's business) -->
                        <inertial pos="0 0 0" mass="0.47" diaginertia="0.00054 0.00054 0.00038"/>
                      </body>
                      <site name="cup" pos="0 0 0" size="0.01"/>
                      <site name="rim" pos="0 0 0.1" size="0.01"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <!-- Joint servos: torque = ctrl - kp q - kd q' (clipped at the iiwa 14's torque limits), so
       ctrl = tau_ff + kp q_ref + kd q'_ref gives feed-forward plus PD tracking. kp and kd are
       set in core/sim/cup_arm.py (ServoGains) from the joint inertias. -->
  <actuator>
    <general name="m1" joint="a1" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-320 320"/>
    <general name="m2" joint="a2" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-320 320"/>
    <general name="m3" joint="a3" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-176 176"/>
    <general name="m4" joint="a4" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-176 176"/>
    <general name="m5" joint="a5" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-110 110"/>
    <general name="m6" joint="a6" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-40 40"/>
    <general name="m7" joint="a7" gaintype="fixed" biastype="affine" forcelimited="true" forcerange="-40 40"/>
  </actuator>
  <sensor>
    <!-- specific force (a - g) at the cup's bottom centre, in the cup's frame [m/s^2] -->
    <accelerometer name="cup_accel" site="cup"/>
    <framepos name="cup_pos" objtype="site" objname="cup"/>
    <framezaxis name="cup_axis" objtype="site" objname="cup"/>
    <actuatorfrc name="tau1" actuator="m1"/>
    <actuatorfrc name="tau2" actuator="m2"/>
    <actuatorfrc name="tau3" actuator="m3"/>
    <actuatorfrc name="tau4" actuator="m4"/>
    <actuatorfrc name="tau5" actuator="m5"/>
    <actuatorfrc name="tau6" actuator="m6"/>
    <actuatorfrc name="tau7" actuator="m7"/>
  </sensor>
</mujoco>
