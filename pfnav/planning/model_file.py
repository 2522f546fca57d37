"""A learned model in one file, for plans in other processes: :class:`PlanModel`.

A model is the operators of one backend (:mod:`pfnav.learning.backends`) on one basis, learnt from
the vehicle's snapshots: it depends on the vehicle, the basis (its shape and planning-frame
domain, sigma and cut-off) and the data settings (:data:`MODEL_SETTINGS`), not on the map,
the goal or the start (:func:`pfnav.planning.task.model_key`). The file is the operator
model's own ``.npz`` (``pfnav.learning.backends.load_model`` reads it) with one more entry,
``pfnav_model``: a JSON record of the basis, the extent it was fitted for and those
settings. It is written atomically (:func:`pfnav.io.atomic_path`).

A model fits a map when the plan's basis is the model's (the same shape, and a planning
frame domain equal to the model's: the extent's aspect ratio, not its size or position)
and the plan's settings agree with the model's on every field of :data:`MODEL_SETTINGS`;
:meth:`PlanModel.check_settings` and :meth:`PlanModel.mismatch` name both sides otherwise.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pfnav.errors import InputError
from pfnav.io import atomic_path
from pfnav.learning import backends
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.planning.settings import PlanSettings
from pfnav.planning.task import model_key
from pfnav.world.sets import Box

#: the file's record entry and its format version
RECORD_KEY = "pfnav_model"
FORMAT = 1
#: the settings a model depends on (beside the basis shape): they must match the plan's
MODEL_SETTINGS = (
    "vehicle",
    "sigma_factor",
    "cutoff",
    "samples_per_rbf",
    "seed",
    "dt",
    "regularization",
    "drop_tolerance",
    "chain_bandwidth",
    "chain_stencil",
    "frame_size",
    "n_headings",
)


@dataclass(frozen=True)
class PlanModel:
    """A learned operator model with what defines it.

    Attributes
    ----------
    operators : OperatorModel        the backend's model (``.save(path)``)
    method : str                     its backend (``"upwind"``, ``"ansdmd"``, ...)
    basis : GaussianRBFGrid          in planning-frame coordinates
    extent : tuple of 4 floats       the map extent it was fitted for (file units)
    n_rbf : int                      centres along the extent's longer side
    n_samples : int                  snapshot samples it was learnt from
    settings : dict                  the :data:`MODEL_SETTINGS` it was learnt with
    """

    operators: object
    method: str
    basis: GaussianRBFGrid
    extent: tuple
    n_rbf: int
    n_samples: int
    settings: dict

    @property
    def key(self) -> tuple:
        """The :func:`pfnav.planning.task.model_key` of the model."""
        return model_key(self.basis, PlanSettings(**self.settings), self.method)

    def describe(self) -> str:
        """One line: shape, backend, vehicle, extent."""
        e = self.extent
        return (
            f"{' x '.join(map(str, self.basis.shape))} RBFs, {self.method}, "
            f"{self.settings['vehicle']}, fitted on [{e[0]:g}, {e[1]:g}] x [{e[2]:g}, {e[3]:g}]"
        )

    # -- the file -------------------------------------------------------------------------
    def record(self) -> dict:
        """The JSON record stored beside the operators."""
        d = self.basis.domain
        return {
            "format": FORMAT,
            "method": self.method,
            "basis": {
                "shape": list(self.basis.shape),
                "lower": d.lower.tolist(),
                "upper": d.upper.tolist(),
                "periodic": list(d.periodic),
                "sigma_factor": self.basis.sigma_factor,
                "cutoff": self.basis.cutoff,
            },
            "extent": list(self.extent),
            "n_rbf": int(self.n_rbf),
            "n_samples": int(self.n_samples),
            "settings": dict(self.settings),
        }

    def save(self, path) -> Path:
        """Write the model to ``path`` (``.npz``) atomically; returns the path."""
        path = Path(path)
        if path.suffix != ".npz":
            raise InputError(f"model file {str(path)!r}; expected a path ending in .npz")
        with atomic_path(path, ".npz") as tmp:
            self.operators.save(tmp)  # the backend's own arrays, then the record beside them
            with np.load(tmp) as f:
                arrays = {k: f[k] for k in f.files}
            arrays[RECORD_KEY] = np.array(json.dumps(self.record()))
            np.savez(tmp, **arrays)
        return path

    @classmethod
    def load(cls, path) -> PlanModel:
        """Read a model written by :meth:`save`; :class:`InputError` for any other file."""
        path = Path(path)
        if not path.is_file():
            raise InputError(
                f"model file {str(path)!r} does not exist; expected a file of pfnav fit"
            )
        try:
            with np.load(path) as f:
                raw = str(f[RECORD_KEY]) if RECORD_KEY in f.files else None
        except (OSError, ValueError) as exc:
            raise InputError(f"model file {str(path)!r} is not an .npz archive ({exc})") from None
        if raw is None:
            raise InputError(
                f"model file {str(path)!r} has no {RECORD_KEY!r} record; expected a file "
                "written by 'pfnav fit' or Planner.save_model"
            )
        rec = json.loads(raw)
        if rec.get("format") != FORMAT:
            raise InputError(
                f"model file {str(path)!r} has format {rec.get('format')!r}; expected {FORMAT}"
            )
        b = rec["basis"]
        domain = Box(np.array(b["lower"]), np.array(b["upper"]), tuple(b["periodic"]))
        basis = GaussianRBFGrid(domain, tuple(b["shape"]), b["sigma_factor"], b["cutoff"])
        operators = backends.load_model(path)
        if operators.n_basis != basis.size:
            raise InputError(
                f"model file {str(path)!r}: operators on {operators.n_basis} centres but a "
                f"basis of {basis.size}; expected a file written by pfnav"
            )
        return cls(
            operators, rec["method"], basis, tuple(rec["extent"]), int(rec["n_rbf"]),
            int(rec["n_samples"]), dict(rec["settings"]),
        )  # fmt: skip

    # -- agreement with a plan ----------------------------------------------------------------
    def check_settings(self, settings: PlanSettings, source: str) -> PlanSettings:
        """``settings`` with the model's resolution (``n_rbf``), after checking that they
        agree with the model on :data:`MODEL_SETTINGS`, the backend and the resolution;
        ``source`` names the model in messages."""
        for name in MODEL_SETTINGS:
            if getattr(settings, name) != self.settings[name]:
                raise InputError(
                    f"the plan's {name} is {getattr(settings, name)!r} but the model "
                    f"{source} was learnt with {name} {self.settings[name]!r}; expected the "
                    "model's (or fit a new model)"
                )
        if settings.operators is not None and settings.operators != self.method:
            raise InputError(
                f"the plan's operators are {settings.operators!r} but the model {source} holds "
                f"{self.method!r}; expected the model's"
            )
        if settings.n_rbf not in ("auto", self.n_rbf):
            raise InputError(
                f"the plan's --rbf is {settings.n_rbf!r} but the model {source} has "
                f"{self.n_rbf} centres along the longer side; expected {self.n_rbf} or auto"
            )
        return dataclasses.replace(settings, n_rbf=self.n_rbf, operators=self.method)

    def mismatch(self, basis: GaussianRBFGrid, extent, source: str) -> InputError:
        """The error for a plan whose basis (on the map's ``extent``) is not the model's."""
        e, m = extent, self.extent
        return InputError(
            f"the map's extent [{e[0]:g}, {e[1]:g}] x [{e[2]:g}, {e[3]:g}] gives a "
            f"{' x '.join(map(str, basis.shape))} basis on the frame domain "
            f"{_box(basis.domain)}, but the model {source} is a "
            f"{' x '.join(map(str, self.basis.shape))} basis on {_box(self.basis.domain)} "
            f"(fitted on [{m[0]:g}, {m[1]:g}] x [{m[2]:g}, {m[3]:g}]); expected a map of the "
            "model's aspect ratio (or fit a model for this extent)"
        )


def _box(box: Box) -> str:
    return " x ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in zip(box.lower, box.upper, strict=True))


def model_settings(settings: PlanSettings) -> dict:
    """The :data:`MODEL_SETTINGS` of ``settings`` (JSON-ready)."""
    return {name: getattr(settings, name) for name in MODEL_SETTINGS}
