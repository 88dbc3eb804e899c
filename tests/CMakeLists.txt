find_package(GTest REQUIRED)
include(GoogleTest)

# core tests: no I/O libraries needed
add_executable(trg_core_tests
  test_terrain.cpp test_params.cpp test_risk.cpp test_builder.cpp test_planner.cpp test_path.cpp
  test_manager.cpp test_zones.cpp test_standing.cpp test_zones_freed_growth.cpp test_merge_boxes.cpp)
target_link_libraries(trg_core_tests PRIVATE trg GTest::gtest GTest::gtest_main)
target_include_directories(trg_core_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)  # core/merge_boxes.hpp
gtest_discover_tests(trg_core_tests DISCOVERY_TIMEOUT 60)

add_executable(trg_service_tests test_service.cpp)
target_link_libraries(trg_service_tests PRIVATE trg_service GTest::gtest GTest::gtest_main)
gtest_discover_tests(trg_service_tests DISCOVERY_TIMEOUT 60)

if(TRG_BUILD_APPS)
  add_executable(trg_io_tests test_io.cpp test_real_terrain.cpp test_render.cpp test_graph_file.cpp test_georef.cpp test_pointcloud.cpp test_bad_input.cpp
                              test_atomic_file.cpp test_load_map.cpp test_zones_io.cpp)
  target_link_libraries(trg_io_tests PRIVATE trg trg_io trg_render PkgConfig::CAIRO GDAL::GDAL nlohmann_json::nlohmann_json ZLIB::ZLIB
                                              GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_io_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  if(PCL_FOUND)  # test_pointcloud.cpp writes .pcd/.ply files with PCL
    target_link_libraries(trg_io_tests PRIVATE ${PCL_LIBRARIES})
    target_compile_definitions(trg_io_tests PRIVATE TRG_HAVE_PCL=1)
    find_package(PCL 1.10 QUIET COMPONENTS segmentation)  # and compares with PCL's ground filter
    if(PCL_SEGMENTATION_FOUND)
      target_link_libraries(trg_io_tests PRIVATE ${PCL_SEGMENTATION_LIBRARIES})
      target_compile_definitions(trg_io_tests PRIVATE TRG_HAVE_PCL_SEGMENTATION=1)
    endif()
  endif()
  gtest_discover_tests(trg_io_tests DISCOVERY_TIMEOUT 60)

  # attack pass: map and zone files that make GDAL read other files (a header naming its data
  # file, a FIFO sidecar)
  add_executable(trg_gdal_reference_tests test_gdal_references.cpp test_pointcloud_duplicates.cpp)
  target_link_libraries(trg_gdal_reference_tests PRIVATE trg trg_io GDAL::GDAL GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_gdal_reference_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(trg_gdal_reference_tests DISCOVERY_TIMEOUT 60)

  add_executable(trg_sim_tests test_sim.cpp test_sim_record.cpp)
  target_link_libraries(trg_sim_tests PRIVATE trg trg_sim trg_io GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_sim_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(trg_sim_tests DISCOVERY_TIMEOUT 60)

  add_executable(trg_eval_tests test_eval.cpp test_prm_star.cpp test_traverse.cpp test_thybrid.cpp)
  target_link_libraries(trg_eval_tests PRIVATE trg trg_eval GTest::gtest GTest::gtest_main)
  gtest_discover_tests(trg_eval_tests DISCOVERY_TIMEOUT 60)

  # physics traversal (MuJoCo): terrain, robots, evaluator, the rover's validation (bounded)
  add_executable(trg_physics_tests test_physics.cpp)
  target_link_libraries(trg_physics_tests PRIVATE trg trg_physics GTest::gtest GTest::gtest_main)
  gtest_discover_tests(trg_physics_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  # the matplotlib figures of `trg bench paper` (Fig. 8), end to end on a few scenarios
  add_test(NAME PlotBench.Fig8AndFig9FromARealRun
           COMMAND sh -c "rm -rf plot_bench && $<TARGET_FILE:trg_cli> bench paper --map ${PROJECT_SOURCE_DIR}/data/olinda_50m.tif --scenarios 2 --out plot_bench >/dev/null && /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/plot_bench.py plot_bench && test -s plot_bench/fig8_success.png && test -s plot_bench/fig9_paths.png")

  # `trg traverse` end to end and its bad input
  add_executable(trg_physics_cli_tests test_physics_cli.cpp)
  target_link_libraries(trg_physics_cli_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_physics_cli_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                            TRG_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TRG_CLI="$<TARGET_FILE:trg_cli>")
  add_dependencies(trg_physics_cli_tests trg_cli)
  gtest_discover_tests(trg_physics_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  # `trg bench paper --traversal physics`: 3 scenarios (one per sequence) per robot, every found path
  # travelled in MuJoCo; the rover's twice, on 2 threads and on 1, which must give the same physics
  # results (physics_runs.csv without its CPU-time column)
  set(_olinda ${PROJECT_SOURCE_DIR}/data/olinda_50m.tif)
  add_test(NAME PhysicsBench.RoverThreeScenariosSameOnOneAndTwoThreads
           COMMAND sh -c "rm -rf pb_rover_1 pb_rover_2 && \
$<TARGET_FILE:trg_cli> bench paper --map ${_olinda} --scenarios 1 --traversal physics --robot rover --threads 2 --out pb_rover_2 >/dev/null && \
$<TARGET_FILE:trg_cli> bench paper --map ${_olinda} --scenarios 1 --traversal physics --robot rover --threads 1 --out pb_rover_1 >/dev/null && \
cut -d, -f1-26 pb_rover_1/physics_runs.csv > pb_rover_1/p.csv && cut -d, -f1-26 pb_rover_2/physics_runs.csv > pb_rover_2/p.csv && \
cmp pb_rover_1/p.csv pb_rover_2/p.csv && test $(wc -l < pb_rover_2/physics_runs.csv) -ge 16 && grep -q ',reached,' pb_rover_2/p.csv && \
grep -q 'Physics traversal: robot .rover.' pb_rover_2/report.md && echo physics-bench-ok")
  add_test(NAME PhysicsBench.QuadrupedThreeScenarios
           COMMAND sh -c "rm -rf pb_quadruped && \
$<TARGET_FILE:trg_cli> bench paper --map ${_olinda} --scenarios 1 --traversal physics --robot quadruped --out pb_quadruped >/dev/null && \
test $(wc -l < pb_quadruped/physics_runs.csv) -ge 16 && grep -q 'Physics traversal: robot .quadruped.' pb_quadruped/report.md && \
echo physics-bench-ok")
  set_tests_properties(PhysicsBench.RoverThreeScenariosSameOnOneAndTwoThreads PhysicsBench.QuadrupedThreeScenarios PROPERTIES
                       PASS_REGULAR_EXPRESSION "physics-bench-ok" TIMEOUT 600)

  # the quadruped and its trot controller through the physics evaluator (bounded: about a minute)
  add_executable(trg_physics_quadruped_tests test_physics_quadruped.cpp)
  target_link_libraries(trg_physics_quadruped_tests PRIVATE trg trg_physics Eigen3::Eigen GTest::gtest GTest::gtest_main)
  gtest_discover_tests(trg_physics_quadruped_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

  # the progress display of the trg command (apps/trg/progress.cpp)
  add_executable(trg_progress_tests test_progress.cpp ${PROJECT_SOURCE_DIR}/apps/trg/progress.cpp)
  target_include_directories(trg_progress_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/trg)
  target_link_libraries(trg_progress_tests PRIVATE trg fmt::fmt GTest::gtest GTest::gtest_main)
  gtest_discover_tests(trg_progress_tests DISCOVERY_TIMEOUT 60)

  add_executable(trg_cli_tests test_cli.cpp test_cli_word.cpp)
  target_link_libraries(trg_cli_tests PRIVATE GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_cli_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                    TRG_CLI="$<TARGET_FILE:trg_cli>")
  add_dependencies(trg_cli_tests trg_cli)
  gtest_discover_tests(trg_cli_tests DISCOVERY_TIMEOUT 60)

  # keep-out zones, allowed areas and avoid zones in trg plan/build/sim, end to end (issue 16)
  add_executable(trg_cli_zones_tests test_cli_zones.cpp)
  target_link_libraries(trg_cli_zones_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_cli_zones_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data" TRG_CLI="$<TARGET_FILE:trg_cli>")
  add_dependencies(trg_cli_zones_tests trg_cli)
  gtest_discover_tests(trg_cli_zones_tests DISCOVERY_TIMEOUT 60)

  # the ground options for point clouds, end to end
  add_executable(trg_cli_ground_tests test_cli_ground.cpp)
  target_link_libraries(trg_cli_ground_tests PRIVATE GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_cli_ground_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data" TRG_CLI="$<TARGET_FILE:trg_cli>")
  add_dependencies(trg_cli_ground_tests trg_cli)
  gtest_discover_tests(trg_cli_ground_tests DISCOVERY_TIMEOUT 60)

  # attack pass: options accepted and silently doing nothing (each case fails until main.cpp
  # refuses them: WILL_FAIL until then, drop it with the fix)
  add_executable(trg_cli_attack_tests test_cli_attack_options.cpp)
  target_link_libraries(trg_cli_attack_tests PRIVATE GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_cli_attack_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data" TRG_CLI="$<TARGET_FILE:trg_cli>")
  add_dependencies(trg_cli_attack_tests trg_cli)
  gtest_discover_tests(trg_cli_attack_tests DISCOVERY_TIMEOUT 60 PROPERTIES WILL_FAIL TRUE)

  # the Python module: pytest, and the example end to end (Debian's python3, numpy, matplotlib)
  if(TARGET trg_python)
    add_test(NAME Python.Pytest COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
    add_test(NAME Python.ExamplePlansOnOlindaAndPlots
             COMMAND sh -c "${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/python/examples/plan_olinda.py plan_olinda.png && test -s plan_olinda.png")
    set_tests_properties(Python.Pytest Python.ExamplePlansOnOlindaAndPlots PROPERTIES
                         ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:trg_python>;MPLBACKEND=Agg")
  endif()

  add_executable(trg_serve_tests test_serve.cpp)
  target_link_libraries(trg_serve_tests PRIVATE trg trg_io trg_serve trg_sim Boost::headers nlohmann_json::nlohmann_json
                                                 GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_serve_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(trg_serve_tests DISCOVERY_TIMEOUT 60)
endif()

# `cmake --install` into a scratch prefix (no root), then an outside project finds the package,
# builds against trg::trg and trg::io and runs; the installed trg command runs too.
if(TRG_BUILD_APPS)
  set(_pkg ${CMAKE_CURRENT_BINARY_DIR}/package)
  add_test(NAME Package.InstallAndUseFromAnotherProject
           COMMAND sh -c "rm -rf ${_pkg} && cmake --install ${PROJECT_BINARY_DIR} --prefix ${_pkg}/prefix >/dev/null && \
cmake -S ${CMAKE_CURRENT_SOURCE_DIR}/package -B ${_pkg}/build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${_pkg}/prefix >/dev/null && \
cmake --build ${_pkg}/build >/dev/null && ${_pkg}/build/consumer ${PROJECT_SOURCE_DIR}/data/olinda_50m.tif ${_pkg}/g.trg && \
${_pkg}/prefix/bin/trg --version && \
{ test ! -f ${PROJECT_SOURCE_DIR}/web/dist/index.html || test -f ${_pkg}/prefix/share/trg/web/index.html; } && echo package-complete")
  set_tests_properties(Package.InstallAndUseFromAnotherProject PROPERTIES
                       PASS_REGULAR_EXPRESSION "consumer ok: plane path [0-9.]+ m.*trg 0\\.1\\.0.*package-complete" TIMEOUT 600)
endif()

# the browser viewer (web/, built by `make web`) on a real `trg serve`, in Debian's chromium through
# playwright-core from web/node_modules; saves the screenshot as an artifact under the build tree
if(TRG_BUILD_APPS)
  add_test(NAME Web.ViewerPlansAndReplans
           COMMAND node ${PROJECT_SOURCE_DIR}/tests/web/viewer.test.mjs $<TARGET_FILE:trg_cli> ${PROJECT_BINARY_DIR}/viewer.png)
  set_tests_properties(Web.ViewerPlansAndReplans PROPERTIES TIMEOUT 150)
  # big graphs by level of detail: tiles, finer tiles over the view, the view's edges when zoomed in
  add_test(NAME Web.ViewerShowsBigGraphsByLevelOfDetail
           COMMAND node ${PROJECT_SOURCE_DIR}/tests/web/lod.test.mjs $<TARGET_FILE:trg_cli> ${PROJECT_BINARY_DIR}/viewer_lod.png)
  set_tests_properties(Web.ViewerShowsBigGraphsByLevelOfDetail PROPERTIES TIMEOUT 210)
  # trg plan + trg traverse (rover, MuJoCo) + trg serve --traverse: the page replays the run
  if(TARGET trg_physics)
    add_test(NAME Web.ViewerReplaysATraverse
             COMMAND node ${PROJECT_SOURCE_DIR}/tests/web/traverse.test.mjs $<TARGET_FILE:trg_cli> ${PROJECT_BINARY_DIR}/viewer_traverse.png)
    set_tests_properties(Web.ViewerReplaysATraverse PROPERTIES TIMEOUT 250)
  endif()
endif()

# the Python module installs into the prefix too and imports from there
if(TARGET trg_python)
  set(_pypkg ${CMAKE_CURRENT_BINARY_DIR}/package_python)
  add_test(NAME Package.PythonModuleImportsFromThePrefix
           COMMAND sh -c "rm -rf ${_pypkg} && cmake --install ${PROJECT_BINARY_DIR} --prefix ${_pypkg} >/dev/null && \
cd / && PYTHONPATH=${_pypkg}/${TRG_PYTHON_INSTALL_DIR} ${Python3_EXECUTABLE} -c \"import trg, numpy; m = trg.ElevationMap(numpy.zeros((60, 60), numpy.float32), 0.05); print('installed', trg.__file__, trg.plan(m, (0.5, 1.5), (2.5, 1.5)).status)\"")
  set_tests_properties(Package.PythonModuleImportsFromThePrefix PROPERTIES
                       PASS_REGULAR_EXPRESSION "installed ${_pypkg}/.*trg.*found")
endif()

# the ROS node's logic without ROS (src/ros_adapter); with the node built, the node itself on a
# real roscore (127.0.0.1, a free port) fed by a rospy script
if(TARGET trg_ros_adapter)
  add_executable(trg_ros_adapter_tests test_ros_adapter.cpp)
  target_link_libraries(trg_ros_adapter_tests PRIVATE trg_ros_adapter trg_io nlohmann_json::nlohmann_json
                                                      GTest::gtest GTest::gtest_main)
  target_compile_definitions(trg_ros_adapter_tests PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  gtest_discover_tests(trg_ros_adapter_tests DISCOVERY_TIMEOUT 60)
endif()
if(TARGET trg_planner_node)
  add_test(NAME Ros.NodePlansFromAPointCloudMap
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ros/node_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/ros
                   ${CMAKE_CURRENT_BINARY_DIR}/ros_test)
  set_tests_properties(Ros.NodePlansFromAPointCloudMap PROPERTIES TIMEOUT 150)
endif()

# `trg bench scale` end to end on a small generated terrain: the CSV gets its header and one row
if(TARGET trg_cli)
  add_test(NAME BenchScale.SmokeWritesACsvRow
           COMMAND sh -c "rm -rf ${PROJECT_BINARY_DIR}/scale_smoke && $<TARGET_FILE:trg_cli> bench scale --size 30 --resolution 0.1 --out ${PROJECT_BINARY_DIR}/scale_smoke >/dev/null && test $(wc -l < ${PROJECT_BINARY_DIR}/scale_smoke/scale.csv) -eq 2 && grep -q '^30,0.1,90000,' ${PROJECT_BINARY_DIR}/scale_smoke/scale.csv")
  set_tests_properties(BenchScale.SmokeWritesACsvRow PROPERTIES TIMEOUT 60)
endif()
