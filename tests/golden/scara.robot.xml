<?xml version='1.0' encoding='utf-8'?>
<Robot name="scara">
  <KinBody name="scara">
    <Body name="base" type="dynamic">
      <Translation>0 0 0</Translation>
      <RotationMat>1 0 0 0 1 0 0 0 1</RotationMat>
      <Geom type="trimesh">
        <Render>meshes/base.stl</Render>
        <Data>meshes/base.stl</Data>
      </Geom>
      <Mass type="custom">
        <total>48.0266</total>
        <com>0 0 0.2</com>
        <inertia>0.69881 0 0 0 0.69881 0 0 0 0.116911</inertia>
      </Mass>
    </Body>
    <Body name="arm1" type="dynamic">
      <Translation>0 0 0.4</Translation>
      <RotationMat>0.866025302838 -0.500000174844 0 0.500000174844 0.866025302838 0 0 0 1</RotationMat>
      <Geom type="trimesh">
        <Render>meshes/arm1.stl</Render>
        <Data>meshes/arm1.stl</Data>
      </Geom>
      <Mass type="custom">
        <total>4.38251</total>
        <com>0.140729111711 -0.0812500284121 0.005</com>
        <inertia>0.0126919189401 0.0159493554227 0 0.0159493554227 0.0311086310599 0 0 0 0.040317</inertia>
      </Mass>
    </Body>
    <Body name="arm2" type="dynamic">
      <Translation>0.325 0 0.42</Translation>
      <RotationMat>0.965925849201 0.258818959594 0 -0.258818959594 0.965925849201 0 0 0 1</RotationMat>
      <Geom type="trimesh">
        <Render>meshes/arm2.stl</Render>
        <Data>meshes/arm2.stl</Data>
      </Geom>
      <Mass type="custom">
        <total>1.70665</total>
        <com>0.108666658035 0.0291171329543 0.015</com>
        <inertia>0.00121981962367 -0.00170459847727 0 -0.00170459847727 0.00712472437633 0 0 0 0.00758147</inertia>
      </Mass>
    </Body>
    <Body name="quill" type="dynamic">
      <Translation>0.55 0 0.42</Translation>
      <RotationMat>0 -1 0 -1 0 0 0 0 -1</RotationMat>
      <Geom type="trimesh">
        <Render>meshes/quill.stl</Render>
        <Data>meshes/quill.stl</Data>
      </Geom>
      <Mass type="custom">
        <total>1.55253</total>
        <com>0 0 0</com>
        <inertia>0.025103 0 0 0 0.025103 0 0 0 0.000111066</inertia>
      </Mass>
    </Body>
    <Body name="tool" type="dynamic">
      <Translation>0.55 0 0.2</Translation>
      <RotationMat>0.258818959594 0.965925849201 0 0.965925849201 -0.258818959594 0 0 0 -1</RotationMat>
      <Geom type="trimesh">
        <Render>meshes/tool.stl</Render>
        <Data>meshes/tool.stl</Data>
      </Geom>
      <Mass type="custom">
        <total>0.168558</total>
        <com>0 0 0.025</com>
        <inertia>5.18641e-05 0 0 0 5.18641e-05 0 0 0 3.34957e-05</inertia>
      </Mass>
    </Body>
    <Body name="F_1_mount" type="dynamic">
      <Translation>0 0 0</Translation>
      <RotationMat>1 0 0 0 1 0 0 0 1</RotationMat>
      <Mass type="custom">
        <total>1e-06</total>
        <com>0 0 0</com>
        <inertia>1e-12 0 0 0 1e-12 0 0 0 1e-12</inertia>
      </Mass>
    </Body>
    <Joint name="J_1_2" type="hinge">
      <Body>base</Body>
      <Body>arm1</Body>
      <offsetfrom>arm1</offsetfrom>
      <axis>0 0 1</axis>
      <anchor>0 0 0</anchor>
      <limitsrad>-2.30383461263 2.30383461263</limitsrad>
      <maxvel>7.33038285838</maxvel>
      <maxtorque>80</maxtorque>
    </Joint>
    <Joint name="J_2_3" type="hinge">
      <Body>arm1</Body>
      <Body>arm2</Body>
      <offsetfrom>arm2</offsetfrom>
      <axis>0 0 1</axis>
      <anchor>0 0 0</anchor>
      <limitsrad>-2.61799387799 2.61799387799</limitsrad>
      <maxvel>12.5663706144</maxvel>
      <maxtorque>40</maxtorque>
    </Joint>
    <Joint name="J_3_4" type="slider">
      <Body>arm2</Body>
      <Body>quill</Body>
      <offsetfrom>quill</offsetfrom>
      <axis>0 0 1</axis>
      <limits>0 0.2</limits>
      <maxvel>1.1</maxvel>
      <maxtorque>200</maxtorque>
    </Joint>
    <Joint name="J_4_5" type="hinge">
      <Body>quill</Body>
      <Body>tool</Body>
      <offsetfrom>tool</offsetfrom>
      <axis>0 0 1</axis>
      <anchor>0 0 0</anchor>
      <limitsrad>-6.28318530718 6.28318530718</limitsrad>
      <maxvel>34.9065850399</maxvel>
      <maxtorque>5</maxtorque>
    </Joint>
    <Joint name="F_1_mount_fixed" type="hinge" enable="false">
      <Body>base</Body>
      <Body>F_1_mount</Body>
      <offsetfrom>F_1_mount</offsetfrom>
      <axis>0 0 1</axis>
      <anchor>0 0 0</anchor>
      <limitsrad>0 0</limitsrad>
    </Joint>
  </KinBody>
  <Manipulator name="F_5_tool">
    <base>base</base>
    <effector>tool</effector>
    <Translation>0 0 0.05</Translation>
    <RotationMat>0.258818959594 -0.965925849201 0 0.965925849201 0.258818959594 0 0 0 1</RotationMat>
    <direction>0 0 1</direction>
  </Manipulator>
</Robot>