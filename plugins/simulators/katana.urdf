<?xml version="1.0"?>
<!--
  A Katana-6M-like 5-DOF arm with an eye-in-hand camera (paper, section IV-B).

  Joints: base yaw (about z), shoulder, elbow and wrist pitch (three parallel axes), wrist roll
  (about the tool axis). Link lengths are the Katana 6M's: upper arm 0.19 m, forearm 0.14 m,
  wrist 0.15 m, gripper 0.17 m; the shoulder sits 0.20 m above the floor on the base axis.
  Joint ranges have the Katana's spans (345, 140, 250, 236 and 337 degrees).

  Zero configuration: the arm stretched horizontally along +x. The pitch axes are -y, so a
  positive pitch raises the link ahead of the joint. The camera is fixed on the gripper link,
  0.03 m in front of the wrist-roll joint and on its axis, looking along the tool axis (OpenCV
  frame: z along the tool, x to the right, y down when the roll is zero). The camera and tcp
  links are fixed frames; no link has visual or collision geometry, so the arm never shows in
  the camera image (the recorder draws it from the link frames). Every inertial frame is the
  link frame, so p.calculateJacobian at localPosition 0 is the Jacobian of the link frame.
-->
<robot name="katana_5dof">
  <link name="base_link">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>

  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/><child link="column"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0107" upper="3.0107" effort="10" velocity="1.5"/>
  </joint>
  <link name="column">
    <inertial><origin xyz="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="column"/><child link="upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="1.9199" effort="10" velocity="1.5"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0 0 0"/><mass value="0.6"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.19 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.1817" upper="2.1817" effort="10" velocity="1.5"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>

  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/><child link="wrist"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0595" upper="2.0595" effort="10" velocity="1.5"/>
  </joint>
  <link name="wrist">
    <inertial><origin xyz="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>

  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/><child link="gripper"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.9409" upper="2.9409" effort="10" velocity="1.5"/>
  </joint>
  <link name="gripper">
    <inertial><origin xyz="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>

  <!-- OpenCV camera frame: z = tool x, x = -tool y, y = -tool z. -->
  <joint name="camera_mount" type="fixed">
    <parent link="gripper"/><child link="camera"/>
    <origin xyz="0.03 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="camera">
    <inertial><origin xyz="0 0 0"/><mass value="0.05"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>

  <joint name="tcp_mount" type="fixed">
    <parent link="gripper"/><child link="tcp"/>
    <origin xyz="0.17 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tcp">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
</robot>
