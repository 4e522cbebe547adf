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
  <!-- Which fingers to emit when with_fingers is true (space-separated names, in any order;
       they are emitted in the order index, middle, ring, little): a job evaluating one finger
       builds a one-finger URDF. -->
  <xacro:arg name="fingers" default="index middle ring little"/>
  <!-- Visual geometry (spheres, bones, palm plate); a design sweep turns it off. -->
  <xacro:arg name="visuals" default="true"/>
  <xacro:arg name="link_radius" default="0.018"/>
  <xacro:arg name="joint_radius" default="0.026"/>
  <xacro:arg name="palm_thickness" default="0.06"/>
  <!-- Collision geometry (off at 0): a capsule of this radius per phalanx, and the palm plate
       as a box (palm_thickness thick). -->
  <xacro:arg name="collision_radius" default="0"/>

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
  <!-- Each finger's own joint ranges, by default the shared finger_qK_* above. -->
  <xacro:arg name="index_q2_lower" default="$(arg finger_q2_lower)"/>
  <xacro:arg name="index_q2_upper" default="$(arg finger_q2_upper)"/>
  <xacro:arg name="index_q3_lower" default="$(arg finger_q3_lower)"/>
  <xacro:arg name="index_q3_upper" default="$(arg finger_q3_upper)"/>
  <xacro:arg name="index_q4_lower" default="$(arg finger_q4_lower)"/>
  <xacro:arg name="index_q4_upper" default="$(arg finger_q4_upper)"/>
  <xacro:arg name="index_q5_lower" default="$(arg finger_q5_lower)"/>
  <xacro:arg name="index_q5_upper" default="$(arg finger_q5_upper)"/>
  <xacro:arg name="middle_q2_lower" default="$(arg finger_q2_lower)"/>
  <xacro:arg name="middle_q2_upper" default="$(arg finger_q2_upper)"/>
  <xacro:arg name="middle_q3_lower" default="$(arg finger_q3_lower)"/>
  <xacro:arg name="middle_q3_upper" default="$(arg finger_q3_upper)"/>
  <xacro:arg name="middle_q4_lower" default="$(arg finger_q4_lower)"/>
  <xacro:arg name="middle_q4_upper" default="$(arg finger_q4_upper)"/>
  <xacro:arg name="middle_q5_lower" default="$(arg finger_q5_lower)"/>
  <xacro:arg name="middle_q5_upper" default="$(arg finger_q5_upper)"/>
  <xacro:arg name="ring_q2_lower" default="$(arg finger_q2_lower)"/>
  <xacro:arg name="ring_q2_upper" default="$(arg finger_q2_upper)"/>
  <xacro:arg name="ring_q3_lower" default="$(arg finger_q3_lower)"/>
  <xacro:arg name="ring_q3_upper" default="$(arg finger_q3_upper)"/>
  <xacro:arg name="ring_q4_lower" default="$(arg finger_q4_lower)"/>
  <xacro:arg name="ring_q4_upper" default="$(arg finger_q4_upper)"/>
  <xacro:arg name="ring_q5_lower" default="$(arg finger_q5_lower)"/>
  <xacro:arg name="ring_q5_upper" default="$(arg finger_q5_upper)"/>
  <xacro:arg name="little_q2_lower" default="$(arg finger_q2_lower)"/>
  <xacro:arg name="little_q2_upper" default="$(arg finger_q2_upper)"/>
  <xacro:arg name="little_q3_lower" default="$(arg finger_q3_lower)"/>
  <xacro:arg name="little_q3_upper" default="$(arg finger_q3_upper)"/>
  <xacro:arg name="little_q4_lower" default="$(arg finger_q4_lower)"/>
  <xacro:arg name="little_q4_upper" default="$(arg finger_q4_upper)"/>
  <xacro:arg name="little_q5_lower" default="$(arg finger_q5_lower)"/>
  <xacro:arg name="little_q5_upper" default="$(arg finger_q5_upper)"/>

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
  <!-- Each chain's mount (hand_design.params.Mount): the whole chain turns by
       R = Rz(yaw) Ry(pitch) Rx(roll) (radians, axes of hand_base) about its base point p,
       then moves by (dx, dy, dz) (hand frame), T = Trans(d) Trans(p) R Trans(-p) before the
       chain's DH product.  p is (thumb_a0, 0, 0) for the thumb (where q1 sits) and
       (finger_d, 0, F_offset) for finger F (where q2 sits); F_dz therefore adds to F_offset.
       When all six are 0 (the default), nothing is emitted and the chain hangs from hand_base. -->
  <xacro:arg name="thumb_dx" default="0"/> <xacro:arg name="thumb_dy" default="0"/> <xacro:arg name="thumb_dz" default="0"/>
  <xacro:arg name="thumb_roll" default="0"/> <xacro:arg name="thumb_pitch" default="0"/> <xacro:arg name="thumb_yaw" default="0"/>
  <xacro:arg name="index_dx" default="0"/> <xacro:arg name="index_dy" default="0"/> <xacro:arg name="index_dz" default="0"/>
  <xacro:arg name="index_roll" default="0"/> <xacro:arg name="index_pitch" default="0"/> <xacro:arg name="index_yaw" default="0"/>
  <xacro:arg name="middle_dx" default="0"/> <xacro:arg name="middle_dy" default="0"/> <xacro:arg name="middle_dz" default="0"/>
  <xacro:arg name="middle_roll" default="0"/> <xacro:arg name="middle_pitch" default="0"/> <xacro:arg name="middle_yaw" default="0"/>
  <xacro:arg name="ring_dx" default="0"/> <xacro:arg name="ring_dy" default="0"/> <xacro:arg name="ring_dz" default="0"/>
  <xacro:arg name="ring_roll" default="0"/> <xacro:arg name="ring_pitch" default="0"/> <xacro:arg name="ring_yaw" default="0"/>
  <xacro:arg name="little_dx" default="0"/> <xacro:arg name="little_dy" default="0"/> <xacro:arg name="little_dz" default="0"/>
  <xacro:arg name="little_roll" default="0"/> <xacro:arg name="little_pitch" default="0"/> <xacro:arg name="little_yaw" default="0"/>

  <xacro:property name="r_link" value="${float(xacro.arg('link_radius'))}"/>
  <xacro:property name="r_joint" value="${float(xacro.arg('joint_radius'))}"/>
  <xacro:property name="fd" value="${float(xacro.arg('finger_d'))}"/>
  <!-- Whether the links carry collision geometry (dh_macros.xacro). -->
  <xacro:property name="hd_collide" value="${float(xacro.arg('collision_radius')) > 0}"/>
  <!-- mounted(C): whether chain C has a mount; chain_parent(C): the link it hangs from. -->
  <xacro:property name="mounted" value="${lambda c: float(xacro.arg(c + '_dx')) != 0 or float(xacro.arg(c + '_dy')) != 0 or float(xacro.arg(c + '_dz')) != 0 or float(xacro.arg(c + '_roll')) != 0 or float(xacro.arg(c + '_pitch')) != 0 or float(xacro.arg(c + '_yaw')) != 0}"/>
  <xacro:property name="chain_parent" value="${lambda c: c + '_mount' if mounted(c) else 'hand_base'}"/>
  <xacro:property name="emitted_fingers" value="${xacro.arg('fingers').split()}"/>
  <xacro:property name="z_lo" value="${min(float(xacro.arg('index_offset')), float(xacro.arg('middle_offset')), float(xacro.arg('ring_offset')), float(xacro.arg('little_offset')))}"/>
  <xacro:property name="z_hi" value="${max(float(xacro.arg('index_offset')), float(xacro.arg('middle_offset')), float(xacro.arg('ring_offset')), float(xacro.arg('little_offset')))}"/>

  <!-- Hand base frame O.  The palm plate spans the finger bases: x in [0, d],
       z over the finger offsets, centred on y = 0. -->
  <link name="hand_base">
    <xacro:if value="$(arg visuals)">
    <visual>
      <origin xyz="${fd/2} 0 ${(z_lo + z_hi)/2}" rpy="0 0 0"/>
      <geometry><box size="${fd} ${float(xacro.arg('palm_thickness'))} ${z_hi - z_lo + 2*r_joint}"/></geometry>
      <material name="hd_palm"/>
    </visual>
    </xacro:if>
    <xacro:if value="${hd_collide}">
    <collision>
      <origin xyz="${fd/2} 0 ${(z_lo + z_hi)/2}" rpy="0 0 0"/>
      <geometry><box size="${fd} ${float(xacro.arg('palm_thickness'))} ${z_hi - z_lo + 2*r_joint}"/></geometry>
    </collision>
    </xacro:if>
  </link>

  <!-- A chain's mount joint and link (when any of its six mount arguments is non-zero); the
       chain then hangs from ${name}_mount instead of hand_base. -->
  <xacro:macro name="hd_chain_mount" params="name px py pz">
    <xacro:if value="${mounted(name)}">
      <xacro:hd_mount name="${name}" parent="hand_base" px="${px}" py="${py}" pz="${pz}"
          dx="${float(xacro.arg(name + '_dx'))}" dy="${float(xacro.arg(name + '_dy'))}"
          dz="${float(xacro.arg(name + '_dz'))}" roll="${float(xacro.arg(name + '_roll'))}"
          pitch="${float(xacro.arg(name + '_pitch'))}" yaw="${float(xacro.arg(name + '_yaw'))}"/>
    </xacro:if>
  </xacro:macro>

  <xacro:if value="$(arg with_thumb)">
  <xacro:hd_chain_mount name="thumb" px="${float(xacro.arg('thumb_a0'))}" py="0" pz="0"/>
  <xacro:hd_thumb parent="${chain_parent('thumb')}"
      a0="${float(xacro.arg('thumb_a0'))}" a1="${float(xacro.arg('thumb_a1'))}"
      metacarpal="${float(xacro.arg('thumb_metacarpal'))}"
      proximal="${float(xacro.arg('thumb_proximal'))}" distal="${float(xacro.arg('thumb_distal'))}"
      q1_lower="$(arg thumb_q1_lower)" q1_upper="$(arg thumb_q1_upper)"
      q2_lower="$(arg thumb_q2_lower)" q2_upper="$(arg thumb_q2_upper)"
      q3_lower="$(arg thumb_q3_lower)" q3_upper="$(arg thumb_q3_upper)"
      q4_lower="$(arg thumb_q4_lower)" q4_upper="$(arg thumb_q4_upper)"
      q5_lower="$(arg thumb_q5_lower)" q5_upper="$(arg thumb_q5_upper)"
      radius="${r_link}" sphere_radius="${r_joint}"/>
  </xacro:if>

  <xacro:macro name="hd_named_finger" params="name">
    <xacro:property name="offset" value="${float(xacro.arg(name + '_offset'))}"/>
    <xacro:hd_chain_mount name="${name}" px="${fd}" py="0" pz="${offset}"/>
    <xacro:hd_finger name="${name}" parent="${chain_parent(name)}" d="${fd}"
        offset="${offset}"
        proximal="${float(xacro.arg(name + '_proximal'))}"
        middle="${float(xacro.arg(name + '_middle'))}"
        distal="${float(xacro.arg(name + '_distal'))}"
        q2_lower="${xacro.arg(name + '_q2_lower')}" q2_upper="${xacro.arg(name + '_q2_upper')}"
        q3_lower="${xacro.arg(name + '_q3_lower')}" q3_upper="${xacro.arg(name + '_q3_upper')}"
        q4_lower="${xacro.arg(name + '_q4_lower')}" q4_upper="${xacro.arg(name + '_q4_upper')}"
        q5_lower="${xacro.arg(name + '_q5_lower')}" q5_upper="${xacro.arg(name + '_q5_upper')}"
        radius="${r_link}" sphere_radius="${r_joint}"/>
  </xacro:macro>
  <xacro:if value="$(arg with_fingers)">
    <xacro:if value="${'index' in emitted_fingers}"><xacro:hd_named_finger name="index"/></xacro:if>
    <xacro:if value="${'middle' in emitted_fingers}"><xacro:hd_named_finger name="middle"/></xacro:if>
    <xacro:if value="${'ring' in emitted_fingers}"><xacro:hd_named_finger name="ring"/></xacro:if>
    <xacro:if value="${'little' in emitted_fingers}"><xacro:hd_named_finger name="little"/></xacro:if>
  </xacro:if>
</robot>
