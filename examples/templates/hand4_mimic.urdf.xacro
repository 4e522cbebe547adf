<?xml version="1.0"?>
<!--
  hand4_mimic: a right hand with four fingers (index, middle, ring, little) and a thumb,
  whose DIP joints are coupled to the PIP joints (a tendon-like <mimic> coupling).

  Units: metres, radians. The palm is a box standing on the base frame (the wrist): z
  points along the fingers, x from the little finger towards the index finger, and the
  palm's front (palmar) face is at -y; fingers flex towards -y.

  Finger (4 joints, 3 of them independent):
    <f>_abd  abduction at the knuckle, about the palm normal (y)
    <f>_mcp  MCP flexion, about x
    <f>_pip  PIP flexion, about x
    <f>_dip  DIP flexion, about x: mimics <f>_pip, q_dip = dip_ratio * q_pip
    <f>_tip  fixed frame at the fingertip
  The four fingers share the phalanx lengths f_prox, f_mid, f_dist (the middle finger's);
  the index, ring and little fingers scale them by 0.95, 0.97 and 0.80.

  Thumb (4 independent joints), mounted low on the palm's front, index side:
    th_cmc_abd   CMC abduction/opposition: swings the thumb out of the palm plane, about -z
    th_cmc_flex  CMC flexion, th_mcp MCP flexion, th_ip IP flexion: about the thumb's x
    th_tip       fixed frame at the thumb tip

  Design arguments (defaults in metres): f_prox, f_mid, f_dist; th_meta, th_prox, th_dist;
  dip_ratio (DIP/PIP coupling, 0.7); palm_w, palm_t, palm_h (palm box); finger_r, thumb_r
  (link radii).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="hand4_mimic">
  <xacro:arg name="f_prox" default="0.045"/>
  <xacro:arg name="f_mid" default="0.027"/>
  <xacro:arg name="f_dist" default="0.018"/>
  <xacro:arg name="th_meta" default="0.045"/>
  <xacro:arg name="th_prox" default="0.034"/>
  <xacro:arg name="th_dist" default="0.028"/>
  <xacro:arg name="dip_ratio" default="0.7"/>
  <xacro:arg name="palm_w" default="0.085"/>
  <xacro:arg name="palm_t" default="0.025"/>
  <xacro:arg name="palm_h" default="0.095"/>
  <xacro:arg name="finger_r" default="0.0085"/>
  <xacro:arg name="thumb_r" default="0.0105"/>

  <xacro:property name="palm_w" value="$(arg palm_w)"/>
  <xacro:property name="palm_t" value="$(arg palm_t)"/>
  <xacro:property name="palm_h" value="$(arg palm_h)"/>
  <xacro:property name="dip_ratio" value="$(arg dip_ratio)"/>
  <xacro:property name="spacing" value="${palm_w / 4}"/>
  <!-- bone-ish links: mass from the volume (kg/m^3) -->
  <xacro:property name="density" value="1100"/>

  <material name="skin"><color rgba="0.93 0.78 0.66 1"/></material>
  <material name="palm_skin"><color rgba="0.85 0.68 0.57 1"/></material>

  <!-- A solid cylinder along z from 0 to length: its inertia about its centre. -->
  <xacro:macro name="rod_inertial" params="radius length">
    <xacro:property name="m" value="${density * pi * radius * radius * length}"/>
    <inertial>
      <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
      <mass value="${m}"/>
      <inertia ixx="${m * (3 * radius * radius + length * length) / 12}" ixy="0" ixz="0"
               iyy="${m * (3 * radius * radius + length * length) / 12}" iyz="0"
               izz="${m * radius * radius / 2}"/>
    </inertial>
  </xacro:macro>

  <!-- A phalanx along z from 0 to length: a cylinder capped at the far end (capsule-like). -->
  <xacro:macro name="phalanx" params="name length radius">
    <link name="${name}">
      <visual>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
        <material name="skin"/>
      </visual>
      <visual>
        <origin xyz="0 0 ${length}" rpy="0 0 0"/>
        <geometry><sphere radius="${radius}"/></geometry>
        <material name="skin"/>
      </visual>
      <collision>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
      </collision>
      <collision>
        <origin xyz="0 0 ${length}" rpy="0 0 0"/>
        <geometry><sphere radius="${radius}"/></geometry>
      </collision>
      <xacro:rod_inertial radius="${radius}" length="${length}"/>
    </link>
  </xacro:macro>

  <!-- A knuckle between two joints at one point: a sphere. -->
  <xacro:macro name="knuckle" params="name radius">
    <link name="${name}">
      <visual>
        <geometry><sphere radius="${radius}"/></geometry>
        <material name="skin"/>
      </visual>
      <collision>
        <geometry><sphere radius="${radius}"/></geometry>
      </collision>
      <inertial>
        <mass value="${density * 4 / 3 * pi * radius ** 3}"/>
        <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
      </inertial>
    </link>
  </xacro:macro>

  <xacro:macro name="revolute" params="name parent child xyz rpy axis lower upper">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <axis xyz="${axis}"/>
      <limit lower="${lower}" upper="${upper}" effort="1.0" velocity="4.0"/>
    </joint>
  </xacro:macro>

  <!-- One finger: its knuckle at (x, 0, palm_h + dz), lengths scaled by scale. -->
  <xacro:macro name="finger" params="prefix x dz scale">
    <xacro:property name="r" value="$(arg finger_r)"/>
    <xacro:property name="l1" value="${scale * $(arg f_prox)}"/>
    <xacro:property name="l2" value="${scale * $(arg f_mid)}"/>
    <xacro:property name="l3" value="${scale * $(arg f_dist)}"/>
    <xacro:revolute name="${prefix}_abd" parent="palm" child="${prefix}_knuckle"
                    xyz="${x} 0 ${palm_h + dz}" rpy="0 0 0" axis="0 1 0" lower="-0.26" upper="0.26"/>
    <xacro:knuckle name="${prefix}_knuckle" radius="${r}"/>
    <xacro:revolute name="${prefix}_mcp" parent="${prefix}_knuckle" child="${prefix}_proximal"
                    xyz="0 0 0" rpy="0 0 0" axis="1 0 0" lower="-0.26" upper="1.57"/>
    <xacro:phalanx name="${prefix}_proximal" length="${l1}" radius="${r}"/>
    <xacro:revolute name="${prefix}_pip" parent="${prefix}_proximal" child="${prefix}_middle"
                    xyz="0 0 ${l1}" rpy="0 0 0" axis="1 0 0" lower="0" upper="1.75"/>
    <xacro:phalanx name="${prefix}_middle" length="${l2}" radius="${0.9 * r}"/>
    <joint name="${prefix}_dip" type="revolute">
      <parent link="${prefix}_middle"/>
      <child link="${prefix}_distal"/>
      <origin xyz="0 0 ${l2}" rpy="0 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="0" upper="1.75" effort="0.5" velocity="4.0"/>
      <mimic joint="${prefix}_pip" multiplier="${dip_ratio}" offset="0"/>
    </joint>
    <xacro:phalanx name="${prefix}_distal" length="${l3}" radius="${0.8 * r}"/>
    <joint name="${prefix}_tip_joint" type="fixed">
      <parent link="${prefix}_distal"/>
      <child link="${prefix}_tip"/>
      <origin xyz="0 0 ${l3}" rpy="0 0 0"/>
    </joint>
    <link name="${prefix}_tip"/>
  </xacro:macro>

  <link name="palm">
    <visual>
      <origin xyz="0 0 ${palm_h / 2}" rpy="0 0 0"/>
      <geometry><box size="${palm_w} ${palm_t} ${palm_h}"/></geometry>
      <material name="palm_skin"/>
    </visual>
    <collision>
      <origin xyz="0 0 ${palm_h / 2}" rpy="0 0 0"/>
      <geometry><box size="${palm_w} ${palm_t} ${palm_h}"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 ${palm_h / 2}" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="${0.25 * (palm_t ** 2 + palm_h ** 2) / 12}" ixy="0" ixz="0"
               iyy="${0.25 * (palm_w ** 2 + palm_h ** 2) / 12}" iyz="0"
               izz="${0.25 * (palm_w ** 2 + palm_t ** 2) / 12}"/>
    </inertial>
  </link>

  <xacro:finger prefix="index" x="${1.5 * spacing}" dz="-0.002" scale="0.95"/>
  <xacro:finger prefix="middle" x="${0.5 * spacing}" dz="0.002" scale="1.0"/>
  <xacro:finger prefix="ring" x="${-0.5 * spacing}" dz="0" scale="0.97"/>
  <xacro:finger prefix="little" x="${-1.5 * spacing}" dz="-0.008" scale="0.80"/>

  <!-- Thumb: CMC on the palm's front, index side, low; at rest it lies in the palm plane,
       pointing up and out (46 degrees from z towards +x). -->
  <xacro:property name="tr" value="$(arg thumb_r)"/>
  <xacro:revolute name="th_cmc_abd" parent="palm" child="th_trapezium"
                  xyz="${palm_w / 2 - 0.01} ${-palm_t / 2} 0.03" rpy="0 0 0" axis="0 0 -1" lower="0" upper="1.57"/>
  <xacro:knuckle name="th_trapezium" radius="${tr}"/>
  <xacro:revolute name="th_cmc_flex" parent="th_trapezium" child="th_metacarpal"
                  xyz="0 0 0" rpy="0 0.8 0" axis="1 0 0" lower="-0.17" upper="0.87"/>
  <xacro:phalanx name="th_metacarpal" length="$(arg th_meta)" radius="${tr}"/>
  <xacro:revolute name="th_mcp" parent="th_metacarpal" child="th_proximal"
                  xyz="0 0 $(arg th_meta)" rpy="0 0 0" axis="1 0 0" lower="0" upper="1.0"/>
  <xacro:phalanx name="th_proximal" length="$(arg th_prox)" radius="${0.9 * tr}"/>
  <xacro:revolute name="th_ip" parent="th_proximal" child="th_distal"
                  xyz="0 0 $(arg th_prox)" rpy="0 0 0" axis="1 0 0" lower="-0.17" upper="1.4"/>
  <xacro:phalanx name="th_distal" length="$(arg th_dist)" radius="${0.8 * tr}"/>
  <joint name="th_tip_joint" type="fixed">
    <parent link="th_distal"/>
    <child link="th_tip"/>
    <origin xyz="0 0 $(arg th_dist)" rpy="0 0 0"/>
  </joint>
  <link name="th_tip"/>
</robot>
