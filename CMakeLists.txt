# Built by scikit-build-core during `pip install`: the ROS 2 interface package (msg_defs/) and the
# ament-index registration of the oswec_ros Python package, so that `ros2 run oswec_ros <node>` works.
cmake_minimum_required(VERSION 3.21)
project(oswec_ros_build NONE)

# The ROS wheels of the build environment live in a prefix four levels above rosidl_generator_py.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import pathlib, rosidl_generator_py as m; print(pathlib.Path(m.__file__).resolve().parents[4])"
  OUTPUT_VARIABLE ROS_WHEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
  COMMAND_ERROR_IS_FATAL ANY)
message(STATUS "ROS 2 wheel prefix: ${ROS_WHEEL_PREFIX}")
list(PREPEND CMAKE_PREFIX_PATH "${ROS_WHEEL_PREFIX}")
set(ENV{AMENT_PREFIX_PATH} "${ROS_WHEEL_PREFIX}")
set(PYTHON_INSTALL_DIR "${SKBUILD_PLATLIB_DIR}")

add_subdirectory(msg_defs)

# ament index registration of the Python package (see the README, "ros2 run").
set(NODES sea_state flap_dynamics pto_controller recorder rerun_bridge standard_topics)
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/oswec_ros_marker" "")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/oswec_ros_marker"
        DESTINATION share/ament_index/resource_index/packages RENAME oswec_ros)
install(FILES oswec_ros/package.xml DESTINATION share/oswec_ros)
# `ros2 launch oswec_ros twin.launch.py` (machines with ROS 2's launch tools), and its params file
install(DIRECTORY oswec_ros/launch/ DESTINATION share/oswec_ros/launch FILES_MATCHING PATTERN "*.launch.py")
install(FILES config/twin/default.yaml DESTINATION share/oswec_ros/config)
foreach(node IN LISTS NODES)
  # A /bin/sh stub works without an activated venv: <prefix>/lib/oswec_ros/x -> <prefix>/bin/python
  # (symlinks resolved). PYTHONPATH is dropped so a sourced system ROS cannot shadow the venv's rclpy.
  file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/stubs/${node}"
    "#!/bin/sh\nhere=\$(dirname -- \"\$(readlink -f -- \"\$0\")\")\nexec env -u PYTHONPATH \"\$here/../../bin/python\" -m oswec_ros.nodes.${node} \"\$@\"\n")
  install(PROGRAMS "${CMAKE_CURRENT_BINARY_DIR}/stubs/${node}" DESTINATION lib/oswec_ros)
endforeach()
# ament_index_python has no default prefix: point it at the environment unless the user set one.
install(FILES oswec_ros/_ament_prefix.pth DESTINATION "${SKBUILD_PLATLIB_DIR}" RENAME oswec_ros_ament.pth)
# The repository's data tree, for a non-editable install (`pip install .`): config.data_root() finds
# it in <prefix>/share/oswec_ros when the package does not sit in a clone.
install(DIRECTORY config DESTINATION share/oswec_ros)
install(DIRECTORY data/demo DESTINATION share/oswec_ros/data)
