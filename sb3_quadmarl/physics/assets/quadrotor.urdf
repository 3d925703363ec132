<?xml version="1.0"?>
<!-- The paper's quadrotor (Yu & Lee, Table II), in Bullet's z-up body frame: x = b1, y = -b2,
     z = -b3. Rotors in the "+" layout at arm length d: 1 (d, 0, 0), 2 (0, -d, 0), 3 (-d, 0, 0),
     4 (0, d, 0). Load with URDF_USE_INERTIA_FROM_FILE, or Bullet recomputes the inertia from the
     collision box. The <properties> element is ignored by Bullet and read by sb3_quadmarl. -->
<robot name="yu_lee_quadrotor">
  <properties arm="0.23" c_tf="0.0135" thrust2weight="2.2" t_min="0.5" prop_radius="0.14"/>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.15"/>
      <inertia ixx="0.022" ixy="0.0" ixz="0.0" iyy="0.022" iyz="0.0" izz="0.035"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.33" length="0.1"/>
      </geometry>
    </collision>
  </link>
</robot>
