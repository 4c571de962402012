<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- colcon / ROS 2: the checkout in a workspace's src/ builds with `colcon build` (docs/python.md). -->
<package format="3">
  <name>spherenet</name>
  <version>0.1.0</version>  <!-- = project(VERSION) in CMakeLists.txt; scripts/colcon_check.sh compares -->
  <description>Rigid registration of two point clouds with the SphereNet learned descriptor or FPFH</description>
  <maintainer email="spherenet@example.org">the spherenet authors</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>cmake</buildtool_depend>
  <build_depend>eigen</build_depend>
  <build_depend>nlohmann-json-dev</build_depend>
  <depend>libpcl-all-dev</depend>
  <depend>libflann-dev</depend>
  <depend>libomp-dev</depend>
  <build_depend>libcli11-dev</build_depend>
  <build_depend>libstb-dev</build_depend>
  <!-- libtorch (Debian libtorch-dev) has no rosdep key: -DSPHERENET_WITH_TORCH=OFF builds without it -->
  <test_depend>gtest</test_depend>

  <export>
    <build_type>cmake</build_type>
  </export>
</package>
