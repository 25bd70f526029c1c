<?xml version="1.0"?>
<!-- Rimless wheel of Asano & Luo (2009) Sec. 2.1: hub point mass M = 1 kg, 8 massless spokes of l = 1 m. -->
<robot name="rimless_wheel">
  <link name="hub">
    <inertial><mass value="1.0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="spoke_0" type="fixed"><parent link="hub"/><child link="foot_0"/>
    <origin xyz="-0 0 -1" rpy="0 0 0"/></joint>
  <link name="foot_0"/>
  <joint name="spoke_1" type="fixed"><parent link="hub"/><child link="foot_1"/>
    <origin xyz="-0.70710678118654746 0 -0.70710678118654757" rpy="0 0.78539816339744828 0"/></joint>
  <link name="foot_1"/>
  <joint name="spoke_2" type="fixed"><parent link="hub"/><child link="foot_2"/>
    <origin xyz="-1 0 -6.123233995736766e-17" rpy="0 1.5707963267948966 0"/></joint>
  <link name="foot_2"/>
  <joint name="spoke_3" type="fixed"><parent link="hub"/><child link="foot_3"/>
    <origin xyz="-0.70710678118654757 0 0.70710678118654746" rpy="0 2.3561944901923448 0"/></joint>
  <link name="foot_3"/>
  <joint name="spoke_4" type="fixed"><parent link="hub"/><child link="foot_4"/>
    <origin xyz="-1.2246467991473532e-16 0 1" rpy="0 3.1415926535897931 0"/></joint>
  <link name="foot_4"/>
  <joint name="spoke_5" type="fixed"><parent link="hub"/><child link="foot_5"/>
    <origin xyz="0.70710678118654757 0 0.70710678118654746" rpy="0 -2.3561944901923448 0"/></joint>
  <link name="foot_5"/>
  <joint name="spoke_6" type="fixed"><parent link="hub"/><child link="foot_6"/>
    <origin xyz="1 0 -6.123233995736766e-17" rpy="0 -1.5707963267948966 0"/></joint>
  <link name="foot_6"/>
  <joint name="spoke_7" type="fixed"><parent link="hub"/><child link="foot_7"/>
    <origin xyz="0.70710678118654746 0 -0.70710678118654757" rpy="0 -0.78539816339744828 0"/></joint>
  <link name="foot_7"/>
</robot>
