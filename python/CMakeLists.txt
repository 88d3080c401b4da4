# The Python package `mskstab` for Debian's Python (MSKSTAB_PYTHON, /usr/bin/python3, which
# python3-numpy installs into): the compiled bindings `mskstab._core` (pybind11, one file per library
# module in src/) and the Python layer in mskstab/. Both land in <build>/python/mskstab, so that
# PYTHONPATH=<build>/python imports the package; `cmake --install` puts it in MSKSTAB_PYTHON_INSTALL_DIR.
set(Python_EXECUTABLE "${MSKSTAB_PYTHON}")
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(package_dir "${CMAKE_CURRENT_BINARY_DIR}/mskstab")
pybind11_add_module(mskstab_python src/module.cpp src/bind_config.cpp src/bind_model.cpp src/bind_simulation.cpp
                    src/bind_stability.cpp src/bind_basin.cpp src/bind_design.cpp)
set_target_properties(mskstab_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY "${package_dir}")
mskstab_project_target(mskstab_python)
# toml++ turns a configuration given as a dict into the TOML the io reader validates.
target_link_libraries(mskstab_python PRIVATE mskstab::mskstab PkgConfig::TOMLPP)
target_compile_definitions(mskstab_python PRIVATE MSKSTAB_PLOT_DIR="${MSKSTAB_PLOT_DIR}" MSKSTAB_PYTHON="${MSKSTAB_PYTHON}"
                                                 MSKSTAB_CLI_PATH="$<TARGET_FILE:mskstab_cli>")

# The Python layer, copied beside _core at every build.
file(GLOB python_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/mskstab/*.py" "${CMAKE_CURRENT_SOURCE_DIR}/mskstab/*.pyi"
     "${CMAKE_CURRENT_SOURCE_DIR}/mskstab/py.typed")
# The figures' script and what it shares with mskstab.plotting, beside _core.
list(APPEND python_sources "${PROJECT_SOURCE_DIR}/scripts/plots.py" "${PROJECT_SOURCE_DIR}/scripts/figure_style.py")
set(copied "")
foreach(f IN LISTS python_sources)
  get_filename_component(name "${f}" NAME)
  add_custom_command(OUTPUT "${package_dir}/${name}" COMMAND ${CMAKE_COMMAND} -E copy_if_different "${f}" "${package_dir}/${name}"
                     DEPENDS "${f}" VERBATIM)
  list(APPEND copied "${package_dir}/${name}")
endforeach()
add_custom_target(mskstab_python_files ALL DEPENDS ${copied})
add_dependencies(mskstab_python mskstab_python_files)
set(MSKSTAB_PYTHON_DIR "${CMAKE_CURRENT_BINARY_DIR}" PARENT_SCOPE)

# cmake --install: the package into lib/python3.X/site-packages under the prefix (the interpreter's
# posix_prefix scheme: with --prefix ~/.local that is the user site, which Python searches), or
# into MSKSTAB_PYTHON_INSTALL_DIR (relative to the prefix).
execute_process(COMMAND "${MSKSTAB_PYTHON}" -c "import sysconfig; import os; print(os.path.relpath(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '/P', 'base': '/P'}), '/P'))"
                OUTPUT_VARIABLE default_python_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
set(MSKSTAB_PYTHON_INSTALL_DIR "${default_python_dir}" CACHE STRING "Where cmake --install puts the Python package (relative to the prefix)")
install(TARGETS mskstab_python LIBRARY DESTINATION "${MSKSTAB_PYTHON_INSTALL_DIR}/mskstab" COMPONENT python)
install(FILES ${python_sources} DESTINATION "${MSKSTAB_PYTHON_INSTALL_DIR}/mskstab" COMPONENT python)
