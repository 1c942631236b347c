"""A small 3-joint arm on a table: the studio's first robot, before a recording is chosen."""

from __future__ import annotations

import mujoco

__all__ = ["STUDIO_ARM_XML", "studio_arm_model"]

STUDIO_ARM_XML = """
<mujoco model="studio_arm">
  <option timestep="0.002"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.9 0.9 0.92 1"/>
    <body name="table" pos="0 0 0.35">
      <geom name="table_top" type="box" size="0.5 0.4 0.02" rgba="0.65 0.5 0.35 1"/>
      <geom name="table_leg" type="cylinder" size="0.05 0.17" pos="0 0 -0.18"
            rgba="0.4 0.3 0.2 1"/>
    </body>
    <body name="base" pos="0 0 0.37">
      <geom name="base_geom" type="cylinder" size="0.07 0.03" rgba="0.2 0.2 0.25 1"/>
      <body name="link1" pos="0 0 0.03">
        <joint name="shoulder_yaw" type="hinge" axis="0 0 1" range="-3.1 3.1"/>
        <geom name="link1_geom" type="capsule" fromto="0 0 0 0 0 0.25" size="0.035"
              rgba="0.95 0.55 0.1 1"/>
        <body name="link2" pos="0 0 0.25">
          <joint name="shoulder_pitch" type="hinge" axis="0 1 0" range="-2 2"/>
          <geom name="link2_geom" type="capsule" fromto="0 0 0 0.22 0 0" size="0.03"
                rgba="0.2 0.5 0.9 1"/>
          <body name="link3" pos="0.22 0 0">
            <joint name="elbow" type="hinge" axis="0 1 0" range="-2.5 2.5"/>
            <geom name="link3_geom" type="capsule" fromto="0 0 0 0.18 0 0" size="0.025"
                  rgba="0.2 0.5 0.9 1"/>
            <body name="hand" pos="0.18 0 0">
              <geom name="hand_geom" type="sphere" size="0.035" rgba="0.9 0.9 0.9 1"/>
              <site name="tip" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="cup" pos="0.3 0.15 0.42">
      <freejoint/>
      <geom name="cup_geom" type="cylinder" size="0.035 0.05" rgba="0.85 0.1 0.15 1" mass="0.2"/>
    </body>
  </worldbody>
  <actuator>
    <position joint="shoulder_yaw" kp="20"/>
    <position joint="shoulder_pitch" kp="40"/>
    <position joint="elbow" kp="20"/>
  </actuator>
</mujoco>
"""


def studio_arm_model() -> mujoco.MjModel:
    """Compile the studio arm.

    Returns:
        The MuJoCo model (3 hinge joints, 3 position actuators, a free cup on the table).
    """
    return mujoco.MjModel.from_xml_string(STUDIO_ARM_XML)
