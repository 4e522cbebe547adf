<?xml version="1.0"?>
<!--
  gripper3: a three-digit gripper, two fingers (f1, f2) facing an opposing thumb (th).

  Units: metres, radians. The palm is a box standing on the base frame (z up). The
  two fingers stand on its top face at y > 0 and close towards -y; the thumb stands
  on the other edge (y < 0), turned by 180 degrees about z, and closes towards +y,
  so the fingertips and the thumb tip meet above the palm.

  Every digit is the same macro: an abduction joint (about the palm normal y, the
  digit swings sideways), a short knuckle, then two flexion joints (MCP, PIP; about
  the digit's x, positive closes the digit), a proximal and a distal phalanx, and a
  fixed fingertip frame <digit>_tip at the end of the distal phalanx.

  Design arguments (defaults in metres):
    f_prox, f_dist     finger proximal / distal phalanx (shared by f1 and f2)
    th_prox, th_dist   thumb proximal / distal phalanx
    finger_gap         distance in x between the two fingers' bases
    palm_w, palm_t, palm_h   palm box (x width, y thickness, z height)
    knuckle            abduction-to-MCP offset of every digit
    digit_r            radius of the digit links (visual and collision cylinders)
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="gripper3">
  <xacro:arg name="f_prox" default="0.05"/>
  <xacro:arg name="f_dist" default="0.04"/>
  <xacro:arg name="th_prox" default="0.045"/>
  <xacro:arg name="th_dist" default="0.035"/>
  <xacro:arg name="finger_gap" default="0.04"/>
  <xacro:arg name="palm_w" default="0.08"/>
  <xacro:arg name="palm_t" default="0.04"/>
  <xacro:arg name="palm_h" default="0.06"/>
  <xacro:arg name="knuckle" default="0.015"/>
  <xacro:arg name="digit_r" default="0.008"/>

  <xacro:property name="palm_w" value="$(arg palm_w)"/>
  <xacro:property name="palm_t" value="$(arg palm_t)"/>
  <xacro:property name="palm_h" value="$(arg palm_h)"/>
  <xacro:property name="knuckle" value="$(arg knuckle)"/>
  <xacro:property name="digit_r" value="$(arg digit_r)"/>
  <!-- digits stand one radius in from the palm's long edges -->
  <xacro:property name="mount_y" value="${palm_t / 2 - digit_r}"/>
  <!-- aluminium-ish links: mass from the volume -->
  <xacro:property name="density" value="2700"/>

  <material name="palm_grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="digit_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="thumb_orange"><color rgba="0.9 0.5 0.15 1"/></material>

  <!-- A solid cylinder along z from z = 0 to z = length, its inertia about its centre. -->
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

  <!-- A link shaped as a rod along z of the given length: cylinder plus a sphere at its far end. -->
  <xacro:macro name="rod_link" params="name length material">
    <link name="${name}">
      <visual>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${digit_r}" length="${length}"/></geometry>
        <material name="${material}"/>
      </visual>
      <visual>
        <origin xyz="0 0 ${length}" rpy="0 0 0"/>
        <geometry><sphere radius="${digit_r}"/></geometry>
        <material name="${material}"/>
      </visual>
      <collision>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${digit_r}" length="${length}"/></geometry>
      </collision>
      <collision>
        <origin xyz="0 0 ${length}" rpy="0 0 0"/>
        <geometry><sphere radius="${digit_r}"/></geometry>
      </collision>
      <xacro:rod_inertial radius="${digit_r}" length="${length}"/>
    </link>
  </xacro:macro>

  <!-- One digit: abduction, MCP and PIP flexion, fixed tip frame ${prefix}_tip.
       x y yaw: base on the palm's top face, turned by yaw about z (0 for the fingers, pi for the thumb). -->
  <xacro:macro name="digit" params="prefix x y yaw prox_len dist_len material">
    <joint name="${prefix}_abd" type="revolute">
      <parent link="palm"/>
      <child link="${prefix}_knuckle"/>
      <origin xyz="${x} ${y} ${palm_h}" rpy="0 0 ${yaw}"/>
      <axis xyz="0 1 0"/>
      <limit lower="${radians(-20)}" upper="${radians(20)}" effort="2.0" velocity="3.0"/>
    </joint>
    <xacro:rod_link name="${prefix}_knuckle" length="${knuckle}" material="${material}"/>

    <joint name="${prefix}_mcp" type="revolute">
      <parent link="${prefix}_knuckle"/>
      <child link="${prefix}_proximal"/>
      <origin xyz="0 0 ${knuckle}" rpy="0 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="${radians(-10)}" upper="${radians(90)}" effort="2.0" velocity="3.0"/>
    </joint>
    <xacro:rod_link name="${prefix}_proximal" length="${prox_len}" material="${material}"/>

    <joint name="${prefix}_pip" type="revolute">
      <parent link="${prefix}_proximal"/>
      <child link="${prefix}_distal"/>
      <origin xyz="0 0 ${prox_len}" rpy="0 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="0" upper="${radians(90)}" effort="1.5" velocity="3.0"/>
    </joint>
    <xacro:rod_link name="${prefix}_distal" length="${dist_len}" material="${material}"/>

    <joint name="${prefix}_tip_joint" type="fixed">
      <parent link="${prefix}_distal"/>
      <child link="${prefix}_tip"/>
      <origin xyz="0 0 ${dist_len}" rpy="0 0 0"/>
    </joint>
    <link name="${prefix}_tip"/>
  </xacro:macro>

  <link name="palm">
    <visual>
      <origin xyz="0 0 ${palm_h / 2}" rpy="0 0 0"/>
      <geometry><box size="${palm_w} ${palm_t} ${palm_h}"/></geometry>
      <material name="palm_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 ${palm_h / 2}" rpy="0 0 0"/>
      <geometry><box size="${palm_w} ${palm_t} ${palm_h}"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 ${palm_h / 2}" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="${0.4 * (palm_t * palm_t + palm_h * palm_h) / 12}" ixy="0" ixz="0"
               iyy="${0.4 * (palm_w * palm_w + palm_h * palm_h) / 12}" iyz="0"
               izz="${0.4 * (palm_w * palm_w + palm_t * palm_t) / 12}"/>
    </inertial>
  </link>

  <xacro:digit prefix="f1" x="${$(arg finger_gap) / 2}" y="${mount_y}" yaw="0"
               prox_len="$(arg f_prox)" dist_len="$(arg f_dist)" material="digit_blue"/>
  <xacro:digit prefix="f2" x="${-$(arg finger_gap) / 2}" y="${mount_y}" yaw="0"
               prox_len="$(arg f_prox)" dist_len="$(arg f_dist)" material="digit_blue"/>
  <xacro:digit prefix="th" x="0" y="${-mount_y}" yaw="${pi}"
               prox_len="$(arg th_prox)" dist_len="$(arg th_dist)" material="thumb_orange"/>
</robot>
