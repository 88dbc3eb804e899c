find_package(benchmark REQUIRED)
add_executable(trg_bench bench_trg.cpp)
target_link_libraries(trg_bench PRIVATE trg trg_io trg_render benchmark::benchmark)
target_compile_definitions(trg_bench PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# trg_ground_bench: the ground methods against the bundled DEMs (docs/pointclouds.md's table);
# with PCL's segmentation it also runs PCL's ApproximateProgressiveMorphologicalFilter
add_executable(trg_ground_bench ground_filter.cpp)
target_link_libraries(trg_ground_bench PRIVATE trg trg_io CLI11::CLI11)
target_compile_definitions(trg_ground_bench PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
target_include_directories(trg_ground_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # dem_surface.hpp, shared with the tests
find_package(PCL 1.10 QUIET COMPONENTS common segmentation)
if(PCL_FOUND)
  target_link_libraries(trg_ground_bench PRIVATE ${PCL_LIBRARIES})
  target_compile_definitions(trg_ground_bench PRIVATE TRG_HAVE_PCL_SEGMENTATION=1)
endif()
