"""Build hook: the shipped problems (``problems/``) go into the package as ``synth/examples/``.

Everything else is declared in ``pyproject.toml``. ``problems/`` stays the repository's
folder (``synth run problems/seed-fig3-13.yaml`` from a clone); the wheel carries a copy,
which ``synth examples`` lists and copies out.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


class BuildWithExamples(build_py):
    """``build_py`` that also copies ``problems/**/*.yaml`` to ``<build>/synth/examples/``."""

    def run(self):
        super().run()
        source = HERE / "problems"
        if not source.is_dir():  # an sdist without them cannot ship them
            raise RuntimeError("problems/ is missing: the shipped examples cannot be packaged")
        target = Path(self.build_lib) / "synth" / "examples"
        for path in sorted(source.rglob("*.yaml")):
            dest = target / path.relative_to(source)
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, dest)


setup(cmdclass={"build_py": BuildWithExamples})
