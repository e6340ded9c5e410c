"""Build hook: ship the repository's top-level ``assets/`` inside the package as ``vega_core/assets``.

Everything else is declared in ``pyproject.toml``. The top-level ``assets/`` stays the single source (the
design, the docs and the training commands name ``assets/...``); a wheel, and so ``pip install .``, gets a
copy, which :func:`vega_core.paths.assets_dir` finds with :mod:`importlib.resources`. An editable install
copies nothing: it reads the checkout's ``assets/`` directly. Documentation-only assets (``screenshots/``)
are left out of the wheel.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
ASSETS = ROOT / "assets"
PACKAGED = Path("vega_core") / "assets"  #: inside the build (must match vega_core.paths.PACKAGED_ASSETS)
EXCLUDE = {"screenshots"}  #: top-level asset folders that stay in the repository only
PACKAGES = ("vega_core", "vega_viz")  #: the build tree's copies of these are made anew by every build


def asset_files() -> list[Path]:
    """The asset files a wheel ships, relative to ``assets/`` (sorted, so builds are reproducible)."""
    return sorted(p.relative_to(ASSETS) for p in ASSETS.rglob("*")
                  if p.is_file() and p.relative_to(ASSETS).parts[0] not in EXCLUDE and "__pycache__" not in p.parts)


class BuildPyWithAssets(build_py):
    """``build_py`` plus a copy of ``assets/`` into ``vega_core/assets`` of the build tree.

    The build tree's package folders are emptied first: a ``build/lib`` left by an earlier build would
    otherwise put modules or assets deleted since into the new wheel."""

    def run(self) -> None:
        if not getattr(self, "editable_mode", False):
            for pkg in PACKAGES:
                shutil.rmtree(Path(self.build_lib) / pkg, ignore_errors=True)
        super().run()
        if getattr(self, "editable_mode", False):  # editable: the checkout's assets/ are read in place
            return
        if not ASSETS.is_dir():
            raise FileNotFoundError(f"{ASSETS} is missing: build VEGA from a complete checkout or sdist")
        for rel in asset_files():
            dest = Path(self.build_lib) / PACKAGED / rel
            self.mkpath(str(dest.parent))
            self.copy_file(str(ASSETS / rel), str(dest))

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        return [*super().get_outputs(include_bytecode),
                *(str(Path(self.build_lib) / PACKAGED / rel) for rel in asset_files())]


if __name__ == "__main__":  # as setuptools runs it (importing this file for its helpers builds nothing)
    setup(cmdclass={"build_py": BuildPyWithAssets})
