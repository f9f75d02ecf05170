<?xml version="1.0"?>
<!-- A two-finger test hand: fingers swing about x towards each other; tip frames' z faces
     the other finger. Written for grasp's tests (BSD-3-Clause, as the library). -->
<robot name="two_finger">
  <link name="palm">
    <inertial><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.04 0.1 0.02"/></geometry></collision>
  </link>
  <link name="left_link">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.03"/><inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0.008 0.035"/><geometry><box size="0.015 0.004 0.06"/></geometry></collision>
  </link>
  <link name="right_link">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.03"/><inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 -0.008 0.035"/><geometry><box size="0.015 0.004 0.06"/></geometry></collision>
  </link>
  <link name="left_tip"/>
  <link name="right_tip"/>
  <joint name="left_joint" type="revolute">
    <parent link="palm"/><child link="left_link"/>
    <origin xyz="0 0.03 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.8" effort="0.8" velocity="5"/>
  </joint>
  <joint name="right_joint" type="revolute">
    <parent link="palm"/><child link="right_link"/>
    <origin xyz="0 -0.03 0"/><axis xyz="-1 0 0"/>
    <limit lower="-0.5" upper="0.8" effort="0.8" velocity="5"/>
  </joint>
  <joint name="left_tip_joint" type="fixed">
    <parent link="left_link"/><child link="left_tip"/>
    <origin xyz="0 0 0.08" rpy="1.5707963267948966 0 0"/>
  </joint>
  <joint name="right_tip_joint" type="fixed">
    <parent link="right_link"/><child link="right_tip"/>
    <origin xyz="0 0 0.08" rpy="-1.5707963267948966 0 0"/>
  </joint>
</robot>
