<?xml version='1.0' encoding='utf-8'?>
<robot name="scara">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0" />
      <mass value="48.0266" />
      <inertia ixx="0.69881" ixy="0" ixz="0" iyy="0.69881" iyz="0" izz="0.116911" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/base.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/base.stl" />
      </geometry>
    </collision>
  </link>
  <link name="arm1">
    <inertial>
      <origin xyz="0.140729111711 -0.0812500284121 0.005" rpy="0 0 0" />
      <mass value="4.38251" />
      <inertia ixx="0.0126919189401" ixy="0.0159493554227" ixz="0" iyy="0.0311086310599" iyz="0" izz="0.040317" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/arm1.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/arm1.stl" />
      </geometry>
    </collision>
  </link>
  <link name="arm2">
    <inertial>
      <origin xyz="0.108666658035 0.0291171329543 0.015" rpy="0 0 0" />
      <mass value="1.70665" />
      <inertia ixx="0.00121981962367" ixy="-0.00170459847727" ixz="0" iyy="0.00712472437633" iyz="0" izz="0.00758147" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/arm2.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/arm2.stl" />
      </geometry>
    </collision>
  </link>
  <link name="quill">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1.55253" />
      <inertia ixx="0.025103" ixy="0" ixz="0" iyy="0.025103" iyz="0" izz="0.000111066" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/quill.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/quill.stl" />
      </geometry>
    </collision>
  </link>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0" />
      <mass value="0.168558" />
      <inertia ixx="5.18641e-05" ixy="0" ixz="0" iyy="5.18641e-05" iyz="0" izz="3.34957e-05" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="meshes/tool.stl" />
      </geometry>
    </visual>
    <collision>
      <geometry>
        <mesh filename="meshes/tool.stl" />
      </geometry>
    </collision>
  </link>
  <joint name="J_1_2" type="revolute">
    <parent link="base" />
    <child link="arm1" />
    <origin xyz="0 0 0.4" rpy="0 0 0.523598977491" />
    <axis xyz="0 0 1" />
    <limit lower="-2.30383461263" upper="2.30383461263" effort="80" velocity="7.33038285838" />
  </joint>
  <joint name="J_2_3" type="revolute">
    <parent link="arm1" />
    <child link="arm2" />
    <origin xyz="0.281458223422 -0.162500056824 0.02" rpy="0 0 -0.785398276764" />
    <axis xyz="0 0 1" />
    <limit lower="-2.61799387799" upper="2.61799387799" effort="40" velocity="12.5663706144" />
  </joint>
  <joint name="J_3_4" type="prismatic">
    <parent link="arm2" />
    <child link="quill" />
    <origin xyz="0.21733331607 0.0582342659086 0" rpy="3.14159265359 0 -1.30899702752" />
    <axis xyz="0 0 1" />
    <limit lower="0" upper="0.2" effort="200" velocity="1.1" />
  </joint>
  <joint name="J_4_5" type="revolute">
    <parent link="quill" />
    <child link="tool" />
    <origin xyz="0 0 0.22" rpy="0 0 -2.87979335432" />
    <axis xyz="0 0 1" />
    <limit lower="-6.28318530718" upper="6.28318530718" effort="5" velocity="34.9065850399" />
  </joint>
  <link name="F_5_tool" />
  <joint name="F_5_tool_fixed" type="fixed">
    <parent link="tool" />
    <child link="F_5_tool" />
    <origin xyz="0 0 0.05" rpy="0 0 1.30899702752" />
  </joint>
  <link name="F_1_mount" />
  <joint name="F_1_mount_fixed" type="fixed">
    <parent link="base" />
    <child link="F_1_mount" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
</robot>