cmake_minimum_required(VERSION 3.22)
project(mskstab VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MSKSTAB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MSKSTAB_BUILD_BENCHMARKS "Build the Google Benchmark target 'bench'" ON)
option(MSKSTAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# The Python module needs position-independent code in the library; a sanitized module cannot be
# loaded into an unsanitized interpreter, so the asan preset turns it off.
option(MSKSTAB_BUILD_PYTHON "Build the Python module mskstab (pybind11)" ON)
# Sweeps shared between MPI processes: the separate target mskstab::mpi, linked by the command line
# only. OFF builds and tests everything else without Open MPI.
option(MSKSTAB_MPI "Build mskstab::mpi (Open MPI) and link it into the command line" ON)
option(MSKSTAB_WERROR "Treat warnings as errors in the project's own targets" ON)

option(MSKSTAB_TSAN "Build with ThreadSanitizer (the tsan preset: make tsan)" OFF)
if(MSKSTAB_TSAN)
  add_compile_options(-O1 -fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(MSKSTAB_SANITIZE)
  # float-cast-overflow is not part of "undefined"; -O1 keeps the suite fast enough for CI.
  add_compile_options(-O1 -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)            # Boost.Odeint is header-only
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(NLopt REQUIRED)
find_package(pugixml REQUIRED)  # MJCF, MuJoCo's model format (io/mjcf.hpp)
if(MSKSTAB_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)  # Open MPI: sweeps shared between processes (mpi/mpi.hpp)
endif()

# Where the command line and the Python module find the figure scripts, and which Python draws
# them (Debian's own, which python3-matplotlib installs into): compiled into those two programs,
# never into the library (io::Figures). Both can be overridden at run time with MSKSTAB_PLOT_DIR
# and MSKSTAB_PYTHON.
set(MSKSTAB_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python interpreter with matplotlib")
set(MSKSTAB_PLOT_DIR "${CMAKE_CURRENT_SOURCE_DIR}/scripts" CACHE PATH "Directory of the plotting scripts")

# The project's own build rules, for every target of its code (library, command line, tests,
# benchmarks, Python module) and exported with none: warnings, as errors; and the floating-point
# options the numbers are built with. No fused multiply-add from contraction (-ffp-contract=off):
# BatchSimulator's AVX-512 and AVX2 clones round as the baseline build does, so that a run in a batch
# is bitwise the run alone (a build for an ISA with FMA or AVX, -march=native, changes Eigen's own
# arithmetic; BatchSimulator then runs one by one). -fno-math-errno lets sqrt vectorise in the inline
# kinematics. -Wno-psabi: the lanes' packed doubles pass between inline functions, no ABI crossed, so
# GCC's note that AVX-512 would pass them differently (repeated where link-time optimisation
# compiles) does not apply. Two of GCC 12's warnings are off: -Wmissing-field-initializers reports
# every C++20 designated initializer that leaves members at their defaults ({.threads = 2}), the
# idiom of the option structs; -Wrestrict reports std::string's own copies where they are inlined
# (GCC bug 105329). -fmacro-prefix-map: __FILE__ in the messages of MSKSTAB_DEMAND is the path in
# the source tree (src/mskstab/...), so that no path of the build machine is compiled in. A consumer
# of the installed library compiles its own code as it likes.
add_library(mskstab_project_options INTERFACE)
target_compile_options(mskstab_project_options INTERFACE -Wall -Wextra -Wpedantic $<$<BOOL:${MSKSTAB_WERROR}>:-Werror>
                                                         -Wno-missing-field-initializers -Wno-restrict
                                                         -fno-math-errno -ffp-contract=off -Wno-psabi
                                                         -fmacro-prefix-map=${PROJECT_SOURCE_DIR}/=)
target_link_options(mskstab_project_options INTERFACE -Wno-psabi)
function(mskstab_project_target target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:mskstab_project_options>)
endfunction()

include(GNUInstallDirs)
add_subdirectory(src)
add_subdirectory(apps)
if(MSKSTAB_BUILD_PYTHON)
  set_target_properties(mskstab PROPERTIES POSITION_INDEPENDENT_CODE ON)  # linked into the module
  add_subdirectory(python)
endif()

# cmake --install <build> --prefix P: the library, its headers, the CMake package mskstab
# (find_package(mskstab) -> mskstab::mskstab) and the shipped data under share/mskstab.
include(CMakePackageConfigHelpers)
set(MSKSTAB_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/mskstab")
install(TARGETS mskstab EXPORT mskstabTargets ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
        INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
if(MSKSTAB_MPI)
  install(TARGETS mskstab_mpi EXPORT mskstabMpiTargets ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")
  install(EXPORT mskstabMpiTargets NAMESPACE mskstab:: DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/mskstab")
endif()
# The public headers: src/mskstab/internal (the integrator, helpers of the .cpp files) is not part
# of the API and is not installed.
install(DIRECTORY src/mskstab DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}" FILES_MATCHING PATTERN "*.hpp"
        PATTERN "internal" EXCLUDE)
install(FILES configs/paper.toml configs/own_arm.toml DESTINATION "${CMAKE_INSTALL_DATADIR}/mskstab/configs")
install(FILES scripts/plots.py scripts/figure_style.py DESTINATION "${CMAKE_INSTALL_DATADIR}/mskstab/scripts")
install(TARGETS mskstab_cli RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
# The documentation (messages cite docs/configuration.md) under share/doc/mskstab.
install(FILES README.md DESTINATION "${CMAKE_INSTALL_DOCDIR}")
install(DIRECTORY docs/ DESTINATION "${CMAKE_INSTALL_DOCDIR}/docs" FILES_MATCHING PATTERN "*.md")
install(EXPORT mskstabTargets NAMESPACE mskstab:: DESTINATION "${MSKSTAB_CMAKE_DIR}")
configure_package_config_file(cmake/mskstabConfig.cmake.in "${CMAKE_CURRENT_BINARY_DIR}/mskstabConfig.cmake"
                              INSTALL_DESTINATION "${MSKSTAB_CMAKE_DIR}" PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/mskstabConfigVersion.cmake"
                                 COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/mskstabConfig.cmake" "${CMAKE_CURRENT_BINARY_DIR}/mskstabConfigVersion.cmake"
        DESTINATION "${MSKSTAB_CMAKE_DIR}")

if(MSKSTAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MSKSTAB_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
