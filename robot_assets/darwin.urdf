<?xml version="1.0"?>
<!-- ROBOTIS DARwIn-OP, written from the joint table of darwin-op-kinematics (ROBOTIS OP2 description,
     Webots model, ROBOTIS framework). Torso frame: origin between the shoulder-pitch axes at their height,
     x forward, y left, z up. Joint angles are servo angles (0 = tick 2048). Limits are the real-robot
     self-collision limits; velocity/effort are the MX-28 at 11.1 V (50 rpm, 2.3 N m).
     Head tilt offset delta = 40 deg (ROBOTIS EYE_TILT_OFFSET_ANGLE). Geometry: primitives only. -->
<robot name="darwin_op">
  <material name="cover"><color rgba="0.86 0.87 0.89 1"/></material>
  <material name="frame"><color rgba="0.22 0.23 0.25 1"/></material>
  <material name="face"><color rgba="0.07 0.07 0.09 1"/></material>
  <material name="eye"><color rgba="0.15 0.55 1 1"/></material>
  <material name="forehead"><color rgba="0.2 0.9 0.35 1"/></material>
  <material name="lens"><color rgba="0.02 0.02 0.02 1"/></material>
  <material name="sole"><color rgba="0.35 0.36 0.38 1"/></material>
  <link name="torso">
    <inertial><origin xyz="-0.0206 0 -0.0353" rpy="0 0 0"/><mass value="0.9756"/><inertia ixx="0.002581" ixy="0" ixz="0" iyy="0.002366" iyz="0" izz="0.002366"/></inertial>
    <visual><origin xyz="-0.025 0 -0.059" rpy="0 0 0"/><geometry><box size="0.091 0.1 0.058"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="-0.038 0 -0.029" rpy="0 0 0"/><geometry><box size="0.076 0.114 0.045"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="-0.027 0 -0.006" rpy="0 0.1 0"/><geometry><box size="0.076 0.114 0.058"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="0.028 0 -0.042" rpy="0 0 0"/><geometry><box size="0.016 0.114 0.046"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.07 0 -0.04" rpy="0 0 0"/><geometry><box size="0.02 0.08 0.07"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="0 0 0.012" rpy="0 0 0"/><geometry><cylinder radius="0.012" length="0.016"/></geometry><material name="frame"/></visual>
  </link>
  <link name="neck">
    <inertial><origin xyz="0 0 0.0163" rpy="0 0 0"/><mass value="0.0244"/><inertia ixx="6.265e-06" ixy="0" ixz="0" iyy="3.132e-06" iyz="0" izz="5.102e-06"/></inertial>
    <visual><origin xyz="0 0 0.0215" rpy="0 0 0"/><geometry><box size="0.022 0.044 0.043"/></geometry><material name="frame"/></visual>
  </link>
  <link name="head">
    <inertial><origin xyz="-0.0199 0 0.02" rpy="0 0 0"/><mass value="0.158"/><inertia ixx="0.0001949" ixy="0" ixz="0" iyy="0.0002762" iyz="0" izz="0.0002853"/></inertial>
    <visual><origin xyz="-0.012 0 0.022" rpy="0 1.5708 0"/><geometry><cylinder radius="0.042" length="0.018"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.021 0 0.022" rpy="0 0 0"/><geometry><sphere radius="0.042"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.003 0 0.022" rpy="0 0 0"/><geometry><sphere radius="0.0405"/></geometry><material name="face"/></visual>
    <visual><origin xyz="0.012 0 0.005" rpy="0 0 0"/><geometry><box size="0.03 0.074 0.03"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="0.034 0.021 0.0344" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0085" length="0.006"/></geometry><material name="eye"/></visual>
    <visual><origin xyz="0.034 -0.021 0.0344" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0085" length="0.006"/></geometry><material name="eye"/></visual>
    <visual><origin xyz="0.0332 0 0.0344" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0055" length="0.006"/></geometry><material name="lens"/></visual>
    <visual><origin xyz="0.024 0 0.057" rpy="0 0 0"/><geometry><sphere radius="0.005"/></geometry><material name="forehead"/></visual>
  </link>
  <link name="camera">
  </link>
  <joint name="head_pan" type="revolute"><parent link="torso"/><child link="neck"/>
    <origin xyz="0 0 0.0205" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.93" upper="1.69" velocity="5.236" effort="2.3"/></joint>
  <joint name="head_tilt" type="revolute"><parent link="neck"/><child link="head"/>
    <origin xyz="0 0 0.03" rpy="0 0.698131701 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.357" upper="0.939" velocity="5.236" effort="2.3"/></joint>
  <joint name="camera_fixed" type="fixed"><parent link="head"/><child link="camera"/><origin xyz="0.0332 0 0.0344" rpy="0 0 0"/></joint>
  <link name="r_shoulder">
    <inertial><origin xyz="0 -0.0177 -0.007" rpy="0 0 0"/><mass value="0.0259"/><inertia ixx="6.173e-06" ixy="0" ixz="0" iyy="7.824e-06" iyz="0" izz="7.091e-06"/></inertial>
    <visual><origin xyz="0 -0.0155 -0.0065" rpy="0.785398 0 0"/><geometry><box size="0.044 0.027 0.022"/></geometry><material name="frame"/></visual>
  </link>
  <link name="r_upper_arm">
    <inertial><origin xyz="0.0027 -0.0028 -0.031" rpy="0 0 0"/><mass value="0.1684"/><inertia ixx="0.0001537" ixy="0" ixz="0" iyy="0.0001605" iyz="0" izz="6.62e-05"/></inertial>
    <visual><origin xyz="0 0 -0.019" rpy="0 0 0"/><geometry><box size="0.04 0.036 0.044"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0.003 0 -0.06" rpy="0 0 0"/><geometry><box size="0.051 0.036 0.036"/></geometry><material name="frame"/></visual>
  </link>
  <link name="r_lower_arm">
    <inertial><origin xyz="-0.015 -0.001 -0.059" rpy="0 0 0"/><mass value="0.0593"/><inertia ixx="0.0001078" ixy="0" ixz="0" iyy="0.0001102" iyz="0" izz="2.428e-05"/></inertial>
    <visual><origin xyz="-0.016 -0.0075 -0.066" rpy="0 0 0"/><geometry><box size="0.036 0.027 0.1"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.016 -0.0075 -0.116" rpy="0 0 0"/><geometry><cylinder radius="0.0135" length="0.0001"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.016 -0.0075 -0.1155" rpy="0 0 0"/><geometry><sphere radius="0.0135"/></geometry><material name="cover"/></visual>
  </link>
  <link name="r_hand_tip">
  </link>
  <joint name="r_sho_pitch" type="revolute"><parent link="torso"/><child link="r_shoulder"/>
    <origin xyz="0 -0.0575 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.849" upper="3.14" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_sho_roll" type="revolute"><parent link="r_shoulder"/><child link="r_upper_arm"/>
    <origin xyz="0 -0.0245 -0.016" rpy="-0.785398163 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="-0.68" upper="2.301" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_el" type="revolute"><parent link="r_upper_arm"/><child link="r_lower_arm"/>
    <origin xyz="0.016 0 -0.06" rpy="0 -1.57079633 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1.654" upper="1.16" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_hand_tip_fixed" type="fixed"><parent link="r_lower_arm"/><child link="r_hand_tip"/><origin xyz="-0.016 -0.008 -0.129" rpy="0 0 0"/></joint>
  <link name="l_shoulder">
    <inertial><origin xyz="0 0.0177 -0.007" rpy="0 0 0"/><mass value="0.0259"/><inertia ixx="6.173e-06" ixy="0" ixz="0" iyy="7.824e-06" iyz="0" izz="7.091e-06"/></inertial>
    <visual><origin xyz="0 0.0155 -0.0065" rpy="-0.785398 0 0"/><geometry><box size="0.044 0.027 0.022"/></geometry><material name="frame"/></visual>
  </link>
  <link name="l_upper_arm">
    <inertial><origin xyz="0.0027 0.0028 -0.031" rpy="0 0 0"/><mass value="0.1684"/><inertia ixx="0.0001537" ixy="0" ixz="0" iyy="0.0001605" iyz="0" izz="6.62e-05"/></inertial>
    <visual><origin xyz="0 0 -0.019" rpy="0 0 0"/><geometry><box size="0.04 0.036 0.044"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0.003 0 -0.06" rpy="0 0 0"/><geometry><box size="0.051 0.036 0.036"/></geometry><material name="frame"/></visual>
  </link>
  <link name="l_lower_arm">
    <inertial><origin xyz="-0.015 0.001 -0.059" rpy="0 0 0"/><mass value="0.0593"/><inertia ixx="0.0001078" ixy="0" ixz="0" iyy="0.0001102" iyz="0" izz="2.428e-05"/></inertial>
    <visual><origin xyz="-0.016 0.0075 -0.066" rpy="0 0 0"/><geometry><box size="0.036 0.027 0.1"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.016 0.0075 -0.116" rpy="0 0 0"/><geometry><cylinder radius="0.0135" length="0.0001"/></geometry><material name="cover"/></visual>
    <visual><origin xyz="-0.016 0.0075 -0.1155" rpy="0 0 0"/><geometry><sphere radius="0.0135"/></geometry><material name="cover"/></visual>
  </link>
  <link name="l_hand_tip">
  </link>
  <joint name="l_sho_pitch" type="revolute"><parent link="torso"/><child link="l_shoulder"/>
    <origin xyz="0 0.0575 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.142" upper="1.606" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_sho_roll" type="revolute"><parent link="l_shoulder"/><child link="l_upper_arm"/>
    <origin xyz="0 0.0245 -0.016" rpy="0.785398163 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="-2.247" upper="0.769" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_el" type="revolute"><parent link="l_upper_arm"/><child link="l_lower_arm"/>
    <origin xyz="0.016 0 -0.06" rpy="0 -1.57079633 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.181" upper="1.628" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_hand_tip_fixed" type="fixed"><parent link="l_lower_arm"/><child link="l_hand_tip"/><origin xyz="-0.016 0.008 -0.129" rpy="0 0 0"/></joint>
  <link name="r_hip_yaw_link">
    <inertial><origin xyz="0.0028 0 -0.0213" rpy="0 0 0"/><mass value="0.0271"/><inertia ixx="5.606e-06" ixy="0" ixz="0" iyy="9.838e-06" iyz="0" izz="7.286e-06"/></inertial>
    <visual><origin xyz="0.001 0 -0.0145" rpy="0 0 0"/><geometry><box size="0.05 0.022 0.028"/></geometry><material name="frame"/></visual>
  </link>
  <link name="r_hip_roll_link">
    <inertial><origin xyz="-0.0174 0.0027 -0.0135" rpy="0 0 0"/><mass value="0.1671"/><inertia ixx="6.568e-05" ixy="0" ixz="0" iyy="0.0001416" iyz="0" izz="0.0001349"/></inertial>
    <visual><origin xyz="-0.023 0 -0.0105" rpy="0 0 0"/><geometry><box size="0.077 0.036 0.043"/></geometry><material name="frame"/></visual>
  </link>
  <link name="r_thigh">
    <inertial><origin xyz="0.0045 0 -0.0472" rpy="0 0 0"/><mass value="0.119"/><inertia ixx="0.0001704" ixy="0" ixz="0" iyy="0.0001605" iyz="0" izz="5.008e-05"/></inertial>
    <visual><origin xyz="0.006 0 -0.058" rpy="0 0 0"/><geometry><box size="0.042 0.053 0.035"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0.002 0 -0.047" rpy="0 0 0"/><geometry><box size="0.036 0.05 0.1"/></geometry><material name="cover"/></visual>
  </link>
  <link name="r_shin">
    <inertial><origin xyz="-0.0015 0 -0.0438" rpy="0 0 0"/><mass value="0.0703"/><inertia ixx="0.0001112" ixy="0" ixz="0" iyy="0.0001135" iyz="0" izz="5.029e-05"/></inertial>
    <visual><origin xyz="-0.001 0 -0.058" rpy="0 0 0"/><geometry><box size="0.041 0.064 0.034"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0.016 0 -0.02" rpy="0 0.04 0"/><geometry><box size="0.027 0.062 0.073"/></geometry><material name="cover"/></visual>
  </link>
  <link name="r_ankle">
    <inertial><origin xyz="-0.0174 0.0027 0.0133" rpy="0 0 0"/><mass value="0.1671"/><inertia ixx="6.568e-05" ixy="0" ixz="0" iyy="0.0001416" iyz="0" izz="0.0001349"/></inertial>
    <visual><origin xyz="-0.0205 0 0.01" rpy="0 0 0"/><geometry><box size="0.083 0.036 0.045"/></geometry><material name="frame"/></visual>
  </link>
  <link name="r_foot">
    <inertial><origin xyz="0.0003 -0.0105 -0.0113" rpy="0 0 0"/><mass value="0.0794"/><inertia ixx="4.192e-05" ixy="0" ixz="0" iyy="8.605e-05" iyz="0" izz="0.0001018"/></inertial>
    <visual><origin xyz="-0.001 -0.011 -0.027" rpy="0 0 0"/><geometry><box size="0.105 0.066 0.013"/></geometry><material name="sole"/></visual>
    <visual><origin xyz="0 -0.006 -0.012" rpy="0 0 0"/><geometry><box size="0.06 0.04 0.018"/></geometry><material name="frame"/></visual>
  </link>
  <link name="r_sole">
  </link>
  <joint name="r_hip_yaw" type="revolute"><parent link="torso"/><child link="r_hip_yaw_link"/>
    <origin xyz="-0.005 -0.037 -0.0907" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-2.421" upper="0.663" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_hip_roll" type="revolute"><parent link="r_hip_yaw_link"/><child link="r_hip_roll_link"/>
    <origin xyz="0 0 -0.0315" rpy="0 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="-1.009" upper="1.012" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_hip_pitch" type="revolute"><parent link="r_hip_roll_link"/><child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.778" upper="0.448" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_knee" type="revolute"><parent link="r_thigh"/><child link="r_shin"/>
    <origin xyz="0 0 -0.093" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.015" upper="2.247" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_ank_pitch" type="revolute"><parent link="r_shin"/><child link="r_ankle"/>
    <origin xyz="0 0 -0.093" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-1.241" upper="1.379" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_ank_roll" type="revolute"><parent link="r_ankle"/><child link="r_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.683" upper="1.043" velocity="5.236" effort="2.3"/></joint>
  <joint name="r_sole_fixed" type="fixed"><parent link="r_foot"/><child link="r_sole"/><origin xyz="0 0 -0.0335" rpy="0 0 0"/></joint>
  <link name="l_hip_yaw_link">
    <inertial><origin xyz="0.0028 0 -0.0213" rpy="0 0 0"/><mass value="0.0271"/><inertia ixx="5.606e-06" ixy="0" ixz="0" iyy="9.838e-06" iyz="0" izz="7.286e-06"/></inertial>
    <visual><origin xyz="0.001 0 -0.0145" rpy="0 0 0"/><geometry><box size="0.05 0.022 0.028"/></geometry><material name="frame"/></visual>
  </link>
  <link name="l_hip_roll_link">
    <inertial><origin xyz="-0.0174 -0.0027 -0.0135" rpy="0 0 0"/><mass value="0.1671"/><inertia ixx="6.568e-05" ixy="0" ixz="0" iyy="0.0001416" iyz="0" izz="0.0001349"/></inertial>
    <visual><origin xyz="-0.023 0 -0.0105" rpy="0 0 0"/><geometry><box size="0.077 0.036 0.043"/></geometry><material name="frame"/></visual>
  </link>
  <link name="l_thigh">
    <inertial><origin xyz="0.0045 0 -0.0472" rpy="0 0 0"/><mass value="0.119"/><inertia ixx="0.0001704" ixy="0" ixz="0" iyy="0.0001605" iyz="0" izz="5.008e-05"/></inertial>
    <visual><origin xyz="0.006 0 -0.058" rpy="0 0 0"/><geometry><box size="0.042 0.053 0.035"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0.002 0 -0.047" rpy="0 0 0"/><geometry><box size="0.036 0.05 0.1"/></geometry><material name="cover"/></visual>
  </link>
  <link name="l_shin">
    <inertial><origin xyz="-0.0015 0 -0.0438" rpy="0 0 0"/><mass value="0.0703"/><inertia ixx="0.0001112" ixy="0" ixz="0" iyy="0.0001135" iyz="0" izz="5.029e-05"/></inertial>
    <visual><origin xyz="-0.001 0 -0.058" rpy="0 0 0"/><geometry><box size="0.041 0.064 0.034"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0.016 0 -0.02" rpy="0 0.04 0"/><geometry><box size="0.027 0.062 0.073"/></geometry><material name="cover"/></visual>
  </link>
  <link name="l_ankle">
    <inertial><origin xyz="-0.0174 -0.0027 0.0133" rpy="0 0 0"/><mass value="0.1671"/><inertia ixx="6.568e-05" ixy="0" ixz="0" iyy="0.0001416" iyz="0" izz="0.0001349"/></inertial>
    <visual><origin xyz="-0.0205 0 0.01" rpy="0 0 0"/><geometry><box size="0.083 0.036 0.045"/></geometry><material name="frame"/></visual>
  </link>
  <link name="l_foot">
    <inertial><origin xyz="0.0003 0.0105 -0.0113" rpy="0 0 0"/><mass value="0.0794"/><inertia ixx="4.192e-05" ixy="0" ixz="0" iyy="8.605e-05" iyz="0" izz="0.0001018"/></inertial>
    <visual><origin xyz="-0.001 0.011 -0.027" rpy="0 0 0"/><geometry><box size="0.105 0.066 0.013"/></geometry><material name="sole"/></visual>
    <visual><origin xyz="0 0.006 -0.012" rpy="0 0 0"/><geometry><box size="0.06 0.04 0.018"/></geometry><material name="frame"/></visual>
  </link>
  <link name="l_sole">
  </link>
  <joint name="l_hip_yaw" type="revolute"><parent link="torso"/><child link="l_hip_yaw_link"/>
    <origin xyz="-0.005 0.037 -0.0907" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-0.687" upper="2.503" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_hip_roll" type="revolute"><parent link="l_hip_yaw_link"/><child link="l_hip_roll_link"/>
    <origin xyz="0 0 -0.0315" rpy="0 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="-0.994" upper="0.923" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_hip_pitch" type="revolute"><parent link="l_hip_roll_link"/><child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.497" upper="1.683" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_knee" type="revolute"><parent link="l_thigh"/><child link="l_shin"/>
    <origin xyz="0 0 -0.093" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.266" upper="0.029" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_ank_pitch" type="revolute"><parent link="l_shin"/><child link="l_ankle"/>
    <origin xyz="0 0 -0.093" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.39" upper="1.223" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_ank_roll" type="revolute"><parent link="l_ankle"/><child link="l_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.017" upper="0.594" velocity="5.236" effort="2.3"/></joint>
  <joint name="l_sole_fixed" type="fixed"><parent link="l_foot"/><child link="l_sole"/><origin xyz="0 0 -0.0335" rpy="0 0 0"/></joint>
</robot>
