find_package(benchmark REQUIRED)
add_executable(trg_bench bench_trg.cpp)
target_link_libraries(trg_bench PRIVATE trg trg_io trg_render benchmark::benchmark)
target_compile_definitions(trg_bench PRIVATE TRG_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
