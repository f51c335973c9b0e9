cmake_minimum_required(VERSION 3.21)
project(oswec_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WaveSpectrum.msg"
  "msg/SeaState.msg"
  "msg/FlapState.msg"
  "msg/PtoCommand.msg"
  "msg/PowerReport.msg"
  DEPENDENCIES builtin_interfaces std_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()

# The wheels' exported *__rosidl_generator_pyExport targets list include dirs of the machine that
# built them (/opt/python/...), which CMake refuses; keep only the ones that exist here.
get_directory_property(imported_targets IMPORTED_TARGETS)
foreach(tgt IN LISTS imported_targets)
  get_target_property(dirs ${tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(dirs)
    set(kept "")
    foreach(d IN LISTS dirs)
      if(d MATCHES "^\\$<" OR EXISTS "${d}")
        list(APPEND kept "${d}")
      endif()
    endforeach()
    set_target_properties(${tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${kept}")
  endif()
endforeach()
