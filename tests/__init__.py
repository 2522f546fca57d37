"""pfnav's tests, one folder per subpackage of :mod:`pfnav` (world, maps, learning, program,
control, baselines, planning, workflow, experiments), ``cli`` for the command line, ``core``
for the top-level modules and ``project`` for the repository's own checks (README, docs,
install, environment, notebooks, benchmarks).

Every folder is a package (it has an ``__init__.py``), so a test module is imported under
its dotted name (``tests.program.test_conic``): two folders may hold files of the same
name, and helpers shared across folders are imported as ``from tests.navigation_scene
import ...``. ``tests/conftest.py`` stops the collection of a test file in a folder without
its ``__init__.py``.
"""
