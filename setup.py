"""`pip install .`: CMake builds the extension mskstab._core and the command line into a build
directory of its own (build/pip), and they are copied into the package with the figures' script.
$MSKSTAB_CMAKE_BUILD_DIR names a build directory where both are built already (the test suite's):
it is used as it is.
The version is the project's (CMakeLists.txt). No network: the C++ dependencies are Debian's
(scripts/install-deps.sh), and pip needs --no-build-isolation to use Debian's setuptools."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
VERSION = re.search(r"project\(mskstab VERSION ([0-9.]+)", (ROOT / "CMakeLists.txt").read_text()).group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        given = os.environ.get("MSKSTAB_CMAKE_BUILD_DIR")
        build = Path(given) if given else ROOT / "build" / "pip"
        if not given:
            subprocess.check_call(["cmake", "-S", str(ROOT), "-B", str(build), "-G", "Ninja",
                                   "-DCMAKE_BUILD_TYPE=Release", "-DMSKSTAB_BUILD_TESTS=OFF",
                                   "-DMSKSTAB_BUILD_BENCHMARKS=OFF", f"-DMSKSTAB_PYTHON={sys.executable}"])
            jobs = str(os.cpu_count() or 1)
            subprocess.check_call(["cmake", "--build", str(build), "-j", jobs, "--target", "mskstab_python",
                                   "mskstab_cli"])
        target = Path(self.get_ext_fullpath(ext.name))
        package = target.parent
        package.mkdir(parents=True, exist_ok=True)
        built = next((build / "python" / "mskstab").glob("_core*.so"))
        shutil.copy2(built, target)
        (package / "bin").mkdir(exist_ok=True)
        shutil.copy2(build / "apps" / "mskstab", package / "bin" / "mskstab")
        for script in ("plots.py", "figure_style.py"):  # the figures' script and what it shares with plotting
            shutil.copy2(ROOT / "scripts" / script, package / script)


setup(version=VERSION, ext_modules=[Extension("mskstab._core", sources=[])], cmdclass={"build_ext": CMakeBuild})
