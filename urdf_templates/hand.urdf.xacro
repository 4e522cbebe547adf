<?xml version="1.0"?>
<!--
  hand_design: five-chain hand (thumb, index, middle, ring, little) in modified DH.

  Every length, base offset and joint limit is an xacro argument; hand_design
  passes them all (see hand_design.params.HandParameters.xacro_arguments).
  Lengths are fractions of the hand length, angles are radians.
  The defaults below are the paper's reference design (thumb 0.17/0.17/0.17,
  finger 0.15/0.15/0.15) with the SPEC's joint ranges.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="hand_design">
  <xacro:include filename="dh_macros.xacro"/>

  <!-- Which chains to emit: a study evaluating only the thumb (or only the
       fingers) of a design builds the smaller URDF. -->
  <xacro:arg name="with_thumb" default="true"/>
  <xacro:arg name="with_fingers" default="true"/>
  <!-- Visual geometry (spheres, bones, palm plate); a design sweep turns it off. -->
  <xacro:arg name="visuals" default="true"/>
  <xacro:arg name="link_radius" default="0.018"/>
  <xacro:arg name="joint_radius" default="0.026"/>
  <xacro:arg name="palm_thickness" default="0.06"/>

  <xacro:arg name="thumb_a0" default="0.10"/>
  <xacro:arg name="thumb_a1" default="0.10"/>
  <xacro:arg name="thumb_metacarpal" default="0.17"/>
  <xacro:arg name="thumb_proximal" default="0.17"/>
  <xacro:arg name="thumb_distal" default="0.17"/>
  <xacro:arg name="thumb_q1_lower" default="${radians(-30)}"/>
  <xacro:arg name="thumb_q1_upper" default="${radians(90)}"/>
  <xacro:arg name="thumb_q2_lower" default="${radians(-90)}"/>
  <xacro:arg name="thumb_q2_upper" default="${radians(30)}"/>
  <xacro:arg name="thumb_q3_lower" default="${radians(-60)}"/>
  <xacro:arg name="thumb_q3_upper" default="${radians(60)}"/>
  <xacro:arg name="thumb_q4_lower" default="${radians(-90)}"/>
  <xacro:arg name="thumb_q4_upper" default="0"/>
  <xacro:arg name="thumb_q5_lower" default="${radians(-90)}"/>
  <xacro:arg name="thumb_q5_upper" default="0"/>

  <xacro:arg name="finger_d" default="0.55"/>
  <xacro:arg name="finger_q2_lower" default="${radians(-30)}"/>
  <xacro:arg name="finger_q2_upper" default="${radians(30)}"/>
  <xacro:arg name="finger_q3_lower" default="${radians(-90)}"/>
  <xacro:arg name="finger_q3_upper" default="${radians(30)}"/>
  <xacro:arg name="finger_q4_lower" default="${radians(-90)}"/>
  <xacro:arg name="finger_q4_upper" default="0"/>
  <xacro:arg name="finger_q5_lower" default="${radians(-90)}"/>
  <xacro:arg name="finger_q5_upper" default="0"/>

  <xacro:arg name="index_offset" default="0.00"/>
  <xacro:arg name="middle_offset" default="0.18"/>
  <xacro:arg name="ring_offset" default="0.36"/>
  <xacro:arg name="little_offset" default="0.54"/>
  <xacro:arg name="index_proximal" default="0.15"/>
  <xacro:arg name="index_middle" default="0.15"/>
  <xacro:arg name="index_distal" default="0.15"/>
  <xacro:arg name="middle_proximal" default="0.15"/>
  <xacro:arg name="middle_middle" default="0.15"/>
  <xacro:arg name="middle_distal" default="0.15"/>
  <xacro:arg name="ring_proximal" default="0.15"/>
  <xacro:arg name="ring_middle" default="0.15"/>
  <xacro:arg name="ring_distal" default="0.15"/>
  <xacro:arg name="little_proximal" default="0.15"/>
  <xacro:arg name="little_middle" default="0.15"/>
  <xacro:arg name="little_distal" default="0.15"/>

  <xacro:property name="r_link" value="${float('$(arg link_radius)')}"/>
  <xacro:property name="r_joint" value="${float('$(arg joint_radius)')}"/>
  <xacro:property name="fd" value="${float('$(arg finger_d)')}"/>
  <xacro:property name="z_lo" value="${min(float('$(arg index_offset)'), float('$(arg middle_offset)'), float('$(arg ring_offset)'), float('$(arg little_offset)'))}"/>
  <xacro:property name="z_hi" value="${max(float('$(arg index_offset)'), float('$(arg middle_offset)'), float('$(arg ring_offset)'), float('$(arg little_offset)'))}"/>

  <!-- Hand base frame O.  The palm plate spans the finger bases: x in [0, d],
       z over the finger offsets, centred on y = 0. -->
  <link name="hand_base">
    <xacro:if value="$(arg visuals)">
    <visual>
      <origin xyz="${fd/2} 0 ${(z_lo + z_hi)/2}" rpy="0 0 0"/>
      <geometry><box size="${fd} ${float('$(arg palm_thickness)')} ${z_hi - z_lo + 2*r_joint}"/></geometry>
      <material name="hd_palm"/>
    </visual>
    </xacro:if>
  </link>

  <xacro:if value="$(arg with_thumb)">
  <xacro:hd_thumb parent="hand_base"
      a0="${float('$(arg thumb_a0)')}" a1="${float('$(arg thumb_a1)')}"
      metacarpal="${float('$(arg thumb_metacarpal)')}"
      proximal="${float('$(arg thumb_proximal)')}" distal="${float('$(arg thumb_distal)')}"
      q1_lower="$(arg thumb_q1_lower)" q1_upper="$(arg thumb_q1_upper)"
      q2_lower="$(arg thumb_q2_lower)" q2_upper="$(arg thumb_q2_upper)"
      q3_lower="$(arg thumb_q3_lower)" q3_upper="$(arg thumb_q3_upper)"
      q4_lower="$(arg thumb_q4_lower)" q4_upper="$(arg thumb_q4_upper)"
      q5_lower="$(arg thumb_q5_lower)" q5_upper="$(arg thumb_q5_upper)"
      radius="${r_link}" sphere_radius="${r_joint}"/>
  </xacro:if>

  <xacro:macro name="hd_named_finger" params="name">
    <xacro:hd_finger name="${name}" parent="hand_base" d="${fd}"
        offset="${float(xacro.arg(name + '_offset'))}"
        proximal="${float(xacro.arg(name + '_proximal'))}"
        middle="${float(xacro.arg(name + '_middle'))}"
        distal="${float(xacro.arg(name + '_distal'))}"
        q2_lower="$(arg finger_q2_lower)" q2_upper="$(arg finger_q2_upper)"
        q3_lower="$(arg finger_q3_lower)" q3_upper="$(arg finger_q3_upper)"
        q4_lower="$(arg finger_q4_lower)" q4_upper="$(arg finger_q4_upper)"
        q5_lower="$(arg finger_q5_lower)" q5_upper="$(arg finger_q5_upper)"
        radius="${r_link}" sphere_radius="${r_joint}"/>
  </xacro:macro>
  <xacro:if value="$(arg with_fingers)">
    <xacro:hd_named_finger name="index"/>
    <xacro:hd_named_finger name="middle"/>
    <xacro:hd_named_finger name="ring"/>
    <xacro:hd_named_finger name="little"/>
  </xacro:if>
</robot>
