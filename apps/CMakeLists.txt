add_executable(mskstab_cli mskstab.cpp cmd_inspect.cpp cmd_simulate.cpp cmd_study.cpp cmd_runs.cpp)
set_target_properties(mskstab_cli PROPERTIES OUTPUT_NAME mskstab)
target_link_libraries(mskstab_cli PRIVATE mskstab::mskstab CLI11::CLI11)
target_compile_options(mskstab_cli PRIVATE -Wall -Wextra)
