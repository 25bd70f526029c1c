<?xml version="1.0"?>
<!-- Planar kneed biped with torso of Satoh & Fujimoto, Sec. 5 (point masses on rigid bars).
     Table 1 convention: b_B is the distance from the torso mass to the hip (a_B = l_B - b_B), a_F the
     distance from the hip to the femur mass, b_T the distance from the tibia mass to the toe
     (a_T = l_T - b_T, i.e. a_T is measured from the knee). Printed values: mB = 10, mF = 3, mT = 2 kg,
     lB = 0.7, aB = 0.2 (so bB = 0.5 above the hip), lF = lT = 0.5, aF = aT = 0.3 m
     (femur mass 0.3 m below the hip, tibia mass 0.3 m below the knee, 0.2 m above the toe). -->
<robot name="kneed_torso">
  <link name="torso">
    <inertial><origin xyz="0 0 0.5"/><mass value="10.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="torso_top_fixed" type="fixed"><parent link="torso"/><child link="torso_top"/>
    <origin xyz="0 0 0.7"/></joint>
  <link name="torso_top"/>
  <joint name="left_hip" type="revolute"><parent link="torso"/><child link="left_femur"/>
    <axis xyz="0 1 0"/><limit lower="-3.14" upper="3.14" effort="100" velocity="100"/></joint>
  <link name="left_femur">
    <inertial><origin xyz="0 0 -0.3"/><mass value="3.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="left_knee" type="revolute"><parent link="left_femur"/><child link="left_tibia"/>
    <origin xyz="0 0 -0.5"/><axis xyz="0 1 0"/><limit lower="-3.14" upper="3.14" effort="100" velocity="100"/></joint>
  <link name="left_tibia">
    <inertial><origin xyz="0 0 -0.3"/><mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="left_toe_fixed" type="fixed"><parent link="left_tibia"/><child link="left_toe"/>
    <origin xyz="0 0 -0.5"/></joint>
  <link name="left_toe"/>
  <joint name="right_hip" type="revolute"><parent link="torso"/><child link="right_femur"/>
    <axis xyz="0 1 0"/><limit lower="-3.14" upper="3.14" effort="100" velocity="100"/></joint>
  <link name="right_femur">
    <inertial><origin xyz="0 0 -0.3"/><mass value="3.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="right_knee" type="revolute"><parent link="right_femur"/><child link="right_tibia"/>
    <origin xyz="0 0 -0.5"/><axis xyz="0 1 0"/><limit lower="-3.14" upper="3.14" effort="100" velocity="100"/></joint>
  <link name="right_tibia">
    <inertial><origin xyz="0 0 -0.3"/><mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="right_toe_fixed" type="fixed"><parent link="right_tibia"/><child link="right_toe"/>
    <origin xyz="0 0 -0.5"/></joint>
  <link name="right_toe"/>
</robot>
