<?xml version='1.0' encoding='utf-8'?>
<robot name="fourbar">
  <link name="ground">
    <inertial>
      <origin xyz="0.3 0 0.1" rpy="0 0 0" />
      <mass value="11.304" />
      <inertia ixx="0.0048984" ixy="0" ixz="0" iyy="0.340627" iyz="0" izz="0.342511" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/ground.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/ground.stl" />
      </geometry>
    </collision>
  </link>
  <link name="crank">
    <inertial>
      <origin xyz="-0.0250000258168 -0.0433012850946 0" rpy="0 0 0" />
      <mass value="0.121362" />
      <inertia ixx="8.12773611464e-05" ixy="-4.19129224322e-05" ixz="0" iyy="3.28805388536e-05" iyz="0" izz="0.000105476" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/crank.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/crank.stl" />
      </geometry>
    </collision>
  </link>
  <link name="coupler">
    <inertial>
      <origin xyz="0.0483032375884 0.168201682919 0" rpy="0 0 0" />
      <mass value="0.294977" />
      <inertia ixx="0.00278968585344" ixy="-0.00079692006492" ixz="0" iyy="0.00024351414656" iyz="0" izz="0.00301855" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/coupler.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/coupler.stl" />
      </geometry>
    </collision>
  </link>
  <link name="rocker">
    <inertial>
      <origin xyz="0.149809146924 0.00756362306858 0" rpy="0 0 0" />
      <mass value="0.364085" />
      <inertia ixx="3.29557874701e-05" ixy="-0.00013685917148" ixz="0" iyy="0.00273675821253" iyz="0" izz="0.00274366" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/rocker.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/rocker.stl" />
      </geometry>
    </collision>
  </link>
  <joint name="J_1_2" type="continuous">
    <parent link="ground" />
    <child link="crank" />
    <origin xyz="0.1 0 0.2" rpy="-1.57079632679 1.0471975512 0" />
    <axis xyz="0 0 1" />
  </joint>
  <joint name="J_2_3" type="continuous">
    <parent link="crank" />
    <child link="coupler" />
    <origin xyz="-0.0499999999999 -0.0866025403785 0" rpy="0 0 -2.96705972839" />
    <axis xyz="0 0 1" />
  </joint>
  <joint name="J_1_4" type="continuous">
    <parent link="ground" />
    <child link="rocker" />
    <origin xyz="0.5 0 0.2" rpy="-1.57079632679 -1.39626340159 3.14159265359" />
    <axis xyz="0 0 1" />
  </joint>
  <link name="F_3_tracer" />
  <joint name="F_3_tracer_fixed" type="fixed">
    <parent link="coupler" />
    <child link="F_3_tracer" />
    <origin xyz="0.125195433597 0.146120167692 0" rpy="0 0 1.91986217719" />
  </joint>
  <link name="F_4_output" />
  <joint name="F_4_output_fixed" type="fixed">
    <parent link="rocker" />
    <child link="F_4_output" />
    <origin xyz="0.14980918266 0.00756364929853 0" rpy="3.14159265359 0 0.050445721401" />
  </joint>
</robot>