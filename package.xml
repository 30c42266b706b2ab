<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pneumatic_pwm_ctrl</name>
  <version>0.1.0</version>
  <description>
    Pneumatic cylinder simulation and sliding-mode PWM control (position,
    force and bilateral teleoperation) with rosbag2 recording and analysis.
  </description>
  <!-- No team address is published yet: replace both with the real maintainers. -->
  <maintainer email="maintainers@pneumatic-pwm-ctrl.invalid">pneumatic_pwm_ctrl maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every third-party import has its rosdep key here: the map from import to key
       is pneumatic_pwm_ctrl/deps.py, checked by test/test_dependencies.py. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- the help text of the nodes finds the installed docs through the ament index -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- the valve side and sensor_driver are managed (lifecycle) nodes -->
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- optional: without it core/_jit.py runs the same code as plain Python -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pneumatic_reproduce renders its report from a template -->
  <exec_depend>python3-jinja2</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <!-- pip only: rosdep installs rosbags with pip (no OS package) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- valve_driver (real valves) needs the libgpiod v2 Python API -->
  <exec_depend>python3-libgpiod</exec_depend>
  <!-- optional: the Dask executor of pneumatic_identify and pneumatic_reproduce -->
  <exec_depend>python3-distributed</exec_depend>
  <!-- the progress line of pneumatic_graph and pneumatic_identify on a terminal -->
  <exec_depend>python3-rich</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-catkin-pkg-modules</test_depend>
  <!-- test_description.py parses the URDF with ROS's Python URDF parser -->
  <test_depend>urdfdom_py</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
