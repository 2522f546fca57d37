"""Atomic writers: a failed run leaves no half-written artefact behind."""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import scipy.sparse as sp


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=suffix or path.suffix
    )
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_npz_atomic(path, compress: bool = False, **arrays) -> None:
    """Write ``arrays`` to ``path`` (``.npz``) atomically; ``compress=True`` adds zlib.

    Uncompressed by default: the workflow's arrays are mostly floating-point samples that
    zlib barely shrinks, and compressing Example 2's snapshots, operators and solution took
    1.6 s of its 10.5 s end to end (measured).
    """
    with atomic_path(path, ".npz") as tmp:
        (np.savez_compressed if compress else np.savez)(tmp, **arrays)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    return obj


def write_json_atomic(path, payload) -> None:
    with atomic_path(path, ".json") as tmp:
        tmp.write_text(json.dumps(_jsonable(payload), indent=2, sort_keys=False) + "\n")


def read_json(path):
    return json.loads(Path(path).read_text())


def save_model_npz(path, arrays: dict, matrices: dict, diagnostics: dict) -> None:
    """Atomically save dense ``arrays``, sparse ``matrices`` (as CSR parts ``<key>_data``,
    ``<key>_indices``, ``<key>_indptr``) and ``diagnostics`` (numbers or lists of numbers, as ``diag_<key>``)."""
    out = dict(arrays)
    for key, mat in matrices.items():
        mat = mat.tocsr()
        out[f"{key}_data"], out[f"{key}_indices"], out[f"{key}_indptr"] = (
            mat.data,
            mat.indices,
            mat.indptr,
        )
    out.update({f"diag_{key}": val for key, val in diagnostics.items()})
    save_npz_atomic(path, **out)


def load_sparse(f, key: str, shape) -> sp.csr_matrix:
    """The CSR matrix ``key`` of an open npz written by :func:`save_model_npz`."""
    return sp.csr_matrix((f[f"{key}_data"], f[f"{key}_indices"], f[f"{key}_indptr"]), shape=shape)


def load_diagnostics(f) -> dict:
    # a diagnostic may be a list (e.g. the logged chain's median_diffusion): keep its shape
    return {
        k[5:]: f[k].item() if f[k].ndim == 0 else f[k].tolist()
        for k in f.files
        if k.startswith("diag_")
    }
