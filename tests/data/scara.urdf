<?xml version="1.0"?>
<!-- A SCARA arm for the tests: two horizontal links, a vertical slide and a wrist yaw. Every
     configuration holds the container upright, so the upright IK has a 4-D target. -->
<robot name="scara">
  <link name="base_link"/>
  <link name="link1">
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.05" length="0.4"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="quill"><collision><geometry><sphere radius="0.03"/></geometry></collision></link>
  <link name="flange"/>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.6"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="2.0" effort="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="2.0" effort="10"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="link2"/><child link="quill"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="0.4" velocity="0.5" effort="10"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="quill"/><child link="flange"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="3.0" effort="10"/>
  </joint>
</robot>
