add_library(mskstab
  mskstab/error.cpp
  mskstab/model/arm.cpp
  mskstab/model/muscles.cpp
  mskstab/model/arm_model.cpp
  mskstab/model/chain.cpp
  mskstab/model/planar_arm.cpp
  mskstab/control/controller.cpp
  mskstab/control/schedule.cpp
  mskstab/simulation/closed_loop.cpp
  mskstab/simulation/simulator.cpp
  mskstab/simulation/chain_simulator.cpp
  mskstab/simulation/sensitivity.cpp
  mskstab/simulation/batch_simulator.cpp
  mskstab/sweep/group.cpp
  mskstab/sweep/sweep.cpp
  mskstab/sweep/checkpoint.cpp
  mskstab/scenario/setup.cpp
  mskstab/stability/linearization.cpp
  mskstab/stability/lk_conditions.cpp
  mskstab/stability/characteristic.cpp
  mskstab/stability/root_count.cpp
  mskstab/stability/roots.cpp
  mskstab/stability/delay_margins.cpp
  mskstab/stability/clamped_target.cpp
  mskstab/stability/potential_scan.cpp
  mskstab/stability/maps.cpp
  mskstab/stability/analyses.cpp
  mskstab/basin/convergence.cpp
  mskstab/design/nlopt_backend.cpp
  mskstab/design/ipopt_backend.cpp
  mskstab/design/tuning.cpp
  mskstab/design/pareto.cpp
  mskstab/design/schedule_design.cpp
  mskstab/design/force_design.cpp
  mskstab/study/config.cpp
  mskstab/study/paper_study.cpp
  mskstab/io/config.cpp
  mskstab/io/output.cpp
  mskstab/io/inspect.cpp
  mskstab/io/simulation_output.cpp
  mskstab/io/study_output.cpp
  mskstab/io/stability_output.cpp
  mskstab/io/design_output.cpp
  mskstab/io/basin_output.cpp
  mskstab/io/mjcf.cpp
)
add_library(mskstab::mskstab ALIAS mskstab)
target_include_directories(mskstab PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                          $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
mskstab_project_target(mskstab)  # warnings as errors, the floating-point options (CMakeLists.txt)
# The version, for the records beside results; the library compiles in no path (io::Figures).
target_compile_definitions(mskstab PRIVATE MSKSTAB_VERSION="${PROJECT_VERSION}")
target_link_libraries(mskstab
  PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json Threads::Threads
  # Boost.Odeint, header-only, in internal/dde_solver.hpp: no public header includes it.
  PRIVATE $<BUILD_INTERFACE:Boost::headers>
  PRIVATE PkgConfig::TOMLPP PkgConfig::IPOPT NLopt::nlopt pugixml::pugixml)

# mskstab::mpi: MPI_COMM_WORLD as the group of a run's sweeps (mpi/mpi.hpp), for programs started
# by mpirun. Optional (MSKSTAB_MPI); the library itself has no MPI.
if(MSKSTAB_MPI)
  add_library(mskstab_mpi mskstab/mpi/mpi.cpp)
  add_library(mskstab::mpi ALIAS mskstab_mpi)
  set_target_properties(mskstab_mpi PROPERTIES EXPORT_NAME mpi)
  mskstab_project_target(mskstab_mpi)
  # MPI ahead of the library: Ipopt's sequential MUMPS carries a stub MPI (rank 0 of 1) that must not
  # shadow Open MPI in a program that links both (mpi/mpi.cpp checks at start).
  target_link_libraries(mskstab_mpi PUBLIC MPI::MPI_CXX mskstab PRIVATE fmt::fmt)
endif()
