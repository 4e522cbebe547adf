<?xml version="1.0"?>
<!--
  Modified (Craig) Denavit-Hartenberg building blocks for hand_design.

  A DH row (alpha_{i-1}, a_{i-1}, d_i, theta_i) stands for
      T_i = RotX(alpha) * TransX(a) * RotZ(theta) * TransZ(d).
  For a revolute row, TransZ(d) commutes with the joint's own rotation, so the
  URDF joint origin is xyz = (a, -d sin(alpha), d cos(alpha)), rpy = (alpha, 0, 0),
  axis 0 0 1.  A fixed row with theta != 0 is split into two fixed joints
  (RotX(alpha) with its offset, then RotZ(theta)), because URDF's rpy means
  Rz(y) Ry(p) Rx(r) and (alpha, 0, theta) is not RotX(alpha) RotZ(theta).
  All angles are radians, all lengths are fractions of the hand length.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <material name="hd_bone"><color rgba="0.85 0.82 0.75 1"/></material>
  <material name="hd_joint"><color rgba="0.25 0.25 0.30 1"/></material>
  <material name="hd_palm"><color rgba="0.70 0.68 0.62 1"/></material>
  <material name="hd_tip"><color rgba="0.80 0.25 0.20 1"/></material>

  <!-- A link with a joint sphere at its origin and a bone (cylinder) from its
       origin to the point (x, y, z) of the next joint, given in this link's frame.
       With collision_radius > 0 the bone's collision geometry is a capsule of that radius:
       a cylinder and a sphere at each end (URDF has no capsule). The geometry is in macros of
       its own, so that a link without it (a design sweep's) does not copy their bodies. -->
  <xacro:macro name="hd_link" params="name x y z radius sphere_radius">
    <link name="${name}">
      <xacro:if value="$(arg visuals)">
        <xacro:hd_link_visuals x="${x}" y="${y}" z="${z}" radius="${radius}" sphere_radius="${sphere_radius}"/>
      </xacro:if>
      <xacro:if value="${hd_collide}">
        <xacro:hd_link_collisions x="${x}" y="${y}" z="${z}"/>
      </xacro:if>
    </link>
  </xacro:macro>
  <xacro:macro name="hd_link_visuals" params="x y z radius sphere_radius">
    <xacro:property name="seg_len" value="${sqrt(x*x + y*y + z*z)}"/>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="${sphere_radius}"/></geometry>
      <material name="hd_joint"/>
    </visual>
    <xacro:if value="${seg_len > 1e-9}">
      <visual>
        <origin xyz="${x/2} ${y/2} ${z/2}" rpy="0 ${atan2(sqrt(x*x + y*y), z)} ${atan2(y, x)}"/>
        <geometry><cylinder radius="${radius}" length="${seg_len}"/></geometry>
        <material name="hd_bone"/>
      </visual>
    </xacro:if>
  </xacro:macro>
  <xacro:macro name="hd_link_collisions" params="x y z">
    <xacro:property name="seg_len" value="${sqrt(x*x + y*y + z*z)}"/>
    <xacro:if value="${seg_len > 1e-9}">
      <xacro:property name="rc" value="${float(xacro.arg('collision_radius'))}"/>
      <collision>
        <origin xyz="${x/2} ${y/2} ${z/2}" rpy="0 ${atan2(sqrt(x*x + y*y), z)} ${atan2(y, x)}"/>
        <geometry><cylinder radius="${rc}" length="${seg_len}"/></geometry>
      </collision>
      <collision><origin xyz="0 0 0"/><geometry><sphere radius="${rc}"/></geometry></collision>
      <collision><origin xyz="${x} ${y} ${z}"/><geometry><sphere radius="${rc}"/></geometry></collision>
    </xacro:if>
  </xacro:macro>

  <!-- A revolute DH row as a URDF joint about its own z axis. -->
  <xacro:macro name="hd_revolute" params="name parent child alpha a d lower upper">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${a} ${-d*sin(alpha)} ${d*cos(alpha)}" rpy="${alpha} 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${lower}" upper="${upper}" effort="1.0" velocity="1.0"/>
    </joint>
  </xacro:macro>

  <!-- A fixed DH row: RotX(alpha) TransX(a) then RotZ(theta) TransZ(d), as two
       fixed joints through the intermediate link ${child}_pre. -->
  <xacro:macro name="hd_fixed" params="name parent child alpha a d theta">
    <joint name="${name}_alpha" type="fixed">
      <parent link="${parent}"/>
      <child link="${child}_pre"/>
      <origin xyz="${a} 0 0" rpy="${alpha} 0 0"/>
    </joint>
    <link name="${child}_pre"/>
    <joint name="${name}" type="fixed">
      <parent link="${child}_pre"/>
      <child link="${child}"/>
      <origin xyz="0 0 ${d}" rpy="0 0 ${theta}"/>
    </joint>
  </xacro:macro>

  <!-- Fingertip: a fixed DH row with theta = 0 ending in a named tip link. -->
  <xacro:macro name="hd_tip" params="name parent alpha a d radius">
    <joint name="${name}_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${name}"/>
      <origin xyz="${a} ${-d*sin(alpha)} ${d*cos(alpha)}" rpy="${alpha} 0 0"/>
    </joint>
    <link name="${name}">
      <xacro:if value="$(arg visuals)">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><sphere radius="${radius}"/></geometry>
        <material name="hd_tip"/>
      </visual>
      </xacro:if>
    </link>
  </xacro:macro>

  <!-- A chain's mount: a fixed joint ${name}_mount from ${parent} to the link ${name}_mount,
       T = Trans(d) Trans(p) R Trans(-p), R = Rz(yaw) Ry(pitch) Rx(roll) (URDF rpy, axes of
       ${parent}): the chain turns by R about its base point p = (px, py, pz), then moves by
       d = (dx, dy, dz).  Its origin is xyz = d + p - R p, rpy = (roll, pitch, yaw). -->
  <xacro:macro name="hd_mount" params="name parent px py pz dx dy dz roll pitch yaw">
    <xacro:property name="cr" value="${cos(roll)}"/>
    <xacro:property name="sr" value="${sin(roll)}"/>
    <xacro:property name="cp" value="${cos(pitch)}"/>
    <xacro:property name="sp" value="${sin(pitch)}"/>
    <xacro:property name="cy" value="${cos(yaw)}"/>
    <xacro:property name="sy" value="${sin(yaw)}"/>
    <xacro:property name="rp_x" value="${cy*cp*px + (cy*sp*sr - sy*cr)*py + (cy*sp*cr + sy*sr)*pz}"/>
    <xacro:property name="rp_y" value="${sy*cp*px + (sy*sp*sr + cy*cr)*py + (sy*sp*cr - cy*sr)*pz}"/>
    <xacro:property name="rp_z" value="${-sp*px + cp*sr*py + cp*cr*pz}"/>
    <joint name="${name}_mount" type="fixed">
      <parent link="${parent}"/>
      <child link="${name}_mount"/>
      <origin xyz="${dx + px - rp_x} ${dy + py - rp_y} ${dz + pz - rp_z}" rpy="${roll} ${pitch} ${yaw}"/>
    </joint>
    <link name="${name}_mount"/>
  </xacro:macro>

  <!-- Thumb, 5 revolute joints q1..q5 (SPEC section 1). -->
  <xacro:macro name="hd_thumb" params="parent a0 a1 metacarpal proximal distal
      q1_lower q1_upper q2_lower q2_upper q3_lower q3_upper q4_lower q4_upper
      q5_lower q5_upper radius sphere_radius">
    <xacro:property name="h" value="${pi/2}"/>
    <xacro:hd_revolute name="thumb_q1" parent="${parent}" child="thumb_link1"
        alpha="0" a="${a0}" d="0" lower="${q1_lower}" upper="${q1_upper}"/>
    <xacro:hd_link name="thumb_link1" x="${a1}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="thumb_q2" parent="thumb_link1" child="thumb_link2"
        alpha="${-h}" a="${a1}" d="0" lower="${q2_lower}" upper="${q2_upper}"/>
    <xacro:hd_link name="thumb_link2" x="${metacarpal}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="thumb_q3" parent="thumb_link2" child="thumb_link3"
        alpha="${h}" a="${metacarpal}" d="0" lower="${q3_lower}" upper="${q3_upper}"/>
    <xacro:hd_link name="thumb_link3" x="0" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="thumb_q4" parent="thumb_link3" child="thumb_link4"
        alpha="${-h}" a="0" d="0" lower="${q4_lower}" upper="${q4_upper}"/>
    <xacro:hd_link name="thumb_link4" x="${proximal}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="thumb_q5" parent="thumb_link4" child="thumb_link5"
        alpha="0" a="${proximal}" d="0" lower="${q5_lower}" upper="${q5_upper}"/>
    <xacro:hd_link name="thumb_link5" x="${distal}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_tip name="thumb_tip" parent="thumb_link5" alpha="0" a="${distal}" d="0" radius="${sphere_radius}"/>
  </xacro:macro>

  <!-- A finger, 4 revolute joints q2..q5 after the fixed row 1 (SPEC section 1). -->
  <xacro:macro name="hd_finger" params="name parent offset d proximal middle distal
      q2_lower q2_upper q3_lower q3_upper q4_lower q4_upper q5_lower q5_upper
      radius sphere_radius">
    <xacro:property name="h" value="${pi/2}"/>
    <xacro:hd_fixed name="${name}_row1" parent="${parent}" child="${name}_base"
        alpha="${h}" a="0" d="0" theta="${h}"/>
    <!-- Next joint origin, row 2 (alpha = 90 deg, a = offset, d): (a, -d, 0). -->
    <xacro:hd_link name="${name}_base" x="${offset}" y="${-d}" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="${name}_q2" parent="${name}_base" child="${name}_link2"
        alpha="${h}" a="${offset}" d="${d}" lower="${q2_lower}" upper="${q2_upper}"/>
    <xacro:hd_link name="${name}_link2" x="0" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="${name}_q3" parent="${name}_link2" child="${name}_link3"
        alpha="${-h}" a="0" d="0" lower="${q3_lower}" upper="${q3_upper}"/>
    <xacro:hd_link name="${name}_link3" x="${proximal}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="${name}_q4" parent="${name}_link3" child="${name}_link4"
        alpha="0" a="${proximal}" d="0" lower="${q4_lower}" upper="${q4_upper}"/>
    <xacro:hd_link name="${name}_link4" x="${middle}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_revolute name="${name}_q5" parent="${name}_link4" child="${name}_link5"
        alpha="0" a="${middle}" d="0" lower="${q5_lower}" upper="${q5_upper}"/>
    <xacro:hd_link name="${name}_link5" x="${distal}" y="0" z="0" radius="${radius}" sphere_radius="${sphere_radius}"/>
    <xacro:hd_tip name="${name}_tip" parent="${name}_link5" alpha="0" a="${distal}" d="0" radius="${sphere_radius}"/>
  </xacro:macro>
</robot>
