<?xml version="1.0"?>
<!--
  FANUC LR Mate 200iD/7L, kinematics and link collision meshes (no inertia), written from the
  published kinematic data: link offsets in metres, joint limits converted from degrees to radians.
  The collision meshes (binary STL, each in its link frame) are ROS-Industrial's
  (fanuc_lrmate200id_support, BSD licence: fanuc_lrmate200id7l/LICENSE), named by paths relative
  to this file.
  All joints are revolute with zero origin rpy, so every joint frame is parallel to base_link
  at the zero configuration. Axes 4, 5 and 6 meet at the origin of joint_5 (spherical wrist).

    joint    parent -> child     xyz (m)             axis   limits (deg)
    joint_1  base_link -> link_1 (0, 0, 0.330)       +z     -170 .. 170
    joint_2  link_1 -> link_2    (0.050, 0, 0)       +y     -100 .. 145
    joint_3  link_2 -> link_3    (0, 0, 0.440)       -y      -70 .. 213
    joint_4  link_3 -> link_4    (0, 0, 0.035)       -x     -190 .. 190
    joint_5  link_4 -> link_5    (0.420, 0, 0)       -y     -125 .. 125
    joint_6  link_5 -> link_6    (0.080, 0, 0)       -x     -360 .. 360
    flange = link_6; tool0 = flange rotated by rpy (pi, -pi/2, 0) (ROS-Industrial convention:
    z out of the flange, x up at the zero configuration).

  The URDF format requires effort and velocity on every limit; this file models kinematics only,
  so they are 0 (not specified) and must not be used for time parameterisation.

  graspxfer embeds this file and the meshes in the C++ library at build time
  (Robot::fanuc_lr_mate_200id_7l()).
-->
<robot name="fanuc_lrmate200id7l">
  <!--
    The collision meshes are convex hulls. link_2's hull fills the yoke at the top of the upper arm
    (y +-0.113 m from z 0.2 m up) in which the forearm (link_4, y +-0.05 m) folds, so the two hulls
    meet at elbow angles the arm reaches (joint_3 near -50 deg, within its -70 deg limit); the
    joint_3 limit bounds that fold instead. An SRDF-style element, read by graspxfer
    (Robot::disabled_collisions) and ignored by urdfdom.
  -->
  <disable_collisions link1="link_2" link2="link_4" reason="convex hull fills the elbow yoke"/>
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/base_link.stl"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/link_1.stl"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/link_2.stl"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/link_3.stl"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/link_4.stl"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/link_5.stl"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="fanuc_lrmate200id7l/collision/link_6.stl"/></geometry>
    </collision>
  </link>
  <link name="flange"/>
  <link name="tool0"/>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.330" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="0" velocity="0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.050 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7453292519943295" upper="2.530727415391778" effort="0" velocity="0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.440" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.2217304763960306" upper="3.717551306747922" effort="0" velocity="0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-3.3161255787892263" upper="3.3161255787892263" effort="0" velocity="0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.420 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.181661564992912" upper="2.181661564992912" effort="0" velocity="0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.080 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0"/>
  </joint>
  <joint name="joint_6-flange" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 -1.5707963267948966 0"/>
  </joint>
</robot>
