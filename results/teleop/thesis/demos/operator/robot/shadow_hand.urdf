<?xml version="1.0"?>
<robot name="shadow_hand">
  <link name="hand mount">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.001 -0.002 0.29" rpy="-0.0314321326619997 -0.006016493548386092 -0.3782198789624449"/>
      <mass value="4"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.0075"/>
    </inertial>
    <visual name="V_forearm">
      <origin xyz="0 0.01 0.04" rpy="0 -0 1.57"/>
      <geometry><mesh filename="meshes/forearm_electric.stl" scale="1 1 1"/></geometry>
      <material name="V_forearm_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_forearm">
      <origin xyz="0 0.01 0.04" rpy="0 -0 1.57"/>
      <geometry><mesh filename="meshes/forearm_electric_cvx.stl" scale="1 1 1"/></geometry>
    </collision>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.003 0 0.016" rpy="1.5537887329481856 -0.0010089354541817535 1.5698044066179893"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual name="V_wrist">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/wrist.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_wrist_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_wrist">
      <origin xyz="0 0 0" rpy="1.5707963267948966 -0 0"/>
      <geometry><capsule radius="0.015" length="0.02"/></geometry>
    </collision>
  </link>
  <link name="palm">
    <inertial>
      <origin xyz="0.006 0 0.036" rpy="0.1678471312422165 0.04641103986884447 1.5420568046006367"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual name="V_palm">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/palm.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_palm_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_palm0">
      <origin xyz="0.011 0 0.038" rpy="0 -0 0"/>
      <geometry><box size="0.064 0.0222 0.098"/></geometry>
    </collision>
    <collision name="C_palm1">
      <origin xyz="-0.032 0 0.014" rpy="0 -0 0"/>
      <geometry><box size="0.022 0.0222 0.05"/></geometry>
    </collision>
  </link>
  <link name="ffknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="2.0477583421747254 0.01136696142706617 0.00713022504753169"/>
      <mass value="0.008"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_ffknuckle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/knuckle.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_ffknuckle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
  </link>
  <link name="ffproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0.011315296524084252 1.5707963267948966"/>
      <mass value="0.014"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_ffproximal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F3.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_ffproximal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_ffproximal">
      <origin xyz="0 0 0.0225" rpy="0 -0 0"/>
      <geometry><capsule radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="ffmiddle">
    <inertial>
      <origin xyz="0 0 0.011" rpy="0 -0 1.5707963267948966"/>
      <mass value="0.012"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_ffmiddle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F2.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_ffmiddle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_ffmiddle">
      <origin xyz="0 0 0.0125" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00805" length="0.025"/></geometry>
    </collision>
  </link>
  <link name="ffdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0.008486512007798793 1.5707963267948966"/>
      <mass value="0.01"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_ffdistal">
      <origin xyz="0 0 0.001" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F1.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_ffdistal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_ffdistal">
      <origin xyz="0 0 0.012" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00705" length="0.024"/></geometry>
    </collision>
  </link>
  <link name="fftip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="0.000000000040000000000000004" ixy="0" ixz="0" iyy="0.000000000040000000000000004" iyz="0" izz="0.000000000040000000000000004"/>
    </inertial>
  </link>
  <link name="mfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="2.0477583421747254 0.01136696142706617 0.00713022504753169"/>
      <mass value="0.008"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_mfknuckle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/knuckle.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_mfknuckle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
  </link>
  <link name="mfproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0.011315296524084252 1.5707963267948966"/>
      <mass value="0.014"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_mfproximal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F3.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_mfproximal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_mfproximal">
      <origin xyz="0 0 0.0225" rpy="0 -0 0"/>
      <geometry><capsule radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="mfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 -0 1.5707963267948966"/>
      <mass value="0.012"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_mfmiddle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F2.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_mfmiddle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_mfmiddle">
      <origin xyz="0 0 0.0125" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00805" length="0.025"/></geometry>
    </collision>
  </link>
  <link name="mfdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0.008486512007798793 1.5707963267948966"/>
      <mass value="0.01"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_mfdistal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F1.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_mfdistal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_mfdistal">
      <origin xyz="0 0 0.012" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00705" length="0.024"/></geometry>
    </collision>
  </link>
  <link name="mftip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="0.000000000040000000000000004" ixy="0" ixz="0" iyy="0.000000000040000000000000004" iyz="0" izz="0.000000000040000000000000004"/>
    </inertial>
  </link>
  <link name="rfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="2.0477583421747254 0.01136696142706617 0.00713022504753169"/>
      <mass value="0.008"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_rfknuckle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/knuckle.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_rfknuckle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
  </link>
  <link name="rfproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0.011315296524084252 1.5707963267948966"/>
      <mass value="0.014"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_rfproximal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F3.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_rfproximal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_rfproximal">
      <origin xyz="0 0 0.0225" rpy="0 -0 0"/>
      <geometry><capsule radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="rfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 -0 1.5707963267948966"/>
      <mass value="0.012"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_rfmiddle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F2.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_rfmiddle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_rfmiddle">
      <origin xyz="0 0 0.0125" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00805" length="0.025"/></geometry>
    </collision>
  </link>
  <link name="rfdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0.008486512007798793 1.5707963267948966"/>
      <mass value="0.01"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_rfdistal">
      <origin xyz="0 0 0.001" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F1.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_rfdistal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_rfdistal">
      <origin xyz="0 0 0.012" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00705" length="0.024"/></geometry>
    </collision>
  </link>
  <link name="rftip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="0.000000000040000000000000004" ixy="0" ixz="0" iyy="0.000000000040000000000000004" iyz="0" izz="0.000000000040000000000000004"/>
    </inertial>
  </link>
  <link name="lfmetacarpal">
    <inertial>
      <origin xyz="-0.014 0.001 0.014" rpy="-0.22019365940569408 0.038757914465076745 1.548006538365339"/>
      <mass value="0.075"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_lfmetacarpal">
      <origin xyz="-0.016 0 -0.023" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/lfmetacarpal.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_lfmetacarpal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_lfmetacarpal">
      <origin xyz="-0.0165 0 0.01" rpy="0 -0 0"/>
      <geometry><box size="0.019 0.0222 0.05"/></geometry>
    </collision>
  </link>
  <link name="lfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="2.0477583421747254 0.01136696142706617 0.00713022504753169"/>
      <mass value="0.008"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_lfknuckle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/knuckle.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_lfknuckle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
  </link>
  <link name="lfproximal">
    <inertial>
      <origin xyz="0 0 0.023" rpy="0 0.011315296524084252 1.5707963267948966"/>
      <mass value="0.014"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_lfproximal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F3.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_lfproximal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_lfproximal">
      <origin xyz="0 0 0.0225" rpy="0 -0 0"/>
      <geometry><capsule radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="lfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 -0 1.5707963267948966"/>
      <mass value="0.012"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_lfmiddle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F2.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_lfmiddle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_lfmiddle">
      <origin xyz="0 0 0.0125" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00805" length="0.025"/></geometry>
    </collision>
  </link>
  <link name="lfdistal">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0.008486512007798793 1.5707963267948966"/>
      <mass value="0.01"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_lfdistal">
      <origin xyz="0 0 0.001" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/F1.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_lfdistal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_lfdistal">
      <origin xyz="0 0 0.012" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00705" length="0.024"/></geometry>
    </collision>
  </link>
  <link name="lftip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="0.000000000040000000000000004" ixy="0" ixz="0" iyy="0.000000000040000000000000004" iyz="0" izz="0.000000000040000000000000004"/>
    </inertial>
  </link>
  <link name="thbase">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.01"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_thbase">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><box size="0.002 0.002 0.002"/></geometry>
      <material name="V_thbase_material"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
    <collision name="V_thbase">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><box size="0.002 0.002 0.002"/></geometry>
    </collision>
  </link>
  <link name="thproximal">
    <inertial>
      <origin xyz="0 0 0.017" rpy="0.00038169310019629674 0.001962419550433204 0.38420543350573505"/>
      <mass value="0.016"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_thproximal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/TH3_z.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_thproximal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_thproximal">
      <origin xyz="0 0 0.019" rpy="0 -0 0"/>
      <geometry><capsule radius="0.013" length="0.038"/></geometry>
    </collision>
  </link>
  <link name="thhub">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.002"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_thhub">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><box size="0.002 0.002 0.002"/></geometry>
      <material name="V_thhub_material"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
    <collision name="V_thhub">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><box size="0.002 0.002 0.002"/></geometry>
    </collision>
  </link>
  <link name="thmiddle">
    <inertial>
      <origin xyz="0 0 0.016" rpy="-0.0020420808868713528 -0.013993631107704362 0.006014270301537723"/>
      <mass value="0.016"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_thmiddle">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/TH2_z.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_thmiddle_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_thmiddle">
      <origin xyz="0 0 0.016" rpy="0 -0 0"/>
      <geometry><capsule radius="0.011" length="0.032"/></geometry>
    </collision>
  </link>
  <link name="thdistal">
    <inertial>
      <origin xyz="0 0 0.016" rpy="-0.010503815367826312 -0.09396984019864613 0.010503815367826312"/>
      <mass value="0.016"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
    <visual name="V_thdistal">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><mesh filename="meshes/TH1_z.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="V_thdistal_material"><color rgba="0.93 0.93 0.93 1"/></material>
    </visual>
    <collision name="C_thdistal">
      <origin xyz="0 0 0.013" rpy="0 -0 0"/>
      <geometry><capsule radius="0.00918" length="0.026"/></geometry>
    </collision>
  </link>
  <link name="thtip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <mass value="0.0001"/>
      <inertia ixx="0.000000000040000000000000004" ixy="0" ixz="0" iyy="0.000000000040000000000000004" iyz="0" izz="0.000000000040000000000000004"/>
    </inertial>
  </link>
  <joint name="forearm_fixed" type="fixed">
    <parent link="hand mount"/>
    <child link="forearm"/>
    <origin xyz="0 0.01 0" rpy="0 -0 0"/>
  </joint>
  <joint name="WRJ2" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0 0 0.256" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.489" upper="0.14" effort="4.785" velocity="0"/>
    <dynamics damping="0.5" friction="0.001"/>
  </joint>
  <joint name="WRJ1" type="revolute">
    <parent link="wrist"/>
    <child link="palm"/>
    <origin xyz="0 0 0.034" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.698" upper="0.489" effort="2.175" velocity="0"/>
    <dynamics damping="0.5" friction="0.001"/>
  </joint>
  <joint name="FFJ4" type="revolute">
    <parent link="palm"/>
    <child link="ffknuckle"/>
    <origin xyz="0.033 0 0.095" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="FFJ3" type="revolute">
    <parent link="ffknuckle"/>
    <child link="ffproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="FFJ2" type="revolute">
    <parent link="ffproximal"/>
    <child link="ffmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="FFJ1" type="revolute">
    <parent link="ffmiddle"/>
    <child link="ffdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
    <mimic joint="FFJ2" multiplier="1" offset="0"/>
  </joint>
  <joint name="fftip_fixed" type="fixed">
    <parent link="ffdistal"/>
    <child link="fftip"/>
    <origin xyz="0 0 0.026" rpy="0 -0 0"/>
  </joint>
  <joint name="MFJ4" type="revolute">
    <parent link="palm"/>
    <child link="mfknuckle"/>
    <origin xyz="0.011 0 0.099" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="MFJ3" type="revolute">
    <parent link="mfknuckle"/>
    <child link="mfproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="MFJ2" type="revolute">
    <parent link="mfproximal"/>
    <child link="mfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="MFJ1" type="revolute">
    <parent link="mfmiddle"/>
    <child link="mfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
    <mimic joint="MFJ2" multiplier="1" offset="0"/>
  </joint>
  <joint name="mftip_fixed" type="fixed">
    <parent link="mfdistal"/>
    <child link="mftip"/>
    <origin xyz="0 0 0.026" rpy="0 -0 0"/>
  </joint>
  <joint name="RFJ4" type="revolute">
    <parent link="palm"/>
    <child link="rfknuckle"/>
    <origin xyz="-0.011 0 0.095" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="RFJ3" type="revolute">
    <parent link="rfknuckle"/>
    <child link="rfproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="RFJ2" type="revolute">
    <parent link="rfproximal"/>
    <child link="rfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="RFJ1" type="revolute">
    <parent link="rfmiddle"/>
    <child link="rfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
    <mimic joint="RFJ2" multiplier="1" offset="0"/>
  </joint>
  <joint name="rftip_fixed" type="fixed">
    <parent link="rfdistal"/>
    <child link="rftip"/>
    <origin xyz="0 0 0.026" rpy="0 -0 0"/>
  </joint>
  <joint name="LFJ5" type="revolute">
    <parent link="palm"/>
    <child link="lfmetacarpal"/>
    <origin xyz="-0.017 0 0.044" rpy="0 -0 0"/>
    <axis xyz="0.5709765904396781 0 0.82096634107001"/>
    <limit lower="0" upper="0.785" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="LFJ4" type="revolute">
    <parent link="lfmetacarpal"/>
    <child link="lfknuckle"/>
    <origin xyz="-0.017 0 0.044" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="LFJ3" type="revolute">
    <parent link="lfknuckle"/>
    <child link="lfproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="LFJ2" type="revolute">
    <parent link="lfproximal"/>
    <child link="lfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="LFJ1" type="revolute">
    <parent link="lfmiddle"/>
    <child link="lfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
    <mimic joint="LFJ2" multiplier="1" offset="0"/>
  </joint>
  <joint name="lftip_fixed" type="fixed">
    <parent link="lfdistal"/>
    <child link="lftip"/>
    <origin xyz="0 0 0.026" rpy="0 -0 0"/>
  </joint>
  <joint name="THJ5" type="revolute">
    <parent link="palm"/>
    <child link="thbase"/>
    <origin xyz="0.034 -0.009 0.029" rpy="0 0.785 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="2.3722" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="THJ4" type="revolute">
    <parent link="thbase"/>
    <child link="thproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.222" effort="1.45" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="THJ3" type="revolute">
    <parent link="thproximal"/>
    <child link="thhub"/>
    <origin xyz="0 0 0.038" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.209" upper="0.209" effort="0.99" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="THJ2" type="revolute">
    <parent link="thhub"/>
    <child link="thmiddle"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.524" upper="0.524" effort="0.99" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="THJ1" type="revolute">
    <parent link="thmiddle"/>
    <child link="thdistal"/>
    <origin xyz="0 0 0.032" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.571" upper="0" effort="0.81" velocity="0"/>
    <dynamics damping="0.1" friction="0.001"/>
  </joint>
  <joint name="thtip_fixed" type="fixed">
    <parent link="thdistal"/>
    <child link="thtip"/>
    <origin xyz="0 0 0.0275" rpy="0 -0 0"/>
  </joint>
</robot>
