"""Ctrl-C while the ``prbcas`` command is still importing the package: one line and exit 130, no traceback.

The interrupt is made deterministic by an import hook that raises KeyboardInterrupt when a module deep in
``prbcas/__init__.py``'s imports is looked up, as a real SIGINT during those 2 s would.
"""

import subprocess
import sys

from tests.paths import REPO

HOOK = """
import sys
sys.argv = [{argv0!r}, "--help"]
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name == "prbcas.planar.modes":
            raise KeyboardInterrupt
        return None
sys.meta_path.insert(0, Interrupt())
from prbcas.cli import main
sys.exit(main())
"""


def _run(argv0):
    return subprocess.run([sys.executable, "-c", HOOK.format(argv0=argv0)], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


def test_command_interrupted_while_importing_exits_130_in_one_line():
    proc = _run("/usr/local/bin/prbcas")
    assert proc.returncode == 130
    assert proc.stderr.strip() == "prbcas: interrupted while starting; nothing was written"
    assert "Traceback" not in proc.stderr


def test_library_import_interrupted_still_raises_keyboard_interrupt():
    proc = _run("my_script.py")  # a user's program: the interrupt is theirs to handle
    assert proc.returncode != 130 and "KeyboardInterrupt" in proc.stderr
