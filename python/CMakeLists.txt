# The Python module `mskstab` (pybind11) for Debian's Python (MSKSTAB_PYTHON, /usr/bin/python3, which
# python3-numpy installs into). It lands in <build>/python: PYTHONPATH=<build>/python imports it.
set(Python_EXECUTABLE "${MSKSTAB_PYTHON}")
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

pybind11_add_module(mskstab_python src/module.cpp)
set_target_properties(mskstab_python PROPERTIES OUTPUT_NAME mskstab LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
mskstab_project_target(mskstab_python)
# toml++ turns a configuration given as a dict into the TOML the io reader validates.
target_link_libraries(mskstab_python PRIVATE mskstab::mskstab PkgConfig::TOMLPP)
target_compile_definitions(mskstab_python PRIVATE MSKSTAB_PLOT_DIR="${MSKSTAB_PLOT_DIR}" MSKSTAB_PYTHON="${MSKSTAB_PYTHON}")
set(MSKSTAB_PYTHON_DIR "${CMAKE_CURRENT_BINARY_DIR}" PARENT_SCOPE)
