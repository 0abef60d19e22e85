<?xml version='1.0' encoding='utf-8'?>
<mujoco model="fourbar">
  <compiler angle="radian" meshdir="meshes" inertiafromgeom="false" autolimits="true" />
  <asset>
    <mesh name="ground" file="ground.stl" />
    <mesh name="crank" file="crank.stl" />
    <mesh name="coupler" file="coupler.stl" />
    <mesh name="rocker" file="rocker.stl" />
  </asset>
  <worldbody>
    <body name="ground" pos="0 0 0" quat="1 0 0 0">
      <inertial pos="0.3 0 0.1" mass="11.304" fullinertia="0.0048984 0.340627 0.342511 0 0 0" />
      <geom type="mesh" mesh="ground" />
      <body name="crank" pos="0.1 0 0.2" quat="0.612372435696 -0.612372435696 0.353553390593 0.353553390593">
        <inertial pos="-0.0250000258168 -0.0433012850946 0" mass="0.121362" fullinertia="8.12773611464e-05 3.28805388536e-05 0.000105476 -4.19129224322e-05 0 0" />
        <joint name="J_1_2" type="hinge" axis="0 0 1" actuatorfrcrange="-20 20" />
        <geom type="mesh" mesh="crank" />
        <body name="coupler" pos="-0.0499999999999 -0.0866025403785 0" quat="0.0871557427482 0 0 -0.996194698092">
          <inertial pos="0.0483032375884 0.168201682919 0" mass="0.294977" fullinertia="0.00278968585344 0.00024351414656 0.00301855 -0.00079692006492 0 0" />
          <joint name="J_2_3" type="hinge" axis="0 0 1" />
          <geom type="mesh" mesh="coupler" />
          <site name="F_3_tracer" pos="0.125195433597 0.146120167692 0" quat="0.573576436351 0 0 0.819152044289" />
        </body>
      </body>
      <body name="rocker" pos="0.5 0 0.2" quat="0.454519477672 0.454519477672 -0.54167522042 0.54167522042">
        <inertial pos="0.149809146924 0.00756362306858 0" mass="0.364085" fullinertia="3.29557874701e-05 0.00273675821253 0.00274366 -0.00013685917148 0 0" />
        <joint name="J_1_4" type="hinge" axis="0 0 1" />
        <geom type="mesh" mesh="rocker" />
        <site name="F_4_output" pos="0.14980918266 0.00756364929853 0" quat="0 0.999681920513 0.0252201863523 0" />
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="J_3_4_1" body1="coupler" body2="rocker" anchor="0.0966064986477 0.336403306195 0" />
    <connect name="J_3_4_2" body1="coupler" body2="rocker" anchor="0.0966064986477 0.336403306195 0.05" />
  </equality>
  <contact>
    <exclude body1="coupler" body2="rocker" />
  </contact>
</mujoco>