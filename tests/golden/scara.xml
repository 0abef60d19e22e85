<?xml version='1.0' encoding='utf-8'?>
<mujoco model="scara">
  <compiler angle="radian" meshdir="meshes" inertiafromgeom="false" autolimits="true" />
  <asset>
    <mesh name="base" file="base.stl" />
    <mesh name="arm1" file="arm1.stl" />
    <mesh name="arm2" file="arm2.stl" />
    <mesh name="quill" file="quill.stl" />
    <mesh name="tool" file="tool.stl" />
  </asset>
  <worldbody>
    <body name="base" pos="0 0 0" quat="1 0 0 0">
      <inertial pos="0 0 0.2" mass="48.0266" fullinertia="0.69881 0.69881 0.116911 0 0 0" />
      <geom type="mesh" mesh="base" />
      <site name="F_1_mount" pos="0 0 0" quat="1 0 0 0" />
      <body name="arm1" pos="0 0 0.4" quat="0.965925800162 0 0 0.258819142609">
        <inertial pos="0.140729111711 -0.0812500284121 0.005" mass="4.38251" fullinertia="0.0126919189401 0.0311086310599 0.040317 0.0159493554227 0 0" />
        <joint name="J_1_2" type="hinge" axis="0 0 1" range="-2.30383461263 2.30383461263" actuatorfrcrange="-80 80" />
        <geom type="mesh" mesh="arm1" />
        <body name="arm2" pos="0.281458223422 -0.162500056824 0.02" quat="0.923879510819 0 0 -0.382683484734">
          <inertial pos="0.108666658035 0.0291171329543 0.015" mass="1.70665" fullinertia="0.00121981962367 0.00712472437633 0.00758147 -0.00170459847727 0 0" />
          <joint name="J_2_3" type="hinge" axis="0 0 1" range="-2.61799387799 2.61799387799" actuatorfrcrange="-40 40" />
          <geom type="mesh" mesh="arm2" />
          <body name="quill" pos="0.21733331607 0.0582342659086 0" quat="0 0.793353313346 -0.608761464125 0">
            <inertial pos="0 0 0" mass="1.55253" fullinertia="0.025103 0.025103 0.000111066 0 0 0" />
            <joint name="J_3_4" type="slide" axis="0 0 1" range="0 0.2" actuatorfrcrange="-200 200" />
            <geom type="mesh" mesh="quill" />
            <body name="tool" pos="0 0 0.22" quat="0.130526148336 0 0 -0.991444867151">
              <inertial pos="0 0 0.025" mass="0.168558" fullinertia="5.18641e-05 5.18641e-05 3.34957e-05 0 0 0" />
              <joint name="J_4_5" type="hinge" axis="0 0 1" range="-6.28318530718 6.28318530718" actuatorfrcrange="-5 5" />
              <geom type="mesh" mesh="tool" />
              <site name="F_5_tool" pos="0 0 0.05" quat="0.793353313346 0 0 0.608761464125" />
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>