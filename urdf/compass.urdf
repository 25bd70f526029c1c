<?xml version="1.0"?>
<!-- Point-foot compass biped of Goswami et al., Asano & Luo (2009) and Hao, Fujimoto & Hayakawa.
     Hip point mass mH = 10 kg; each leg a point mass m = 5 kg at a = 0.5 m from its foot
     (b = 0.5 m from the hip); leg length l = 1 m. Link frames sit at the hip, legs hang along -z.
     The hip mass is fixed to the left leg: a point mass on the hip axis belongs to either leg alike. -->
<robot name="compass">
  <link name="left_leg">
    <inertial><origin xyz="0 0 -0.5"/><mass value="5.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="hip_mass" type="fixed"><parent link="left_leg"/><child link="hip"/></joint>
  <link name="hip">
    <inertial><mass value="10.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="hip_joint" type="revolute">
    <parent link="left_leg"/><child link="right_leg"/>
    <axis xyz="0 1 0"/><limit lower="-3.14" upper="3.14" effort="100" velocity="100"/>
  </joint>
  <link name="right_leg">
    <inertial><origin xyz="0 0 -0.5"/><mass value="5.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="left_foot_fixed" type="fixed"><parent link="left_leg"/><child link="left_foot"/>
    <origin xyz="0 0 -1.0"/></joint>
  <link name="left_foot"/>
  <joint name="right_foot_fixed" type="fixed"><parent link="right_leg"/><child link="right_foot"/>
    <origin xyz="0 0 -1.0"/></joint>
  <link name="right_foot"/>
</robot>
