"""``python3 -m mskstab ARGS``: the command line ``mskstab ARGS``.

The executable is, in this order: $MSKSTAB_CLI; the one installed beside the package
(``<prefix>/bin/mskstab`` of a ``cmake --install``, or ``mskstab/bin/mskstab`` inside a wheel); the
build's own (the build tree this package was built in); ``mskstab`` on PATH."""
import os
import shutil
import sys

from . import _core


def _is_program(path: str) -> bool:
    """A compiled program, not a script (pip's `mskstab` entry point is one, and runs this module)."""
    with open(path, "rb") as f:
        return f.read(4) == b"\x7fELF"


def executable() -> str:
    given = os.environ.get("MSKSTAB_CLI", "")
    if given:  # named: it must be a program, else this says so rather than running another
        if not (os.path.isfile(given) and os.access(given, os.X_OK)):
            sys.exit(f"error: MSKSTAB_CLI = {given}: not an executable file")
        return given
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, "bin", "mskstab"),
                  os.path.normpath(os.path.join(here, "..", "..", "..", "..", "bin", "mskstab")), _core._cli_path,
                  shutil.which("mskstab") or ""]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK) and _is_program(c):
            return c
    sys.exit("error: the mskstab executable was not found (set MSKSTAB_CLI to its path)")


def main() -> None:
    exe = executable()
    os.execv(exe, [exe] + sys.argv[1:])


if __name__ == "__main__":
    main()
