find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per source module, mirroring src/mskstab/<module>/.
function(mskstab_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE mskstab::mskstab GTest::gtest GTest::gtest_main Boost::headers)
  mskstab_project_target(${name})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE MSKSTAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

# MuJoCo (Debian's libmujoco-dev) is the reference for the models written as MJCF: its own test
# executable, so that only it links MuJoCo. Found by its header and library: the package's CMake
# config names /usr/include/libqhull_r/, which Debian 12's libmujoco-dev does not bring.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
mskstab_add_test(test_mjcf io/test_mjcf.cpp)
target_include_directories(test_mjcf SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(test_mjcf PRIVATE ${MUJOCO_LIBRARY})
mskstab_add_test(test_model model/test_arm.cpp model/test_sincos.cpp model/test_muscles.cpp model/test_arm_model.cpp
                 model/test_chain.cpp model/test_planar_arm.cpp)
mskstab_add_test(test_control control/test_controller.cpp control/test_feedback_formulas.cpp control/test_schedule.cpp)
mskstab_add_test(test_simulation simulation/test_history.cpp simulation/test_dde_solver.cpp simulation/test_closed_loop.cpp
                 simulation/test_simulator.cpp simulation/test_batch_simulator.cpp
                 simulation/test_chain_simulator.cpp simulation/test_sensitivity.cpp)
mskstab_add_test(test_io io/test_config.cpp io/test_config_fuzz.cpp io/test_output.cpp io/test_inspect.cpp io/test_simulation_output.cpp
                 io/test_stability_output.cpp io/test_design_output.cpp io/test_study_output.cpp io/test_basin_output.cpp)
# GCC 12 under ASan at -O1 reports -Wmaybe-uninitialized inside libstdc++'s std::regex, which this
# file uses (the sanitizers cause such false positives, GCC's manual says): a warning there, not an error.
if(MSKSTAB_SANITIZE)
  set_source_files_properties(io/test_config_fuzz.cpp PROPERTIES COMPILE_OPTIONS "-Wno-error=maybe-uninitialized")
endif()

add_test(NAME cli.bad_input_and_outputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:mskstab_cli> ${PROJECT_SOURCE_DIR})
# Seeded trial of every command with generated inputs (issue 11); MSKSTAB_CLI_FUZZ_INPUTS and
# MSKSTAB_CLI_FUZZ_SEED change its size and seed.
set(MSKSTAB_CLI_FUZZ_INPUTS 600 CACHE STRING "Generated inputs of the CLI fuzz test")
set(MSKSTAB_CLI_FUZZ_MPI "")  # a command line built without MPI refuses mpirun: no MPI inputs
if(NOT MSKSTAB_MPI)
  set(MSKSTAB_CLI_FUZZ_MPI --no-mpi)
endif()
add_test(NAME cli.fuzz
         COMMAND ${MSKSTAB_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli/fuzz_cli.py $<TARGET_FILE:mskstab_cli>
                 --inputs ${MSKSTAB_CLI_FUZZ_INPUTS} ${MSKSTAB_CLI_FUZZ_MPI})
set_tests_properties(cli.fuzz PROPERTIES TIMEOUT 900)
if(MSKSTAB_SANITIZE)  # see UNTIMED_DISK in cli/fuzz_cli.py
  set_tests_properties(cli.fuzz PROPERTIES ENVIRONMENT "MSKSTAB_CLI_FUZZ_UNTIMED_DISK=1")
endif()
mskstab_add_test(test_stability stability/test_linearization.cpp stability/test_lk_conditions.cpp stability/test_maps.cpp stability/test_analyses.cpp
                 stability/test_characteristic.cpp stability/test_root_count.cpp stability/test_roots.cpp stability/test_roots_n.cpp stability/test_delay_margins.cpp stability/test_potential_scan.cpp
                 stability/test_clamped_target.cpp)
mskstab_add_test(test_sweep sweep/test_sweep.cpp sweep/test_checkpoint.cpp)
mskstab_add_test(test_basin basin/test_convergence.cpp)
mskstab_add_test(test_stop test_stop.cpp)
mskstab_add_test(test_scenario scenario/test_setup.cpp)
mskstab_add_test(test_study study/test_config.cpp study/test_paper_study.cpp)
mskstab_add_test(test_design design/test_schedule_design.cpp design/test_nlopt_backend.cpp design/test_ipopt_backend.cpp design/test_force_design.cpp
                 design/test_tuning.cpp design/test_pareto.cpp)

# Habits enforced (issue 26): the sources are clang-formatted (Debian 12's clang-format 14, which
# scripts/install-deps.sh installs; the reformat commit is in .git-blame-ignore-revs).
find_program(MSKSTAB_CLANG_FORMAT NAMES clang-format-14 clang-format)
if(NOT MSKSTAB_SANITIZE)
  add_test(NAME habits.clang_format
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/habits/check_format.sh
                   $<IF:$<BOOL:${MSKSTAB_CLANG_FORMAT}>,${MSKSTAB_CLANG_FORMAT},clang-format-14> ${PROJECT_SOURCE_DIR})
  # .clang-tidy's checks over src/ and apps/ (about 5 minutes on 2 busy cores).
  find_program(MSKSTAB_RUN_CLANG_TIDY NAMES run-clang-tidy-14 run-clang-tidy)
  find_program(MSKSTAB_CLANG_TIDY NAMES clang-tidy-14 clang-tidy)
  add_test(NAME habits.clang_tidy
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/habits/check_tidy.sh
                   $<IF:$<BOOL:${MSKSTAB_RUN_CLANG_TIDY}>,${MSKSTAB_RUN_CLANG_TIDY},run-clang-tidy-14>
                   $<IF:$<BOOL:${MSKSTAB_CLANG_TIDY}>,${MSKSTAB_CLANG_TIDY},clang-tidy-14> ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(habits.clang_tidy PROPERTIES TIMEOUT 1500)
endif()

# The README's "Library API" program, compiled and run (tests/examples/readme_examples.cmake checks
# that the README shows this very file).
add_executable(example_library_api examples/library_api.cpp)
target_link_libraries(example_library_api PRIVATE mskstab::mskstab)
mskstab_project_target(example_library_api)
add_test(NAME example.library_api COMMAND example_library_api)
set_tests_properties(example.library_api PROPERTIES PASS_REGULAR_EXPRESSION "^settled: t_s\\(1 mm\\) = [0-9.]+ s, peak tension [0-9.]+ N; linearisation stable")
add_test(NAME example.readme_shows_the_examples
         COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md -DEXAMPLES=${CMAKE_CURRENT_SOURCE_DIR}/examples
                 "-DEXTRA=${CMAKE_CURRENT_SOURCE_DIR}/package/consumer/CMakeLists.txt,${CMAKE_CURRENT_SOURCE_DIR}/package/consumer/main.cpp,${PROJECT_SOURCE_DIR}/scripts/slurm/basin.sbatch"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/examples/readme_examples.cmake)

# The Slurm example parses (docs/hpc.md: sbatch --test-only needs a Slurm controller).
add_test(NAME example.slurm_script_syntax COMMAND bash -n ${PROJECT_SOURCE_DIR}/scripts/slurm/basin.sbatch)

# Sweeps shared between MPI processes (issue 13): mpirun -np 2 and 3 against threads, bad input,
# a failing process. Not under the sanitizers (Open MPI's own allocations would be reported).
if(MSKSTAB_MPI AND NOT MSKSTAB_SANITIZE AND NOT MSKSTAB_TSAN)
  add_test(NAME mpi.shared_sweeps
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_mpi.sh $<TARGET_FILE:mskstab_cli> ${PROJECT_SOURCE_DIR}
                   ${MPIEXEC_EXECUTABLE})
  set_tests_properties(mpi.shared_sweeps PROPERTIES TIMEOUT 600 ENVIRONMENT "MSKSTAB_PYTHON=${MSKSTAB_PYTHON}")
endif()

# The installable package (issue 14): an install into a temporary prefix, and a consumer project
# built against it with find_package(mskstab). Not under the sanitizers: the consumer would need
# their link options, which the package does not carry.
if(NOT MSKSTAB_SANITIZE AND NOT MSKSTAB_TSAN)
  add_test(NAME package.find_package_consumer
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/package_test.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR}/package/consumer ${PROJECT_SOURCE_DIR}
                   $<$<BOOL:${MSKSTAB_BUILD_PYTHON}>:${MSKSTAB_PYTHON}>)
  set_tests_properties(package.find_package_consumer PROPERTIES TIMEOUT 300
                       PASS_REGULAR_EXPRESSION "^settled, peak tension [0-9.]+ N; linearisation stable, [0-9]+ stable delay interval")
endif()

# pip install --no-build-isolation . into a virtual environment, reusing this build (issue 28).
if(MSKSTAB_BUILD_PYTHON AND NOT MSKSTAB_SANITIZE AND NOT MSKSTAB_TSAN)
  add_test(NAME package.pip_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/pip_test.sh ${MSKSTAB_PYTHON}
                                            ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(package.pip_install PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "pip install: mskstab")
endif()

# The Python module's pytest suite (python/tests), one ctest per file; the timing test runs alone.
if(MSKSTAB_BUILD_PYTHON)
  foreach(suite cli_equality errors api threads package)
    add_test(NAME python.${suite}
             COMMAND ${MSKSTAB_PYTHON} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests/test_${suite}.py)
    set_tests_properties(python.${suite} PROPERTIES TIMEOUT 300 ENVIRONMENT
                         "PYTHONPATH=${MSKSTAB_PYTHON_DIR};MSKSTAB_CLI=$<TARGET_FILE:mskstab_cli>")
  endforeach()
  set_tests_properties(python.threads PROPERTIES RUN_SERIAL ON)
  # The README's "From Python" example, run in a directory of its own.
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/readme_python)
  add_test(NAME example.readme_python COMMAND ${MSKSTAB_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/examples/readme_python.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/readme_python)
  set_tests_properties(example.readme_python PROPERTIES ENVIRONMENT "PYTHONPATH=${MSKSTAB_PYTHON_DIR};MPLBACKEND=Agg"
                       PASS_REGULAR_EXPRESSION "mskstab.Outcome\\(settled.*mskstab.RootsAnalysis\\(stable.*Invalid controller: controller.delay = -1 s")
endif()

# The notebooks (issue 14) run without error, with coarse grids (MSKSTAB_NOTEBOOK_QUICK=1); make demo
# runs them in full into notebooks_out/notebooks.
if(MSKSTAB_BUILD_PYTHON)
  add_test(NAME notebooks.execute
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/run_notebooks.sh ${MSKSTAB_PYTHON_DIR} ${CMAKE_CURRENT_BINARY_DIR}/notebooks)
  set_tests_properties(notebooks.execute PROPERTIES TIMEOUT 600 ENVIRONMENT "MSKSTAB_NOTEBOOK_QUICK=1")
endif()
