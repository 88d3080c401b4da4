find_package(benchmark REQUIRED)
add_executable(bench bench.cpp)
target_link_libraries(bench PRIVATE mskstab::mskstab benchmark::benchmark)
mskstab_project_target(bench)
