<?xml version="1.0"?>
<!-- uArm Swift Pro, built from the vector-loop geometry (config/*.yaml), so a calibrated geometry
     gives a calibrated URDF. Lengths in metres (REP 103); the YAML is in mm and degrees.
     Frames: Base is the firmware frame (x forward at B = 90, z up, z = 0 at the firmware's zero).
     Joint1 turns about z; Joint2..Joint9 turn about -y (positive = the link's far end goes up).
     Active joints: Joint1 (base), Joint2 (left motor), Joint5 (right motor crank); the others are
     passive, solved from the loop equations and published by swiftpro_state_node. Primitive shapes
     approximate the parts (the maker's meshes are not ours to ship). -->
<robot name="swiftpro" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="geometry" default="$(find swiftpro_ros)/config/nominal_geometry.yaml"/>
  <!-- Put before every link and joint name, so several arms' models coexist (e.g. arm1_). -->
  <xacro:arg name="prefix" default=""/>
  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="g" value="${xacro.load_yaml('$(arg geometry)')['geometry']}"/>
  <xacro:property name="mm" value="0.001"/>
  <xacro:property name="deg" value="${pi / 180.0}"/>

  <material name="grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="black"><color rgba="0.12 0.12 0.14 1"/></material>
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>

  <!-- A bar along the link's +x from its joint, length in mm. -->
  <xacro:macro name="bar" params="name length radius material">
    <link name="${prefix}${name}">
      <visual>
        <origin xyz="${length * mm / 2} 0 0" rpy="0 ${pi / 2} 0"/>
        <geometry><cylinder length="${length * mm}" radius="${radius}"/></geometry>
        <material name="${material}"/>
      </visual>
      <inertial>
        <origin xyz="${length * mm / 2} 0 0"/>
        <mass value="0.05"/>
        <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
      </inertial>
    </link>
  </xacro:macro>

  <xacro:macro name="plane_joint" params="name parent child x z">
    <joint name="${prefix}${name}" type="revolute">
      <parent link="${prefix}${parent}"/>
      <child link="${prefix}${child}"/>
      <origin xyz="${x * mm} 0 ${z * mm}" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="${-2 * pi}" upper="${2 * pi}" effort="10" velocity="3"/>
    </joint>
  </xacro:macro>

  <link name="${prefix}Base">
    <visual>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder length="0.06" radius="0.07"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <link name="${prefix}Link1">
    <visual>
      <origin xyz="0 0 ${g['shoulder_height_mm'] * mm / 2}"/>
      <geometry><box size="0.09 0.08 ${g['shoulder_height_mm'] * mm}"/></geometry>
      <material name="white"/>
    </visual>
  </link>
  <joint name="${prefix}Joint1" type="revolute">
    <parent link="${prefix}Base"/>
    <child link="${prefix}Link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="${-pi / 2 - 0.2}" upper="${pi / 2 + 0.2}" effort="10" velocity="3"/>
  </joint>

  <xacro:bar name="Link2" length="${g['lower_arm_mm']}" radius="0.012" material="white"/>
  <xacro:plane_joint name="Joint2" parent="Link1" child="Link2"
                     x="${g['shoulder_forward_mm']}" z="${g['shoulder_height_mm']}"/>

  <xacro:bar name="Link3" length="${g['upper_arm_mm']}" radius="0.011" material="white"/>
  <xacro:plane_joint name="Joint3" parent="Link2" child="Link3" x="${g['lower_arm_mm']}" z="0"/>

  <!-- Effector: its frame stays level when the parallelograms are ideal. -->
  <link name="${prefix}Link4">
    <visual>
      <origin xyz="${g['tool_forward_mm'] * mm / 2} 0 ${-g['tool_down_mm'] * mm / 2}"/>
      <geometry><box size="${g['tool_forward_mm'] * mm} 0.04 ${g['tool_down_mm'] * mm}"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <xacro:plane_joint name="Joint4" parent="Link3" child="Link4" x="${g['upper_arm_mm']}" z="0"/>

  <xacro:bar name="Link5" length="${g['crank_mm']}" radius="0.008" material="black"/>
  <xacro:plane_joint name="Joint5" parent="Link1" child="Link5"
                     x="${g['shoulder_forward_mm'] + g['right_axis_forward_mm']}"
                     z="${g['shoulder_height_mm'] + g['right_axis_up_mm']}"/>

  <xacro:bar name="Link6" length="${g['connecting_rod_mm']}" radius="0.005" material="black"/>
  <xacro:plane_joint name="Joint6" parent="Link5" child="Link6" x="${g['crank_mm']}" z="0"/>

  <xacro:bar name="Link7" length="${g['rear_rod_mm']}" radius="0.004" material="black"/>
  <xacro:plane_joint name="Joint7" parent="Link1" child="Link7"
                     x="${g['shoulder_forward_mm'] + g['ground_link_forward_mm']}"
                     z="${g['shoulder_height_mm'] + g['ground_link_up_mm']}"/>

  <xacro:bar name="Link8" length="${g['plate_rear_mm']}" radius="0.006" material="grey"/>
  <xacro:plane_joint name="Joint8" parent="Link2" child="Link8" x="${g['lower_arm_mm']}" z="0"/>

  <xacro:bar name="Link9" length="${g['front_rod_mm']}" radius="0.004" material="black"/>
  <xacro:plane_joint name="Joint9" parent="Link8" child="Link9"
                     x="${g['plate_front_mm'] * cos(g['plate_angle_deg'] * deg)}"
                     z="${g['plate_front_mm'] * sin(g['plate_angle_deg'] * deg)}"/>

  <!-- Tool points. tool_point: this geometry's tool (its mode); tool_<mode>: the firmware's
       offsets of each mode, for reference. -->
  <link name="${prefix}tool_point"/>
  <joint name="${prefix}tool_point_joint" type="fixed">
    <parent link="${prefix}Link4"/>
    <child link="${prefix}tool_point"/>
    <origin xyz="${g['tool_forward_mm'] * mm} 0 ${-g['tool_down_mm'] * mm}"/>
  </joint>
  <xacro:macro name="mode_tool" params="mode front down">
    <link name="${prefix}tool_${mode}"/>
    <joint name="${prefix}tool_${mode}_joint" type="fixed">
      <parent link="${prefix}Link4"/>
      <child link="${prefix}tool_${mode}"/>
      <origin xyz="${front * mm} 0 ${-down * mm}"/>
    </joint>
  </xacro:macro>
  <xacro:mode_tool mode="normal" front="56.65" down="74.55"/>
  <xacro:mode_tool mode="laser" front="64.4" down="51.04"/>
  <xacro:mode_tool mode="print_3d" front="56.5" down="74.43"/>
  <xacro:mode_tool mode="pen" front="69.5" down="74.43"/>
</robot>
