# Fuzzing. Two libFuzzer targets, built only with VINS_BUILD_FUZZERS and clang
# (scripts/fuzz.sh configures build/fuzz that way and runs them):
#   fuzz_config    the bytes as a YAML config through every start-up reader (fuzz_config.cpp)
#   fuzz_messages  the bytes as serialized ROS messages through the nodes' conversions and guards
# and, in every build, a replay program per target (the same LLVMFuzzerTestOneInput, a plain main)
# that ctest runs on the seed corpus (corpus/<target>/) and on the minimized crashes that were
# found and fixed (regressions/<target>/). Config replay: with the ROS-free tests; message replay:
# in ROS builds, also when VINS_BUILD_CORE_TESTS is OFF (the colcon build of `make test`).
set(VINS_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

set(vins_fuzz_config_libs vins_camera_models vins_feature_tracker vins_estimator vins_pose_graph)
set(vins_fuzz_messages_sources
  fuzz_messages.cpp
  ${PROJECT_SOURCE_DIR}/vins_estimator/ros/conversions.cpp
  ${PROJECT_SOURCE_DIR}/pose_graph/ros/conversions.cpp
  ${PROJECT_SOURCE_DIR}/feature_tracker/ros/conversions.cpp)

# The node conversions are compiled into these programs directly (the nodes' CMake compiles them
# into the node executables only).
function(vins_fuzz_messages_setup target)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR} ${catkin_INCLUDE_DIRS})
  target_link_libraries(${target} PRIVATE vins_estimator vins_pose_graph vins_feature_tracker vins_ros_common
    opencv_imgproc ${catkin_LIBRARIES})
endfunction()

# vins_add_fuzz_replay_test(<target>): ctest runs <target>_replay on its seeds and regressions.
function(vins_add_fuzz_replay_test target)
  set(dirs)
  foreach(d corpus/${target} regressions/${target})
    if(EXISTS ${VINS_FUZZ_DIR}/${d})
      list(APPEND dirs ${VINS_FUZZ_DIR}/${d})
    endif()
  endforeach()
  add_test(NAME ${target}_replay COMMAND ${target}_replay ${dirs})
  set_tests_properties(${target}_replay PROPERTIES TIMEOUT 300)
endfunction()

if(VINS_BUILD_CORE_TESTS)
  add_executable(fuzz_config_replay fuzz_config.cpp replay_main.cpp)
  target_link_libraries(fuzz_config_replay PRIVATE ${vins_fuzz_config_libs})
  vins_add_fuzz_replay_test(fuzz_config)
endif()
if(VINS_ROS_ENABLED)
  add_executable(fuzz_messages_replay ${vins_fuzz_messages_sources} replay_main.cpp)
  vins_fuzz_messages_setup(fuzz_messages_replay)
  vins_add_fuzz_replay_test(fuzz_messages)
endif()

if(VINS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VINS_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does)")
  endif()
  add_executable(fuzz_config fuzz_config.cpp)
  target_link_libraries(fuzz_config PRIVATE ${vins_fuzz_config_libs})
  target_compile_options(fuzz_config PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_config PRIVATE -fsanitize=fuzzer)
  if(VINS_ROS_ENABLED)
    add_executable(fuzz_messages ${vins_fuzz_messages_sources})
    vins_fuzz_messages_setup(fuzz_messages)
    target_compile_options(fuzz_messages PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_messages PRIVATE -fsanitize=fuzzer)
    # Writes the message seeds of corpus/fuzz_messages/ (committed; run after a layout change).
    add_executable(fuzz_message_seeds make_message_seeds.cpp)
    target_include_directories(fuzz_message_seeds PRIVATE ${catkin_INCLUDE_DIRS})
    target_link_libraries(fuzz_message_seeds PRIVATE ${catkin_LIBRARIES})
  endif()
  # Where scripts/fuzz.sh runs them (catkin would put them into devel/lib/vins/).
  foreach(t fuzz_config fuzz_messages fuzz_message_seeds)
    if(TARGET ${t})
      set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    endif()
  endforeach()
endif()
