"""Models sent to a worker process as their MJB bytes, rebuilt there without an ``MjModel`` unpickle each.

Unpickling an ``MjModel`` costs about 0.1-0.18 ms, mostly the Python
wrapper's construction (``copy.copy`` 0.2-0.3 ms); writing one simulation's
model of a ``mujoco.batch.Batch`` into an existing model of the same layout
(``Batch.get_model(i, scratch)``) costs about 5-8 us, and ``mj_saveModel``
into a buffer about 4 us (measured, 2-core machine). :func:`pack` saves each
model's MJB bytes (models of one :func:`~physzeros.physics.mjcf.layout` as the
rows of one array); :func:`unpack` loads the first model of each layout as
the template, finds which bytes of the others differ from it, reads those
bytes as the values of the batch's per-simulation fields
(``Batch.expand(name)``: ``mujoco.batch.MODEL_FIELDS``, ``opt.<name>``) and of
``MjStatistic`` (written after ``get_model``), and writes each model into a
scratch model kept per thread and layout. Where each field lies in the MJB
is found once per layout, by flipping every byte of the field in a copy and
seeing which bytes of its MJB change (:func:`_field_map`, in the caller's :func:`pack`, so that workers
forked after it have the map).

Exactness: every rebuilt model is saved again and compared with the bytes
it was sent as, byte for byte; a model whose bytes differ (a difference no
expandable field covers, or anything else), a model with meshes, textures,
height fields, skins, flexes or plugins, and a layout of one model, are
loaded from their bytes plainly (``MjModel.from_binary_path`` on an in-memory
asset, what unpickling does), the twin (``unpack(..., rebuild=False)``).
A scratch model is overwritten by the next :func:`unpack` of its layout in
the same thread: the models are the caller's until then.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

import mujoco
from mujoco import batch as mj_batch

from physzeros.physics.mjcf import model_mjb as mjb, shares_assets

__all__ = ["Packed", "all_models", "pack", "unpack"]

#: The ``MjStatistic`` fields :func:`unpack` writes itself (``mujoco.batch`` cannot expand them).
_STAT_FIELDS = ("meaninertia", "meanmass", "meansize", "extent", "center")
#: Scratch models are kept between calls up to this many bytes of model buffers per thread.
SCRATCH_BYTES = 64 << 20


@dataclass(frozen=True)
class Packed:
    """Models as MJB bytes, for a worker's :func:`unpack`.

    Attributes
    ----------
    count : int
        Models packed.
    groups : tuple of (ndarray of int, ndarray of uint8)
        Per layout: the models' indices and their MJB bytes, one row each.
    plain : tuple of (int, object)
        The others (a model with assets or plugins, not a model at all), each with its index, as given
        (pickled as they are).
    """

    count: int
    groups: tuple
    plain: tuple


def all_models(models) -> bool:
    """Whether every entry of ``models`` is an ``MjModel`` (anything else need not pickle: a caller refuses it
    in its own process)."""
    return all(isinstance(m, mujoco.MjModel) for m in models)


def _eligible(m) -> bool:
    """Whether ``m`` is an ``MjModel`` :func:`unpack` may rebuild (no assets or plugins the batch shares)."""
    return isinstance(m, mujoco.MjModel) and not shares_assets(m)


def pack(models) -> Packed:
    """``models`` as :class:`Packed`: each eligible model's MJB bytes, grouped by layout; the rest as given."""
    from physzeros.physics.mjcf import layout

    models = list(models)
    by_key: dict = {}
    plain = []
    for i, m in enumerate(models):
        if _eligible(m):
            by_key.setdefault(layout(m), []).append(i)
        else:
            plain.append((i, m))
    groups = []
    for idx in by_key.values():
        if len(idx) < 2:  # a template alone: nothing to rebuild
            plain.extend((i, models[i]) for i in idx)
            continue
        rows = np.empty((len(idx), mujoco.mj_sizeModel(models[idx[0]])), np.uint8)
        for r, i in enumerate(idx):
            mjb(models[i], rows[r])
        _map_of(models[idx[0]], rows[0])  # here once, so that workers forked from now on have it
        groups.append((np.array(idx), rows))
    return Packed(count=len(models), groups=tuple(groups), plain=tuple(plain))


def load(row: np.ndarray) -> mujoco.MjModel:
    """A new ``MjModel`` from its MJB bytes (the plain load)."""
    return mujoco.MjModel.from_binary_path("model.mjb", {"model.mjb": row.tobytes()})


def unpack(packed: Packed, *, rebuild: bool = True) -> tuple[list, np.ndarray]:
    """The models of :func:`pack`, in their order, and which were rebuilt into scratch models.

    Parameters
    ----------
    packed : Packed
    rebuild : bool
        Rebuild each layout's models into scratch models kept per thread, the default; False loads each
        from its bytes (:func:`load`), the twin (equal MJB bytes, tested).

    Returns
    -------
    models : list
        ``packed.count`` models; every rebuilt one's MJB bytes are those it was packed as (checked).
    rebuilt : (count,) ndarray of bool
        Which models were rebuilt (the others were loaded plainly or sent as they are).
    """
    out: list = [None] * packed.count
    rebuilt = np.zeros(packed.count, bool)
    for i, m in packed.plain:
        out[i] = m
    taken: set = set()  # the scratch keys this call's groups have written into
    for idx, rows in packed.groups:
        ms, ok = _rebuilt(rows, taken) if rebuild else ([load(r) for r in rows], np.zeros(len(rows), bool))
        for r, i in enumerate(idx):
            out[int(i)] = ms[r]
        rebuilt[idx] = ok
    return out, rebuilt


#: One thread's field maps (by sizes) and scratch models (the layout, its template's MJB bytes, its models,
#: whether their MjStatistic fields were written).
_HELD = threading.local()


def _rebuilt(rows: np.ndarray, taken: set) -> tuple[list, np.ndarray]:
    """One layout's models from their MJB rows: rebuilt into scratch models where the bytes say they can be,
    checked byte for byte, else loaded plainly; and which were rebuilt.

    ``taken``: the scratch keys of the groups of this :func:`unpack` before this one (this group's is added).
    A loaded model's signature is 0, so two layouts of equal sizes (one body nested in another instead of
    a sibling's) share a key: the second group takes fresh scratch models, not the first's, which are
    the caller's.
    """
    from physzeros.physics.mjcf import layout

    n = len(rows)
    template = load(rows[0])
    key = layout(template)
    fields, owner = _map_of(template, rows[0])
    differ = np.flatnonzero((rows[1:] != rows[0]).any(axis=0)) if n > 1 else np.zeros(0, int)
    ok = np.ones(n, bool)
    uncovered = differ[owner[differ] < 0]
    if uncovered.size:  # a difference no field covers: those models are loaded plainly
        ok &= ~(rows[:, uncovered] != rows[0, uncovered]).any(axis=1)
    ks = set(owner[differ[owner[differ] >= 0]].tolist())
    held = getattr(_HELD, "scratch", None)
    # a held scratch serves where its template's bytes equal this one's outside the fields written below
    # (else, an MjVisual say, every rebuilt model would miss the byte check, in this call and the next)
    scratch = (held[2] if held is not None and held[0] == key and key not in taken
               and (owner[np.flatnonzero(held[1] != rows[0])] >= 0).all() else [])
    taken.add(key)
    # get_model writes no MjStatistic field: a held model has the values last written into it, its template's
    # unless the held flag says otherwise; written again where they may not be this template's
    stat = {k for k, f in enumerate(fields) if f[0].startswith("stat.")}
    differs = bool(ks & stat)
    if scratch and held is not None and (held[3] or any(
            not np.array_equal(held[1][f[1]:f[1] + f[2]], rows[0][f[1]:f[1] + f[2]]) for f in map(fields.__getitem__, stat))):
        ks |= stat
    touched = [fields[k] for k in sorted(ks)]
    # the flag: whether a held model's statistics may not be its template's (written, and either differing
    # or some held model, beyond this call's, not written)
    dirty = bool(ks & stat) and (differs or len(scratch) > n)
    while len(scratch) < n:
        scratch.append(load(rows[0]))
    _HELD.scratch = ((key, rows[0].copy(), scratch, dirty)
                     if len(scratch) * int(template.nbuffer) <= SCRATCH_BYTES else None)
    out: list = list(scratch[:n])
    try:
        b = mj_batch.Batch(template, n, 1)
        stats = []
        for name, off, size, dtype, shape in touched:
            values = np.ascontiguousarray(rows[:, off:off + size]).view(dtype).reshape((n,) + shape)
            if name.startswith("stat."):
                stats.append((name[5:], values.tolist()))
            else:
                b.expand(name)[...] = values
        check = np.empty_like(rows)
        for i, m in enumerate(out):
            b.get_model(i, m)
            if stats:
                m_stat = m.stat
                for attr, values in stats:
                    if isinstance(values[i], list):
                        getattr(m_stat, attr)[...] = values[i]
                    else:
                        setattr(m_stat, attr, values[i])
            mujoco.mj_saveModel(m, None, check[i])
        ok &= (check == rows).all(axis=1)
    except (ValueError, TypeError):  # a field the batch would not take after all: every model plainly
        ok[:] = False
    for j in np.flatnonzero(~ok):
        out[j] = load(rows[j])
    return out, ok


def _map_of(model: mujoco.MjModel, row: np.ndarray) -> tuple[list, np.ndarray]:
    """:func:`_field_map` of ``model`` (its MJB bytes ``row``), kept per thread by the model's sizes (the MJB's
    offsets are its sizes'; a loaded model's signature is not the original's)."""
    from physzeros.physics.mjcf import layout

    key = layout(model)[1:]
    maps = getattr(_HELD, "maps", None)
    if maps is None:
        maps = _HELD.maps = {}
    if key not in maps:
        maps[key] = _field_map(row)
    return maps[key]


def _field_map(row: np.ndarray) -> tuple[list, np.ndarray]:
    """Where each expandable field (and each ``MjStatistic`` field) lies in a model's MJB bytes ``row``.

    ``(fields, owner)``: ``fields[k] = (name, offset, nbytes, dtype, shape)``; ``owner[j]``, the index of the
    field byte ``j`` belongs to, or -1. Each field's bytes are flipped in a copy (and put back): the bytes
    of the MJB that change must be one range of the field's own size, claimed by no other field, and the
    batch must expand the field to its shape; else the field is left out (its bytes -1: a model that
    differs there is loaded plainly).
    """
    s = load(row)
    probe = mj_batch.Batch(s, 1, 1)
    owner = np.full(row.size, -1, np.int64)
    fields: list = []
    claimed = np.zeros(row.size, bool)
    names = sorted(mj_batch.MODEL_FIELDS) + [f"stat.{f}" for f in _STAT_FIELDS]
    buf = np.empty_like(row)
    for name in names:
        head, _, attr = name.partition(".")
        obj = s.opt if head == "opt" else s.stat if head == "stat" else s
        attr = attr if attr else name
        value = getattr(obj, attr, None)
        if isinstance(value, np.ndarray):
            if value.size == 0 or not value.flags.c_contiguous:
                continue
            dtype, shape = value.dtype, value.shape
            old = value.copy()
            value.view(np.uint8)[...] ^= 0xFF
            mjb(s, buf)
            value[...] = old
        elif isinstance(value, float):
            dtype, shape = np.dtype(np.float64), ()
            setattr(obj, attr, float((np.array(value).view(np.uint64) ^ np.uint64(2**64 - 1)).view(np.float64)))
            mjb(s, buf)
            setattr(obj, attr, value)
        elif isinstance(value, int) and not isinstance(value, bool):
            dtype, shape = np.dtype(np.int32), ()
            setattr(obj, attr, ~value)
            mjb(s, buf)
            setattr(obj, attr, value)
        else:
            continue
        changed = np.flatnonzero(buf != row)
        size = int(np.prod(shape, dtype=int)) * dtype.itemsize
        if changed.size != size or size == 0 or changed[-1] - changed[0] + 1 != size or claimed[changed].any():
            continue
        if head != "stat":
            try:
                if probe.expand(name).shape != (1,) + shape:
                    continue
            except ValueError:
                continue
        claimed[changed] = True
        owner[changed] = len(fields)
        fields.append((name, int(changed[0]), size, dtype, shape))
    if not np.array_equal(mjb(s), row):  # every field put back (else no map: every model plainly)
        return [], np.full(row.size, -1, np.int64)
    return fields, owner
