cmake_minimum_required(VERSION 3.16)
# C is enabled because PCL pulls in VTK, which needs MPI::MPI_C on Debian 12.
project(touchcal VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TOUCHCAL_BUILD_TESTS "Build the tests" ON)
option(TOUCHCAL_BUILD_BENCHMARKS "Build the Google Benchmark targets" OFF)
option(TOUCHCAL_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

option(TOUCHCAL_FUZZ "Build the libFuzzer targets in fuzz/ (clang)" OFF)
# ROS 1 acquisition (src/ros: bag import and writing, record-session):
# built when Debian's ROS 1 libraries are found, unless OFF.
option(TOUCHCAL_WITH_ROS "Build the ROS 1 parts when ROS 1 is found" ON)
# ROS 2 bags (src/ros2: rosbag2 .db3 and MCAP, no ROS 2 libraries): built
# when SQLite 3, zstd and lz4 are found, unless OFF.
option(TOUCHCAL_WITH_ROSBAG2 "Build the rosbag2 reader when its libraries are found" ON)
# The sanitizer suite (scripts/test-sanitized) runs only the test
# executables not labelled slow, each as one process: it builds without the
# slow ones and without gtest test discovery (which runs every executable at
# build time, slow under ASan).
option(TOUCHCAL_SLOW_TEST_TARGETS "Build the test executables labelled slow" ON)
option(TOUCHCAL_DISCOVER_TESTS "Register each GoogleTest test with ctest" ON)

if(TOUCHCAL_SANITIZE)
  # UB aborts the test (no recovery), so a sanitizer finding fails ctest.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TOUCHCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TOUCHCAL_FUZZ needs clang: configure with "
                        "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Everything is instrumented for coverage and checked by ASan + UBSan (UB
  # aborts, so the fuzzer sees it); only the fuzz targets link libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
                      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
find_package(PCL 1.12 REQUIRED COMPONENTS common sample_consensus)
find_package(yaml-cpp REQUIRED)
find_package(gflags REQUIRED)
find_package(PNG REQUIRED)  # src/png_io.cc: session images without imgcodecs

# ROS 1 (catkin packages from Debian 12). Their CMake configs run ament
# templates with Python 3, which fail with a Python without ament_package:
# Debian's /usr/bin/python3 has it.
set(TOUCHCAL_HAVE_ROS OFF)
if(TOUCHCAL_WITH_ROS)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(rosbag QUIET)
  find_package(roscpp QUIET)
  find_package(sensor_msgs QUIET)
  find_package(geometry_msgs QUIET)
  find_package(topic_tools QUIET)
  if(rosbag_FOUND AND roscpp_FOUND AND sensor_msgs_FOUND AND geometry_msgs_FOUND
     AND topic_tools_FOUND)
    set(TOUCHCAL_HAVE_ROS ON)
    message(STATUS "touchcal: ROS 1 found: building src/ros and record-session")
  else()
    message(STATUS "touchcal: ROS 1 not found: no rosbag import, no record-session "
                   "(scripts/install-deps installs it)")
  endif()
endif()

# rosbag2 (src/ros2): SQLite 3 for .db3, zstd and lz4 for MCAP chunks.
set(TOUCHCAL_HAVE_ROSBAG2 OFF)
if(TOUCHCAL_WITH_ROSBAG2)
  find_package(SQLite3 QUIET)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(TOUCHCAL_ZSTD QUIET IMPORTED_TARGET libzstd)
    pkg_check_modules(TOUCHCAL_LZ4 QUIET IMPORTED_TARGET liblz4)
  endif()
  if(SQLite3_FOUND AND TOUCHCAL_ZSTD_FOUND AND TOUCHCAL_LZ4_FOUND)
    set(TOUCHCAL_HAVE_ROSBAG2 ON)
    message(STATUS "touchcal: SQLite 3, zstd and lz4 found: building src/ros2 (rosbag2)")
  else()
    message(STATUS "touchcal: SQLite 3, zstd or lz4 not found: no rosbag2 import "
                   "(scripts/install-deps installs them)")
  endif()
endif()

# ---- version ---------------------------------------------------------------
# The project version above and the git commit at configure time (rerun
# cmake to refresh it), for touchcal::VersionString() and the tools'
# --version; "unknown" outside a git checkout.
set(TOUCHCAL_GIT_COMMIT "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(
    COMMAND ${GIT_EXECUTABLE} rev-parse --short HEAD
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    OUTPUT_VARIABLE TOUCHCAL_GIT_OUTPUT
    OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE TOUCHCAL_GIT_RESULT
    ERROR_QUIET)
  if(TOUCHCAL_GIT_RESULT EQUAL 0 AND TOUCHCAL_GIT_OUTPUT)
    set(TOUCHCAL_GIT_COMMIT "${TOUCHCAL_GIT_OUTPUT}")
  endif()
endif()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/cmake/version_config.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/touchcal_version_config.h
               @ONLY)

# ---- library ---------------------------------------------------------------
# The library by layer (src/core, io, frontend, solve, analysis, export,
# sim) plus the joint problem beside its cost terms (problems/*.cc).
file(GLOB_RECURSE TOUCHCAL_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/problems/*.cc)
# The importers (src/import/) read JPEG, BMP, ... through OpenCV's
# imgcodecs, which on Debian loads ~140 shared libraries (GDAL, ...) at every
# start; they live in touchcal_import so that the other tools start fast.
file(GLOB_RECURSE TOUCHCAL_IMPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/import/*.cc)
# The command-line plumbing (flags, exit codes, output checks) is not part of
# the library: touchcal_tool, linked by tools/ and the tests.
file(GLOB_RECURSE TOUCHCAL_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/tool/*.cc)
# ROS 1 (src/ros/): touchcal_ros, so that the core library links no ROS.
file(GLOB_RECURSE TOUCHCAL_ROS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/ros/*.cc)
# ROS 2 bags (src/ros2/): touchcal_rosbag2, so that the core library links
# no SQLite, zstd or lz4.
file(GLOB_RECURSE TOUCHCAL_ROSBAG2_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/ros2/*.cc)
list(REMOVE_ITEM TOUCHCAL_SOURCES ${TOUCHCAL_IMPORT_SOURCES} ${TOUCHCAL_TOOL_SOURCES}
     ${TOUCHCAL_ROS_SOURCES} ${TOUCHCAL_ROSBAG2_SOURCES})
# OpenCV modules of libtouchcal: no imgcodecs (PNG goes through libpng).
set(TOUCHCAL_OPENCV_LIBS opencv_core opencv_imgproc opencv_calib3d opencv_aruco)
add_library(touchcal ${TOUCHCAL_SOURCES})
add_library(touchcal::touchcal ALIAS touchcal)
target_include_directories(touchcal
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}  # problems/*.h
    ${CMAKE_CURRENT_BINARY_DIR}/generated)  # touchcal_version_config.h
target_link_libraries(touchcal
  PUBLIC Eigen3::Eigen ${TOUCHCAL_OPENCV_LIBS}
  PRIVATE Ceres::ceres yaml-cpp PNG::PNG ${PCL_LIBRARIES})
# PCL stays private: only src/frontend/plane_fit.cc includes it.
target_include_directories(touchcal SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(touchcal PRIVATE ${PCL_DEFINITIONS})
target_compile_options(touchcal PRIVATE -Wall -Wextra)

add_library(touchcal_import ${TOUCHCAL_IMPORT_SOURCES})
add_library(touchcal::touchcal_import ALIAS touchcal_import)
target_include_directories(touchcal_import PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # yaml_io.h
target_link_libraries(touchcal_import
  PUBLIC touchcal
  PRIVATE opencv_imgcodecs yaml-cpp)
target_compile_options(touchcal_import PRIVATE -Wall -Wextra)

add_library(touchcal_tool ${TOUCHCAL_TOOL_SOURCES})
add_library(touchcal::touchcal_tool ALIAS touchcal_tool)
target_include_directories(touchcal_tool PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(touchcal_tool PUBLIC touchcal PRIVATE gflags)
target_compile_options(touchcal_tool PRIVATE -Wall -Wextra)

if(TOUCHCAL_HAVE_ROS)
  add_library(touchcal_ros ${TOUCHCAL_ROS_SOURCES})
  add_library(touchcal::touchcal_ros ALIAS touchcal_ros)
  target_include_directories(touchcal_ros PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(touchcal_ros SYSTEM PRIVATE
    ${rosbag_INCLUDE_DIRS} ${roscpp_INCLUDE_DIRS} ${sensor_msgs_INCLUDE_DIRS}
    ${geometry_msgs_INCLUDE_DIRS} ${topic_tools_INCLUDE_DIRS})
  target_link_libraries(touchcal_ros
    PUBLIC touchcal
    PRIVATE ${rosbag_LIBRARIES} ${roscpp_LIBRARIES} ${topic_tools_LIBRARIES}
            yaml-cpp)  # yaml-cpp: record-session's journal
  target_compile_options(touchcal_ros PRIVATE -Wall -Wextra)
endif()

if(TOUCHCAL_HAVE_ROSBAG2)
  add_library(touchcal_rosbag2 ${TOUCHCAL_ROSBAG2_SOURCES})
  add_library(touchcal::touchcal_rosbag2 ALIAS touchcal_rosbag2)
  target_include_directories(touchcal_rosbag2 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(touchcal_rosbag2
    PUBLIC touchcal
    PRIVATE SQLite::SQLite3 PkgConfig::TOUCHCAL_ZSTD PkgConfig::TOUCHCAL_LZ4 yaml-cpp)
  target_compile_options(touchcal_rosbag2 PRIVATE -Wall -Wextra)
endif()

# ---- tools -----------------------------------------------------------------
file(GLOB TOUCHCAL_TOOLS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cc)
# Tools that need ROS 1 (the live recorder, autonomous touching and its
# simulated dVRK arm); the others take --format rosbag only when
# TOUCHCAL_HAVE_ROS.
set(TOUCHCAL_ROS_ONLY_TOOLS record-session autotouch sim-dvrk-arm)
set(TOUCHCAL_ROS_TOOLS import-session simulate-session record-session autotouch
    sim-dvrk-arm)
foreach(tool_src ${TOUCHCAL_TOOLS})
  get_filename_component(tool ${tool_src} NAME_WE)
  string(REPLACE "_" "-" tool_name ${tool})
  if(tool_name IN_LIST TOUCHCAL_ROS_ONLY_TOOLS AND NOT TOUCHCAL_HAVE_ROS)
    continue()
  endif()
  add_executable(${tool_name} ${tool_src})
  target_link_libraries(${tool_name} PRIVATE touchcal::touchcal touchcal::touchcal_tool gflags)
  if(TOUCHCAL_HAVE_ROS AND tool_name IN_LIST TOUCHCAL_ROS_TOOLS)
    target_link_libraries(${tool_name} PRIVATE touchcal::touchcal_ros)
    target_compile_definitions(${tool_name} PRIVATE TOUCHCAL_HAVE_ROS=1)
    target_include_directories(${tool_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    if(tool_name STREQUAL "record-session")
      target_include_directories(${tool_name} SYSTEM PRIVATE
        ${roscpp_INCLUDE_DIRS} ${sensor_msgs_INCLUDE_DIRS} ${geometry_msgs_INCLUDE_DIRS}
        ${topic_tools_INCLUDE_DIRS} ${rosbag_INCLUDE_DIRS})
      target_link_libraries(${tool_name} PRIVATE ${roscpp_LIBRARIES} ${rosbag_LIBRARIES}
                            ${topic_tools_LIBRARIES})
    endif()
  endif()
  # --format rosbag2 (src/ros2): import-session reads, simulate-session writes.
  if(TOUCHCAL_HAVE_ROSBAG2 AND tool_name MATCHES "^(import|simulate)-session$")
    target_link_libraries(${tool_name} PRIVATE touchcal::touchcal_rosbag2)
    target_compile_definitions(${tool_name} PRIVATE TOUCHCAL_HAVE_ROSBAG2=1)
  endif()
  if(tool_name STREQUAL "import-session")
    target_link_libraries(${tool_name} PRIVATE touchcal::touchcal_import)
  elseif(tool_name STREQUAL "png-stats")
    target_link_libraries(${tool_name} PRIVATE opencv_imgcodecs)
  endif()
  set_target_properties(${tool_name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  install(TARGETS ${tool_name} RUNTIME DESTINATION bin)
endforeach()

# ---- fuzz targets (fuzz/*_fuzzer.cc -> fuzz/<name>; see fuzz/README.md) ----
if(TOUCHCAL_FUZZ)
  file(GLOB TOUCHCAL_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/*_fuzzer.cc)
  foreach(fuzz_src ${TOUCHCAL_FUZZERS})
    get_filename_component(fuzzer ${fuzz_src} NAME_WE)
    # cdr_fuzzer, mcap_fuzzer: the rosbag2 parsers (src/ros2).
    set(rosbag2_fuzzer OFF)
    if(fuzzer MATCHES "^(cdr|mcap)_")
      set(rosbag2_fuzzer ON)
    endif()
    if(rosbag2_fuzzer AND NOT TOUCHCAL_HAVE_ROSBAG2)
      continue()
    endif()
    add_executable(${fuzzer} ${fuzz_src})
    if(rosbag2_fuzzer)
      target_link_libraries(${fuzzer} PRIVATE touchcal::touchcal_rosbag2)
    endif()
    target_link_libraries(${fuzzer} PRIVATE touchcal::touchcal)
    # import_*_fuzzer: the importers (src/import, OpenCV's imgcodecs).
    if(fuzzer MATCHES "^import_")
      target_link_libraries(${fuzzer} PRIVATE touchcal::touchcal_import opencv_imgcodecs)
    endif()
    target_include_directories(${fuzzer} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${fuzzer} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endforeach()
endif()

install(TARGETS touchcal touchcal_import touchcal_tool EXPORT touchcalTargets
  ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(DIRECTORY include/touchcal DESTINATION include)
install(EXPORT touchcalTargets NAMESPACE touchcal:: DESTINATION lib/cmake/touchcal)
# find_package(touchcal) for C++ users (examples/cpp-consumer/,
# scripts/test-install): the config finds the dependencies of the exported
# link interface; 0.x: a minor version may break the API (SameMinorVersion).
include(CMakePackageConfigHelpers)
configure_package_config_file(
  ${CMAKE_CURRENT_SOURCE_DIR}/cmake/touchcalConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/touchcalConfig.cmake
  INSTALL_DESTINATION lib/cmake/touchcal)
write_basic_package_version_file(
  ${CMAKE_CURRENT_BINARY_DIR}/touchcalConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/touchcalConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/touchcalConfigVersion.cmake
        DESTINATION lib/cmake/touchcal)

# ---- Python module (python/; `import touchcal`) ----------------------------
# Built when Debian's pybind11 is found (pybind11-dev, python3-dev), with
# Debian's /usr/bin/python3, into build/python/touchcal*.so: use it from the
# build tree with PYTHONPATH=build/python. Not in the sanitizer / fuzz builds.
option(TOUCHCAL_PYTHON "Build the Python module when pybind11 is found" ON)
set(TOUCHCAL_HAVE_PYTHON OFF)
if(TOUCHCAL_PYTHON AND NOT TOUCHCAL_SANITIZE AND NOT TOUCHCAL_FUZZ)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development QUIET)
  if(Python3_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(TOUCHCAL_HAVE_PYTHON ON)
    message(STATUS "touchcal: building the Python module (${Python3_EXECUTABLE})")
  else()
    message(STATUS "touchcal: pybind11 or the Python 3 headers not found: no Python module "
                   "(scripts/install-deps installs them)")
  endif()
endif()
if(TOUCHCAL_HAVE_PYTHON)
  # The static library goes into a shared module.
  set_target_properties(touchcal PROPERTIES POSITION_INDEPENDENT_CODE ON)
  pybind11_add_module(touchcal_python MODULE python/touchcal_py.cc)
  set_target_properties(touchcal_python PROPERTIES
    OUTPUT_NAME touchcal
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_link_libraries(touchcal_python PRIVATE touchcal::touchcal)
  target_compile_options(touchcal_python PRIVATE -Wall -Wextra)
  # Installed where the system's Python finds it: /usr/lib/python3/
  # dist-packages under the prefix /usr (the .deb), else Debian's
  # lib/python3.X/dist-packages (e.g. /usr/local); decided at install time,
  # so that cmake --install --prefix and cpack both get it right.
  # TOUCHCAL_PYTHON_INSTALL_DIR (relative to the prefix) overrides it.
  set(TOUCHCAL_PYTHON_INSTALL_DIR "" CACHE STRING
      "Python module folder, relative to the install prefix (empty: automatic)")
  if(TOUCHCAL_PYTHON_INSTALL_DIR)
    set(touchcal_python_dir "${TOUCHCAL_PYTHON_INSTALL_DIR}")
  else()
    set(touchcal_python_dir "\${TOUCHCAL_PYTHON_DIR}")
    install(CODE "
      if(CMAKE_INSTALL_PREFIX MATCHES \"/usr/?$\")
        set(TOUCHCAL_PYTHON_DIR lib/python3/dist-packages)
      else()
        set(TOUCHCAL_PYTHON_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
      endif()")
  endif()
  install(TARGETS touchcal_python LIBRARY DESTINATION "${touchcal_python_dir}")
endif()

# ---- tests -----------------------------------------------------------------
# Without GoogleTest (scripts/run-default installs only the core packages)
# there are no tests; scripts/test installs it and ctest refuses an empty
# suite (--no-tests=error).
if(TOUCHCAL_BUILD_TESTS)
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    message(STATUS "touchcal: GoogleTest not found: no tests "
                   "(scripts/install-deps installs it)")
    set(TOUCHCAL_BUILD_TESTS OFF)
  endif()
endif()
if(TOUCHCAL_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
  # Test executables whose tests share an expensive fixture (a whole dataset
  # calibrated once per process) run as one ctest test each, so that the
  # fixture is computed once rather than once per test.
  set(TOUCHCAL_WHOLE_BINARY_TESTS compare_test report_test)
  # Label `slow`: Monte-Carlo studies, whole-dataset and tool-level runs.
  # They run in the Release suite only; the sanitizer suite (scripts/
  # test-sanitized) runs every other test executable (docs/robustness.md).
  set(TOUCHCAL_SLOW_TESTS
      arm_chain_test study_test compare_test report_test accuracy_docs_test
      doc_commands_test tool_runs_test render_test datasets_accuracy_test
      simulator_test target_test tool_cli_test realdata_test depth_scale_mc_test
      ros_bag_test ros_recorder_test pose_pair_test autotouch_study_test
      ros_autotouch_test cameras_equivalence_test endoscope_ecm_test
      endoscope_study_test d435_plus_endoscope_test rosbag2_simulate_stereo_test
      stereo_depth_test ros_bag_memory_test rosbag2_memory_test)
  set(TOUCHCAL_FAST_TEST_BINARIES "")
  # touchcal_add_test(<name> <source>): one GoogleTest executable per file.
  function(touchcal_add_test name src)
    if(NOT TOUCHCAL_SLOW_TEST_TARGETS AND name IN_LIST TOUCHCAL_SLOW_TESTS)
      return()
    endif()
    add_executable(${name} ${src})
    # Tests read and write images freely (cv::imread/imwrite).
    target_link_libraries(${name} PRIVATE touchcal::touchcal touchcal::touchcal_import touchcal::touchcal_tool opencv_imgcodecs Ceres::ceres yaml-cpp GTest::gmock GTest::gtest GTest::gtest_main)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${name} PRIVATE
      TOUCHCAL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
      TOUCHCAL_BINARY_DIR="${CMAKE_BINARY_DIR}")
    if(TOUCHCAL_HAVE_ROS)
      target_compile_definitions(${name} PRIVATE TOUCHCAL_HAVE_ROS=1)
    endif()
    set(labels unit)
    if(name IN_LIST TOUCHCAL_SLOW_TESTS)
      set(labels slow)
    else()
      set(TOUCHCAL_FAST_TEST_BINARIES ${TOUCHCAL_FAST_TEST_BINARIES} ${name} PARENT_SCOPE)
    endif()
    if(name IN_LIST TOUCHCAL_WHOLE_BINARY_TESTS OR NOT TOUCHCAL_DISCOVER_TESTS)
      add_test(NAME ${name} COMMAND ${name})
      set_tests_properties(${name} PROPERTIES TIMEOUT 900 LABELS "${labels}")
    else()
      gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                           PROPERTIES TIMEOUT 900 LABELS "${labels}")
    endif()
  endfunction()
  file(GLOB TOUCHCAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cc)
  foreach(test_src ${TOUCHCAL_TESTS})
    get_filename_component(test_name ${test_src} NAME_WE)
    # ros_*_test: the ROS 1 parts (bags, the recorder against a real master).
    if(test_name MATCHES "^ros_" AND NOT TOUCHCAL_HAVE_ROS)
      continue()
    endif()
    # rosbag2_test: the ROS 2 bag parts (src/ros2), no ROS needed.
    if(test_name MATCHES "^rosbag2_" AND NOT TOUCHCAL_HAVE_ROSBAG2)
      continue()
    endif()
    touchcal_add_test(${test_name} ${test_src})
    if(test_name MATCHES "^ros_" AND TARGET ${test_name})
      target_link_libraries(${test_name} PRIVATE touchcal::touchcal_ros)
      # The tests read bags back with the rosbag library.
      target_include_directories(${test_name} SYSTEM PRIVATE ${rosbag_INCLUDE_DIRS}
                                 ${roscpp_INCLUDE_DIRS})
      target_link_libraries(${test_name} PRIVATE ${rosbag_LIBRARIES} ${roscpp_LIBRARIES})
    endif()
    if(test_name MATCHES "^rosbag2_" AND TARGET ${test_name})
      # SQLite: the tests craft hostile .db3 files.
      target_link_libraries(${test_name} PRIVATE touchcal::touchcal_rosbag2 SQLite::SQLite3)
      # rosbag2_stereo_test compares with the ROS 1 import when ROS 1 is here.
      if(TOUCHCAL_HAVE_ROS)
        target_link_libraries(${test_name} PRIVATE touchcal::touchcal_ros)
      endif()
    endif()
  endforeach()
  # The executables the sanitizer suite runs, each as one process.
  string(REPLACE ";" "\n" fast_list "${TOUCHCAL_FAST_TEST_BINARIES}")
  file(WRITE ${CMAKE_BINARY_DIR}/fast_test_binaries.txt "${fast_list}\n")
  # The short kill -9 loop over the writing tools (scripts/kill-loop,
  # docs/robustness.md): 12 kills, about 40 s; label "slow" (ctest -LE slow
  # leaves it out).
  if(TOUCHCAL_SLOW_TEST_TARGETS)
    add_test(NAME kill_loop_short
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/kill-loop --kills 12
                     --bin ${CMAKE_BINARY_DIR}/bin)
    set_tests_properties(kill_loop_short PROPERTIES LABELS slow TIMEOUT 600)
    # scripts/run-default builds only the library and refine-calibration
    # (issue 25, U1), into a scratch folder.
    add_test(NAME run_default
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test-run-default)
    set_tests_properties(run_default PROPERTIES LABELS slow TIMEOUT 900)
    # find_package(touchcal) from a temporary install prefix, with the
    # consumer project examples/cpp-consumer (scripts/test-install).
    add_test(NAME install_consumer
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test-install ${CMAKE_BINARY_DIR})
    set_tests_properties(install_consumer PROPERTIES LABELS slow TIMEOUT 600)
    if(TOUCHCAL_HAVE_PYTHON)
      # The Python module against the tools' files (python/tests, pytest).
      add_test(NAME python_tests
               COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                       ${CMAKE_CURRENT_SOURCE_DIR}/python/tests)
      set_tests_properties(python_tests PROPERTIES LABELS slow TIMEOUT 600
        ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TOUCHCAL_BIN=${CMAKE_BINARY_DIR}/bin")
      # The .deb: cpack, dpkg -c, dpkg-deb -x, its tools and Python module.
      add_test(NAME deb_package
               COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test-deb ${CMAKE_BINARY_DIR})
      set_tests_properties(deb_package PROPERTIES LABELS slow TIMEOUT 600 RUN_SERIAL ON)
    endif()
  endif()
endif()

# ---- Debian package (cpack -G DEB; scripts/test-deb) -----------------------
# touchcal_<version>_amd64.deb: the tools, the libraries, the headers, the
# CMake config and the Python module, under /usr; its dependencies are
# computed from the binaries (dpkg-shlibdeps).
set(CPACK_PACKAGE_NAME touchcal)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "touchcal maintainers <touchcal@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Calibration of dVRK surgical robot arms and an RGB-D camera into one board frame")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # touchcal_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
if(TOUCHCAL_HAVE_PYTHON)
  set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3 (>= 3.11), python3 (<< 3.12), python3-numpy")
endif()
include(CPack)

if(TOUCHCAL_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB TOUCHCAL_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cc)
  foreach(bench_src ${TOUCHCAL_BENCHES})
    get_filename_component(bench ${bench_src} NAME_WE)
    add_executable(${bench} ${bench_src})
    target_link_libraries(${bench} PRIVATE touchcal::touchcal benchmark::benchmark)
  endforeach()
endif()
