add_executable(mskstab_cli mskstab.cpp cmd_inspect.cpp cmd_simulate.cpp cmd_study.cpp cmd_runs.cpp)
set_target_properties(mskstab_cli PROPERTIES OUTPUT_NAME mskstab)
if(MSKSTAB_MPI)
  # Open MPI ahead of the library's dependencies: Ipopt's sequential MUMPS carries a stub MPI (rank 0
  # of 1) that must not shadow it (mpi/mpi.cpp checks at start).
  target_link_libraries(mskstab_cli PRIVATE mskstab::mpi MPI::MPI_CXX)
  target_compile_definitions(mskstab_cli PRIVATE MSKSTAB_WITH_MPI=1)
else()
  target_compile_definitions(mskstab_cli PRIVATE MSKSTAB_WITH_MPI=0)
endif()
target_link_libraries(mskstab_cli PRIVATE mskstab::mskstab CLI11::CLI11)
target_compile_definitions(mskstab_cli PRIVATE MSKSTAB_PLOT_DIR="${MSKSTAB_PLOT_DIR}" MSKSTAB_PYTHON="${MSKSTAB_PYTHON}")
mskstab_project_target(mskstab_cli)
