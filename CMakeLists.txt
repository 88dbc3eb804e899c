cmake_minimum_required(VERSION 3.22)
project(trg VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# the static core is linked into the shared I/O and render libraries
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)
# installed programs find the installed shared libraries wherever the prefix is
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

option(TRG_BUILD_TESTS "Build the tests" ON)
option(TRG_BUILD_BENCH "Build the benchmarks" ON)
option(TRG_BUILD_APPS "Build the trg command and the I/O and render layers" ON)
option(TRG_BUILD_FUZZ "Build the libFuzzer targets (clang; see make fuzz)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# --- core: terrain, risk, graph, builder, planner, path (no I/O, no threads) ----------------
add_library(trg
  src/core/terrain.cpp
  src/core/params.cpp
  src/core/risk.cpp
  src/core/graph.cpp
  src/core/builder.cpp
  src/core/planner.cpp
  src/core/path.cpp
  src/core/manager.cpp
  src/core/navigator.cpp
  src/core/zones.cpp
  src/core/merge_boxes.cpp
  src/core/standing.cpp)
add_library(trg::trg ALIAS trg)
target_include_directories(trg PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# Boost.Geometry's R-tree (header-only) inside the core's sources only: not part of the package
find_package(Boost 1.74 REQUIRED)
target_link_libraries(trg PRIVATE Eigen3::Eigen $<BUILD_INTERFACE:Boost::headers>)
target_compile_options(trg PRIVATE -Wall -Wextra -Wpedantic)

# --- thread-safe planning service (threads live here, not in the core) -------------------
find_package(Threads REQUIRED)
add_library(trg_service src/service/service.cpp src/service/workers.cpp)
add_library(trg::service ALIAS trg_service)
target_include_directories(trg_service PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
target_link_libraries(trg_service PUBLIC trg Threads::Threads)
target_compile_options(trg_service PRIVATE -Wall -Wextra)

if(TRG_BUILD_APPS)
  find_package(GDAL REQUIRED)
  find_package(yaml-cpp REQUIRED)
  find_package(nlohmann_json REQUIRED)
  find_package(CLI11 REQUIRED)
  find_package(fmt REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

  # --- I/O layer: rasters (GDAL), YAML params, path and graph exports -------------------
  find_package(ZLIB REQUIRED)
  # elevation maps from in-memory points (trg/pointcloud.hpp's elevation_from_points): needs only
  # the core, so that the ROS adapter links no GDAL or PCL
  add_library(trg_points STATIC src/io/pointcloud.cpp)
  target_link_libraries(trg_points PUBLIC trg)
  target_compile_options(trg_points PRIVATE -Wall -Wextra)
  add_library(trg_io SHARED src/io/raster.cpp src/io/params_yaml.cpp src/io/export.cpp src/io/graph_file.cpp src/io/georef.cpp
                     src/io/atomic_file.cpp src/io/load_map.cpp src/io/zones_io.cpp src/io/traversability_tif.cpp)
  add_library(trg::io ALIAS trg_io)
  target_include_directories(trg_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(trg_io PUBLIC trg trg_points PRIVATE GDAL::GDAL yaml-cpp nlohmann_json::nlohmann_json ZLIB::ZLIB)
  target_compile_definitions(trg_io PRIVATE TRG_VERSION="${PROJECT_VERSION}")
  target_compile_options(trg_io PRIVATE -Wall -Wextra)
  # point clouds: the in-memory path is trg_points; .pcd/.ply files are read with PCL's io.
  # Debian 12's PCL pulls in VTK, whose config needs MPI::MPI_C, hence the C language.
  enable_language(C)
  find_package(PCL 1.10 QUIET COMPONENTS common io)
  target_sources(trg_io PRIVATE src/io/pointcloud_pcl.cpp)  # without PCL its load_point_cloud() throws
  if(PCL_FOUND)
    message(STATUS "PCL ${PCL_VERSION}: .pcd/.ply point cloud maps enabled")
    target_link_libraries(trg_io PRIVATE ${PCL_LIBRARIES})
    target_compile_definitions(trg_io PRIVATE TRG_HAVE_PCL=1)
  else()
    message(STATUS "PCL not found: load_point_cloud() throws; elevation_from_points() works")
  endif()

  # --- pictures (cairo) ----------------------------------------------------------------
  add_library(trg_render SHARED src/render/render.cpp)
  add_library(trg::render ALIAS trg_render)
  target_link_libraries(trg_render PUBLIC trg PRIVATE trg_io PkgConfig::CAIRO)  # trg_io: atomic PNG writes
  target_compile_options(trg_render PRIVATE -Wall -Wextra)

  # --- closed-loop simulation: sensor window, pure pursuit, run records ----------------
  add_library(trg_sim src/sim/sim.cpp src/sim/record.cpp)
  add_library(trg::sim ALIAS trg_sim)
  target_include_directories(trg_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
  target_link_libraries(trg_sim PUBLIC trg nlohmann_json::nlohmann_json PRIVATE trg_io fmt::fmt)  # trg_io: atomic record writes
  target_compile_options(trg_sim PRIVATE -Wall -Wextra)

  # --- evaluation: scenarios, methods behind one interface, metrics (the paper's Sec. IV-V) --
  add_library(trg_eval src/eval/scenario.cpp src/eval/methods.cpp src/eval/metrics.cpp src/eval/prm_star.cpp
                     src/eval/traverse.cpp src/eval/thybrid.cpp)
  add_library(trg::eval ALIAS trg_eval)
  target_include_directories(trg_eval PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
  target_link_libraries(trg_eval PUBLIC trg)
  target_compile_options(trg_eval PRIVATE -Wall -Wextra)
  # --- OMPL (PRM*) ---
  # Debian's libompl-dev ships omplConfig.cmake (package "ompl"): variables only, no imported
  # target. Its OMPL_LIBRARIES also lists the boost .so links of libboost-*-dev, which
  # libompl-dev does not pull in; libompl.so names its boost runtime libraries itself, so
  # entries that do not exist are left out. Without OMPL, make_prm_star() returns nullptr.
  find_package(ompl QUIET)
  if(OMPL_FOUND)
    message(STATUS "OMPL ${OMPL_VERSION}: PRM* baseline enabled")
    set(TRG_OMPL_LIBS "")
    foreach(_lib IN LISTS OMPL_LIBRARIES)
      if(NOT IS_ABSOLUTE "${_lib}" OR EXISTS "${_lib}")
        list(APPEND TRG_OMPL_LIBS "${_lib}")
      endif()
    endforeach()
    target_include_directories(trg_eval SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
    target_link_libraries(trg_eval PRIVATE ${TRG_OMPL_LIBS})
    target_compile_definitions(trg_eval PRIVATE TRG_HAVE_OMPL=1)
  else()
    message(STATUS "OMPL not found: PRM* baseline disabled (make_prm_star returns nullptr)")
  endif()
  # --- end OMPL ---

  # --- physics traversal (MuJoCo, Debian's libmujoco-dev): terrain as a height field, robots
  # from data/robots, controllers, the evaluator; shares nothing with the planners ----------
  find_package(mujoco REQUIRED)
  add_library(trg_physics src/physics/robot.cpp src/physics/world.cpp src/physics/traverse.cpp src/physics/validate.cpp
                          src/physics/rover.cpp src/physics/quadruped.cpp)
  add_library(trg::physics ALIAS trg_physics)
  target_include_directories(trg_physics PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
  target_link_libraries(trg_physics PUBLIC trg mujoco::mujoco Threads::Threads PRIVATE Eigen3::Eigen)
  target_compile_definitions(trg_physics PRIVATE TRG_ROBOTS_DIR="${PROJECT_SOURCE_DIR}/data/robots"
                                                 TRG_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
  target_compile_options(trg_physics PRIVATE -Wall -Wextra)

  # --- trg serve: HTTP API and the viewer page (Boost.Beast + Boost.Asio from Debian, header-only)
  find_package(Boost 1.74 REQUIRED)
  add_library(trg_serve src/serve/server.cpp src/serve/http_rules.cpp src/serve/traverse_replay.cpp)
  target_include_directories(trg_serve PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
  target_link_libraries(trg_serve PUBLIC trg_service nlohmann_json::nlohmann_json PRIVATE trg_render trg_io trg_sim Boost::headers Threads::Threads)
  # Beast's string_view is std::string_view (every file that includes Beast must agree)
  target_compile_definitions(trg_serve PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW)
  target_compile_options(trg_serve PRIVATE -Wall -Wextra)

  # --- the trg command -----------------------------------------------------------------
  add_executable(trg_cli apps/trg/main.cpp apps/trg/common.cpp apps/trg/plan.cpp apps/trg/build.cpp apps/trg/sim.cpp
                       apps/trg/serve.cpp apps/trg/bench.cpp apps/trg/bench_paper.cpp apps/trg/bench_scale.cpp
                       apps/trg/traverse.cpp apps/trg/bench_physics.cpp apps/trg/progress.cpp)
  set_target_properties(trg_cli PROPERTIES OUTPUT_NAME trg)
  target_link_libraries(trg_cli PRIVATE trg trg_io trg_render trg_sim trg_eval trg_serve trg_physics CLI11::CLI11 fmt::fmt)
  # the viewer page that `trg serve` serves by default (built by `make web`)
  target_compile_definitions(trg_cli PRIVATE TRG_WEB_DIR="${PROJECT_SOURCE_DIR}/web/dist")
  target_compile_options(trg_cli PRIVATE -Wall -Wextra)
endif()

# --- the Python module `trg` (pybind11 from Debian) -------------------------------------------
option(TRG_BUILD_PYTHON "Build the Python module" ON)
if(TRG_BUILD_APPS AND TRG_BUILD_PYTHON)
  # Debian's interpreter (the one python3-numpy, -pytest and -matplotlib are for), not a pyenv one
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    message(STATUS "pybind11 ${pybind11_VERSION}, Python ${Python3_VERSION}: Python module enabled")
    # NO_EXTRAS: no LTO (GCC 12 gives false -Wstringop-overflow warnings through it, and it is slow)
    pybind11_add_module(trg_python NO_EXTRAS python/trg_module.cpp)
    set_target_properties(trg_python PROPERTIES CXX_VISIBILITY_PRESET hidden)
    set_target_properties(trg_python PROPERTIES OUTPUT_NAME trg LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python
                                                INSTALL_RPATH "$ORIGIN/../..")
    target_link_libraries(trg_python PRIVATE trg trg_io trg_service)
    target_compile_definitions(trg_python PRIVATE TRG_VERSION="${PROJECT_VERSION}")
    set(TRG_PYTHON_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages CACHE STRING "where cmake --install puts the module")
    install(TARGETS trg_python LIBRARY DESTINATION ${TRG_PYTHON_INSTALL_DIR})
  else()
    message(STATUS "pybind11 or Python development files not found: no Python module")
  endif()
endif()

# --- ROS: the node's logic without ROS (always), the ROS 1 node when roscpp is found ----------
option(TRG_BUILD_ROS "Build the ROS 1 node trg_planner_node when roscpp and the messages are found" ON)
if(TRG_BUILD_APPS)
  add_library(trg_ros_adapter src/ros_adapter/adapter.cpp)
  target_include_directories(trg_ros_adapter PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
  target_link_libraries(trg_ros_adapter PUBLIC trg trg_points PRIVATE nlohmann_json::nlohmann_json)
  target_compile_options(trg_ros_adapter PRIVATE -Wall -Wextra)
endif()
if(TRG_BUILD_APPS AND TRG_BUILD_ROS)
  # Debian's ROS 1 (libroscpp-dev, lib*-msgs-dev, libtf2-ros-dev). roscpp's catkin-generated
  # config works with plain CMake; the message packages' and tf2_ros's configs need catkin
  # (genmsg), so those are found as headers (messages are header-only) and libraries.
  find_package(roscpp QUIET)
  set(TRG_ROS_OK ${roscpp_FOUND})
  foreach(_h sensor_msgs/PointCloud2.h nav_msgs/Odometry.h nav_msgs/Path.h nav_msgs/OccupancyGrid.h
             geometry_msgs/PoseStamped.h geometry_msgs/PolygonStamped.h visualization_msgs/MarkerArray.h
             std_msgs/String.h tf2_ros/transform_listener.h)
    string(MAKE_C_IDENTIFIER "TRG_ROS_HDR_${_h}" _var)
    find_path(${_var} ${_h})
    if(NOT ${_var})
      set(TRG_ROS_OK FALSE)
    endif()
  endforeach()
  find_library(TRG_TF2_ROS_LIBRARY tf2_ros)
  find_library(TRG_TF2_LIBRARY tf2)
  if(TRG_ROS_OK AND TRG_TF2_ROS_LIBRARY AND TRG_TF2_LIBRARY)
    message(STATUS "roscpp ${roscpp_VERSION}: ROS 1 node trg_planner_node enabled")
    # the node sits in a generated ROS package (build/ros/trg_ros) so that roslaunch finds it
    # with ROS_PACKAGE_PATH=<build>/ros
    set(TRG_ROS_PACKAGE_DIR ${CMAKE_BINARY_DIR}/ros/trg_ros)
    configure_file(ros/package.xml.in ${TRG_ROS_PACKAGE_DIR}/package.xml @ONLY)
    add_executable(trg_planner_node apps/ros/trg_planner_node.cpp)
    # C++17: ROS 1's generated message headers use std::allocator<void>::rebind (gone in C++20)
    set_target_properties(trg_planner_node PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${TRG_ROS_PACKAGE_DIR} CXX_STANDARD 17)
    target_include_directories(trg_planner_node SYSTEM PRIVATE ${roscpp_INCLUDE_DIRS})
    target_link_libraries(trg_planner_node PRIVATE trg_ros_adapter trg_io ${roscpp_LIBRARIES} ${TRG_TF2_ROS_LIBRARY}
                                                   ${TRG_TF2_LIBRARY})
    target_compile_options(trg_planner_node PRIVATE -Wall -Wextra)
    # a map file as sensor_msgs/PointCloud2, to try the node without a robot (docs/ros.md)
    add_executable(trg_publish_cloud apps/ros/trg_publish_cloud.cpp)
    set_target_properties(trg_publish_cloud PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${TRG_ROS_PACKAGE_DIR} CXX_STANDARD 17)
    target_include_directories(trg_publish_cloud SYSTEM PRIVATE ${roscpp_INCLUDE_DIRS})
    target_link_libraries(trg_publish_cloud PRIVATE trg_ros_adapter trg_io ${roscpp_LIBRARIES})
    target_compile_options(trg_publish_cloud PRIVATE -Wall -Wextra)
  else()
    message(STATUS "roscpp, the ROS message headers or tf2_ros not found: no ROS node (scripts/install-deps installs them)")
  endif()
endif()

if(TRG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(TRG_BUILD_BENCH AND TRG_BUILD_APPS)
  add_subdirectory(bench)
endif()

if(TRG_BUILD_FUZZ AND TRG_BUILD_APPS)
  add_subdirectory(fuzz)
endif()

# --- install: headers, libraries, the trg command and a CMake package (find_package(trg)) --------
include(CMakePackageConfigHelpers)
set(TRG_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/trg)
install(DIRECTORY include/trg DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(TRG_INSTALL_TARGETS trg)
if(TRG_BUILD_APPS)
  list(APPEND TRG_INSTALL_TARGETS trg_points trg_io trg_render)
  set_target_properties(trg_points PROPERTIES EXPORT_NAME points)
  set_target_properties(trg_io PROPERTIES EXPORT_NAME io)
  set_target_properties(trg_render PROPERTIES EXPORT_NAME render)
  install(TARGETS trg_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # the viewer page, when built (make web): an installed trg serve finds it in share/trg/web
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/web/dist/ DESTINATION ${CMAKE_INSTALL_DATADIR}/trg/web OPTIONAL)
endif()
install(TARGETS ${TRG_INSTALL_TARGETS} EXPORT trgTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT trgTargets NAMESPACE trg:: DESTINATION ${TRG_CMAKE_DIR})
configure_package_config_file(cmake/trgConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/trgConfig.cmake
                              INSTALL_DESTINATION ${TRG_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/trgConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/trgConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/trgConfigVersion.cmake
        DESTINATION ${TRG_CMAKE_DIR})
