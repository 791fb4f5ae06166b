"""The optional parts of mptc (the extras of pyproject.toml): what each brings, whether it is
installed, and the typed error when a package of one is missing.

The core (``pip install mptc``: Pinocchio, numpy, SciPy, daqp) runs ``Controller.compute``
for a robot from the user's URDF or MJCF file. Everything else is imported where it is used,
never by ``import mptc``, inside :func:`needs`, which turns the ``ModuleNotFoundError`` of a
missing package into :class:`mptc.errors.MissingExtraError` naming the extra::

    with needs("sim"):
        import mujoco        # MissingExtraError: MuJoCo is not installed: pip install 'mptc[sim]'
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from mptc.errors import MissingExtraError, MptcError


@dataclass(frozen=True)
class Package:
    """An optional package: its import name and the name users know it by."""

    module: str
    name: str


#: extra -> the packages it brings itself (robots brings robot files, see robot_data_found)
EXTRAS: dict[str, tuple[Package, ...]] = {
    "sim": (Package("mujoco", "MuJoCo"),),
    "video": (Package("av", "PyAV"), Package("PIL", "Pillow")),
    "robots": (),
    "proxqp": (Package("proxsuite", "ProxSuite"),),
    "cli": (
        Package("matplotlib", "matplotlib"),
        Package("yaml", "PyYAML"),
        Package("pydantic", "pydantic"),
        Package("tqdm", "tqdm"),
    ),
    "sweep": (Package("pyarrow", "pyarrow"), Package("distributed", "dask distributed")),
    "view": (Package("rerun", "rerun-sdk"),),
}
#: extras that pull in others (as in pyproject.toml)
INCLUDES: dict[str, tuple[str, ...]] = {"video": ("sim",), "sweep": ("cli",)}
#: what each extra is for (mptc doctor)
PURPOSE = {
    "sim": "the MuJoCo simulator (floating-base scenarios)",
    "video": "offscreen MP4 videos (--video)",
    "robots": "the built-in robots (Talos, G1, Romeo, Solo-12, Go2, Panda, UR5) from example-robot-data",
    "proxqp": "the second QP backend (rung 3 of the QP recovery ladder)",
    "cli": "scenario files, plots and progress bars of the mptc command",
    "sweep": "robustness campaigns (mptc sweep)",
    "view": "3-D recordings of runs for rerun (--record FILE.rrd)",
}
#: what the robots extra installs: example-robot-data's robot files
ROBOT_DATA = "example-robot-data"


def packages(extra: str) -> tuple[Package, ...]:
    """The packages ``extra`` brings, with those of the extras it includes."""
    own = EXTRAS[extra]
    return own + tuple(p for inc in INCLUDES.get(extra, ()) for p in packages(inc))


@contextmanager
def needs(extra: str) -> Iterator[None]:
    """Run imports that need ``extra``: a missing package of it raises MissingExtraError
    naming the extra. Any other ImportError (a broken install) passes unchanged."""
    try:
        yield
    except ModuleNotFoundError as exc:
        top = (exc.name or "").split(".")[0]
        pkg = next((p for p in packages(extra) if p.module.split(".")[0] == top), None)
        if pkg is None:
            raise
        raise MissingExtraError(pkg.name, extra) from exc
    except MissingExtraError as exc:  # from a module of a smaller extra this one includes
        if exc.extra != extra and any(p.name == exc.package for p in packages(extra)):
            raise MissingExtraError(exc.package, extra) from exc
        raise


def robot_data_found() -> bool:
    """True when example-robot-data's robot files are found (:func:`mptc.robots.robots_dir`)."""
    from mptc.robots import robots_dir

    try:
        robots_dir()
    except MptcError:
        return False
    return True


def missing(extra: str) -> list[str]:
    """The packages of ``extra`` (and of the extras it includes) that are not installed."""
    absent = [p.name for p in packages(extra) if not _importable(p.module)]
    if extra == "robots" and not robot_data_found():
        absent.append(ROBOT_DATA)
    return absent


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a parent package missing, or a None in sys.modules
        return False
