"""The Zarr store of a scan: one array per summary over the scan's axes, chunked by block.

Layout (Zarr format 3, read by :func:`xarray.open_zarr`):
one coordinate per axis (named after its parameter, ``units`` and ``spacing``
attributes); the variables ``regime`` and ``criticality`` (int8 codes, the
legend in the attributes ``flag_values`` / ``flag_meanings`` and ``legend``),
``period``, ``amplitude``, ``v_max``, ``stick_fraction``, ``t_end``, ``k_star``,
``l1`` (float64, NaN where undefined or not computed) and ``n_steps`` (int64),
each over the axes with one chunk per block; and ``done`` (bool, one entry per
block, dimensions ``<axis>_block``), set after the block's data, so a block is
either done or recomputed.  The group attribute ``granfric_scan`` records the
canonical arguments, the model's hash and granfric's version; a store is only
continued with the same three.  The store records the model (its name and the
digest of its equations, :func:`granfric.scan.grid.model_identity`) in both,
its axes carry the units of the model's parameters, and its regime legend is
:data:`granfric.scan.blocks.REGIME_CODES` (with the code of ``"v reached 0"``).
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from granfric.model.params import ParameterError
from granfric.scan.blocks import CRITICALITY_CODES, NOT_COMPUTED, REGIME_CODES, BlockResult
from granfric.scan.grid import ScanSpec

__all__ = ["VARIABLES", "ScanStore", "StoreMismatch", "open_scan", "prepare_store"]

#: variable -> (dtype, fill value, units, description)
VARIABLES: dict[str, tuple[str, object, str, str]] = {
    "regime": ("int8", NOT_COMPUTED, "1", "attractor of the run (coded, see legend)"),
    "period": ("float64", np.nan, "s", "period of the slips (stick-slip) or of the oscillation"),
    "amplitude": ("float64", np.nan, "N", "spring-force amplitude (max - min)/2 over the window"),
    "v_max": ("float64", np.nan, "m/s", "largest slider velocity over the window"),
    "stick_fraction": ("float64", np.nan, "1", "fraction of the window spent stuck"),
    "n_steps": ("int64", -1, "1", "integration steps taken"),
    "t_end": ("float64", np.nan, "s", "run length"),
    "k_star": ("float64", np.nan, "N/m", "analytic critical stiffness (granfric.analysis.hopf.critical_stiffness; "
               "the paper's model: Eq. 9, Eq. 10 without inertia)"),
    "l1": ("float64", np.nan, "1", "first Lyapunov coefficient on the model's Hopf curve at this V"),
    "criticality": ("int8", NOT_COMPUTED, "1", "Hopf criticality from the sign of l1 (coded, see legend)"),
}
#: the attribute holding the scan's identity
META_KEY = "granfric_scan"


class StoreMismatch(ParameterError):
    """The store was made by a scan with other arguments, another model or another granfric."""


def _legend(codes: dict[str, int]) -> dict:
    full = {**codes, "not computed": NOT_COMPUTED}
    items = sorted(full.items(), key=lambda kv: kv[1])
    return {"flag_values": [v for _k, v in items], "flag_meanings": " ".join(k.replace(" ", "_") for k, _v in items),
            "legend": json.dumps({str(v): k for k, v in items})}


def _identity(spec: ScanSpec) -> dict:
    version = sys.modules["granfric"].__version__    # the package root, loaded with this module
    return {"arguments": spec.canonical(), "model_hash": spec.model_hash(), "version": version}


@dataclass
class ScanStore:
    """An open scan store (the client is its one writer).

    Attributes
    ----------
    path : str
    spec : ScanSpec
    """

    path: str
    spec: ScanSpec
    _arrays: dict | None = field(default=None, repr=False)

    def _group(self, writable: bool = True):
        import zarr
        return zarr.open_group(self.path, mode="r+" if writable else "r", zarr_format=3)

    def done_mask(self) -> np.ndarray:
        """Per block (C order over :attr:`ScanSpec.block_grid`): written."""
        return np.asarray(self._group(writable=False)["done"][...], dtype=bool).ravel()

    def missing_blocks(self) -> list[int]:
        """Indices of the blocks not written yet."""
        return [int(i) for i in np.flatnonzero(~self.done_mask())]

    def write_block(self, index: int, result: BlockResult) -> None:
        """Write block ``index`` (the first perturbation's runs), then mark it done."""
        if self._arrays is None:                  # opened once: the arrays' metadata is read once per scan
            g = self._group()
            self._arrays = {name: g[name] for name in (*VARIABLES, "done")}
        sl = self.spec.block_slices(index)
        for name in VARIABLES:
            arr = np.asarray(getattr(result, name))
            self._arrays[name][sl] = arr[0] if arr.ndim == len(sl) + 1 else arr
        self._arrays["done"][self.spec.block_position(index)] = True


def _create(path: str, spec: ScanSpec) -> None:
    import zarr
    g = zarr.open_group(path, mode="w-", zarr_format=3)
    g.attrs.update({META_KEY: _identity(spec), "title": "granfric parameter scan"})
    dims = list(spec.names)
    for a in spec.axes:
        arr = g.create_array(a.name, shape=(a.size,), chunks=(a.size,), dtype="float64", dimension_names=[a.name],
                             attributes={"units": a.unit, "spacing": a.spacing})
        arr[...] = np.asarray(a.values)
    for name, (dtype, fill, units, desc) in VARIABLES.items():
        attrs: dict = {"units": units, "long_name": desc}
        if name == "regime":
            attrs.update(_legend(REGIME_CODES))
        elif name == "criticality":
            attrs.update(_legend(CRITICALITY_CODES))
        g.create_array(name, shape=spec.shape, chunks=spec.block_shape, dtype=dtype, fill_value=fill,
                       dimension_names=dims, attributes=attrs)
    g.create_array("done", shape=spec.block_grid, chunks=spec.block_grid, dtype="bool", fill_value=False,
                   dimension_names=[f"{n}_block" for n in dims],
                   attributes={"long_name": "block written", "block_shape": list(spec.block_shape)})


def _difference(old: dict, new: dict) -> str:
    """The first field in which two identities differ, for the message."""
    a, b = json.loads(old.get("arguments", "{}")), json.loads(new["arguments"])
    if a.get("model") != b.get("model"):
        return f"{_model_text(a.get('model'))} (this scan: {_model_text(b.get('model'))})"
    if old.get("model_hash") != new["model_hash"]:
        return "other parameter values"
    if old.get("version") != new["version"]:
        return f"granfric {old.get('version')} (this is {new['version']})"
    keys = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    return f"other {keys[0]}" if keys else "other arguments"


def _model_text(ident: dict | None) -> str:
    if not ident:
        return "the paper's model"
    return f"model {ident.get('name')!r} (equations digest {ident.get('digest')})"


def prepare_store(path: str | os.PathLike, spec: ScanSpec) -> ScanStore:
    """The store at ``path`` for ``spec``: created if absent, else checked to be the same scan.

    Raises
    ------
    StoreMismatch
        The store records other arguments, parameters or version (nothing is written).
    ParameterError
        ``path`` exists and is not a scan store, or ``spec`` has two perturbations.
    """
    path = os.path.normpath(os.fspath(path))
    if len(spec.dz) != 1:
        raise ParameterError(f"a scan store takes one perturbation dz, got {len(spec.dz)}")
    if not os.path.exists(path):
        tmp = f"{path}.partial-{os.getpid()}"       # complete before it appears under its name
        _create(tmp, spec)
        os.replace(tmp, path)
        return ScanStore(path, spec)
    old = _read_identity(path)
    new = _identity(spec)
    if old != new:
        raise StoreMismatch(f"store {path!r} was made by a scan with {_difference(old, new)}: "
                            "rerun with its arguments or choose another --store")
    return ScanStore(path, spec)


def _read_identity(path: str) -> dict:
    import zarr
    try:
        g = zarr.open_group(path, mode="r")
        meta = dict(g.attrs).get(META_KEY)
    except (FileNotFoundError, ValueError, KeyError, zarr.errors.GroupNotFoundError):
        meta = None
    if not isinstance(meta, dict):
        raise ParameterError(f"{path!r} exists and is not a granfric scan store")
    return meta


def open_scan(path: str | os.PathLike, chunks="auto"):
    """The scan store at ``path`` as an :class:`xarray.Dataset`.

    ``chunks`` as :func:`xarray.open_zarr`: ``"auto"`` (default) gives dask arrays on the
    store's chunks, None lazily indexed numpy arrays (no dask).  The identity (arguments,
    model hash, version) is in ``ds.attrs["granfric_scan"]``.
    """
    import xarray as xr
    path = os.fspath(path)
    _read_identity(path)
    return xr.open_zarr(path, consolidated=False, chunks={} if chunks == "auto" else chunks)
